"""Side by side, in one run on the shared meshes at unlimited range: obscura against the
ray-based AO that Python users reach for (trimesh's ray module with Embree, Open3D's
RaycastingScene, libigl's ambient_occlusion) and Blender's Cycles "Bake AO" into vertex
colours (through bpy), each timed and compared (RMSE) with data/reference.

Every ray-based competitor gets the same receivers as obscura and the reference: the vertex
positions, the area-weighted vertex normals of the README's convention, and cosine-weighted
directions (libigl samples its own directions). Vertices NaN in the reference are left out.

Usage (a venv with obscura, trimesh, embreex, open3d-cpu, libigl, bpy==5.0.1):
    python crates/obscura-py/bench/side_by_side.py [--meshes a,b] [--out docs/python-bench.json]
"""

import argparse
import json
import pathlib
import platform
import subprocess
import sys
import time

import numpy as np

import obscura

ROOT = pathlib.Path(__file__).resolve().parents[3]
DATA = ROOT / "data"
sys.path.insert(0, str(ROOT / "bench"))
from embree_ao import vertex_normals  # noqa: E402  (the reference's normals; imports embreex)


def normals(v, f):
    """The README's vertex normals, normalize(sum of cross(b - a, c - a)), as the reference's
    baker computes them (bench/embree_ao.py), with zero rows where they are undefined."""
    return np.nan_to_num(vertex_normals(v, f), nan=0.0)


def cosine_rays(n, count, seed=7):
    """`count` cosine-weighted directions about each normal (rows of n), (len(n)*count, 3)."""
    rng = np.random.default_rng(seed)
    u1, u2 = rng.random((2, len(n), count))
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    local = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], -1)
    t = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    bx = np.cross(n, t)
    bx /= np.maximum(np.linalg.norm(bx, axis=1, keepdims=True), 1e-30)
    by = np.cross(n, bx)
    d = (local[..., :1] * bx[:, None] + local[..., 1:2] * by[:, None]
         + local[..., 2:] * n[:, None])
    return d.reshape(-1, 3)


def rmse(reference, values):
    ok = np.isfinite(reference) & np.isfinite(values)
    return float(np.sqrt(np.mean((values[ok] - reference[ok]) ** 2)))


def run_trimesh(v, f, n, rays):
    import trimesh

    mesh = trimesh.Trimesh(v, f, process=False)
    engine = type(mesh.ray).__module__
    t = time.perf_counter()
    d = cosine_rays(n, rays)
    origins = np.repeat(v + 1e-5 * mesh.scale * n, rays, axis=0)
    hit = mesh.ray.intersects_any(origins, d)
    ao = 1.0 - hit.reshape(len(v), rays).mean(1)
    return ao, time.perf_counter() - t, engine.split(".")[-1]


def run_open3d(v, f, n, rays):
    import open3d as o3d

    t = time.perf_counter()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)),
                        o3d.core.Tensor(f.astype(np.uint32)))
    d = cosine_rays(n, rays)
    scale = np.linalg.norm(v.max(0) - v.min(0))
    o = np.repeat(v + 1e-5 * scale * n, rays, axis=0)
    r = o3d.core.Tensor(np.hstack([o, d]).astype(np.float32))
    hit = scene.test_occlusions(r).numpy()
    ao = 1.0 - hit.reshape(len(v), rays).mean(1)
    return ao, time.perf_counter() - t, o3d.__version__


def run_libigl(v, f, n, rays):
    import igl

    try:  # the Embree-accelerated version, when the wheel has it
        from igl.embree import ambient_occlusion
        which = "embree"
    except ImportError:
        ambient_occlusion, which = igl.ambient_occlusion, "core"
    t = time.perf_counter()
    s = ambient_occlusion(v, f.astype(np.int64), v + 1e-5 * n, n, rays)
    s = s[0] if isinstance(s, tuple) else s
    version = getattr(igl, "__version__", "2.6.3")
    return 1.0 - np.asarray(s).ravel(), time.perf_counter() - t, f"{version}, {which}"


CYCLES = """
import sys, time, json, numpy as np, bpy
path, samples, adaptive, out = sys.argv[-4], int(sys.argv[-3]), sys.argv[-2] == "1", sys.argv[-1]
# No read_factory_settings: in bpy 5.0.1 as a module it fails to re-enable Cycles.
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
v = np.fromfile(path + ".v", np.float64).reshape(-1, 3)
f = np.fromfile(path + ".f", np.int64).reshape(-1, 3)
mesh = bpy.data.meshes.new("m")
mesh.from_pydata(v.tolist(), [], f.tolist())
mesh.update()
obj = bpy.data.objects.new("m", mesh)
bpy.context.scene.collection.objects.link(obj)
bpy.context.view_layer.objects.active = obj
obj.select_set(True)
for p in mesh.polygons:
    p.use_smooth = True
mesh.color_attributes.new("AO", "FLOAT_COLOR", "POINT")
mesh.color_attributes.active_color = mesh.color_attributes["AO"]
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = samples
scene.cycles.use_adaptive_sampling = adaptive  # Blender's default is on (noise threshold 0.01)
scene.world = bpy.data.worlds.new("w")
scene.world.light_settings.distance = 1e6
t = time.perf_counter()
bpy.ops.object.bake(type="AO", target="VERTEX_COLORS")
seconds = time.perf_counter() - t
c = np.empty(len(mesh.vertices) * 4, np.float32)
mesh.color_attributes["AO"].data.foreach_get("color", c)
np.save(out, c.reshape(-1, 4)[:, 0])
print(json.dumps({"seconds": seconds, "vertices": len(mesh.vertices)}))
"""


def run_cycles(v, f, samples, adaptive, tmp):
    base = tmp / "mesh"
    v.astype(np.float64).tofile(str(base) + ".v")
    f.astype(np.int64).tofile(str(base) + ".f")
    out = tmp / "cycles.npy"
    script = tmp / "bake_ao_with_cycles.py"  # not cycles.py: that name hides the add-on
    script.write_text(CYCLES)
    r = subprocess.run([sys.executable, str(script), str(base), str(samples),
                        "1" if adaptive else "0", str(out)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    info = json.loads(r.stdout.strip().splitlines()[-1])
    if info["vertices"] != len(v):
        raise RuntimeError(f"Blender kept {info['vertices']} of {len(v)} vertices")
    c = np.load(out).astype(np.float64)
    return c, info["seconds"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--meshes", default="suzanne,spot,stanford-bunny")
    ap.add_argument("--rays", type=int, default=64)
    ap.add_argument("--out", default=None)
    ap.add_argument("--skip", default="", help="comma-separated: obscura,trimesh,open3d,libigl,cycles")
    ap.add_argument("--cycles-adaptive", default="on", choices=["on", "off", "both"],
                    help="Cycles' adaptive sampling (Blender's default: on)")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    import tempfile

    rows = []
    for name in args.meshes.split(","):
        path = DATA / "meshes" / f"{name}.obj"
        reference = np.fromfile(DATA / "reference" / f"{name}.inf.f32", "<f4").astype(float)
        v, f = obscura.load(path)
        n = normals(v, f)
        results = []

        def add(tool, settings, values, seconds):
            results.append({"mesh": name, "vertices": len(v), "tool": tool,
                            "settings": settings, "seconds": round(seconds, 3),
                            "rmse": round(rmse(reference, np.asarray(values, float)), 4)})
            print(json.dumps(results[-1]), flush=True)

        for preset in () if "obscura" in skip else ("fast", "balanced", "accurate"):
            t = time.perf_counter()
            values = obscura.bake(v, f, preset=preset, range="inf")
            add("obscura", f"preset={preset}", values, time.perf_counter() - t)
        if "obscura" not in skip:
            raw = pathlib.Path(tempfile.mkdtemp()) / "ao.f32"
            t = time.perf_counter()
            r = subprocess.run([str(ROOT / "target" / "release" / "obscura"), "bake", str(path),
                                "--range", "inf", "--preset", "balanced", "-q", "--raw",
                                str(raw)])
            seconds = time.perf_counter() - t
            assert r.returncode == 0
            add("obscura CLI", "--preset balanced (process, load, write)",
                np.fromfile(raw, "<f4"), seconds)
        for tool, fn in (("trimesh", run_trimesh), ("open3d", run_open3d),
                         ("libigl", run_libigl)):
            if tool in skip:
                continue
            try:
                values, seconds, version = fn(v, f, n, args.rays)
                add(f"{tool} ({version})", f"{args.rays} rays", values, seconds)
            except Exception as e:  # a competitor that does not install or run is said so
                print(f"{tool}: {type(e).__name__}: {e}", file=sys.stderr)
        if "cycles" not in skip:
            modes = {"on": [True], "off": [False], "both": [True, False]}[args.cycles_adaptive]
            for samples, adaptive in [(s, a) for a in modes for s in (64, 256)]:
                with tempfile.TemporaryDirectory() as tmp:
                    try:
                        values, seconds = run_cycles(v, f, samples, adaptive, pathlib.Path(tmp))
                        add("Blender Cycles bake AO (bpy 5.0.1)",
                            f"{samples} samples, adaptive {'on' if adaptive else 'off'}",
                            values, seconds)
                    except Exception as e:
                        print(f"cycles: {type(e).__name__}: {e}", file=sys.stderr)
        rows += results
    cpu = next((line.split(":", 1)[1].strip() for line in
                subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines()
                if line.startswith("Model name")), platform.processor())
    doc = {"cpu": cpu, "threads": __import__("os").cpu_count(), "rows": rows}
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
