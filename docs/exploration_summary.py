#!/usr/bin/env python3
"""Summarises docs/exploration_bench.sh: per exploration rule over its
seeds, the greedy return over 10 episodes after the run (mean ± std, and
how many seeds reach 475), and the env steps until the 10-episode moving
average of the training returns first reaches 475 (mean over the seeds
that get there).

    python3 docs/exploration_summary.py OUT_DIR
"""
import csv
import glob
import json
import os
import statistics
import sys

out = sys.argv[1]
names = {
    "eps-linear": "ε-greedy, linear decay (1 → 0.04 over 16 %)",
    "eps-exponential": "ε-greedy, exponential decay (same span)",
    "boltzmann-t1": "Boltzmann, T = 1",
    "boltzmann-t0.1": "Boltzmann, T = 0.1",
}
print("| exploration | seeds | greedy return | seeds ≥ 475 | steps to a training mean of 475 (seeds that get there) |")
print("|---|---:|---:|---:|---:|")
for case, label in names.items():
    finals, first = [], []
    for js in sorted(glob.glob(os.path.join(out, f"{case}-s*.json"))):
        finals.append(json.load(open(js))["mean_return"])
        with open(js[: -len(".json")] + "/metrics.csv") as f:
            rows = list(csv.DictReader(f))
        window = []
        for r in rows:
            window = (window + [float(r["episode_return"])])[-10:]
            if len(window) == 10 and statistics.mean(window) >= 475:
                first.append(int(r["global_step"]))
                break
    if not finals:
        continue
    spread = statistics.stdev(finals) if len(finals) > 1 else 0.0
    reach = f"{statistics.mean(first):,.0f} ({len(first)}/{len(finals)})" if first else f"never (0/{len(finals)})"
    print(f"| {label} | {len(finals)} | {statistics.mean(finals):.1f} ± {spread:.1f} | {sum(f >= 475 for f in finals)} | {reach} |")
