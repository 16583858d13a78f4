#!/usr/bin/env bash
# PETS-CEM (the defaults) on Pendulum-v1, 5,000 env steps, on SEEDS fresh
# seeds (default 11..20), each then evaluated greedily for 10 episodes on two
# evaluation seeds (100 and 200): issue 39's check that the greedy policy
# plays as well as the training episodes. Then the greedy policy again on
# the training's own start states (`--seed` of the run itself replays the
# reset sequence of its env): the episodes before the last ten, and all of
# them, so that the summary can compare the last ten on the same starts.
# JOBS runs at a time (default 2), one thread each. Summarised by
# docs/pets_eval_summary.py.
#
#   docs/pets_eval_bench.sh OUT_DIR [FIRST_SEED LAST_SEED]
set -euo pipefail
out=$1
first=${2:-11}
last=${3:-20}
jobs=${JOBS:-2}
drl=${DRL:-target/release/drl}
mkdir -p "$out"

run() {
  local seed=$1 dir="$out/pendulum-s$1"
  [ -f "$dir.same-all.json" ] && return 0
  if [ ! -f "$dir.eval200.json" ]; then
    rm -rf "$dir"
    "$drl" train pets --env Pendulum-v1 --steps 5000 --seed "$seed" --threads 1 \
      --out "$dir" > "$dir.log" 2>&1
    for eval_seed in 100 200; do
      "$drl" eval "$dir" --episodes 10 --seed "$eval_seed" --json | tail -1 \
        > "$dir.eval$eval_seed.json.tmp"
      mv "$dir.eval$eval_seed.json.tmp" "$dir.eval$eval_seed.json"
    done
  fi
  local episodes
  episodes=$(($(wc -l < "$dir/metrics.csv") - 1))
  "$drl" eval "$dir" --episodes $((episodes - 10)) --seed "$seed" --json | tail -1 \
    > "$dir.same-head.json"
  "$drl" eval "$dir" --episodes "$episodes" --seed "$seed" --json | tail -1 \
    > "$dir.same-all.json.tmp"
  mv "$dir.same-all.json.tmp" "$dir.same-all.json"
}
export -f run
export out drl
seq "$first" "$last" | xargs -P "$jobs" -I{} bash -c 'run {}'
python3 "$(dirname "$0")/pets_eval_summary.py" "$out"
