#!/usr/bin/env python3
"""Summarises docs/pets_bench.sh: per case over its seeds, the greedy return
over 10 episodes after 5,000 env steps (mean ± std of the per-seed means),
the training return by env steps (mean of the episodes ending in each
1,000-step bin), the model's held-out errors (the mean over the last five
refits of model_rmse_1step and model_rmse_kstep), the train wall time and
the planning time per step. (docs/pets_bench.sh draws the architecture
plot with `drl plot`.)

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
    f, fs = mean_std(finals)
    o, _ = mean_std(one)
    k, _ = mean_std(kstep)
    w, _ = mean_std(walls)
    print(
        f"| {label} | {len(finals)} | {f:.1f} ± {fs:.1f} | "
        + ", ".join(f"{c:.0f}" for c in curve)
        + f" | {o:.4f} | {k:.3f} | {w:.0f} s |"
    )
