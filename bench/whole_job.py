#!/usr/bin/env python3
"""Whole-job timing: `obscura bake` against a user's Embree script, each a separate process.

For each shared mesh and range (unlimited, and R = L/12) the driver runs
- Embree jobs (`bench/embree_job.py`: Python, NumPy and embreex load the OBJ, build the scene,
  trace N cosine-weighted rays per vertex, write raw f32) at each of `--embree-rays`, with a
  seed other than the reference's, and
- obscura jobs (`obscura bake MESH ... --range inf|L/12 --threads T --quiet --raw OUT`), one per
  named configuration of `--configs`,
and takes each process's wall time (`time.perf_counter` around `subprocess.run`), the minimum
over `--repeats`. Within a repeat the two kinds alternate, so that both see the same load.
Every output is compared with the 4096-ray reference: RMSE and p99 of |error| over the
vertices finite in both. Each obscura configuration is set against Embree at 64 rays and
against Embree's time at the same RMSE (log-log interpolation over Embree's ray counts).

Before timing anything the Embree job bakes `--validate` at 4096 rays with the reference's seed
and must reproduce the reference bit for bit. Everything is written to `--json`; a Markdown
report goes to stdout.
"""

import argparse
import datetime
import importlib.metadata
import json
import os
import resource
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np

from metrics import cpu_flags, cpu_model, errors, time_at_rmse, write_json

BENCH = os.path.dirname(os.path.abspath(__file__))
RANGES = {"inf": "inf", "r12": "L/12"}  # our name -> obscura's --range
DEFAULT_CONFIGS = ("default=;rays:16,32,64,128,256,512;spiral:32,64,96,128,256,512;"
                   "point-based:0.05,0.1,0.2;preset:paper,fast")
FAMILIES = {
    # `--method rays` alone takes the default preset's sampler (spiral): name the set.
    "rays": lambda v: (f"rays {v}", ["--method", "rays", "--rays", v, "--sampler", "hammersley"]),
    "spiral": lambda v: (f"spiral {v}", ["--method", "rays", "--rays", v, "--sampler", "spiral"]),
    "point-based": lambda v: (f"point-based {v}", ["--method", "point-based", "--splat", v]),
    "preset": lambda v: (f"preset {v}", ["--preset", v]),
}
REFERENCE_SEED = 12345  # as in embree_ao, which is not imported: the driver needs no embreex
PHASES = ["imports", "load", "setup", "build", "sampling", "trace", "write"]


# --- jobs -------------------------------------------------------------------------------------


def parse_configs(spec):
    """Named obscura configurations [(name, flags)] from `;`-separated items, each either
    FAMILY:V1,V2,... (rays:N, point-based:SPLAT, preset:NAME) or NAME=FLAGS."""
    configs = []
    for item in filter(None, (s.strip() for s in spec.split(";"))):
        if "=" in item:
            name, flags = item.split("=", 1)
            configs.append((name.strip(), shlex.split(flags)))
            continue
        family, _, values = item.partition(":")
        if family not in FAMILIES or not values:
            sys.exit(f"whole_job: bad configuration {item!r} (FAMILY:V1,V2 with FAMILY one of "
                     f"{', '.join(FAMILIES)}, or NAME=FLAGS)")
        configs.extend(FAMILIES[family](v) for v in values.split(","))
    return configs


def embree_command(args, mesh, rays, rng, seed, out, timings=None):
    """The Embree job's command line (`timings`: where it reports its phases, if anywhere)."""
    cmd = [args.python, os.path.join(BENCH, "embree_job.py"), mesh, "--rays", str(rays),
           "--range", rng, "--seed", str(seed), "--threads", str(args.threads), "--out", out]
    return cmd + (["--timings", timings] if timings else [])


def obscura_command(args, mesh, flags, rng, out):
    """The obscura job's command line."""
    return [args.obscura, "bake", mesh, *flags, "--range", RANGES[rng],
            "--threads", str(args.threads), "--quiet", "--raw", out]


def run_timed(cmd):
    """(wall seconds, CPU seconds: user + system of the child) of one process; exits with its
    output if it fails. The runs are sequential, so the change in RUSAGE_CHILDREN is this
    child's."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"whole_job: failed ({done.returncode}): {shlex.join(cmd)}\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return seconds, cpu


def interleave(a, b):
    """a0, b0, a1, b1, ...; the rest of the longer list at the end."""
    out = []
    for i in range(max(len(a), len(b))):
        out.extend(x[i] for x in (a, b) if i < len(x))
    return out


def validate(args, mesh_name, tmp):
    """The Embree job at 4096 rays, the reference's seed, range inf, against the reference."""
    out = os.path.join(tmp, "validate.f32")
    run_timed(embree_command(args, os.path.join(args.meshes, mesh_name + ".obj"), 4096, "inf",
                             REFERENCE_SEED, out))
    vals = np.fromfile(out, dtype="<f4")
    ref = np.fromfile(os.path.join(args.reference, mesh_name + ".inf.f32"), dtype="<f4")
    same = int(np.sum(vals.view(np.uint32) == ref.view(np.uint32))) if len(vals) == len(ref) else 0
    text = (f"{mesh_name} inf, 4096 rays, seed {REFERENCE_SEED}: {same} of {len(ref)} values bit-identical "
            f"to the reference")
    if same != len(ref):
        sys.exit(f"whole_job: the Embree job does not reproduce the reference: {text}")
    return text


def measure(args, name, path, rng, configs, tmp):
    """One mesh and range: every job `--repeats` times, alternating Embree and obscura."""
    ref = np.fromfile(os.path.join(args.reference, f"{name}.{rng}.f32"), dtype="<f4")
    jobs_e, jobs_o = [], []
    for n in args.embree_rays:
        out, tim = (os.path.join(tmp, f"embree-{n}.{ext}") for ext in ("f32", "json"))
        jobs_e.append({"kind": "embree", "key": n, "out": out, "timings": tim,
                       "cmd": embree_command(args, path, n, rng, args.seed, out, tim)})
    for i, (cname, flags) in enumerate(configs):
        out = os.path.join(tmp, f"obscura-{i}.f32")
        jobs_o.append({"kind": "obscura", "key": cname, "out": out,
                       "cmd": obscura_command(args, path, flags, rng, out)})
    jobs = interleave(jobs_e, jobs_o)
    for job in jobs:
        job["seconds"], job["wall_seconds"], job["cpu_seconds"], job["phases"] = [], [], [], []
    for rep in range(args.repeats):
        for job in jobs:
            wall, cpu = run_timed(job["cmd"])
            job["wall_seconds"].append(wall)
            job["cpu_seconds"].append(cpu)
            job["seconds"].append(cpu if args.clock == "cpu" else wall)
            if job["kind"] == "embree":
                with open(job["timings"]) as f:
                    job["phases"].append(json.load(f))
            if rep == 0:  # the values are the same bits every run (fixed seeds)
                vals = np.fromfile(job["out"], dtype="<f4")
                if len(vals) != len(ref):
                    sys.exit(f"whole_job: {shlex.join(job['cmd'])} wrote {len(vals)} values, "
                             f"the reference has {len(ref)}")
                job["errors"] = errors(vals, ref)
            print(f"{name:15} {rng:4} {job['kind']:7} {str(job['key']):18} "
                  f"RMSE {job['errors']['rmse']:.5f}  {job['seconds'][-1]:7.3f} s", file=sys.stderr)
    return {"embree": {j["key"]: summarize(j, args.clock) for j in jobs_e},
            "obscura": {j["key"]: summarize(j, args.clock) for j in jobs_o},
            "vertices": len(ref)}


def summarize(job, clock):
    """A job's JSON record: command, every run's seconds and their minimum, errors, and (Embree)
    the phases of its fastest run, with the process's time outside the script."""
    best = int(np.argmin(job["seconds"]))
    rec = {"command": shlex.join(job["cmd"]), "seconds": job["seconds"],
           "min_seconds": job["seconds"][best], "wall_seconds": job["wall_seconds"],
           "cpu_seconds": job["cpu_seconds"], **job["errors"]}
    if job["phases"] and clock == "wall":  # the script's phases are wall times
        fastest = job["phases"][best]
        rec["phases"] = {**fastest["phases"],
                         "interpreter_start_and_exit": job["seconds"][best] - fastest["script"]}
        rec["all_phases"] = [p["phases"] for p in job["phases"]]
    return rec


def compare(row, baseline):
    """Per obscura configuration: ratios to Embree at `baseline` rays and at equal RMSE."""
    emb = row["embree"]
    curve = [(n, e["rmse"], e["min_seconds"]) for n, e in emb.items()
             if np.isfinite(e["rmse"]) and e["rmse"] > 0]
    base = emb[baseline]["min_seconds"]
    for o in row["obscura"].values():
        o["ratio_to_embree_baseline"] = o["min_seconds"] / base
        if len(curve) >= 2 and np.isfinite(o["rmse"]) and o["rmse"] > 0:
            t, rays, extrapolated = time_at_rmse(curve, o["rmse"])
            o.update(embree_seconds_at_rmse=t, embree_rays_at_rmse=rays,
                     extrapolated=extrapolated, ratio_to_embree_at_rmse=o["min_seconds"] / t)


# --- report -----------------------------------------------------------------------------------


def table_main(results, baseline):
    """Per mesh x range: Embree at `baseline` rays, then each obscura configuration."""
    b = baseline
    lines = [
        f"| mesh | range | Embree-{b} RMSE | Embree-{b} s | obscura configuration | RMSE | p99 | s "
        f"| ÷ Embree-{b} s | Embree s at this RMSE (rays) | ÷ that |",
        "|---|---|---:|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        e = r["embree"][b]
        lead = f"| {r['mesh']} | {r['range']} | {e['rmse']:.4f} | {e['min_seconds']:.3f} "
        for cname, o in r["obscura"].items():
            if "embree_seconds_at_rmse" in o:
                mark = "*" if o["extrapolated"] else ""
                at = f"{o['embree_seconds_at_rmse']:.3f}{mark} ({o['embree_rays_at_rmse']:.0f}{mark})"
                ratio = f"{o['ratio_to_embree_at_rmse']:.2f}{mark}"
            else:
                at = ratio = "—"
            lines.append(f"{lead}| {cname} | {o['rmse']:.4f} | {o['p99']:.3f} | {o['min_seconds']:.3f} "
                         f"| {o['ratio_to_embree_baseline']:.2f} | {at} | {ratio} |")
            lead = "| | | | "
    return lines


def table_embree_curve(results, ray_counts):
    """Embree's (RMSE, seconds) at every ray count: the curve the interpolation uses."""
    lines = ["| mesh | range | " + " | ".join(f"Embree-{n}: RMSE, s" for n in ray_counts) + " |",
             "|---|---|" + "---:|" * len(ray_counts)]
    for r in results:
        cells = [f"{r['embree'][n]['rmse']:.4f}, {r['embree'][n]['min_seconds']:.3f}" for n in ray_counts]
        lines.append(f"| {r['mesh']} | {r['range']} | " + " | ".join(cells) + " |")
    return lines


def table_phases(results, baseline):
    """Where Embree's whole job goes at `baseline` rays: seconds and share of each phase."""
    cols = ["interpreter_start_and_exit"] + PHASES
    names = ["interpreter start + exit"] + PHASES
    lines = [f"| mesh | range | Embree-{baseline} wall s | " + " | ".join(names) + " |",
             "|---|---|---:|" + "---:|" * len(cols)]
    for r in results:
        e = r["embree"][baseline]
        if "phases" not in e:  # --clock cpu: the script's phases are wall times
            continue
        wall = e["min_seconds"]
        cells = [f"{e['phases'][c]:.3f} ({100 * e['phases'][c] / wall:.0f}%)" for c in cols]
        lines.append(f"| {r['mesh']} | {r['range']} | {wall:.3f} | " + " | ".join(cells) + " |")
    return lines


def report(header, results, args):
    """The Markdown report: conditions, then the three tables."""
    la = " ".join(f"{x:.2f}" for x in header["load_average_before"])
    lb = " ".join(f"{x:.2f}" for x in header["load_average_after"])
    flags = ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in header["cpu_flags"].items())
    b = args.baseline
    return "\n".join([
        f"- machine: {header['cpu']} ({flags}), {header['logical_cpus']} logical CPUs; "
        f"load average before {la}, after {lb}",
        f"- date: {header['date']}",
        f"- command: `{header['command']}`",
        f"- obscura: {header['obscura']}; Embree: embreex {header['embreex']}, NumPy "
        f"{header['numpy']}, Python {header['python']}; {args.threads} threads each",
        f"- seconds: {'CPU time (user + system, all threads)' if args.clock == 'cpu' else 'wall time'} "
        f"of the whole process, minimum of {args.repeats} run(s); "
        f"RMSE and p99 |error| vs the 4096-ray reference; Embree seed {args.seed}",
        f"- Embree check: {header['validation']}",
        "- ratios: obscura s ÷ Embree s (< 1: obscura is faster; the target is ≤ 0.33). "
        "`*`: the configuration's RMSE lies outside Embree's measured range (extrapolated).",
        "",
        *table_main(results, b),
        "",
        "Embree at every ray count (whole job):",
        "",
        *table_embree_curve(results, args.embree_rays),
        "",
        f"Where Embree-{b}'s whole job goes (fastest run; phases timed inside the script, "
        "interpreter start + exit = wall − script):",
        "",
        *table_phases(results, b),
    ])


def machine_header(args):
    """Conditions of the run: CPU, load, versions, command, date."""
    version = subprocess.run([args.obscura, "--version"], capture_output=True, text=True).stdout
    commit = subprocess.run(["git", "-C", BENCH, "describe", "--always", "--dirty"],
                            capture_output=True, text=True).stdout
    return {
        "cpu": cpu_model(),
        "cpu_flags": cpu_flags(),
        "logical_cpus": os.cpu_count(),
        "load_average_before": os.getloadavg(),
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "command": shlex.join([sys.argv[0]] + sys.argv[1:]),
        "obscura": f"{version.strip()} (commit {commit.strip()})",
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "embreex": importlib.metadata.version("embreex"),
        "threads": args.threads,
        "repeats": args.repeats,
        "embree_rays": args.embree_rays,
        "embree_seed": args.seed,
        "baseline_rays": args.baseline,
        "timing": ("CPU time of each process (user + system of RUSAGE_CHILDREN)" if args.clock == "cpu" else "wall time of each process (perf_counter around subprocess.run)") + ", min over repeats",
        "clock": args.clock,
    }


def parse_args():
    """The command line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default="data/meshes", help="folder of the shared OBJ meshes")
    ap.add_argument("--reference", default="data/reference", help="folder of <mesh>.<range>.f32")
    ap.add_argument("--obscura", default="target/release/obscura", help="the obscura binary")
    ap.add_argument("--python", default=sys.executable, help="the Python that runs the Embree job")
    ap.add_argument("--configs", default=DEFAULT_CONFIGS,
                    help="obscura configurations, ';'-separated: rays:N,..., point-based:SPLAT,..., "
                         f"preset:NAME,... or NAME=FLAGS (default: {DEFAULT_CONFIGS})")
    ap.add_argument("--embree-rays", default="16,32,64,128,256,512", help="Embree's ray counts")
    ap.add_argument("--baseline", type=int, default=64, help="Embree ray count the ratios use")
    ap.add_argument("--seed", type=int, default=777, help="Embree's seed (the reference used 12345)")
    ap.add_argument("--threads", type=int, default=2, help="threads for both")
    ap.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                    help="what the seconds are: wall time of each process, or its CPU time (user + "
                         "system, all threads; steadier on a loaded machine)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per job (minimum kept)")
    ap.add_argument("--only", default="", help="comma-separated mesh names (default: all)")
    ap.add_argument("--validate", default="cow",
                    help="mesh whose 4096-ray Embree job must reproduce the reference bit for bit")
    ap.add_argument("--json", default="target/whole-job.json", help="where to write the results")
    args = ap.parse_args()
    args.embree_rays = sorted(int(r) for r in args.embree_rays.split(","))
    if args.baseline not in args.embree_rays:
        sys.exit(f"whole_job: --baseline {args.baseline} must be one of --embree-rays")
    if not os.access(args.obscura, os.X_OK):
        sys.exit(f"whole_job: {args.obscura} missing (cargo build --release -p obscura-cli)")
    if args.seed == REFERENCE_SEED:
        sys.exit("whole_job: --seed 12345 is the reference's own; its errors would not be noise")
    return args


def main():
    """Validate the Embree job, time every job on every mesh and range, write JSON and report."""
    args = parse_args()
    configs = parse_configs(args.configs)
    meshes = sorted(f[:-4] for f in os.listdir(args.meshes) if f.endswith(".obj"))
    if args.only:
        wanted = set(args.only.split(","))
        meshes = [m for m in meshes if m in wanted]
    if not meshes:
        sys.exit(f"whole_job: no meshes in {args.meshes}")
    header = machine_header(args)
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        header["validation"] = validate(args, args.validate, tmp)
        print(header["validation"], file=sys.stderr)
        for name in meshes:
            path = os.path.join(args.meshes, name + ".obj")
            for rng in RANGES:
                row = {"mesh": name, "range": rng, **measure(args, name, path, rng, configs, tmp)}
                compare(row, args.baseline)
                results.append(row)
    header["load_average_after"] = os.getloadavg()
    text = report(header, results, args)
    print(text)
    write_json(args.json, {**header, "configs": [{"name": n, "flags": fl} for n, fl in configs],
                           "results": results, "report_markdown": text})


if __name__ == "__main__":
    main()
