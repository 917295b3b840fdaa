#!/usr/bin/env python3
"""Per-ray speed of obscura's ray tracer against native Intel Embree (C++), same run, same machine.

For each shared mesh (`data/meshes/*.obj`), range (`inf`, `r12` = L/12) and ray count N, the
driver runs, alternately, `bench/native/embree_ao` (native Embree 3, one process per run, in each
query/scene variant of `--variants`) and `obscura bake MESH --method rays --sampler hammersley
--rays N --range inf|L/12 --threads T --raw ... --report ... --quiet`, `--repeats` times, and keeps
the minimum trace time of each. Both compute the AO definition of `data/reference/README.md` with
the same directions: embree_ao's default shift is a port of obscura's (`--shift obscura`), so the
values can be compared bit for bit (the `same bits` column).

Times: native = `trace_s` of embree_ao (steady_clock around its trace loop, ray generation
inside); obscura = `seconds.solve` of its report (its per-receiver trace loop, direction
generation inside, BVH build outside). Rays per second = (vertices traced) x N / trace seconds for
both, i.e. the rays the bake asks for. obscura's fully-open test would trace fewer
(`ray_counts.rays_traced` in its report, kept in the JSON), and counting only those would hide
what the test saves; but it runs only with a finite range and at least 512 rays
(`OPEN_TEST_MIN_RAYS`), so at 64 and 128 rays the two counts are equal. Ratio = obscura rays/s / native rays/s (> 1: obscura is faster).
RMSE against the 4096-ray reference via bench/metrics.py.

Before timing, `--check` (default cow) bakes native Embree with the reference's own shift
(`--shift reference`, NumPy PCG64 seed 12345) at 4096 rays, range inf, and counts the values that
are bit-identical to `data/reference/<mesh>.inf.f32`.
"""

import argparse
import datetime
import json
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))  # bench/, for metrics.py
from metrics import cpu_flags, cpu_model, errors, write_json  # noqa: E402

RANGES = {"inf": "inf", "r12": "L/12"}


def run_json(cmd):
    """Runs `cmd` and returns the JSON of its last stdout line."""
    out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def native(binary, mesh, rays, rng, threads, query, scene, raw, extra=()):
    cmd = [binary, mesh, "--rays", str(rays), "--range", rng, "--threads", str(threads),
           "--query", query, "--scene", scene, "--raw", raw, *extra]
    return run_json(cmd), cmd


def obscura(binary, mesh, rays, rng, threads, raw, report):
    cmd = [binary, "bake", mesh, "--method", "rays", "--sampler", "hammersley", "--rays", str(rays),
           "--range", RANGES[rng], "--threads", str(threads), "--raw", raw, "--report", report,
           "--quiet"]
    subprocess.run(cmd, check=True)
    with open(report) as f:
        return json.load(f), cmd


def same_bits(a, b):
    return int(np.sum((a == b) | (np.isnan(a) & np.isnan(b))))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--native", default="target/native/embree_ao", help="the embree_ao binary")
    ap.add_argument("--obscura", default="target/release/obscura", help="the obscura binary")
    ap.add_argument("--meshes", default="data/meshes", help="folder of the shared OBJ meshes")
    ap.add_argument("--reference", default="data/reference", help="folder of <mesh>.<range>.f32")
    ap.add_argument("--rays", default="64,128", help="ray counts")
    ap.add_argument("--ranges", default="inf,r12", help="ranges: inf, r12")
    ap.add_argument("--variants", default="1:robust,1M:robust,16:robust,1:default,1M:default,16:default",
                    help="native query:scene pairs (query 1, 1M or 16; scene robust or default)")
    ap.add_argument("--threads", type=int, default=2, help="tracing threads for both")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per point (minimum kept)")
    ap.add_argument("--only", default="", help="comma-separated mesh names (default: all)")
    ap.add_argument("--check", default="cow",
                    help="mesh for the 4096-ray check against the reference ('' to skip)")
    ap.add_argument("--json", default="target/native-compare.json", help="where to write the results")
    args = ap.parse_args()

    ray_counts = [int(r) for r in args.rays.split(",")]
    ranges = args.ranges.split(",")
    variants = [tuple(v.split(":")) for v in args.variants.split(",")]
    meshes = sorted(f[:-4] for f in os.listdir(args.meshes) if f.endswith(".obj"))
    if args.only:
        wanted = args.only.split(",")
        missing = [w for w in wanted if w not in meshes]
        if missing:
            sys.exit(f"compare: no mesh {', '.join(missing)} in {args.meshes}")
        meshes = [m for m in meshes if m in wanted]
    for b in (args.native, args.obscura):
        if not os.access(b, os.X_OK):
            sys.exit(f"compare: {b} missing (bench/native/run.sh builds it)")

    command = " ".join(shlex.quote(a) for a in [sys.argv[0]] + sys.argv[1:])
    header = {
        "machine": cpu_model(), "cpu_flags": cpu_flags(), "logical_cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "command": command, "threads": args.threads, "repeats": args.repeats,
        "timing": "min over repeats, one process per run, alternating native and obscura; "
                  "trace only, ray generation inside for both; BVH build separate",
    }
    print(f"machine: {header['machine']} ({os.cpu_count()} logical CPUs, load at start "
          f"{' '.join(f'{x:.2f}' for x in header['load_average_at_start'])})", file=sys.stderr)

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        raw_n, raw_o, rep_o = (os.path.join(tmp, f) for f in ("n.f32", "o.f32", "o.json"))
        if args.check:
            path = os.path.join(args.meshes, args.check + ".obj")
            ref = np.fromfile(os.path.join(args.reference, args.check + ".inf.f32"), dtype="<f4")
            checks = []
            for q, s in variants:
                j, _ = native(args.native, path, 4096, "inf", args.threads, q, s, raw_n,
                              ("--shift", "reference"))
                v = np.fromfile(raw_n, dtype="<f4")
                e = errors(v, ref)
                checks.append({"query": j["query"], "scene": j["scene"], "same_bits": same_bits(v, ref),
                               "values": len(ref), "rmse": e["rmse"], "nan_mismatch": e["nan_mismatch"]})
                print(f"check {args.check} inf 4096 rays, reference shift, {j['query']} {j['scene']}: "
                      f"{checks[-1]['same_bits']} of {len(ref)} values bit-identical to the reference, "
                      f"RMSE {e['rmse']:.3g}", file=sys.stderr)
            header["check"] = checks
            header["embree"] = j["embree"]

        for name in meshes:
            path = os.path.join(args.meshes, name + ".obj")
            for rng in ranges:
                ref = np.fromfile(os.path.join(args.reference, f"{name}.{rng}.f32"), dtype="<f4")
                for n in ray_counts:
                    nat = {v: [] for v in variants}
                    obs = []
                    for _ in range(args.repeats):
                        for q, s in variants:
                            j, cmd = native(args.native, path, n, rng, args.threads, q, s, raw_n)
                            nat[(q, s)].append((j, np.fromfile(raw_n, dtype="<f4"), cmd))
                        rep, cmd_o = obscura(args.obscura, path, n, rng, args.threads, raw_o, rep_o)
                        obs.append((rep, np.fromfile(raw_o, dtype="<f4"), cmd_o))
                    o_vals = obs[0][1]
                    o_s = min(r["seconds"]["solve"] for r, _, _ in obs)
                    o_rep = obs[0][0]
                    receivers = o_rep["elements"]
                    o_err = errors(o_vals, ref)
                    o_row = {"seconds": o_s, "all_seconds": [r["seconds"]["solve"] for r, _, _ in obs],
                             "build_seconds": min(r["seconds"]["build"] for r, _, _ in obs),
                             "receivers": receivers, "rays_requested": receivers * n,
                             "rays_traced": o_rep["ray_counts"]["rays_traced"],
                             "vertices_skipped_open": o_rep["ray_counts"]["vertices_skipped_open"],
                             "rays_per_s": receivers * n / o_s, "simd": o_rep.get("simd"),
                             **o_err, "command": obs[0][2]}
                    for (q, s), runs in nat.items():
                        js = [j for j, _, _ in runs]
                        vals = runs[0][1]
                        t = min(j["trace_s"] for j in js)
                        e = errors(vals, ref)
                        if js[0]["receivers"] != receivers:
                            sys.exit(f"compare: {name}: native traces {js[0]['receivers']} vertices, "
                                     f"obscura {receivers}")
                        row = {"mesh": name, "range": rng, "rays": n, "query": js[0]["query"],
                               "scene": js[0]["scene"], "vertices": js[0]["vertices"],
                               "native": {"seconds": t, "all_seconds": [j["trace_s"] for j in js],
                                          "build_seconds": min(j["build_s"] for j in js),
                                          "rays_traced": js[0]["rays_traced"],
                                          "rays_per_s": js[0]["rays_traced"] / t, **e,
                                          "embree": js[0]["embree"], "command": runs[0][2]},
                               "obscura": o_row,
                               "same_bits": same_bits(vals, o_vals)}
                        row["ratio"] = o_row["rays_per_s"] / row["native"]["rays_per_s"]
                        results.append(row)
                        print(f"{name:15} {rng:4} {n:4} {row['query']:14} {row['scene']:8} native "
                              f"{t:7.3f} s | obscura {o_s:7.3f} s | ratio {row['ratio']:.2f} | "
                              f"same bits {row['same_bits']}/{len(vals)}", file=sys.stderr)

    lines = [
        f"- machine: {header['machine']}, {os.cpu_count()} logical CPUs (load average at start "
        f"{' '.join(f'{x:.2f}' for x in header['load_average_at_start'])})",
        f"- date: {header['date']}",
        f"- command: `{command}`",
        f"- Embree {header.get('embree', results[0]['native']['embree'] if results else '?')} "
        f"(native, bench/native/embree_ao.cpp); threads: {args.threads} for both",
        f"- seconds: trace only (ray generation inside, BVH build outside), minimum of "
        f"{args.repeats} alternating runs; rays/s = vertices x N / seconds; "
        "ratio = obscura rays/s / native rays/s (> 1: obscura is faster)",
    ]
    for c in header.get("check", []):
        lines.append(f"- check: {args.check} inf, 4096 rays, reference shift, {c['query']} {c['scene']}: "
                     f"{c['same_bits']} of {c['values']} values bit-identical to the reference "
                     f"(RMSE {c['rmse']:.3g})")
    lines += [
        "",
        "| mesh | range | N | native query | scene | native Mrays/s | obscura Mrays/s | ratio "
        "| native s | obscura s | native RMSE | obscura RMSE | same bits |",
        "|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        nn, oo = r["native"], r["obscura"]
        lines.append(
            f"| {r['mesh']} | {r['range']} | {r['rays']} | {r['query']} | {r['scene']} "
            f"| {nn['rays_per_s'] / 1e6:.2f} | {oo['rays_per_s'] / 1e6:.2f} | {r['ratio']:.2f} "
            f"| {nn['seconds']:.4f} | {oo['seconds']:.4f} | {nn['rmse']:.4f} | {oo['rmse']:.4f} "
            f"| {r['same_bits']}/{r['vertices']} |")
    if results:
        # The same rows side by side: one line per mesh, range and N, Mrays/s of every variant.
        keys = []
        for r in results:
            if (r["query"], r["scene"]) not in keys:
                keys.append((r["query"], r["scene"]))
        short = {"rtcOccluded1": "1", "rtcOccluded1M": "1M", "rtcOccluded16": "16"}
        lines += ["", "Mrays/s side by side (native columns: query, scene; ratio: obscura / the "
                  "fastest native variant):", "",
                  "| mesh | range | N | obscura | " + " | ".join(f"{short[q]} {s}" for q, s in keys)
                  + " | ratio to fastest | RMSE native / obscura | same bits (min) |",
                  "|---|---|---:|---:|" + "---:|" * len(keys) + "---:|---|---:|"]
        points = []
        for r in results:
            if (r["mesh"], r["range"], r["rays"]) not in points:
                points.append((r["mesh"], r["range"], r["rays"]))
        for p in points:
            rs = {(r["query"], r["scene"]): r for r in results if (r["mesh"], r["range"], r["rays"]) == p}
            oo = next(iter(rs.values()))["obscura"]
            best = max(r["native"]["rays_per_s"] for r in rs.values())
            rmses = sorted({f"{r['native']['rmse']:.4f}" for r in rs.values()})
            lines.append(
                f"| {p[0]} | {p[1]} | {p[2]} | {oo['rays_per_s'] / 1e6:.2f} | "
                + " | ".join(f"{rs[k]['native']['rays_per_s'] / 1e6:.2f}" if k in rs else "" for k in keys)
                + f" | {oo['rays_per_s'] / best:.2f} | {'/'.join(rmses)} / {oo['rmse']:.4f} "
                f"| {min(r['same_bits'] for r in rs.values())}/{next(iter(rs.values()))['vertices']} |")
        lines.append("")
        for q, s in variants:
            rs = [r["ratio"] for r in results if (r["query"], r["scene"]) ==
                  ({"1": "rtcOccluded1", "1M": "rtcOccluded1M", "1m": "rtcOccluded1M",
                    "16": "rtcOccluded16"}[q], s)]
            if rs:
                geo = float(np.exp(np.mean(np.log(rs))))
                lines.append(f"- geometric mean ratio against {q}:{s}: {geo:.2f}")
    print("\n".join(lines))

    write_json(args.json, {**header, "results": results, "table_markdown": "\n".join(lines)})


if __name__ == "__main__":
    main()
