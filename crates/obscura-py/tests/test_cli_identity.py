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
    (["--method", "octree", "--passes", "3", "--range", "inf"],
     {"method": "octree", "passes": 3, "range": "inf"}, ["teapot"]),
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


def python_spelling(message):
    """A CLI message with its flags spelled as this package's keyword arguments: `--method
    rays` → `method="rays"`, `--flip-normals` → `flip_normals=True`, `--rays` → `rays`."""
    import re
    message = message.replace("--flip-normals", "flip_normals=True")
    message = re.sub(r"--(method|orientation) ([a-z-]+)", r'\1="\2"', message)
    return re.sub(r"--([a-z][a-z-]*)", lambda m: m.group(1).replace("-", "_"), message)


def inside_out_cube(tmp_path):
    """A closed cube wound inwards, as an OBJ file."""
    v = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    quads = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    path = tmp_path / "inside-out.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v)
                    + "".join("f " + " ".join(map(str, q[::-1])) + "\n" for q in quads))
    return path


# (CLI flags, the same options as keywords, mesh): each says something.
WARNING_CASES = [
    (["--method", "octree", "--rays", "16"], {"method": "octree", "rays": 16}, "suzanne"),
    (["--method", "rays", "--passes", "3"], {"method": "rays", "passes": 3}, "suzanne"),
    (["--orientation", "warn"], {"orientation": "warn"}, None),
    (["--orientation", "auto"], {"orientation": "auto"}, None),
    (["--method", "point-based", "--rays", "8", "--orientation", "warn"],
     {"method": "point-based", "rays": 8, "orientation": "warn"}, None),
]


@pytest.mark.parametrize("flags,kw,name", WARNING_CASES,
                         ids=[" ".join(f) for f, _, _ in WARNING_CASES])
def test_the_warnings_are_the_clis_in_the_packages_spelling(cli, tmp_path, flags, kw, name):
    import warnings
    path = mesh_path(name) if name else inside_out_cube(tmp_path)
    r = run_cli(cli, "bake", path, "--raw", tmp_path / "out.f32", *flags)
    assert r.returncode == 0, r.stderr
    said = [line.split(": ", 2)[2] for line in r.stderr.splitlines()
            if line.startswith(("obscura: note: ", "obscura: warning: "))]
    assert said, r.stderr
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        values = obscura.bake_file(path, **kw)
    assert [str(w.message) for w in caught] == [python_spelling(m) for m in said]
    assert values.tobytes() == (tmp_path / "out.f32").read_bytes()
