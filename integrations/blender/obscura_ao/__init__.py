"""obscura AO for Blender: bakes ambient occlusion of the selected mesh objects into a color
attribute named ``AO`` (and optionally into an image over the active UV map) with the obscura
Python package.

Object ▸ Bake AO (obscura), or the "obscura" tab of the 3D view's sidebar (preset, range,
rays, together, texture). Works on evaluated meshes (modifiers applied) in world space; with
"Together" ticked the selected objects occlude each other (one bake of all their triangles).

The add-on needs the ``obscura`` package in Blender's Python: the extension zip made by
``integrations/blender/build.sh`` bundles its wheel, or install it by hand with
``<blender>/<version>/python/bin/python3.11 -m pip install obscura-*.whl``.
"""

bl_info = {
    "name": "obscura AO",
    "author": "obscura",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "View3D > Object > Bake AO (obscura); View3D > Sidebar > obscura",
    "description": "Bake ambient occlusion into a color attribute (and an image) with obscura",
    "category": "Object",
}

import bpy
import numpy as np

ATTRIBUTE = "AO"


def _obscura():
    """The obscura package, or an ImportError that says how to install it."""
    try:
        import obscura
    except ImportError as e:
        raise ImportError(
            "the obscura Python package is not installed in Blender's Python: install the "
            "extension zip (it bundles the wheel) or pip-install the wheel into Blender's "
            "Python"
        ) from e
    return obscura


def _preset_items():
    """The preset menu: the library's default, then every preset obscura names (built once:
    Blender needs the strings of an enum's items to stay alive)."""
    try:
        names = _obscura().DEFAULTS["presets"]
    except ImportError:
        names = []
    default = [("DEFAULT", "Default", "The library's default preset")]
    return default + [(n, n.capitalize(), f"obscura's {n!r} preset") for n in names]


PRESET_ITEMS = _preset_items()


class ObscuraSettings(bpy.types.PropertyGroup):
    """The panel's settings, stored on the scene."""

    preset: bpy.props.EnumProperty(
        name="Preset",
        description="Settings chosen by measurement (fast: disk octree; balanced: 64 rays; "
        "accurate: the RMSE of 256 rays). 'Default' is the library's default preset",
        items=PRESET_ITEMS,
        default="DEFAULT",
    )
    range: bpy.props.StringProperty(
        name="Range",
        description="Occlusion range: inf, L/12 (a fraction of the scene's bounding-box "
        "diagonal), 0.1L, or a distance in scene units. Empty: the library's default (L/12)",
        default="",
    )
    rays: bpy.props.IntProperty(
        name="Rays",
        description="Rays per vertex for the ray-traced methods (0: the preset's)",
        default=0,
        min=0,
        max=65536,
    )
    together: bpy.props.BoolProperty(
        name="Together",
        description="The selected objects occlude each other (one bake of all of them)",
        default=True,
    )
    texture: bpy.props.BoolProperty(
        name="Image",
        description="Also bake an image over each object's active UV map (occluded by the "
        "object itself)",
        default=False,
    )
    texture_size: bpy.props.IntProperty(
        name="Size", description="Image side in pixels", default=1024, min=16, max=8192
    )


def _options(settings):
    """obscura.bake keywords from the panel's settings (None: the library's default)."""
    return {
        "preset": None if settings.preset == "DEFAULT" else settings.preset,
        "range": settings.range.strip() or None,
        "rays": settings.rays or None,
    }


def world_triangles(obj, depsgraph):
    """World-space vertices (n, 3) float64 and loop triangles (m, 3) of the evaluated mesh of
    `obj` (modifiers applied), and its loop indices per triangle corner (m, 3), for UVs."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        n, m = len(mesh.vertices), len(mesh.loop_triangles)
        co = np.empty(n * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(n, 3).astype(np.float64)
        matrix = np.array(evaluated.matrix_world, np.float64)
        world = co @ matrix[:3, :3].T + matrix[:3, 3]
        tris = np.empty(m * 3, np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
        loops = np.empty(m * 3, np.int32)
        mesh.loop_triangles.foreach_get("loops", loops)
        uv = None
        if mesh.uv_layers.active is not None:
            uv = np.empty(len(mesh.loops) * 2, np.float32)
            mesh.uv_layers.active.data.foreach_get("uv", uv)
            uv = uv.reshape(-1, 2)
        return world, tris.reshape(m, 3), loops.reshape(m, 3), uv
    finally:
        evaluated.to_mesh_clear()


def write_attribute(mesh, values):
    """Stores per-vertex AO as a gray FLOAT_COLOR point attribute named AO (NaN, a vertex no
    triangle uses, as 1.0: open, as obscura's vertex colours do)."""
    if ATTRIBUTE in mesh.color_attributes:
        mesh.color_attributes.remove(mesh.color_attributes[ATTRIBUTE])
    attr = mesh.color_attributes.new(name=ATTRIBUTE, type="FLOAT_COLOR", domain="POINT")
    a = np.where(np.isnan(values), 1.0, values).astype(np.float32)
    rgba = np.repeat(a[:, None], 4, axis=1)
    rgba[:, 3] = 1.0
    attr.data.foreach_set("color", rgba.ravel())
    mesh.color_attributes.active_color = attr
    mesh.update()


def write_image(name, image_values):
    """Stores a (size, size) AO texture (row 0 at the top) as a float image `name`."""
    size = image_values.shape[0]
    if name in bpy.data.images:
        bpy.data.images.remove(bpy.data.images[name])
    img = bpy.data.images.new(name, size, size, float_buffer=True)
    rgba = np.repeat(image_values[::-1].reshape(-1, 1), 4, axis=1)  # Blender: bottom row first
    rgba[:, 3] = 1.0
    img.pixels.foreach_set(rgba.ravel())
    img.update()
    return img


class OBJECT_OT_obscura_bake_ao(bpy.types.Operator):
    """Bake ambient occlusion of the selected mesh objects into a color attribute named AO"""

    bl_idname = "object.obscura_bake_ao"
    bl_label = "Bake AO (obscura)"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return any(o.type == "MESH" for o in context.selected_objects)

    def execute(self, context):
        try:
            obscura = _obscura()
        except ImportError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        settings = context.scene.obscura
        options = _options(settings)
        depsgraph = context.evaluated_depsgraph_get()
        objects = [o for o in context.selected_objects if o.type == "MESH"]
        parts = []
        for obj in objects:
            v, f, loops, uv = world_triangles(obj, depsgraph)
            if len(v) != len(obj.data.vertices):
                self.report({"WARNING"}, f"{obj.name}: its modifiers change the vertex count "
                            f"({len(obj.data.vertices)} → {len(v)}); apply them to bake it")
                continue
            parts.append((obj, v, f, loops, uv))
        if not parts:
            self.report({"ERROR"}, "no selected mesh object can be baked")
            return {"CANCELLED"}

        wm = context.window_manager
        last = [0]

        def progress(done, total):
            if total:
                wm.progress_update(int(1000 * done / total))
                pct = 100 * done // total
                if pct != last[0]:
                    last[0] = pct
                    if context.workspace is not None:
                        context.workspace.status_text_set(f"obscura: baking AO {pct}%")

        wm.progress_begin(0, 1000)
        try:
            groups = [parts] if settings.together else [[p] for p in parts]
            for group in groups:
                offsets = np.cumsum([0] + [len(p[1]) for p in group])
                v = np.concatenate([p[1] for p in group])
                f = np.concatenate([p[2] + o for p, o in zip(group, offsets)])
                values = obscura.bake(v, f, progress=progress, **options)
                for p, a, b in zip(group, offsets[:-1], offsets[1:]):
                    write_attribute(p[0].data, values[a:b])
            if settings.texture:
                for obj, v, f, loops, uv in parts:
                    if uv is None:
                        self.report({"WARNING"}, f"{obj.name}: no UV map; no image baked")
                        continue
                    image = obscura.bake_texture(v, f, uv, loops, settings.texture_size,
                                                 progress=progress, **options)
                    write_image(f"{obj.name}_AO", image)
        except (ValueError, OSError) as e:
            self.report({"ERROR"}, f"obscura: {e}")
            return {"CANCELLED"}
        except KeyboardInterrupt:
            self.report({"WARNING"}, "obscura: bake cancelled")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
            if context.workspace is not None:
                context.workspace.status_text_set(None)
        self.report({"INFO"}, f"obscura: baked AO of {len(parts)} objects into '{ATTRIBUTE}'")
        return {"FINISHED"}


class VIEW3D_PT_obscura(bpy.types.Panel):
    """The settings and the bake button, in the 3D view's sidebar."""

    bl_label = "obscura AO"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "obscura"

    def draw(self, context):
        s = context.scene.obscura
        col = self.layout.column()
        col.prop(s, "preset")
        col.prop(s, "range")
        col.prop(s, "rays")
        col.prop(s, "together")
        row = col.row()
        row.prop(s, "texture")
        sub = row.row()
        sub.enabled = s.texture
        sub.prop(s, "texture_size")
        col.operator(OBJECT_OT_obscura_bake_ao.bl_idname)


def menu_entry(self, context):
    self.layout.operator(OBJECT_OT_obscura_bake_ao.bl_idname)


CLASSES = (ObscuraSettings, OBJECT_OT_obscura_bake_ao, VIEW3D_PT_obscura)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.obscura = bpy.props.PointerProperty(type=ObscuraSettings)
    bpy.types.VIEW3D_MT_object.append(menu_entry)


def unregister():
    bpy.types.VIEW3D_MT_object.remove(menu_entry)
    del bpy.types.Scene.obscura
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)
