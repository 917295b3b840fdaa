"""What bake() accepts and refuses: every dtype and memory order gives the same values; bad
shapes, dtypes, indices, coordinates and options raise ValueError (never a crash or a
PanicException); contiguous float32/uint32 input is read in place."""

import math
import tracemalloc

import numpy as np
import pytest

import obscura
from conftest import mesh_path

INT_DTYPES = [np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32,
              np.uint64]


@pytest.fixture(scope="module")
def suzanne():
    v, f = obscura.load(mesh_path("suzanne"))  # 507 vertices: indices fit in int16
    return v, f, obscura.bake(v, f)


def small_box_on_plane(n=9):
    """A 3 × 3 plane of (n-1)² quads (n = 9: vertices 0.375 apart) with a unit cube resting
    on its middle (the last 8 vertices), as triangle arrays."""
    g = np.linspace(-1.5, 1.5, n)
    plane = np.array([[x, y, 0.0] for y in g for x in g])
    quads = [[r * n + c, r * n + c + 1, (r + 1) * n + c + 1, (r + 1) * n + c]
             for r in range(n - 1) for c in range(n - 1)]
    cube = np.array([[x, y, z] for z in (0.0, 1.0) for y in (-0.5, 0.5) for x in (-0.5, 0.5)])
    # Counter-clockwise seen from outside: bottom, top, front, back, left, right.
    cq = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    faces = quads + [[i + n * n for i in q] for q in cq]
    tris = [[q[0], q[k], q[k + 1]] for q in faces for k in (1, 2)]
    return np.vstack([plane, cube]), np.array(tris, dtype=np.uint32)


NEAR, FAR = 4 * 9 + 2, 0  # the plane vertex at (-0.75, 0, 0), a quarter from the cube; a corner


@pytest.mark.parametrize("vdtype", [np.float32, np.float64])
@pytest.mark.parametrize("order", ["C", "F"])
def test_every_float_dtype_and_order_gives_the_float64_values(suzanne, vdtype, order):
    v, f, expected64 = suzanne
    vv = np.asarray(v, dtype=vdtype, order=order)
    got = obscura.bake(vv, np.asarray(f, order=order))
    if vdtype == np.float64:
        assert got.tobytes() == expected64.tobytes()
    else:
        # float32 positions are other positions: the same as baking them widened to f64.
        assert got.tobytes() == obscura.bake(vv.astype(np.float64), f).tobytes()


@pytest.mark.parametrize("idtype", [d for d in INT_DTYPES if np.iinfo(d).max > 507],
                         ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("order", ["C", "F"])
def test_every_integer_dtype_and_order_gives_the_same_values(suzanne, idtype, order):
    v, f, expected = suzanne
    got = obscura.bake(v, np.asarray(f, dtype=idtype, order=order))
    assert got.tobytes() == expected.tobytes()


@pytest.mark.parametrize("order", ["C", "F"])
def test_int8_and_uint8_faces_index_a_small_mesh(order):
    v, f = small_box_on_plane()  # 89 vertices
    expected = obscura.bake(v, f, method="rays")
    for dt in (np.int8, np.uint8):
        got = obscura.bake(v, np.asarray(f, dtype=dt, order=order), method="rays")
        assert got.tobytes() == expected.tobytes()


def test_strided_views_and_lists_give_the_same_values(suzanne):
    v, f, expected = suzanne
    wide = np.zeros((len(v), 6))
    wide[:, ::2] = v
    assert obscura.bake(wide[:, ::2], f).tobytes() == expected.tobytes()
    assert obscura.bake(v.tolist(), f.tolist()).tobytes() == expected.tobytes()


def test_quads_are_fan_triangulated_like_a_files_polygons():
    v, tris = small_box_on_plane()
    quads = tris.reshape(-1, 6)[:, [0, 1, 2, 5]]  # (a,b,c),(a,c,d) -> (a,b,c,d)
    assert obscura.bake(v, quads).tobytes() == obscura.bake(v, tris).tobytes()


def test_unused_vertices_are_nan_and_keep_the_input_order():
    v, f = small_box_on_plane()
    extra = np.vstack([v, [[9.0, 9.0, 9.0]]])
    values = obscura.bake(extra, f, method="rays")
    assert values.shape == (len(extra),)
    assert math.isnan(values[-1]) and np.isfinite(values[:-1]).all()
    # A plane vertex beside the cube is darker than a far corner.
    assert values[NEAR] < values[FAR] - 0.05, (values[NEAR], values[FAR])


def test_contiguous_float32_and_uint32_input_is_not_copied():
    # 2 M vertices, one triangle: the conversion dominates, the bake is instant. tracemalloc
    # sees every numpy allocation, so a copy of the 24 MB array would show.
    n = 2_000_000
    v = np.random.default_rng(1).random((n, 3), dtype=np.float32)
    f = np.array([[0, 1, 2]], dtype=np.uint32)
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        values = obscura.bake(v, f)
        peak = tracemalloc.get_traced_memory()[1] - base
        # The control: a list input goes through numpy.asarray, a copy the same check sees.
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        obscura.bake(v[:50_000].tolist(), f)
        list_peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert values.shape == (n,)
    assert peak < 1_000_000, f"{peak} bytes allocated by numpy for a {v.nbytes}-byte input"
    assert list_peak > 50_000 * 3 * 8, "the control should have seen the list's conversion"


BAD_ARRAYS = [
    ("vertices (n, 2)", lambda v, f: (v[:, :2], f), "vertices must have shape (n, 3)"),
    ("vertices 1-D", lambda v, f: (v.ravel(), f), "vertices must have shape (n, 3)"),
    ("vertices 3-D", lambda v, f: (v[None], f), "vertices must have shape (n, 3)"),
    ("vertices int", lambda v, f: (v.astype(np.int64), f), "float32 or float64"),
    ("vertices float16", lambda v, f: (v.astype(np.float16), f), "float32 or float64"),
    ("vertices complex", lambda v, f: (v.astype(complex), f), "float32 or float64"),
    ("faces (m, 2)", lambda v, f: (v, f[:, :2]), "faces must have shape (m, 3)"),
    ("faces 1-D", lambda v, f: (v, f.ravel()), "faces must have shape"),
    ("faces float", lambda v, f: (v, f.astype(np.float64)), "integer array"),
    ("faces bool", lambda v, f: (v, f.astype(bool)), "integer array"),
    ("index too large", lambda v, f: (v, np.vstack([f, [[0, 1, len(v)]]])), "out of range"),
    ("negative index", lambda v, f: (v, np.vstack([f.astype(np.int64), [[0, -1, 2]]])),
     "out of range"),
    ("NaN vertex", lambda v, f: (np.vstack([v, [[np.nan, 0, 0]]]), f), "not finite"),
    ("infinite vertex", lambda v, f: (np.vstack([v, [[0, np.inf, 0]]]), f), "not finite"),
    ("no vertices, no faces", lambda v, f: (np.zeros((0, 3)), np.zeros((0, 3), np.uint32)),
     "no surface elements"),
    ("no faces", lambda v, f: (v, np.zeros((0, 3), np.uint32)), "no surface elements"),
    ("only degenerate faces", lambda v, f: (v, np.array([[0, 0, 1], [2, 2, 2]])),
     "no surface elements"),
    ("ragged list", lambda v, f: (v, [[0, 1, 2], [0, 1]]), "faces"),
    ("a string", lambda v, f: ("vertices", f), "vertices"),
]


@pytest.mark.parametrize("make,message", [(m, s) for _, m, s in BAD_ARRAYS],
                         ids=[n for n, _, _ in BAD_ARRAYS])
def test_bad_arrays_raise_value_error(make, message):
    v, f = small_box_on_plane()
    vv, ff = make(v, f)
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        obscura.bake(vv, ff)


BAD_OPTIONS = [
    ({"preset": "fastest"}, "unknown preset"),
    ({"method": "raytrace"}, "unknown method"),
    ({"range": "L/0"}, "bad range"),
    ({"range": "far"}, "bad range"),
    ({"range": -1.0}, "positive distance"),
    ({"range": 0}, "positive distance"),
    ({"range": float("nan")}, "positive distance"),
    ({"range": [1]}, "range must be"),
    ({"rays": 0, "method": "rays"}, "rays must be between 1 and 65536"),
    ({"rays": -3}, "rays must be between"),
    ({"passes": 17}, "passes must be between 1 and 16"),
    ({"threads": 0}, "threads must be between 1 and 1024"),
    ({"orientation": "flip"}, "unknown orientation"),
]


@pytest.mark.parametrize("kw,message", BAD_OPTIONS, ids=[str(k) for k, _ in BAD_OPTIONS])
def test_bad_options_raise_value_error(kw, message):
    v, f = small_box_on_plane()
    with pytest.raises(ValueError, match=message):
        obscura.bake(v, f, **kw)


def test_a_bake_of_arrays_with_degenerate_triangles_warns_like_the_cli():
    v, f = small_box_on_plane()
    with pytest.warns(UserWarning, match="dropped 1 degenerate triangles"):
        values = obscura.bake(v, np.vstack([f, [[0, 0, 1]]]))
    assert values.tobytes() == obscura.bake(v, f).tobytes()


def test_range_accepts_the_cli_strings_and_numbers():
    v, f = small_box_on_plane()
    assert obscura.bake(v, f, range="inf").tobytes() == \
        obscura.bake(v, f, range=math.inf).tobytes()
    assert obscura.bake(v, f, range="2.5").tobytes() == obscura.bake(v, f, range=2.5).tobytes()
    assert obscura.bake(v, f, range="L/12").tobytes() == obscura.bake(v, f).tobytes()


def test_flip_normals_bakes_the_other_side():
    v, f = small_box_on_plane()
    a = obscura.bake(v, f, method="rays")
    b = obscura.bake(v, f, method="rays", flip_normals=True)
    assert b.tobytes() == obscura.bake(v, f[:, [0, 2, 1]], method="rays").tobytes()
    assert a.tobytes() != b.tobytes()
