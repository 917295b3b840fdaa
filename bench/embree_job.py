#!/usr/bin/env python3
"""A user's whole AO job with Embree: load an OBJ, bake it, write raw f32.

What a Python user with embreex would run to bake the reference's definition
(`data/reference/README.md`, implemented in `embree_ao.py`): parse the OBJ, build a
robust two-sided Embree scene, trace N cosine-weighted rays per vertex with `rtcOccluded1`
from `--threads` Python threads, and write one little-endian f32 per vertex (NaN for unused
vertices and zero normals). `bench/whole_job.py` times this script as a separate process;
`--timings` writes the seconds of each phase inside it, so that the driver can tell where the
process's wall time goes.

With `--rays 4096 --seed 12345 --range inf` it reproduces the reference bit for bit.
"""

import time

SCRIPT_START = time.perf_counter()  # before the imports, so that their time is measured

import argparse  # noqa: E402
import json  # noqa: E402

import embree_ao  # noqa: E402  (imports NumPy and embreex)


def parse_args():
    """The command line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", help="the OBJ file")
    ap.add_argument("--rays", type=int, default=64, help="cosine-weighted rays per vertex")
    ap.add_argument("--range", choices=sorted(embree_ao.RANGES), default="inf",
                    help="occlusion range: inf, or r12 (R = L/12)")
    ap.add_argument("--seed", type=int, default=embree_ao.REFERENCE_SEED,
                    help="seed of the per-vertex digital shifts (the reference's: 12345)")
    ap.add_argument("--threads", type=int, default=2, help="Python threads that trace")
    ap.add_argument("--out", required=True, help="where to write the raw little-endian f32")
    ap.add_argument("--timings", help="also write the seconds of each phase as JSON here")
    return ap.parse_args()


def main():
    """Load, build, bake, write; optionally report the phases' seconds."""
    imported = time.perf_counter()
    args = parse_args()
    t = time.perf_counter()
    pos, tri = embree_ao.load_obj(args.mesh)
    load_s = time.perf_counter() - t
    baker = embree_ao.EmbreeBaker(pos, tri, args.threads, seed=args.seed)
    values, trace_s, sample_s = baker.bake(args.rays, embree_ao.RANGES[args.range])
    t = time.perf_counter()
    values.astype("<f4").tofile(args.out)
    write_s = time.perf_counter() - t
    if args.timings:
        phases = {
            "imports": imported - SCRIPT_START,
            "load": load_s,
            "setup": baker.setup_seconds,
            "build": baker.build_seconds,
            "sampling": sample_s,
            "trace": trace_s,
            "write": write_s,
        }
        with open(args.timings, "w") as f:
            json.dump({"phases": phases, "script": time.perf_counter() - SCRIPT_START,
                       "vertices": len(pos), "triangles": len(tri),
                       "traced_vertices": len(baker.traced)}, f, indent=1)


if __name__ == "__main__":
    main()
