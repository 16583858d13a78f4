#!/usr/bin/env bash
# Sutton & Barto's Figure 8.2 on DynaMaze-v0: Dyna-Q with n = 0, 5 and 50
# planning steps (the book's alpha 0.1, gamma 0.95, epsilon 0.1, random
# tie-breaking: drl train dyna-q's defaults), SEEDS seeds (default 30, as
# the book's 30 repetitions), 50 episodes each. Each run's metrics.csv holds
# the steps per episode (episode_length). examples/dyna_maze_greedy.rs
# repeats the runs (same seeds, same agents) and reads the greedy path's
# length after every episode, into greedy.csv. Summarised by
# docs/dyna_summary.py: mean steps per episode for episodes 2-50 (the
# figure), and the episodes until the greedy path is at most 20 steps and
# 14 (the shortest).
#
#   docs/dyna_bench.sh OUT_DIR [SEEDS]
set -euo pipefail
out=$1
seeds=${2:-30}
drl=${DRL:-target/release/drl}
mkdir -p "$out"
for n in 0 5 50; do
  for seed in $(seq 1 "$seeds"); do
    dir="$out/dyna-q-n$n-s$seed"
    [ -f "$dir/metrics.csv" ] && [ -f "$dir/checkpoint.safetensors" ] && continue
    rm -rf "$dir"
    "$drl" train dyna-q --set planning_steps="$n" --seed "$seed" --out "$dir" > "$dir.log" 2>&1
  done
done
cargo run --release --quiet --example dyna_maze_greedy -- "$seeds" > "$out/greedy.csv"
python3 "$(dirname "$0")/dyna_summary.py" "$out"
"$drl" plot "$out"/dyna-q-n*-s* --x episodes --y length --smooth 1 \
  --out "$(dirname "$0")/figures/dyna_maze.png"
