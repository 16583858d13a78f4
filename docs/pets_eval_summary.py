#!/usr/bin/env python3
"""Summarises docs/pets_eval_bench.sh: per seed, the mean of the last ten
training episodes, the greedy mean over 10 episodes on each evaluation seed
and their mean, and the gap (greedy minus training); then the greedy policy
on the training's own start states (the last ten of them) and the gap on
those same starts; then issue 39's two checks: greedy mean >= -200, and no
gap below -50.

    python3 docs/pets_eval_summary.py OUT_DIR
"""
import csv
import glob
import json
import os
import re
import statistics
import sys

out = sys.argv[1]
runs = sorted(
    glob.glob(os.path.join(out, "pendulum-s*.eval200.json")),
    key=lambda p: int(re.search(r"-s(\d+)\.", p).group(1)),
)
print("| seed | last 10 training episodes | greedy, eval seed 100 | greedy, eval seed 200 | greedy mean | gap | greedy on the same 10 starts | gap on the same starts |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|")
greedy_means, gaps, same_gaps = [], [], []
for path in runs:
    run = path[: -len(".eval200.json")]
    seed = int(re.search(r"-s(\d+)$", run).group(1))
    with open(os.path.join(run, "metrics.csv")) as f:
        returns = [float(r["episode_return"]) for r in csv.DictReader(f)]
    train = statistics.mean(returns[-10:])
    evals = [json.load(open(f"{run}.eval{s}.json"))["mean_return"] for s in (100, 200)]
    greedy = statistics.mean(evals)
    gap = greedy - train
    greedy_means.append(greedy)
    gaps.append(gap)
    same = same_gap = float("nan")
    if os.path.exists(f"{run}.same-all.json"):
        n = len(returns)
        head = json.load(open(f"{run}.same-head.json"))["mean_return"] * (n - 10)
        whole = json.load(open(f"{run}.same-all.json"))["mean_return"] * n
        same = (whole - head) / 10
        same_gap = same - train
        same_gaps.append(same_gap)
    print(f"| {seed} | {train:.1f} | {evals[0]:.1f} | {evals[1]:.1f} | {greedy:.1f} | {gap:+.1f} | {same:.1f} | {same_gap:+.1f} |")
if greedy_means:
    print()
    print(f"greedy mean over seeds: {statistics.mean(greedy_means):.1f} "
          f"± {statistics.stdev(greedy_means) if len(greedy_means) > 1 else 0.0:.1f}")
    print(f"seeds with a greedy mean >= -200: {sum(g >= -200 for g in greedy_means)} of {len(greedy_means)}")
    print(f"seeds whose greedy mean is more than 50 below training: {sum(g < -50 for g in gaps)}")
if same_gaps:
    print(f"on the training's own start states: gap {statistics.mean(same_gaps):+.1f} on average, "
          f"largest {min(same_gaps):+.1f}; more than 50 below on {sum(g < -50 for g in same_gaps)} seeds")
