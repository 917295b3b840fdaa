"""obscura AO for Blender: bakes ambient occlusion of the selected mesh objects into a color
attribute named ``AO`` (and optionally into an image over the active UV map, wired into the
objects' materials if asked) with the obscura Python package.

Object ▸ Bake AO (obscura), or the "obscura" tab of the 3D view's sidebar (preset, range,
rays, together, image, size, material). Works on evaluated meshes (modifiers applied) in
world space. With "Together" ticked the selected objects occlude each other: one vertex bake
of all their triangles, and each object's image is baked over its own UV map with all the
selected objects' triangles occluding it (``obscura.bake_texture(..., subset=...)``: the
scene's triangles concatenated once, the object's rows as the subset). Without it each object
is baked alone.

The bake runs in a background thread, so Blender stays responsive: the operator reads the
meshes on the main thread, a worker thread runs the bakes (the package releases the GIL),
a timer polls it and shows the progress in the status bar and the progress cursor, and
**Esc** cancels it (the package stops within a fraction of a second; nothing is written).
The results are written into Blender data on the main thread once every bake has finished.
In background mode (``blender -b``, Blender as a Python module), which runs no event loop,
the operator bakes synchronously (``execute``).

"Add to material" (off by default) wires each baked image into the object's materials the way
Blender's glTF exporter reads occlusion: an Image Texture node with the image (Non-Color, over
the baked UV map through a UV Map node), its Red channel (Separate Color) into the
``Occlusion`` input of a "glTF Material Output" node group (the group the glTF importer
creates; Principled BSDF has no AO input). A glTF export then carries the image as the
material's ``occlusionTexture``; Blender's own shading ignores it. An object without a
material gets one. The nodes are named ``obscura AO …`` and reused by the next bake.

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

import threading

import bpy
import numpy as np

ATTRIBUTE = "AO"
#: The node group the glTF exporter reads the occlusion from (its importer's name for it).
GLTF_GROUP = "glTF Material Output"
#: Older files name the group "glTF Settings"; the exporter reads both.
GLTF_GROUP_OLD = "glTF Settings"
#: Names of the nodes the add-on adds to a material (reused by later bakes).
NODE_IMAGE = "obscura AO"
NODE_UV = "obscura AO UV"
NODE_SEPARATE = "obscura AO Red"
NODE_GLTF = "obscura AO glTF"
#: How often the modal operator polls the worker, in seconds.
POLL = 0.1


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
        description="The selected objects occlude each other, in the color attribute and in "
        "the images",
        default=True,
    )
    texture: bpy.props.BoolProperty(
        name="Image",
        description="Also bake an image over each object's active UV map",
        default=False,
    )
    texture_size: bpy.props.IntProperty(
        name="Size", description="Image side in pixels", default=1024, min=16, max=8192
    )
    material: bpy.props.BoolProperty(
        name="Add to Material",
        description="Wire each baked image into the object's materials as the glTF "
        "exporter's occlusion (an Image Texture into a 'glTF Material Output' group's "
        "Occlusion); a glTF export then carries it as occlusionTexture",
        default=False,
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
    `obj` (modifiers applied), its loop indices per triangle corner (m, 3), for UVs, and the
    UVs per loop (None without a UV map)."""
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


def scene_uvs(parts):
    """The UVs and per-corner UV rows of the concatenated triangles of `parts` (world
    triangles as :func:`world_triangles` returns them): each object's UVs in turn, and one
    row (0, 0) for the corners of objects without a UV map, which ``subset=`` never reads."""
    uvs, rows, start = [], [], 0
    for _, f, loops, uv in parts:
        if uv is None:
            uv = np.zeros((1, 2), np.float32)
            loops = np.zeros_like(f)
        uvs.append(uv)
        rows.append(loops + start)
        start += len(uv)
    return np.concatenate(uvs), np.concatenate(rows)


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
    """Stores a (size, size) AO texture (row 0 at the top) as a float image `name` (Non-Color
    data). An existing image of that name is replaced everywhere it is used."""
    size = image_values.shape[0]
    img = bpy.data.images.new(name, size, size, float_buffer=True)
    old = bpy.data.images.get(name) if img.name != name else None
    if old is not None:
        old.user_remap(img)
        bpy.data.images.remove(old)
        img.name = name
    img.colorspace_settings.name = "Non-Color"
    rgba = np.repeat(image_values[::-1].reshape(-1, 1), 4, axis=1)  # Blender: bottom row first
    rgba[:, 3] = 1.0
    img.pixels.foreach_set(rgba.ravel())
    img.update()
    return img


def _gltf_group():
    """The "glTF Material Output" node group, made as the glTF importer makes it (inputs
    Occlusion and Thickness) when the file has none."""
    group = bpy.data.node_groups.get(GLTF_GROUP)
    if group is None:
        group = bpy.data.node_groups.new(GLTF_GROUP, "ShaderNodeTree")
        group.interface.new_socket("Occlusion", in_out="INPUT", socket_type="NodeSocketFloat")
        thickness = group.interface.new_socket("Thickness", in_out="INPUT",
                                               socket_type="NodeSocketFloat")
        thickness.default_value = 0.0
        group.nodes.new("NodeGroupOutput")
        group.nodes.new("NodeGroupInput").location = -200, 0
    return group


def _node(nodes, name, kind):
    """The node `name` of `nodes`, added as a `kind` when missing (or of another kind)."""
    node = nodes.get(name)
    if node is not None and node.bl_idname != kind:
        nodes.remove(node)
        node = None
    if node is None:
        node = nodes.new(kind)
        node.name = node.label = name
    return node


def wire_material(material, image, uv_map):
    """Wires `image` into `material` as its glTF occlusion: UV Map (`uv_map`) → Image Texture
    (`image`) → Separate Color → Red → Occlusion of a glTF Material Output group node (the
    material's own such node when it has one, else one added). Returns the image node."""
    if material.node_tree is None:
        material.use_nodes = True
    tree = material.node_tree
    nodes, links = tree.nodes, tree.links
    group_node = next(
        (n for n in nodes if n.type == "GROUP" and n.node_tree is not None
         and n.node_tree.name.lower().startswith((GLTF_GROUP.lower(), GLTF_GROUP_OLD.lower()))
         and "Occlusion" in n.inputs),
        None,
    )
    if group_node is None:
        group_node = _node(nodes, NODE_GLTF, "ShaderNodeGroup")
        group_node.node_tree = _gltf_group()
    uv = _node(nodes, NODE_UV, "ShaderNodeUVMap")
    uv.uv_map = uv_map
    tex = _node(nodes, NODE_IMAGE, "ShaderNodeTexImage")
    tex.image = image
    separate = _node(nodes, NODE_SEPARATE, "ShaderNodeSeparateColor")
    x, y = group_node.location
    separate.location = x - 200, y
    tex.location = x - 500, y
    uv.location = x - 700, y
    occlusion = group_node.inputs["Occlusion"]
    for link in list(occlusion.links):
        links.remove(link)
    links.new(uv.outputs["UV"], tex.inputs["Vector"])
    links.new(tex.outputs["Color"], separate.inputs["Color"])
    links.new(separate.outputs["Red"], occlusion)
    return tex


class Cancelled(Exception):
    """Raised in the worker thread (from the package's progress callback) to stop a bake."""


class BakeJob:
    """One bake of the operator: the inputs read from Blender on the main thread
    (:meth:`from_context`), the bakes run by :meth:`run` (numpy and obscura only, no Blender
    data: the worker thread's part), the results written by :meth:`finish` on the main thread.

    The modal operator calls :meth:`start` (a worker thread), :meth:`poll` on every timer
    tick, :meth:`cancel` on Esc and :meth:`finish` once :meth:`poll` says the worker is done;
    the synchronous path calls :meth:`run` then :meth:`finish`."""

    def __init__(self, obscura, settings, parts, skipped):
        self.obscura = obscura
        self.options = _options(settings)
        self.together = settings.together
        self.texture = settings.texture
        self.texture_size = settings.texture_size
        self.material = settings.texture and settings.material
        #: (object name, world vertices, triangles, loops per corner, UVs, UV map name)
        self.parts = parts
        #: Warnings found while reading the objects.
        self.warnings = list(skipped)
        self.steps = self._steps()
        self.results = []
        self.error = None
        self.cancelled = False
        #: Work done, 0..1 over all the steps.
        self.fraction = 0.0
        self._stop = threading.Event()
        self._thread = None

    @classmethod
    def from_context(cls, context):
        """The job of the selected mesh objects and the scene's settings (its :attr:`parts`
        empty when none can be baked). Raises ImportError without the obscura package."""
        obscura = _obscura()
        depsgraph = context.evaluated_depsgraph_get()
        parts, skipped = [], []
        for obj in (o for o in context.selected_objects if o.type == "MESH"):
            v, f, loops, uv = world_triangles(obj, depsgraph)
            if len(v) != len(obj.data.vertices):
                skipped.append(f"{obj.name}: its modifiers change the vertex count "
                               f"({len(obj.data.vertices)} → {len(v)}); apply them to bake it")
                continue
            active = obj.data.uv_layers.active
            parts.append((obj.name, v, f, loops, uv, active.name if active else None))
        return cls(obscura, context.scene.obscura, parts, skipped)

    def _steps(self):
        """The bakes to run, in order: (what it writes, a function of a progress callback
        that bakes it). Only numpy arrays cross into them."""
        ob, options, parts = self.obscura, self.options, self.parts
        steps = []
        groups = [parts] if self.together else [[p] for p in parts]
        for group in groups:
            offsets = np.cumsum([0] + [len(p[1]) for p in group])
            v = np.concatenate([p[1] for p in group])
            f = np.concatenate([p[2] + o for p, o in zip(group, offsets)])
            spans = [(p[0], a, b) for p, a, b in zip(group, offsets[:-1], offsets[1:])]
            steps.append((("attribute", spans),
                          lambda progress, v=v, f=f: ob.bake(v, f, progress=progress,
                                                             **options)))
        if not self.texture:
            return steps
        with_uv = [p for p in parts if p[4] is not None]
        for p in parts:
            if p[4] is None:
                self.warnings.append(f"{p[0]}: no UV map; no image baked")
        size = self.texture_size
        if self.together and len(parts) > 1 and with_uv:
            offsets = np.cumsum([0] + [len(p[1]) for p in parts])
            rows = np.cumsum([0] + [len(p[2]) for p in parts])
            v = np.concatenate([p[1] for p in parts])
            f = np.concatenate([p[2] + o for p, o in zip(parts, offsets)])
            uv, corners = scene_uvs([p[1:5] for p in parts])
            for p, a, b in zip(parts, rows[:-1], rows[1:]):
                if p[4] is None:
                    continue
                steps.append((("image", p[0], p[5]),
                              lambda progress, scene=(v, f, uv, corners), s=np.arange(a, b):
                              ob.bake_texture(*scene, size, subset=s, progress=progress,
                                              **options)))
        else:
            for name, v, f, loops, uv, uv_map in with_uv:
                steps.append((("image", name, uv_map),
                              lambda progress, v=v, f=f, loops=loops, uv=uv: ob.bake_texture(
                                  v, f, uv, loops, size, progress=progress, **options)))
        return steps

    def run(self):
        """Runs every bake in the calling thread, stopping at :meth:`cancel`: the results,
        or :attr:`cancelled` or :attr:`error` set. Touches no Blender data."""
        n = len(self.steps)
        try:
            for k, (_, bake) in enumerate(self.steps):
                if self._stop.is_set():
                    raise Cancelled()

                def progress(done, total, k=k):
                    if self._stop.is_set():
                        raise Cancelled()
                    if total:
                        self.fraction = (k + min(done, total) / total) / n

                self.results.append(bake(progress))
                self.fraction = (k + 1) / n
        except (Cancelled, KeyboardInterrupt):
            self.cancelled = True
        except (ValueError, OSError) as e:
            self.error = f"obscura: {e}"
        except Exception as e:  # an error must reach the report, not die with the thread
            self.error = f"obscura: unexpected {type(e).__name__}: {e}"

    def start(self):
        """Runs :meth:`run` in a background thread."""
        self._thread = threading.Thread(target=self.run, name="obscura bake", daemon=True)
        self._thread.start()

    def poll(self):
        """True while the worker thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def wait(self, timeout=None):
        """Waits for the worker thread (at most `timeout` seconds); True once it is done."""
        if self._thread is not None:
            self._thread.join(timeout)
        return not self.poll()

    def cancel(self):
        """Asks the bake to stop: the package's progress callback raises at its next call
        (within a fraction of a second) and no later step starts."""
        self._stop.set()

    def finish(self, report):
        """Writes the results into Blender data (main thread only), reporting through
        `report(kind, message)`; nothing is written when the bake was cancelled or failed.
        Returns the operator's result set."""
        for w in self.warnings:
            report({"WARNING"}, w)
        if self.cancelled:
            report({"WARNING"}, "obscura: bake cancelled; nothing written")
            return {"CANCELLED"}
        if self.error is not None:
            report({"ERROR"}, self.error)
            return {"CANCELLED"}
        if len(self.results) != len(self.steps):
            report({"ERROR"}, "obscura: the bake did not finish")
            return {"CANCELLED"}
        images = {}
        for (what, *args), values in zip((s[0] for s in self.steps), self.results):
            if what == "attribute":
                for name, a, b in args[0]:
                    obj = bpy.data.objects.get(name)
                    if obj is None or len(obj.data.vertices) != b - a:
                        report({"WARNING"}, f"{name}: changed during the bake; not written")
                        continue
                    write_attribute(obj.data, values[a:b])
            else:
                name, uv_map = args
                images[name] = (write_image(f"{name}_AO", values), uv_map)
        if self.material:
            self._wire(images, report)
        names = ", ".join(p[0] for p in self.parts)
        report({"INFO"}, f"obscura: baked AO of {len(self.parts)} objects ({names}) into "
               f"'{ATTRIBUTE}'" + (f" and {len(images)} images" if images else ""))
        return {"FINISHED"}

    @staticmethod
    def _wire(images, report):
        """Wires each object's image into its materials (one made when it has none)."""
        owner = {}
        for name, (image, uv_map) in images.items():
            obj = bpy.data.objects.get(name)
            if obj is None:
                continue
            if not any(s.material for s in obj.material_slots):
                material = bpy.data.materials.new(f"{name}_material")
                if obj.material_slots:
                    obj.material_slots[0].material = material
                else:
                    obj.data.materials.append(material)
            for slot in obj.material_slots:
                material = slot.material
                if material is None:
                    continue
                if material.name in owner and owner[material.name] != name:
                    report({"WARNING"}, f"material {material.name} is shared by "
                           f"{owner[material.name]} and {name}: its occlusion is {name}'s")
                owner[material.name] = name
                wire_material(material, image, uv_map or "")


class OBJECT_OT_obscura_bake_ao(bpy.types.Operator):
    """Bake ambient occlusion of the selected mesh objects into a color attribute named AO
    (in the background: Esc cancels)"""

    bl_idname = "object.obscura_bake_ao"
    bl_label = "Bake AO (obscura)"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return any(o.type == "MESH" for o in context.selected_objects)

    def _job(self, context):
        """The bake of the selection, or None (reported) when there is nothing to bake."""
        try:
            job = BakeJob.from_context(context)
        except ImportError as e:
            self.report({"ERROR"}, str(e))
            return None
        if not job.parts:
            for w in job.warnings:
                self.report({"WARNING"}, w)
            self.report({"ERROR"}, "no selected mesh object can be baked")
            return None
        return job

    def execute(self, context):
        job = self._job(context)
        if job is None:
            return {"CANCELLED"}
        job.run()
        return job.finish(self.report)

    def invoke(self, context, event):
        # Background mode (blender -b, Blender as a Python module) runs no event loop to
        # deliver the timer, and has no UI to keep alive: bake at once.
        if bpy.app.background or context.window is None:
            return self.execute(context)
        job = self._job(context)
        if job is None:
            return {"CANCELLED"}
        self._bake = job
        wm = context.window_manager
        self._timer = wm.event_timer_add(POLL, window=context.window)
        wm.progress_begin(0, 1000)
        wm.modal_handler_add(self)
        job.start()
        self._show(context)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._bake.cancel()
        elif event.type != "TIMER":
            return {"PASS_THROUGH"}
        if self._bake.poll():
            self._show(context)
            return {"RUNNING_MODAL"}
        self._end(context)
        return self._bake.finish(self.report)

    def cancel(self, context):
        # Blender ends the operator (the window closes): stop the worker and write nothing.
        self._bake.cancel()
        self._bake.wait()
        self._end(context)

    def _show(self, context):
        pct = int(100 * self._bake.fraction)
        context.window_manager.progress_update(int(1000 * self._bake.fraction))
        if context.workspace is not None:
            context.workspace.status_text_set(f"obscura: baking AO {pct}% (Esc to cancel)")

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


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
        sub = col.row()
        sub.enabled = s.texture
        sub.prop(s, "material")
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
