"""The Blender add-on, tested headless with Blender as a Python module (bpy 5.0.1 from PyPI,
CPython 3.11): registered, run on a plane with a cube resting on it, the AO attribute checked
against the geometry and against obscura.bake on the same world-space triangles."""

import pathlib
import sys

import numpy as np
import pytest

import bpy  # a test dependency (ci.sh installs bpy==5.0.1): never skipped
import obscura

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
import obscura_ao  # noqa: E402


@pytest.fixture()
def scene():
    """A 4 × 4 plane of 25 × 25 quads (26 × 26 vertices 0.16 apart) with a unit cube
    (6 × 6 quads a side) resting on its middle, both selected."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obscura_ao.register()
    bpy.ops.mesh.primitive_grid_add(x_subdivisions=25, y_subdivisions=25, size=4)
    plane = bpy.context.active_object
    bpy.ops.mesh.primitive_cube_add(size=1, location=(0.0, 0.0, 0.5))
    cube = bpy.context.active_object
    # Vertices 1/6 apart, so that the disk methods see the cube from the plane within L/12.
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=5)
    bpy.ops.object.mode_set(mode="OBJECT")
    for o in (plane, cube):
        o.select_set(True)
    yield plane, cube
    obscura_ao.unregister()


def ao_of(obj):
    attr = obj.data.color_attributes[obscura_ao.ATTRIBUTE]
    assert attr.domain == "POINT" and attr.data_type == "FLOAT_COLOR"
    rgba = np.empty(len(obj.data.vertices) * 4, np.float32)
    attr.data.foreach_get("color", rgba)
    rgba = rgba.reshape(-1, 4)
    assert np.array_equal(rgba[:, 0], rgba[:, 1]) and np.all(rgba[:, 3] == 1.0)
    return rgba[:, 0]


def world_arrays(obj):
    """World-space vertices and loop triangles, read here independently of the add-on."""
    mesh = obj.data
    mesh.calc_loop_triangles()
    local = np.array([v.co[:] for v in mesh.vertices], np.float64)
    m = np.array(obj.matrix_world, np.float64)
    co = local @ m[:3, :3].T + m[:3, 3]  # in float64, as the add-on transforms
    tris = np.array([t.vertices[:] for t in mesh.loop_triangles], np.int64)
    return co, tris


def test_the_operator_is_in_the_object_menu_and_the_panel_is_registered(scene):
    assert obscura_ao.menu_entry in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()
    assert hasattr(bpy.types, "VIEW3D_PT_obscura")
    assert bpy.ops.object.obscura_bake_ao.get_rna_type().name == "Bake AO (obscura)"


def test_together_bakes_the_ao_attribute_darker_at_the_contact(scene):
    plane, cube = scene
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    ao_plane, ao_cube = ao_of(plane), ao_of(cube)
    co = np.array([v.co[:] for v in plane.data.vertices])
    ring = np.max(np.abs(co[:, :2]), axis=1)
    near = (ring > 0.5) & (ring < 0.75)  # just outside the cube's footprint
    corners = np.min(np.abs(co[:, :2]), axis=1) > 1.99
    assert near.sum() >= 8 and corners.sum() == 4
    assert ao_plane[near].max() < ao_plane[corners].min(), ao_plane[near].max()
    assert ao_plane[near].mean() < ao_plane[corners].min() - 0.1, ao_plane[near].mean()
    # The values are obscura.bake of the same world-space triangles, bit for bit.
    (pv, pf), (cv, cf) = world_arrays(plane), world_arrays(cube)
    expected = obscura.bake(np.vstack([pv, cv]), np.vstack([pf, cf + len(pv)]))
    assert np.array_equal(np.concatenate([ao_plane, ao_cube]), expected)


def test_apart_each_object_is_baked_alone(scene):
    plane, cube = scene
    bpy.context.scene.obscura.together = False
    bpy.context.scene.obscura.preset = "balanced"
    bpy.context.scene.obscura.range = "inf"
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    for obj in (plane, cube):
        v, f = world_arrays(obj)
        assert np.array_equal(ao_of(obj), obscura.bake(v, f, preset="balanced", range="inf"))
    # A lone plane is fully open.
    assert np.all(ao_of(plane) == 1.0)


def test_modifiers_and_transforms_are_applied(scene):
    plane, cube = scene
    cube.rotation_euler = (0.3, 0.0, 0.7)
    cube.scale = (1.0, 1.0, 1.5)
    plane.modifiers.new("wave", "WAVE")  # deforms, keeps the vertex count
    bpy.context.view_layer.update()
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    depsgraph = bpy.context.evaluated_depsgraph_get()
    parts = [obscura_ao.world_triangles(o, depsgraph)[:2] for o in (plane, cube)]
    # The wave moved the plane's evaluated vertices off z = 0.
    assert np.abs(parts[0][0][:, 2]).max() > 1e-3
    expected = obscura.bake(np.vstack([parts[0][0], parts[1][0]]),
                            np.vstack([parts[0][1], parts[1][1] + len(parts[0][0])]))
    assert np.array_equal(np.concatenate([ao_of(plane), ao_of(cube)]), expected)


def test_a_modifier_that_changes_the_vertex_count_is_reported(scene):
    plane, cube = scene
    cube.modifiers.new("subsurf", "SUBSURF")
    bpy.context.view_layer.update()
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert obscura_ao.ATTRIBUTE in plane.data.color_attributes
    assert obscura_ao.ATTRIBUTE not in cube.data.color_attributes


def test_the_image_over_the_active_uv_map_is_bake_texture(scene):
    plane, cube = scene
    s = bpy.context.scene.obscura
    s.texture, s.texture_size = True, 32
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    img = bpy.data.images["Cube_AO"]
    assert tuple(img.size) == (32, 32)
    px = np.empty(32 * 32 * 4, np.float32)
    img.pixels.foreach_get(px)
    gray = px.reshape(32, 32, 4)[::-1, :, 0]  # Blender's rows start at the bottom
    v, f, loops, uv = obscura_ao.world_triangles(cube, bpy.context.evaluated_depsgraph_get())
    expected = obscura.bake_texture(v, f, uv, loops, 32)
    assert np.array_equal(gray, expected)


INSTALL_SCRIPT = """
import sys, bpy, addon_utils
r = bpy.ops.extensions.package_install_files(filepath=sys.argv[-1], repo="user_default",
                                             enable_on_install=True)
assert r == {"FINISHED"}, r
assert "bl_ext.user_default.obscura_ao" in {m.__name__ for m in addon_utils.modules()}
bpy.ops.mesh.primitive_cube_add()
bpy.context.active_object.select_set(True)
assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
assert "AO" in bpy.context.active_object.data.color_attributes
print("ok")
"""


def test_the_extension_zip_installs_its_bundled_wheel_and_bakes(tmp_path):
    """The zip of build.sh (OBSCURA_BLENDER_ZIP, set by ci.sh) installs through Blender's
    extension system, which installs the bundled wheel; the operator then runs."""
    import os
    import subprocess

    zip_path = os.environ.get("OBSCURA_BLENDER_ZIP")
    if not zip_path or not os.path.isfile(zip_path):
        pytest.fail("OBSCURA_BLENDER_ZIP must name the zip of integrations/blender/build.sh")
    script = tmp_path / "install.py"
    script.write_text(INSTALL_SCRIPT)
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "blender"))
    r = subprocess.run([sys.executable, str(script), zip_path], env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
    site = list((tmp_path / "blender" / "extensions").glob(
        ".local/lib/python3.*/site-packages/obscura/_obscura*.so"))
    assert site, "Blender did not install the bundled wheel"
