#!/usr/bin/env python3
"""The accuracy-time frontier: RMSE against whole-job seconds per mesh and range.

Reads the JSON that `bench/whole_job.py` writes (every obscura configuration and Embree at each
ray count, from the same run on the same machine) and draws one panel per shared mesh and range:
log RMSE against log seconds, a line per family (obscura rays with the Hammersley set, rays with
the spiral set, point-based at several splat angles, Embree), the disk presets and the default
as single points. Writes a PNG (matplotlib) and prints a Markdown table of the same numbers.

    python bench/frontier.py target/whole-job.json --png docs/images/frontier.png > docs/frontier.md

The plot is drawn here rather than in the evaluation crate so that a plotting crate (plotters
and its font stack) is not compiled by every `cargo test --workspace`; the numbers it draws are
the harness's, unchanged.
"""

import argparse
import json
import math
import sys


def family(name):
    """(family, x-label value) of an obscura configuration name from whole_job.py."""
    for prefix in ("rays ", "spiral ", "point-based "):
        if name.startswith(prefix):
            return prefix.strip(), name[len(prefix):]
    return name, None


STYLE = {
    "embree": dict(color="black", marker="s", ls="--", label="Embree (embreex, Python job)"),
    "rays": dict(color="tab:blue", marker="o", ls="-", label="obscura rays, Hammersley"),
    "spiral": dict(color="tab:green", marker="o", ls="-", label="obscura rays, spiral"),
    "point-based": dict(color="tab:purple", marker="^", ls="-", label="obscura point-based"),
    "default": dict(color="red", marker="*", ms=14, ls="none", label="obscura default"),
    "preset paper": dict(color="tab:orange", marker="D", ls="none", label="preset paper (no visibility)"),
    "preset fast": dict(color="tab:brown", marker="D", ls="none", label="preset fast (no visibility)"),
}


def curves(result):
    """{family: [(seconds, rmse, label)]} of one mesh and range, each in the order of its
    parameter (ray count or splat angle), so that a line joins neighbouring settings."""
    out = {"embree": [(j["min_seconds"], j["rmse"], k) for k, j in result["embree"].items()]}
    for name, j in result["obscura"].items():
        fam, label = family(name)
        out.setdefault(fam, []).append((j["min_seconds"], j["rmse"], label or fam))
    def order(point):
        try:
            return float(point[2])
        except ValueError:
            return point[0]

    for v in out.values():
        v.sort(key=order)
    return out


def table(data):
    lines = [
        f"Whole-job seconds (min over {data['repeats']} runs) and RMSE against the 4096-ray "
        f"reference; {data['cpu']} (AVX-512: {data['cpu_flags'].get('avx512f')}), "
        f"{data['threads']} threads, {data['date'][:10]}, load average before/after "
        f"{data['load_average_before'][0]:.1f}/{data['load_average_after'][0]:.1f}; "
        f"{data['obscura']}, embreex {data['embreex']}.",
        "",
        "| mesh | range | configuration | seconds | RMSE | p99 |",
        "|---|---|---|---:|---:|---:|",
    ]
    for r in data["results"]:
        rows = [(f"Embree {k}", j) for k, j in r["embree"].items()]
        rows += list(r["obscura"].items())
        for name, j in rows:
            lines.append(f"| {r['mesh']} | {r['range']} | {name} | {j['min_seconds']:.3f} | "
                         f"{j['rmse']:.4f} | {j['p99']:.4f} |")
    return "\n".join(lines)


def plot(data, png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    results = data["results"]
    cols = 4
    rows = math.ceil(len(results) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, r in zip(axes.flat, results):
        for fam, pts in curves(r).items():
            style = dict(STYLE.get(fam, dict(marker="x", ls="none", label=fam)))
            xs, ys = [p[0] for p in pts], [p[1] for p in pts]
            ax.plot(xs, ys, ms=style.pop("ms", 5), **style)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(0.010, color="gray", lw=0.8, ls=":")
        ax.set_title(f"{r['mesh']} ({r['vertices']} vertices), range {r['range']}", fontsize=9)
        ax.set_xlabel("whole job, seconds", fontsize=8)
        ax.set_ylabel("RMSE", fontsize=8)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.tick_params(labelsize=7)
        ax.grid(True, which="both", lw=0.3)
    for ax in axes.flat[len(results):]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle(f"Accuracy against time: {data['cpu']}, {data['threads']} threads, "
                 f"{data['date'][:10]} (dotted: RMSE 0.010)", fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    fig.savefig(png, dpi=80)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json", help="whole_job.py's --json output")
    ap.add_argument("--png", help="where to write the plot (needs matplotlib)")
    args = ap.parse_args()
    with open(args.json) as f:
        data = json.load(f)
    if not data.get("results"):
        sys.exit(f"frontier: {args.json} holds no results")
    if args.png:
        plot(data, args.png)
    print(table(data))


if __name__ == "__main__":
    main()
