#!/usr/bin/env bash
# Exercise 16.1: DQN on CartPole-v1 (rl-zoo's settings, 50k steps) with
# epsilon-greedy (linear and exponential decay) against Boltzmann
# exploration at two temperatures, SEEDS seeds (default 5, seeds 101..),
# each ending with `drl eval --episodes 10 --json`. Summarised by
# docs/exploration_summary.py; the plot is drawn by `drl plot`.
#
#   docs/exploration_bench.sh OUT_DIR [SEEDS]
set -euo pipefail
out=$1
seeds=${2:-5}
drl=${DRL:-target/release/drl}
mkdir -p "$out"
cases=(
  "eps-linear|exploration=epsilon-linear"
  "eps-exponential|exploration=epsilon-exponential"
  "boltzmann-t1|exploration=boltzmann exploration_temperature=1.0"
  "boltzmann-t0.1|exploration=boltzmann exploration_temperature=0.1"
)
# shellcheck source=docs/seeded_runs.sh
source "$(dirname "$0")/seeded_runs.sh"
for case in "${cases[@]}"; do
  IFS='|' read -r name sets <<< "$case"
  for k in $(seq 1 "$seeds"); do
    printf '%s|%s|%s\n' "$name" "$sets" "$((100 + k))"
  done
done | run_all
python3 "$(dirname "$0")/exploration_summary.py" "$out"
"$drl" plot "$out"/eps-linear-s*/ "$out"/eps-exponential-s*/ "$out"/boltzmann-t1-s*/ "$out"/boltzmann-t0.1-s*/ \
  --smooth 10 --label "ε-greedy, linear decay" --label "ε-greedy, exponential decay" \
  --label "Boltzmann, T = 1" --label "Boltzmann, T = 0.1" \
  --out "$(dirname "$0")/figures/dqn_exploration.png"
