"""The table of docs/dqn_robust_bench.sh: per case and variant, the final
greedy return of each seed, their mean ± std, how many reach 475, and the
wall time of a run (from metrics.csv's last wall_time_s)."""
import csv
import json
import pathlib
import statistics
import sys
from collections import defaultdict

out = pathlib.Path(sys.argv[1])
runs = defaultdict(list)
for result in sorted(out.glob("*.json")):
    name, seed = result.stem.rsplit("-s", 1)
    mean = json.loads(result.read_text())["mean_return"]
    rows = list(csv.DictReader(open(result.with_suffix("") / "metrics.csv")))
    wall = float(rows[-1]["wall_time_s"]) if rows else float("nan")
    runs[name].append((int(seed), mean, wall))

print("| setting | variant | final greedy return per seed | mean ± std | ≥ 475 | wall per run |")
print("|---|---|---|---:|---:|---:|")
for name, results in runs.items():
    case, variant = name.split("+")
    results.sort()
    returns = [r for _, r, _ in results]
    std = statistics.pstdev(returns) if len(returns) > 1 else 0.0
    hits = sum(r >= 475 for r in returns)
    wall = statistics.mean(w for _, _, w in results)
    per_seed = ", ".join(f"{r:.0f}" for r in returns)
    print(f"| {case} | {variant} | {per_seed} | {statistics.mean(returns):.1f} ± {std:.1f} | {hits} of {len(returns)} | {wall:.1f} s |")
