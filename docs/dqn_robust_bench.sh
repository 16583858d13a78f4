#!/usr/bin/env bash
# Issue 23, item 2: one DQN setting for CartPole-v1 at 100k steps that holds
# for DQN, Double DQN and Double DQN + PER. Each case (a name and its --set
# values, from CASES or the list below) runs the three variants on SEEDS
# seeds from SEED0+1 (tuning: 201.., confirmation: 301..), each ending with
# `drl eval --episodes 10 --json`; docs/dqn_robust_summary.py makes the table.
#
#   docs/dqn_robust_bench.sh OUT_DIR [SEEDS] [SEED0]
set -euo pipefail
out=$1
seeds=${2:-5}
seed0=${3:-200}
drl=${DRL:-target/release/drl}
mkdir -p "$out"
if [ -n "${CASES:-}" ]; then
  mapfile -t cases <<< "$CASES"
else
  cases=(
    "lr1e-3|learning_rate=1e-3"
    "gamma0.98|gamma=0.98"
    "lr1e-3-gamma0.98|learning_rate=1e-3 gamma=0.98"
  )
fi
variants=(
  "dqn|double_q=false prioritized_replay=false"
  "double|double_q=true prioritized_replay=false"
  "double-per|double_q=true prioritized_replay=true"
)
# shellcheck source=docs/seeded_runs.sh
source "$(dirname "$0")/seeded_runs.sh"
TRAIN_ARGS="--steps 100000"
for case in "${cases[@]}"; do
  IFS='|' read -r name sets <<< "$case"
  for variant in "${variants[@]}"; do
    IFS='|' read -r vname vsets <<< "$variant"
    for k in $(seq 1 "$seeds"); do
      printf '%s|%s|%s\n' "$name+$vname" "$sets $vsets" "$((seed0 + k))"
    done
  done
done | run_all
python3 "$(dirname "$0")/dqn_robust_summary.py" "$out"
