"""Error against the reference, Embree's time at a given RMSE, and the machine's description:
shared by the bench drivers (`embree_compare.py`, `whole_job.py`)."""

import math
import platform

import numpy as np


def errors(values, ref):
    """RMSE and 99th percentile of |values - ref| over the vertices finite in both, that
    count, and the number of vertices that are NaN in one but not the other."""
    ok = np.isfinite(values) & np.isfinite(ref)
    d = values[ok].astype(np.float64) - ref[ok].astype(np.float64)
    rmse = float(np.sqrt(np.mean(d * d))) if ok.any() else float("nan")
    p99 = float(np.percentile(np.abs(d), 99)) if ok.any() else float("nan")
    return {"rmse": rmse, "p99": p99, "compared": int(ok.sum()),
            "nan_mismatch": int(np.sum(np.isnan(values) != np.isnan(ref)))}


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
    """The CPU's model name from /proc/cpuinfo."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def cpu_flags(wanted=("avx512f", "avx2")):
    """Which of the `wanted` instruction-set flags /proc/cpuinfo lists, as {flag: bool}."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    have = set(line.split(":", 1)[1].split())
                    return {w: w in have for w in wanted}
    except OSError:
        pass
    return {w: None for w in wanted}


def write_json(path, record):
    """Writes a benchmark's `record` (its header, results and Markdown report) to `path`,
    making its folder, and says so on stderr: the last step of every bench script."""
    import json
    import os
    import sys

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(record, f, indent=1)
    print(f"\nwrote {path}", file=sys.stderr)
