#!/usr/bin/env python3
"""Summarises docs/pets_bench.sh: per case over its seeds, the greedy return
over 10 episodes after 5,000 env steps (mean ± std of the per-seed means),
the training return by env steps (mean of the episodes ending in each
1,000-step bin), the model's held-out errors (the mean over the last five
refits of model_rmse_1step and model_rmse_kstep), the train wall time and
the planning time per step. Writes the architecture plot as
docs/figures/pets_architectures.svg (plain SVG: no plotting library).

    python3 docs/pets_summary.py OUT_DIR
"""
import csv
import glob
import json
import os
import statistics
import sys

out = sys.argv[1]
names = {
    "pendulum-pe-cem": "Pendulum, PE + CEM (defaults)",
    "pendulum-pe-random": "Pendulum, PE + random shooting",
    "pendulum-d": "Pendulum, D (one deterministic net)",
    "pendulum-p": "Pendulum, P (one probabilistic net)",
    "pendulum-de": "Pendulum, DE (deterministic ensemble)",
    "cartpole-pe-cem": "CartPole, PE + CEM (defaults)",
}


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def mean_std(xs):
    xs = [x for x in xs if x == x]
    if not xs:
        return float("nan"), float("nan")
    return statistics.mean(xs), (statistics.stdev(xs) if len(xs) > 1 else 0.0)


curves = {}
print("| case | seeds | greedy return (10 episodes) | training return by env steps (1k, 2k, 3k, 4k, 5k) | 1-step RMSE | 25-step RMSE | train wall time |")
print("|---|---:|---:|---|---:|---:|---:|")
for case, label in names.items():
    finals, bins_by_seed, one, kstep, walls = [], [], [], [], []
    for js in sorted(glob.glob(os.path.join(out, f"{case}-s*.json"))):
        run = js[: -len(".json")]
        finals.append(json.load(open(js))["mean_return"])
        episodes = rows(os.path.join(run, "metrics.csv"))
        bins = [[] for _ in range(5)]
        for e in episodes:
            step = int(e["global_step"])
            bins[min((step - 1) // 1000, 4)].append(float(e["episode_return"]))
        bins_by_seed.append([statistics.mean(b) if b else float("nan") for b in bins])
        walls.append(float(episodes[-1]["wall_time_s"]))
        losses = rows(os.path.join(run, "losses.csv"))
        last = [r for r in losses if r.get("model_rmse_1step")][-5:]
        one.append(statistics.mean(float(r["model_rmse_1step"]) for r in last))
        kstep.append(statistics.mean(float(r["model_rmse_kstep"]) for r in last if r.get("model_rmse_kstep")))
    if not finals:
        continue
    curve = [mean_std([b[i] for b in bins_by_seed])[0] for i in range(5)]
    curves[case] = curve
    f, fs = mean_std(finals)
    o, _ = mean_std(one)
    k, _ = mean_std(kstep)
    w, _ = mean_std(walls)
    print(
        f"| {label} | {len(finals)} | {f:.1f} ± {fs:.1f} | "
        + ", ".join(f"{c:.0f}" for c in curve)
        + f" | {o:.4f} | {k:.3f} | {w:.0f} s |"
    )

# The architecture plot: training return against env steps, Pendulum.
pendulum = [c for c in ["pendulum-d", "pendulum-p", "pendulum-de", "pendulum-pe-cem", "pendulum-pe-random"] if c in curves]
if pendulum:
    width, height, pad = 640, 360, 50
    lo, hi = -1600.0, 0.0
    colors = ["#d62728", "#ff7f0e", "#2ca02c", "#1f77b4", "#9467bd"]

    def xy(i, v):
        x = pad + (width - 2 * pad) * (i + 0.5) / 5
        y = pad + (height - 2 * pad) * (hi - max(lo, min(hi, v))) / (hi - lo)
        return x, y

    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="12">',
             f'<rect width="{width}" height="{height}" fill="white"/>',
             f'<text x="{width / 2}" y="20" text-anchor="middle">PETS on Pendulum-v1: training return by env steps (mean of 3 seeds)</text>']
    for v in range(-1600, 1, 400):
        _, y = xy(0, v)
        parts.append(f'<line x1="{pad}" y1="{y}" x2="{width - pad}" y2="{y}" stroke="#ddd"/>')
        parts.append(f'<text x="{pad - 5}" y="{y + 4}" text-anchor="end">{v}</text>')
    for i in range(5):
        x, _ = xy(i, lo)
        parts.append(f'<text x="{x}" y="{height - pad + 18}" text-anchor="middle">{i}k–{i + 1}k</text>')
    for n, case in enumerate(pendulum):
        points = " ".join(f"{x:.1f},{y:.1f}" for x, y in (xy(i, v) for i, v in enumerate(curves[case])))
        parts.append(f'<polyline points="{points}" fill="none" stroke="{colors[n]}" stroke-width="2"/>')
        parts.append(f'<text x="{width - pad - 200}" y="{height - pad - 90 + 15 * n}" fill="{colors[n]}">{names[case].split(", ", 1)[1]}</text>')
    parts.append("</svg>")
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "figures", "pets_architectures.svg")
    with open(path, "w") as f:
        f.write("\n".join(parts) + "\n")
    print(f"\nplot: {path}")
