"""Mesh objects: trimesh.Trimesh (installed from PyPI in the test venv) and anything shaped
like Open3D's TriangleMesh (`.vertices`/`.triangles`) bake like their arrays."""

import numpy as np
import pytest

import obscura
from conftest import mesh_path

import trimesh  # noqa: E402  (a test dependency: installed by ci.sh, never skipped)


def test_a_trimesh_bakes_like_its_arrays_and_like_the_file():
    v, f = obscura.load(mesh_path("stanford-bunny"))
    mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    expected = obscura.bake_file(mesh_path("stanford-bunny"))
    assert obscura.bake(mesh).tobytes() == expected.tobytes()
    assert obscura.bake(mesh.vertices, mesh.faces).tobytes() == expected.tobytes()


def test_trimesh_primitives_bake_open_outside():
    box = trimesh.creation.box()
    values = obscura.bake(box, range="inf")
    assert values.shape == (len(box.vertices),) and np.all(values > 0.5)
    # Inverted (inside-out) box: warned about, as the CLI does.
    inverted = box.copy()
    inverted.invert()
    with pytest.warns(UserWarning, match="inside-out"):
        obscura.bake(inverted)
    with pytest.warns(UserWarning, match="flipped its normals"):
        flipped = obscura.bake(inverted, orientation="auto")
    assert flipped.tobytes() == obscura.bake(box).tobytes()


class Vector3dVector:
    """Stands in for open3d.utility.Vector3dVector/Vector3iVector: not an ndarray, but
    convertible by numpy.asarray (Open3D's are, through the buffer protocol)."""

    def __init__(self, a):
        self._a = np.asarray(a)

    def __array__(self, dtype=None, copy=None):
        return self._a if dtype is None else self._a.astype(dtype)


class TriangleMeshLike:
    """The attributes of open3d.geometry.TriangleMesh that obscura reads (Open3D itself is
    not installed in the test venv: no wheel for every Python it supports)."""

    def __init__(self, v, f):
        self.vertices = Vector3dVector(v)
        self.triangles = Vector3dVector(f.astype(np.int32))


def test_an_open3d_like_mesh_bakes_like_its_arrays():
    v, f = obscura.load(mesh_path("suzanne"))
    assert obscura.bake(TriangleMeshLike(v, f)).tobytes() == obscura.bake(v, f).tobytes()


def test_an_object_without_faces_is_a_value_error():
    with pytest.raises(ValueError, match="needs faces"):
        obscura.bake(object())
