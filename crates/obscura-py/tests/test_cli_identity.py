"""Bit-identity with `obscura bake --raw`: for the same options, bake_file(path) and
bake(*load(path)) return exactly the bytes the CLI writes (NaN patterns included), and the
report has the CLI's keys and counts."""

import json

import numpy as np
import pytest

import obscura
from conftest import MESH_NAMES, mesh_path, run_cli

# (CLI flags, the same options as keywords, meshes).
CASES = [
    ([], {}, MESH_NAMES),
    (["--range", "inf"], {"range": "inf"}, ["cow", "suzanne", "teapot"]),
    (["--range", "0.5"], {"range": 0.5}, ["suzanne"]),
    (["--preset", "balanced"], {"preset": "balanced"}, ["stanford-bunny", "spot"]),
    (["--preset", "accurate"], {"preset": "accurate"}, ["suzanne", "cow"]),
    (["--preset", "paper", "--method", "brute"], {"preset": "paper", "method": "brute"},
     ["suzanne", "teapot"]),
    (["--method", "hierarchy", "--range", "inf"], {"method": "hierarchy", "range": "inf"},
     ["fandisk"]),
    (["--method", "rays", "--rays", "16", "--range", "0.05L"],
     {"method": "rays", "rays": 16, "range": "0.05L"}, ["spot"]),
    (["--passes", "3", "--range", "inf"], {"passes": 3, "range": "inf"}, ["teapot"]),
]
PARAMS = [(flags, kw, name) for flags, kw, names in CASES for name in names]


def cli_raw(cli, tmp_path, name, flags):
    raw = tmp_path / f"{name}.f32"
    r = run_cli(cli, "bake", mesh_path(name), "--raw", raw, "-q", *flags)
    assert r.returncode == 0, r.stderr
    return raw.read_bytes()


@pytest.mark.parametrize("flags,kw,name", PARAMS,
                         ids=[f"{n}-{' '.join(f) or 'defaults'}" for f, _, n in PARAMS])
def test_bake_file_and_bake_of_load_equal_the_cli_raw_bytes(cli, tmp_path, flags, kw, name):
    expected = cli_raw(cli, tmp_path, name, flags)
    values = obscura.bake_file(mesh_path(name), **kw)
    assert values.dtype == np.float32 and values.ndim == 1
    assert values.tobytes() == expected
    v, f = obscura.load(mesh_path(name))
    assert obscura.bake(v, f, **kw).tobytes() == expected


def test_the_default_preset_and_range_come_from_the_library():
    d = obscura.DEFAULTS
    assert d["preset"] in d["presets"]
    assert d["range"] == "L/12"
    v, f = obscura.load(mesh_path("suzanne"))
    default = obscura.bake(v, f)
    explicit = obscura.bake(v, f, preset=d["preset"], range=d["range"])
    assert default.tobytes() == explicit.tobytes()


def test_the_report_has_the_cli_keys_and_counts(cli, tmp_path):
    path = mesh_path("suzanne")
    report_path = tmp_path / "r.json"
    r = run_cli(cli, "bake", path, "--report", report_path, "-q")
    assert r.returncode == 0, r.stderr
    expected = json.loads(report_path.read_text())
    values, report = obscura.bake_file(path, return_report=True)
    assert set(report) == set(expected)
    timing = {"seconds", "peak_rss_bytes", "solve_peak_rss_bytes", "solve_added_rss_bytes"}
    def untimed(v):  # ray_counts holds a build time of its own
        return {k: x for k, x in v.items() if not k.endswith("_seconds")} \
            if isinstance(v, dict) else v

    for key in set(expected) - timing - {"written"}:
        assert untimed(report[key]) == untimed(expected[key]), key
    # The CLI wrote its report; a bake from Python writes nothing.
    assert expected["written"] == [str(report_path)] and report["written"] == []
    assert set(report["seconds"]) == set(expected["seconds"])
    # From arrays: the same counts, with "arrays" as input and format.
    _, r2 = obscura.bake(*obscura.load(path), return_report=True)
    assert r2["input"] == "arrays" and r2["format"] == "arrays"
    for key in ("vertices", "elements", "triangles", "pairs_evaluated", "method", "preset",
                "range", "mean_accessibility", "nan_vertices"):
        assert r2[key] == expected[key], key


def test_compare_equals_the_cli_compare_json(cli, tmp_path):
    name = "suzanne"
    ours = obscura.bake_file(mesh_path(name), range="inf")
    raw = tmp_path / "ours.f32"
    raw.write_bytes(ours.astype("<f4").tobytes())
    reference = mesh_path(name).parents[1] / "reference" / f"{name}.inf.f32"
    r = run_cli(cli, "compare", reference, raw, "--json")
    assert r.returncode == 0, r.stderr
    expected = json.loads(r.stdout)
    assert obscura.compare(reference, raw) == expected
    truth = np.fromfile(reference, dtype="<f4")
    got = obscura.compare(truth, ours)
    assert got == expected
    assert obscura.compare(truth.astype(np.float64), ours)["rmse"] == expected["rmse"]
