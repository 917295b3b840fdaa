"""Files: load() and bake_file() errors map to OSError / MeshError with the CLI's messages,
and bake_texture() equals `obscura bake --texture` texel for texel."""

import struct
import zlib

import numpy as np
import pytest

import obscura
from conftest import mesh_path, run_cli


def test_a_missing_file_is_file_not_found_naming_it(tmp_path):
    p = tmp_path / "nope.obj"
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        obscura.load(p)
    with pytest.raises(OSError, match="nope.obj"):
        obscura.bake_file(p)


def test_a_directory_is_an_os_error(tmp_path):
    d = tmp_path / "dir.obj"
    d.mkdir()
    with pytest.raises(OSError, match="dir.obj"):
        obscura.load(d)


@pytest.mark.parametrize("name,text,message", [
    ("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"),
    ("syntax.obj", "v 0 0 zero\n", "line 1"),
    ("empty.obj", "", "empty"),
    ("short.stl", "solid x\n facet normal 0 0 1\n", "short.stl"),
    ("mesh.xyz", "1 2 3\n", "unknown file extension"),
])
def test_a_malformed_file_is_a_mesh_error_naming_it(tmp_path, name, text, message):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(obscura.MeshError, match=message) as e:
        obscura.load(p)
    assert isinstance(e.value, ValueError)
    assert name in str(e.value)
    with pytest.raises(obscura.MeshError):
        obscura.bake_file(p)


def test_the_cli_gives_the_same_message_for_a_malformed_file(cli, tmp_path):
    p = tmp_path / "bad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    r = run_cli(cli, "bake", p, "--raw", tmp_path / "x.f32", "-q")
    assert r.returncode == 2
    with pytest.raises(obscura.MeshError) as e:
        obscura.load(p)
    assert str(e.value) in r.stderr


def test_bake_file_refuses_unknown_options():
    with pytest.raises(TypeError, match="raise"):
        obscura.bake_file(mesh_path("suzanne"), raise_=1)


def test_compare_reports_bad_inputs():
    with pytest.raises(ValueError, match="different lengths"):
        obscura.compare(np.zeros(3, np.float32), np.zeros(4, np.float32))
    with pytest.raises(ValueError, match="1-D"):
        obscura.compare(np.zeros((3, 1)), np.zeros(3))
    with pytest.raises(FileNotFoundError):
        obscura.compare("missing.f32", np.zeros(3))


def read_gray_png(path):
    """The pixels of an 8-bit grayscale PNG (every filter type), as a (h, w) uint8 array."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
    w, h, depth, color = header[:4]
    assert (depth, color) == (8, 0), "8-bit gray expected"
    raw = zlib.decompress(idat)
    out = np.zeros((h, w), np.uint8)
    prev = np.zeros(w, np.int32)
    for y in range(h):
        ftype, row = raw[y * (w + 1)], np.frombuffer(raw, np.uint8, w, y * (w + 1) + 1)
        row = row.astype(np.int32)
        cur = np.zeros(w, np.int32)
        for x in range(w):
            a = cur[x - 1] if x else 0
            b, c = prev[x], (prev[x - 1] if x else 0)
            if ftype == 0:
                p = 0
            elif ftype == 1:
                p = a
            elif ftype == 2:
                p = b
            elif ftype == 3:
                p = (a + b) // 2
            else:
                pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
            cur[x] = (row[x] + p) & 255
        out[y], prev = cur, cur
    return out


def read_obj_uvs(path):
    """Triangles, texture coordinates and per-corner UV indices of a triangulated OBJ."""
    vt, faces, face_uvs = [], [], []
    for line in path.read_text().splitlines():
        t = line.split()
        if t and t[0] == "vt":
            vt.append([float(t[1]), float(t[2])])
        elif t and t[0] == "f":
            corners = [c.split("/") for c in t[1:]]
            assert len(corners) == 3
            faces.append([int(c[0]) - 1 for c in corners])
            face_uvs.append([int(c[1]) - 1 for c in corners])
    return np.array(faces), np.array(vt), np.array(face_uvs)


def test_bake_texture_equals_the_cli_texture(cli, tmp_path):
    path = mesh_path("spot")
    png = tmp_path / "spot.png"
    r = run_cli(cli, "bake", path, "--texture", 64, "--texture-out", png, "-q")
    assert r.returncode == 0, r.stderr
    expected = read_gray_png(png)
    v, f = obscura.load(path)
    faces, vt, face_uvs = read_obj_uvs(path)
    assert np.array_equal(faces, f)
    image = obscura.bake_texture(v, faces, vt, face_uvs, 64)
    assert image.shape == (64, 64) and image.dtype == np.float32
    gray = np.round(np.clip(image, 0, 1) * 255).astype(np.uint8)
    assert np.array_equal(gray, expected)
    assert (image < 0.9).any()  # not a blank texture


def test_bake_texture_texel_step_equals_the_cli_and_refuses_bad_steps(cli, tmp_path):
    path = mesh_path("spot")
    v, f = obscura.load(path)
    faces, vt, face_uvs = read_obj_uvs(path)
    for step in (1, 4):
        png = tmp_path / f"spot{step}.png"
        r = run_cli(cli, "bake", path, "--texture", 64, "--texel-step", step,
                    "--texture-out", png, "-q")
        assert r.returncode == 0, r.stderr
        image = obscura.bake_texture(v, faces, vt, face_uvs, 64, texel_step=step)
        gray = np.round(np.clip(image, 0, 1) * 255).astype(np.uint8)
        assert np.array_equal(gray, read_gray_png(png))
    for bad in (3, 0, -2, 128):
        with pytest.raises(ValueError):
            obscura.bake_texture(v, faces, vt, face_uvs, 16, texel_step=bad)


def test_bake_texture_refuses_bad_uvs():
    v, f = obscura.load(mesh_path("suzanne"))
    uv = np.zeros((len(v), 2))
    with pytest.raises(ValueError, match="uvs must have shape"):
        obscura.bake_texture(v, f, uv[:, :1], f, 16)
    with pytest.raises(ValueError, match="face_uvs"):
        obscura.bake_texture(v, f, uv, f[:-1], 16)
    with pytest.raises(ValueError, match="out of range"):
        obscura.bake_texture(v, f, uv[:10], f, 16)
    with pytest.raises(ValueError, match="size"):
        obscura.bake_texture(v, f, uv, f, 0)
    with pytest.raises(ValueError, match="size"):
        obscura.bake_texture(v, f, uv, f, -5)


def test_bake_texture_over_every_face_as_a_subset_is_bit_identical():
    path = mesh_path("spot")
    v, _ = obscura.load(path)
    faces, vt, face_uvs = read_obj_uvs(path)
    whole = obscura.bake_texture(v, faces, vt, face_uvs, 64)
    rows = np.arange(len(faces))
    for subset in (rows, rows[::-1], np.concatenate([rows, rows[:10]]).astype(np.int32)):
        got = obscura.bake_texture(v, faces, vt, face_uvs, 64, subset=subset)
        assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32),
                                                          whole.view(np.uint32))


def floor_and_box():
    """A 4 × 4 floor at z = 0 (8 × 8 quads, UVs over the unit square) and a closed unit box
    standing on its middle: vertices, triangles, uvs, face_uvs (the box's faces reuse UV
    triangles of the floor, so the whole layout overlaps itself; a subset of the floor never
    reads them) and the floor's rows."""
    import trimesh

    k = 9
    g = np.linspace(-2.0, 2.0, k)
    x, y = np.meshgrid(g, g)
    floor_v = np.column_stack([x.ravel(), y.ravel(), np.zeros(k * k)])
    quads = [(j * k + i, j * k + i + 1, (j + 1) * k + i + 1, (j + 1) * k + i)
             for j in range(k - 1) for i in range(k - 1)]
    floor_f = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    box_v = np.asarray(box.vertices) + [0.0, 0.0, 0.5]
    v = np.vstack([floor_v, box_v])
    f = np.vstack([floor_f, np.asarray(box.faces) + len(floor_v)])
    uvs = (floor_v[:, :2] + 2.0) / 4.0
    face_uvs = np.vstack([floor_f, floor_f[:len(box.faces)]])
    return v, f, uvs, face_uvs, np.arange(len(floor_f))


def test_a_subset_is_occluded_by_the_rest_of_the_mesh():
    v, f, uvs, face_uvs, floor = floor_and_box()
    n = 9 * 9
    # The floor alone is open everywhere.
    alone = obscura.bake_texture(v[:n], f[floor], uvs, face_uvs[floor], 32, range="inf")
    assert np.all(alone == 1.0)
    # The whole mesh's layout overlaps itself: refused when asked, else shared texels are
    # baked and counted in a warning; the floor's subset bakes, and the box occludes it.
    with pytest.raises(ValueError, match="overlaps"):
        obscura.bake_texture(v, f, uvs, face_uvs, 32, range="inf", overlap="refuse")
    with pytest.warns(UserWarning, match="overlapping UV islands"):
        obscura.bake_texture(v, f, uvs, face_uvs, 32, range="inf")
    image = obscura.bake_texture(v, f, uvs, face_uvs, 32, range="inf", subset=floor)
    c = (np.arange(32) + 0.5) / 32 * 4.0 - 2.0
    ring = np.maximum(*np.meshgrid(np.abs(c), np.abs(c)))
    under, far = ring < 0.4, ring > 1.8
    assert image[under].mean() < 0.5, image[under].mean()
    assert image[far].min() > image[under].max()
    assert image[ring > 0.6].min() < 1.0  # shaded beside the box too
    # Rows given as any integer dtype; out-of-range rows and a 2-D subset are refused.
    assert np.array_equal(image, obscura.bake_texture(v, f, uvs, face_uvs, 32, range="inf",
                                                      subset=list(floor)))
    with pytest.raises(ValueError, match="out of range"):
        obscura.bake_texture(v, f, uvs, face_uvs, 32, subset=[0, len(f)])
    with pytest.raises(ValueError, match="1-D"):
        obscura.bake_texture(v, f, uvs, face_uvs, 32, subset=floor.reshape(-1, 2))
