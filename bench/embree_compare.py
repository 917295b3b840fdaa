#!/usr/bin/env python3
"""Ray-traced AO, obscura against Intel Embree, in the same run and on the same machine.

For each shared mesh and range (unlimited, and R = L/12) both bake the reference's definition
(`data/reference/README.md`) at N = 32, 64, 128, 256 cosine-weighted rays per vertex;
each result's RMSE against the 4096-ray Embree reference and its trace time (BVH build
excluded) are measured. The headline is the time ratio at equal RMSE: Embree's time at our
64-ray RMSE, read off Embree's (rays -> RMSE) and (rays -> seconds) curves by log-log
interpolation, divided by our 64-ray time (> 1: obscura is faster).

The Embree side is `embree_ao.py`: the reference README's definition, its sampler and a
robust two-sided scene traced with `rtcOccluded1` from `--threads` Python threads.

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
import shlex
import subprocess
import sys
import tempfile

import numpy as np

try:
    from embreex import rtcore
    from embree_ao import RANGES, REFERENCE_SEED, EmbreeBaker, load_obj
except ImportError:  # pragma: no cover - the bench script installs it
    sys.exit("embree_compare: embreex is not installed (run bench/run_embree.sh)")
from metrics import cpu_model, errors, time_at_rmse, write_json

CLI_RANGE = {"inf": "inf", "r12": "L/12"}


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="data/meshes", help="folder of the shared OBJ meshes")
    ap.add_argument("--reference", default="data/reference", help="folder of <mesh>.<range>.f32")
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
        vals, _, _ = EmbreeBaker(pos, tri, args.threads, seed=REFERENCE_SEED).bake(4096, None)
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
                    e_err = errors(vals, ref)
                    e_rmse = e_err["rmse"]
                    row["embree"][n] = {**e_err, "seconds": min(e_times),
                                        "sampling_seconds": min(sample_times),
                                        "mrays_per_s": len(emb.traced) * n / min(e_times) / 1e6,
                                        "all_seconds": e_times}
                    o_err = errors(ours, ref)
                    o_rmse = o_err["rmse"]
                    row["ours"][n] = {**o_err, "seconds": min(times),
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

    write_json(args.json, {**header, "results": results, "table_markdown": "\n".join(lines)})


if __name__ == "__main__":
    main()
