"""The Blender add-on, tested headless with Blender as a Python module (bpy 5.0.1 from PyPI,
CPython 3.11): registered, run on a plane with a cube resting on it, the AO attribute checked
against the geometry and against obscura.bake on the same world-space triangles."""

import pathlib
import sys
import time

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
    plane.name = "Plane"  # its image is then "Plane_AO"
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


def image_of(name, size):
    """The gray values of image `name`, row 0 at the top (as obscura.bake_texture returns)."""
    img = bpy.data.images[name]
    assert tuple(img.size) == (size, size)
    px = np.empty(size * size * 4, np.float32)
    img.pixels.foreach_get(px)
    px = px.reshape(size, size, 4)[::-1]  # Blender's rows start at the bottom
    assert np.array_equal(px[..., 0], px[..., 1]) and np.all(px[..., 3] == 1.0)
    return px[..., 0]


def test_apart_the_image_over_the_active_uv_map_is_bake_texture_of_the_object(scene):
    plane, cube = scene
    s = bpy.context.scene.obscura
    s.texture, s.texture_size, s.together = True, 32, False
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    v, f, loops, uv = obscura_ao.world_triangles(cube, bpy.context.evaluated_depsgraph_get())
    assert np.array_equal(image_of("Cube_AO", 32), obscura.bake_texture(v, f, uv, loops, 32))
    # The plane alone is open: its image is white (what "Together" gave before it baked the
    # images against the whole selection).
    assert np.all(image_of("Plane_AO", 32) == 1.0)


def plane_texel_rings(size):
    """For the plane's `size` × `size` image (row 0 at the top), the world-space max(|x|, |y|)
    at each texel centre: the grid primitive maps its 4 × 4 square onto the unit UV square."""
    c = (np.arange(size) + 0.5) / size * 4.0 - 2.0
    x, y = np.meshgrid(c, c[::-1])
    return np.maximum(np.abs(x), np.abs(y))


def test_together_the_images_are_occluded_by_every_selected_object(scene):
    plane, cube = scene
    s = bpy.context.scene.obscura
    s.texture, s.texture_size = True, 64
    assert s.together
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    ao = image_of("Plane_AO", 64)
    ring = plane_texel_rings(64)
    # Just outside the cube's footprint, shaded; far from it, open. (Under the cube the plane
    # touches the cube's bottom face, coincident surfaces no method resolves: not checked.)
    near, far = (ring > 0.5) & (ring < 0.75), ring > 1.8
    assert near.sum() > 50 and far.sum() > 50
    assert ao[far].min() > 0.99, ao[far].min()
    assert ao[near].mean() < ao[far].mean() - 0.2, (ao[near].mean(), ao[far].mean())
    assert ao[near].max() < ao[far].min(), (ao[near].max(), ao[far].min())
    # Each image is bake_texture of the whole selection, over that object's faces.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    parts = [obscura_ao.world_triangles(o, depsgraph) for o in (plane, cube)]
    v = np.vstack([parts[0][0], parts[1][0]])
    f = np.vstack([parts[0][1], parts[1][1] + len(parts[0][0])])
    uv = np.vstack([parts[0][3], parts[1][3]])
    corners = np.vstack([parts[0][2], parts[1][2] + len(parts[0][3])])
    m = len(parts[0][1])
    assert np.array_equal(ao, obscura.bake_texture(v, f, uv, corners, 64,
                                                   subset=np.arange(m)))
    assert np.array_equal(image_of("Cube_AO", 64), obscura.bake_texture(
        v, f, uv, corners, 64, subset=np.arange(m, len(f))))


def test_an_object_without_uv_map_still_occludes_the_images_of_the_others(scene):
    plane, cube = scene
    while cube.data.uv_layers:
        cube.data.uv_layers.remove(cube.data.uv_layers[0])
    cube.data.update()  # else the evaluated mesh keeps the UV map
    bpy.context.view_layer.update()
    s = bpy.context.scene.obscura
    s.texture, s.texture_size = True, 32
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert "Cube_AO" not in bpy.data.images
    ao, ring = image_of("Plane_AO", 32), plane_texel_rings(32)
    near, far = (ring > 0.5) & (ring < 0.75), ring > 1.8
    assert ao[near].mean() < ao[far].mean() - 0.2, (ao[near].mean(), ao[far].mean())


class Reports:
    """Collects BakeJob.finish's reports."""

    def __init__(self):
        self.messages = []

    def __call__(self, kind, message):
        self.messages.append((set(kind), message))


def test_the_operator_is_modal_with_a_synchronous_path_in_background_mode(scene):
    op = obscura_ao.OBJECT_OT_obscura_bake_ao
    assert callable(op.invoke) and callable(op.modal) and callable(op.cancel)
    # Blender as a module runs in background mode, with no event loop: invoking bakes at once.
    assert bpy.app.background
    assert bpy.ops.object.obscura_bake_ao("INVOKE_DEFAULT") == {"FINISHED"}
    assert obscura_ao.ATTRIBUTE in scene[0].data.color_attributes


def test_the_job_bakes_in_a_worker_thread_and_writes_on_finish(scene):
    """The modal operator's steps, driven by hand: start, poll until done, finish."""
    import threading
    import types

    plane, cube = scene
    s = bpy.context.scene.obscura
    s.texture, s.texture_size = True, 32
    job = obscura_ao.BakeJob.from_context(bpy.context)
    threads = []

    def recorded(name):
        def call(*args, **kwargs):
            threads.append(threading.get_ident())
            return getattr(obscura, name)(*args, **kwargs)
        return call

    # The same job with the package's calls recorded: where do they run?
    job = obscura_ao.BakeJob(types.SimpleNamespace(bake=recorded("bake"),
                                                   bake_texture=recorded("bake_texture")),
                             s, job.parts, job.warnings)
    assert [step[0][0] for step in job.steps] == ["attribute", "image", "image"]
    job.start()
    while job.poll():
        time.sleep(0.01)
    assert len(threads) == 3 and threading.get_ident() not in threads
    assert job.fraction == 1.0 and not job.cancelled and job.error is None
    # Nothing is written before finish (on the main thread).
    assert obscura_ao.ATTRIBUTE not in plane.data.color_attributes
    assert "Plane_AO" not in bpy.data.images
    reports = Reports()
    assert job.finish(reports) == {"FINISHED"}
    assert any("INFO" in k for k, _ in reports.messages)
    ao_modal = np.concatenate([ao_of(plane), ao_of(cube)])
    images = [image_of(n, 32) for n in ("Plane_AO", "Cube_AO")]
    # The same as the synchronous operator.
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert np.array_equal(ao_modal, np.concatenate([ao_of(plane), ao_of(cube)]))
    for img, name in zip(images, ("Plane_AO", "Cube_AO")):
        assert np.array_equal(img, image_of(name, 32))


class Event:
    """The two fields of a Blender event the operator's modal() reads."""

    def __init__(self, type, value="NOTHING"):
        self.type, self.value = type, value


def modal_operator(job, reports):
    """A stand-in for the running operator instance (Blender makes those only for the UI):
    the operator's own methods, bound to an object holding the job and a real timer."""
    import types

    op = obscura_ao.OBJECT_OT_obscura_bake_ao
    wm = bpy.context.window_manager
    me = types.SimpleNamespace(report=reports, _bake=job,
                               _timer=wm.event_timer_add(0.1, window=bpy.context.window))
    me._show = lambda context: op._show(me, context)
    me._end = lambda context: op._end(me, context)
    me.modal = lambda context, event: op.modal(me, context, event)
    wm.progress_begin(0, 1000)
    return me


def test_esc_cancels_the_modal_bake_soon_and_nothing_is_written(scene):
    plane, cube = scene
    s = bpy.context.scene.obscura
    # Far more work than the test waits for: 65536 rays per vertex, then two 1024² images.
    s.preset, s.rays, s.range = "balanced", 65536, "inf"
    s.texture, s.texture_size = True, 1024
    job = obscura_ao.BakeJob.from_context(bpy.context)
    reports = Reports()
    op = modal_operator(job, reports)
    job.start()
    t = time.monotonic()
    while job.fraction == 0.0 and job.poll() and time.monotonic() - t < 60:
        time.sleep(0.01)
    assert job.poll() and 0.0 < job.fraction < 1 / 3, job.fraction  # in the first bake
    # Other events pass through; a timer tick while it runs keeps the operator running.
    assert op.modal(bpy.context, Event("MOUSEMOVE")) == {"PASS_THROUGH"}
    assert op.modal(bpy.context, Event("TIMER")) == {"RUNNING_MODAL"}
    t = time.monotonic()
    result = op.modal(bpy.context, Event("ESC", "PRESS"))
    while result == {"RUNNING_MODAL"} and time.monotonic() - t < 10:
        time.sleep(0.05)
        result = op.modal(bpy.context, Event("TIMER"))
    stopped = time.monotonic() - t
    assert result == {"CANCELLED"}, result
    assert stopped < 5.0, stopped  # the rest of the bake would take minutes
    assert job.cancelled and job.results == [] and job.error is None
    assert ({"WARNING"}, "obscura: bake cancelled; nothing written") in reports.messages
    assert obscura_ao.ATTRIBUTE not in plane.data.color_attributes
    assert obscura_ao.ATTRIBUTE not in cube.data.color_attributes
    assert "Plane_AO" not in bpy.data.images and "Cube_AO" not in bpy.data.images


def test_the_modal_bake_finishes_on_a_timer_tick_and_writes(scene):
    plane, cube = scene
    job = obscura_ao.BakeJob.from_context(bpy.context)
    reports = Reports()
    op = modal_operator(job, reports)
    job.start()
    result, t = {"RUNNING_MODAL"}, time.monotonic()
    while result == {"RUNNING_MODAL"} and time.monotonic() - t < 60:
        time.sleep(0.05)
        result = op.modal(bpy.context, Event("TIMER"))
    assert result == {"FINISHED"}, (result, reports.messages)
    (pv, pf), (cv, cf) = world_arrays(plane), world_arrays(cube)
    expected = obscura.bake(np.vstack([pv, cv]), np.vstack([pf, cf + len(pv)]))
    assert np.array_equal(np.concatenate([ao_of(plane), ao_of(cube)]), expected)


def occlusion_link(material):
    """The image node feeding the Occlusion input of the material's glTF Material Output
    group through a Separate Color's Red, or None."""
    for node in material.node_tree.nodes:
        if node.type == "GROUP" and node.node_tree is not None \
                and node.node_tree.name == obscura_ao.GLTF_GROUP:
            for link in node.inputs["Occlusion"].links:
                sep = link.from_node
                if sep.type == "SEPARATE_COLOR" and link.from_socket.name == "Red":
                    for l2 in sep.inputs["Color"].links:
                        if l2.from_node.type == "TEX_IMAGE":
                            return l2.from_node
    return None


def test_the_image_is_wired_into_the_material_as_gltf_occlusion_when_asked(scene, tmp_path):
    import json
    import struct

    plane, cube = scene
    given = bpy.data.materials.new("Given")
    plane.data.materials.append(given)
    s = bpy.context.scene.obscura
    s.texture, s.texture_size, s.material = True, 32, True
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert plane.material_slots[0].material == given  # the plane's own material
    assert len(cube.material_slots) == 1  # the cube, which had none, got one
    for obj in (plane, cube):
        mat = obj.material_slots[0].material
        tex = occlusion_link(mat)
        assert tex is not None and tex.image == bpy.data.images[f"{obj.name}_AO"]
        assert tex.image.colorspace_settings.name == "Non-Color"
        uv = tex.inputs["Vector"].links[0].from_node
        assert uv.type == "UVMAP" and uv.uv_map == obj.data.uv_layers.active.name
    # A second bake reuses the nodes and the (replaced) image.
    count = len(given.node_tree.nodes)
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert len(given.node_tree.nodes) == count
    assert occlusion_link(given).image == bpy.data.images["Plane_AO"]
    assert "Plane_AO.001" not in bpy.data.images
    # Blender's glTF exporter writes it as the materials' occlusionTexture.
    path = tmp_path / "scene.glb"
    assert bpy.ops.export_scene.gltf(filepath=str(path), export_format="GLB") == {"FINISHED"}
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    gltf = json.loads(data[20:20 + length])
    by_name = {m["name"]: m for m in gltf["materials"]}
    for name in ("Given", "Cube_material"):
        texture = gltf["textures"][by_name[name]["occlusionTexture"]["index"]]
        assert gltf["images"][texture["source"]]["mimeType"] == "image/png"


def test_nothing_is_added_to_materials_unless_asked(scene):
    plane, cube = scene
    given = bpy.data.materials.new("Given")
    plane.data.materials.append(given)
    nodes = len(given.node_tree.nodes)
    s = bpy.context.scene.obscura
    s.texture, s.texture_size = True, 32
    assert not s.material  # off by default
    assert bpy.ops.object.obscura_bake_ao() == {"FINISHED"}
    assert "Plane_AO" in bpy.data.images
    assert len(given.node_tree.nodes) == nodes and occlusion_link(given) is None
    assert len(cube.material_slots) == 0
    assert obscura_ao.GLTF_GROUP not in bpy.data.node_groups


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
