#!/usr/bin/env python3
"""Ray-traced AO, obscura against Intel Embree, in the same run and on the same machine (issue 3).

For each shared mesh and range (unlimited, and R = L/12) both bake the reference's definition
(`shared/data/reference/README.md`) at N = 32, 64, 128, 256 cosine-weighted rays per vertex;
each result's RMSE against the 4096-ray Embree reference and its trace time (BVH build
excluded) are measured. The headline is the time ratio at equal RMSE: Embree's time at our
64-ray RMSE, read off Embree's (rays -> RMSE) and (rays -> seconds) curves by log-log
interpolation, divided by our 64-ray time (> 1: obscura is faster).

The Embree side follows the reference README exactly:
- OBJ: `v` lines in order; faces fan-triangulated from their first vertex; triangles with a
  repeated index dropped.
- Vertex normal = normalize(sum of cross(b - a, c - a)); unused vertices and zero normals: NaN.
- L = bounding-box diagonal of all vertices; rays start at p + 1e-4 L n, tnear = 0, tfar = R.
- Directions: the N-point Hammersley set (i/N, radical inverse of i) as 32-bit fractions, XORed
  with a random 32-bit digital shift per vertex (NumPy PCG64, seed 12345), polar map to the
  disk (r = sqrt(u0), phi = 2 pi u1), lifted by Malley's method; frame of Duff et al. (2017).
- Queries: embreex's `EmbreeScene.run(..., query='OCCLUDED')`, a nogil loop of `rtcOccluded1`
  over a robust (`RTC_SCENE_FLAG_ROBUST`) scene of two-sided triangles. embreex has no thread
  pool of its own, so the rays are split into chunks that `--threads` Python threads trace
  concurrently (the GIL is released inside `run`).

Only the tracing is timed: the scene commit (BVH build) and the NumPy direction generation are
timed separately and reported in the JSON. Our `seconds.solve` includes our own direction
generation, which runs inside the trace loop. Times are the minimum over `--repeats` runs.
"""

import argparse
import datetime
import importlib.metadata
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

try:
    from embreex import mesh_construction, rtcore, rtcore_scene
except ImportError:  # pragma: no cover - the bench script installs it
    sys.exit("embree_compare: embreex is not installed (run bench/run_embree.sh)")

RANGES = {"inf": None, "r12": 1.0 / 12.0}  # fraction of L; None = unlimited
CLI_RANGE = {"inf": "inf", "r12": "L/12"}
SEED = 12345
OFFSET = 1e-4  # ray origin offset along the normal, in units of L
CHUNK_RAYS = 1 << 15  # rays per call of EmbreeScene.run (one task of the thread pool)
BATCH_RAYS = 1 << 21  # rays generated at once (bounds memory: ~50 MB of origins + directions)


# --- mesh -------------------------------------------------------------------------------------


def load_obj(path):
    """Positions (V, 3) float64 in `v` order and triangles (T, 3) int64 per the convention."""
    positions, triangles = [], []
    with open(path, "r", encoding="utf-8", errors="replace") as f:
        for line in f:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                positions.append([float(c) for c in parts[1:4]])
            elif parts[0] == "f":
                n = len(positions)
                idx = []
                for tok in parts[1:]:
                    k = int(tok.split("/")[0])
                    idx.append(k - 1 if k > 0 else n + k)  # 1-based, or relative if negative
                for j in range(1, len(idx) - 1):
                    a, b, c = idx[0], idx[j], idx[j + 1]
                    if a != b and b != c and a != c:
                        triangles.append((a, b, c))
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if tri.size and (tri.min() < 0 or tri.max() >= len(pos)):
        raise ValueError(f"{path}: face index out of range")
    return pos, tri


def vertex_normals(pos, tri):
    """Unit normals (V, 3); NaN rows for unused vertices and for zero summed normals."""
    a, b, c = pos[tri[:, 0]], pos[tri[:, 1]], pos[tri[:, 2]]
    face = np.cross(b - a, c - a)
    acc = np.zeros_like(pos)
    for k in range(3):
        np.add.at(acc, tri[:, k], face)
    length = np.linalg.norm(acc, axis=1)
    used = np.zeros(len(pos), dtype=bool)
    used[tri.ravel()] = True
    ok = used & (length > 0.0)
    n = np.full_like(pos, np.nan)
    n[ok] = acc[ok] / length[ok, None]
    return n


# --- sampler ----------------------------------------------------------------------------------


def reverse_bits32(x):
    x = x.astype(np.uint32)
    x = ((x >> 1) & 0x55555555) | ((x & 0x55555555) << 1)
    x = ((x >> 2) & 0x33333333) | ((x & 0x33333333) << 2)
    x = ((x >> 4) & 0x0F0F0F0F) | ((x & 0x0F0F0F0F) << 4)
    x = ((x >> 8) & 0x00FF00FF) | ((x & 0x00FF00FF) << 8)
    return ((x >> 16) | (x << 16)).astype(np.uint32)


def hammersley_set(n):
    """The unshifted n-point Hammersley set as 32-bit fractions, two (n,) uint32 arrays."""
    i = np.arange(n, dtype=np.uint64)
    return ((i << np.uint64(32)) // np.uint64(n)).astype(np.uint32), reverse_bits32(i)


def frame(n):
    """Duff et al. 2017: t, b with (t, b, n) orthonormal, for unit normals n (B, 3)."""
    sign = np.where(n[:, 2] >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bb = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bb


def directions(normals, shifts, hset):
    """Cosine-weighted directions (B * n, 3) float32 for B vertices, vertex-major."""
    ha, hb = hset
    scale = 1.0 / 4294967296.0
    u0 = (ha[None, :] ^ shifts[:, 0:1]).astype(np.float64) * scale
    u1 = (hb[None, :] ^ shifts[:, 1:2]).astype(np.float64) * scale
    r = np.sqrt(u0)
    phi = 2.0 * np.pi * u1
    x, y, z = r * np.cos(phi), r * np.sin(phi), np.sqrt(np.maximum(1.0 - u0, 0.0))
    t, b = frame(normals)
    d = x[..., None] * t[:, None, :] + y[..., None] * b[:, None, :] + z[..., None] * normals[:, None, :]
    return np.ascontiguousarray(d.reshape(-1, 3), dtype=np.float32)


# --- Embree -----------------------------------------------------------------------------------


class EmbreeBaker:
    """One committed Embree scene of a mesh and the per-vertex sampling inputs."""

    def __init__(self, pos, tri, threads):
        self.pos, self.tri = pos, tri
        self.L = float(np.linalg.norm(pos.max(axis=0) - pos.min(axis=0))) if len(pos) else 0.0
        self.normals = vertex_normals(pos, tri)
        self.traced = np.flatnonzero(np.isfinite(self.normals[:, 0]))
        # One 32-bit shift pair per input vertex, drawn in vertex order.
        self.shifts = np.random.default_rng(SEED).integers(
            0, 1 << 32, size=(len(pos), 2), dtype=np.uint64
        ).astype(np.uint32)
        self.threads = threads
        self.pool = ThreadPoolExecutor(max_workers=threads)
        t = time.perf_counter()
        self.scene = rtcore_scene.EmbreeScene()  # robust=True by default in embreex 4
        mesh_construction.TriangleMesh(
            self.scene, pos.astype(np.float32), tri.astype(np.int32)
        )
        # The scene is committed (BVH built) on the first query: do it here, outside the timing.
        one = np.zeros((1, 3), dtype=np.float32)
        self.scene.run(one, one + np.float32(1.0), query="OCCLUDED")
        self.build_seconds = time.perf_counter() - t

    def bake(self, rays, range_fraction):
        """(accessibility (V,) float32 with NaN, trace seconds, sampling seconds)."""
        hset = hammersley_set(rays)
        tfar = None if range_fraction is None else float(range_fraction * self.L)
        out = np.full(len(self.pos), np.nan, dtype=np.float32)
        per_batch = max(1, BATCH_RAYS // rays)
        trace_s = sample_s = 0.0
        for s in range(0, len(self.traced), per_batch):
            vs = self.traced[s : s + per_batch]
            t = time.perf_counter()
            n = self.normals[vs]
            org = self.pos[vs] + (OFFSET * self.L) * n
            org = np.ascontiguousarray(np.repeat(org, rays, axis=0), dtype=np.float32)
            dirs = directions(n, self.shifts[vs], hset)
            sample_s += time.perf_counter() - t

            t = time.perf_counter()
            chunks = [slice(c, c + CHUNK_RAYS) for c in range(0, len(org), CHUNK_RAYS)]
            hits = list(
                self.pool.map(
                    lambda sl: self.scene.run(org[sl], dirs[sl], dists=tfar, query="OCCLUDED"),
                    chunks,
                )
            )
            trace_s += time.perf_counter() - t
            # run() returns -1 for a ray that hit nothing, 0 for an occluded one.
            open_ = np.concatenate(hits).reshape(len(vs), rays) == -1
            out[vs] = open_.mean(axis=1, dtype=np.float64)
        return out, trace_s, sample_s


# --- obscura ----------------------------------------------------------------------------------


def bake_ours(binary, mesh, rays, rng, threads, tmp):
    """(accessibility (V,) float32, seconds.solve, report) from one `obscura bake`."""
    raw = os.path.join(tmp, "ours.f32")
    rep = os.path.join(tmp, "ours.json")
    cmd = [binary, "bake", mesh, "--method", "rays", "--rays", str(rays), "--range",
           CLI_RANGE[rng], "--threads", str(threads), "--raw", raw, "--report", rep, "--quiet"]
    subprocess.run(cmd, check=True)
    with open(rep) as f:
        report = json.load(f)
    return np.fromfile(raw, dtype="<f4"), float(report["seconds"]["solve"]), report


# --- comparison -------------------------------------------------------------------------------


def rmse(values, ref):
    """RMSE over vertices finite in both, and that count."""
    ok = np.isfinite(values) & np.isfinite(ref)
    d = values[ok].astype(np.float64) - ref[ok].astype(np.float64)
    return float(np.sqrt(np.mean(d * d))) if ok.any() else float("nan"), int(ok.sum())


def time_at_rmse(curve, target):
    """Embree's seconds at `target` RMSE by log-log interpolation over its (rays, RMSE, s)
    points; the nearest end segment is extended when `target` lies outside them. Returns
    (seconds, rays, extrapolated)."""
    pts = sorted(curve, key=lambda p: p[0])
    lr = [math.log(p[0]) for p in pts]
    le = [math.log(p[1]) for p in pts]
    lt = [math.log(p[2]) for p in pts]
    lo_e, hi_e = min(le), max(le)
    extrapolated = not (lo_e <= math.log(target) <= hi_e)
    # Segment k between points k and k + 1 whose RMSE bracket holds the target (RMSE falls
    # with rays); else the end segment on the target's side.
    k = None
    for j in range(len(pts) - 1):
        a, b = le[j], le[j + 1]
        if min(a, b) <= math.log(target) <= max(a, b):
            k = j
            break
    if k is None:
        k = 0 if math.log(target) > le[0] else len(pts) - 2
    e0, e1 = le[k], le[k + 1]
    f = 0.0 if e1 == e0 else (math.log(target) - e0) / (e1 - e0)
    log_rays = lr[k] + f * (lr[k + 1] - lr[k])
    g = (log_rays - lr[k]) / (lr[k + 1] - lr[k])
    log_t = lt[k] + g * (lt[k + 1] - lt[k])
    return math.exp(log_t), math.exp(log_rays), extrapolated


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="../shared/data/meshes", help="folder of the shared OBJ meshes")
    ap.add_argument("--reference", default="../shared/data/reference", help="folder of <mesh>.<range>.f32")
    ap.add_argument("--obscura", default="target/release/obscura", help="the obscura binary")
    ap.add_argument("--rays", default="32,64,128,256", help="ray counts for both bakers")
    ap.add_argument("--at", type=int, default=64, help="our ray count for the equal-RMSE ratio")
    ap.add_argument("--threads", type=int, default=2, help="tracing threads for both")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per point (minimum kept)")
    ap.add_argument("--only", default="", help="comma-separated mesh names (default: all)")
    ap.add_argument("--validate", default="cow",
                    help="mesh whose 4096-ray Embree bake is first checked against the reference "
                         "bit for bit ('' to skip)")
    ap.add_argument("--json", default="target/embree-compare.json", help="where to write the results")
    args = ap.parse_args()

    ray_counts = sorted(int(r) for r in args.rays.split(","))
    if args.at not in ray_counts:
        sys.exit(f"embree_compare: --at {args.at} must be one of --rays")
    meshes = sorted(f for f in os.listdir(args.meshes) if f.endswith(".obj"))
    if args.only:
        wanted = set(args.only.split(","))
        meshes = [m for m in meshes if m[:-4] in wanted]
    if not meshes:
        sys.exit(f"embree_compare: no meshes in {args.meshes}")
    if not os.access(args.obscura, os.X_OK):
        sys.exit(f"embree_compare: {args.obscura} missing (cargo build --release)")

    command = " ".join(shlex.quote(a) for a in [sys.argv[0]] + sys.argv[1:])
    machine = cpu_model()
    date = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    header = {
        "machine": machine,
        "logical_cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        "date": date,
        "command": command,
        "embree": " ".join(repr(rtcore.EmbreeDevice()).replace("version:", "").split()),
        "embreex": importlib.metadata.version("embreex"),
        "numpy": np.__version__,
        "threads": args.threads,
        "embree_threads": f"{args.threads} Python threads, each a nogil rtcOccluded1 loop (embreex has no pool)",
        "repeats": args.repeats,
        "timing": "min over repeats; trace only (build and, for Embree, NumPy sampling excluded)",
        "rays": ray_counts,
        "at": args.at,
    }
    print(f"machine: {machine} ({os.cpu_count()} logical CPUs, load at start "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())})", file=sys.stderr)

    if args.validate:
        # The Embree side must be the reference's own baker: same values, bit for bit.
        pos, tri = load_obj(os.path.join(args.meshes, args.validate + ".obj"))
        vals, _, _ = EmbreeBaker(pos, tri, args.threads).bake(4096, None)
        ref = np.fromfile(os.path.join(args.reference, args.validate + ".inf.f32"), dtype="<f4")
        same = int(np.sum((vals == ref) | (np.isnan(vals) & np.isnan(ref))))
        header["validation"] = f"{args.validate} inf, 4096 rays: {same} of {len(ref)} values bit-identical to the reference"
        print(header["validation"], file=sys.stderr)

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for mesh_file in meshes:
            name = mesh_file[:-4]
            path = os.path.join(args.meshes, mesh_file)
            pos, tri = load_obj(path)
            emb = EmbreeBaker(pos, tri, args.threads)
            for rng, frac in RANGES.items():
                ref_path = os.path.join(args.reference, f"{name}.{rng}.f32")
                ref = np.fromfile(ref_path, dtype="<f4")
                if len(ref) != len(pos):
                    sys.exit(f"embree_compare: {ref_path} has {len(ref)} values, mesh {len(pos)}")
                row = {"mesh": name, "range": rng, "vertices": len(pos), "triangles": len(tri),
                       "L": emb.L, "embree_build_seconds": emb.build_seconds, "ours": {}, "embree": {}}
                for n in ray_counts:
                    # The two bakers alternate, so that both see the same load on a shared machine.
                    e_times, sample_times, times = [], [], []
                    for _ in range(args.repeats):
                        vals, t_trace, t_sample = emb.bake(n, frac)
                        e_times.append(t_trace)
                        sample_times.append(t_sample)
                        ours, t_solve, report = bake_ours(args.obscura, path, n, rng, args.threads, tmp)
                        times.append(t_solve)
                    e_rmse, e_count = rmse(vals, ref)
                    nan_mismatch = int(np.sum(np.isnan(vals) != np.isnan(ref)))
                    row["embree"][n] = {"rmse": e_rmse, "seconds": min(e_times),
                                        "sampling_seconds": min(sample_times),
                                        "compared": e_count, "nan_mismatch": nan_mismatch,
                                        "mrays_per_s": len(emb.traced) * n / min(e_times) / 1e6,
                                        "all_seconds": e_times}
                    o_rmse, o_count = rmse(ours, ref)
                    row["ours"][n] = {"rmse": o_rmse, "seconds": min(times), "compared": o_count,
                                      "nan_mismatch": int(np.sum(np.isnan(ours) != np.isnan(ref))),
                                      "rays_traced": report.get("rays_traced"),
                                      "vertices_skipped_open": report.get("vertices_skipped_open"),
                                      "build_seconds": report["seconds"]["build"],
                                      "mrays_per_s": (report.get("rays_traced") or 0) / min(times) / 1e6,
                                      "all_seconds": times}
                    print(f"{name:15} {rng:4} {n:4} rays: ours RMSE {o_rmse:.5f} {min(times):7.3f} s | "
                          f"Embree RMSE {e_rmse:.5f} {row['embree'][n]['seconds']:7.3f} s",
                          file=sys.stderr)
                curve = [(n, row["embree"][n]["rmse"], row["embree"][n]["seconds"]) for n in ray_counts]
                target = row["ours"][args.at]["rmse"]
                t_eq, rays_eq, extrap = time_at_rmse(curve, target)
                row["embree_seconds_at_our_rmse"] = t_eq
                row["embree_rays_at_our_rmse"] = rays_eq
                row["extrapolated"] = extrap
                row["ratio_equal_rmse"] = t_eq / row["ours"][args.at]["seconds"]
                row["ratio_same_rays"] = {n: row["embree"][n]["seconds"] / row["ours"][n]["seconds"]
                                          for n in ray_counts}
                results.append(row)

    a = args.at
    lines = [
        f"- machine: {machine}, {os.cpu_count()} logical CPUs (shared; load average at start "
        f"{' '.join(f'{x:.2f}' for x in header['load_average_at_start'])})",
        f"- date: {date}",
        f"- command: `{command}`",
        f"- {header['embree']} via embreex {header['embreex']} (robust scene, rtcOccluded1); "
        f"threads: {args.threads} for both ({header['embree_threads']})",
        f"- seconds: trace only, minimum of {args.repeats} runs; RMSE vs the 4096-ray reference",
        *([f"- Embree check: {header['validation']}"] if "validation" in header else []),
        "",
        f"| mesh | range | ours {a}: RMSE | ours {a}: s | Embree {a}: RMSE | Embree {a}: s "
        f"| Embree rays at our RMSE | Embree s at our RMSE | ratio at equal RMSE "
        f"| same-rays ratio ({', '.join(str(n) for n in ray_counts)}) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in results:
        o, e = r["ours"][a], r["embree"][a]
        mark = "*" if r["extrapolated"] else ""
        same = ", ".join(f"{r['ratio_same_rays'][n]:.2f}" for n in ray_counts)
        lines.append(
            f"| {r['mesh']} | {r['range']} | {o['rmse']:.4f} | {o['seconds']:.3f} | {e['rmse']:.4f} "
            f"| {e['seconds']:.3f} | {r['embree_rays_at_our_rmse']:.0f}{mark} "
            f"| {r['embree_seconds_at_our_rmse']:.3f}{mark} | {r['ratio_equal_rmse']:.2f} | {same} |"
        )
    ratios = [r["ratio_equal_rmse"] for r in results]
    if ratios:
        geo = math.exp(sum(math.log(x) for x in ratios) / len(ratios))
        lines.append("")
        lines.append(f"Geometric mean of the equal-RMSE ratio: {geo:.2f} (> 1: obscura is faster). "
                     "`*`: our RMSE lies outside Embree's measured range (extrapolated).")
        header["geometric_mean_ratio_equal_rmse"] = geo
    print("\n".join(lines))

    os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
    with open(args.json, "w") as f:
        json.dump({**header, "results": results, "table_markdown": "\n".join(lines)}, f, indent=1)
    print(f"\nwrote {args.json}", file=sys.stderr)


if __name__ == "__main__":
    main()
