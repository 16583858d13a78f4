#!/usr/bin/env bash
# PETS on Pendulum-v1 and CartPole-v1, 5,000 env steps each, SEEDS seeds
# (default 3): the return targets, random shooting beside CEM, and Chua et
# al.'s architecture study (D, P, DE, PE) on Pendulum. Every run ends with
# `drl eval --episodes 10 --json` (the greedy return over 10 episodes).
# Two runs at a time (JOBS); each run's losses.csv holds the model's
# held-out one-step and 25-step errors at every refit. Summarised by
# docs/pets_summary.py.
#
# FIRST_SEED (default 1) starts the seeds; CASES (default all) names the
# cases to run, e.g. CASES="pendulum-pe-random cartpole-pe-cem".
#
#   docs/pets_bench.sh OUT_DIR [SEEDS]
set -euo pipefail
out=$1
seeds=${2:-3}
first_seed=${FIRST_SEED:-1}
only=${CASES:-}
jobs=${JOBS:-2}
drl=${DRL:-target/release/drl}
mkdir -p "$out"

# name | env | --set overrides (- for none)
cases=(
  "pendulum-pe-cem|Pendulum-v1|-"
  "pendulum-pe-random|Pendulum-v1|planner=random"
  "pendulum-d|Pendulum-v1|ensemble_size=1 probabilistic=false particles=1"
  "pendulum-p|Pendulum-v1|ensemble_size=1"
  "pendulum-de|Pendulum-v1|probabilistic=false"
  "cartpole-pe-cem|CartPole-v1|-"
)

run() {
  local name=$1 env=$2 sets=$3 seed=$4
  local dir="$out/$name-s$seed"
  [ -f "$dir.json" ] && return 0
  rm -rf "$dir"
  local args=()
  for s in $sets; do [ "$s" = - ] || args+=(--set "$s"); done
  "$drl" train pets --env "$env" --steps 5000 --seed "$seed" --threads 1 \
    "${args[@]}" --out "$dir" > "$dir.log" 2>&1
  "$drl" eval "$dir" --episodes 10 --json | tail -1 > "$dir.json.tmp"
  mv "$dir.json.tmp" "$dir.json"
}
export -f run
export out drl

for case in "${cases[@]}"; do
  IFS='|' read -r name env sets <<< "$case"
  if [ -n "$only" ] && [[ " $only " != *" $name "* ]]; then continue; fi
  for seed in $(seq "$first_seed" $((first_seed + seeds - 1))); do
    printf '%s|%s|%s|%s\n' "$name" "$env" "$sets" "$seed"
  done
done | xargs -P "$jobs" -d '\n' -I{} bash -c 'IFS="|" read -r n e s k <<< "{}"; run "$n" "$e" "$s" "$k"'
python3 "$(dirname "$0")/pets_summary.py" "$out"
[ -n "$only" ] && exit 0
"$drl" plot "$out"/pendulum-{d,p,de,pe-cem,pe-random}-s*/ --smooth 3 \
  --label "D: one deterministic net" --label "P: one probabilistic net" \
  --label "DE: deterministic ensemble" --label "PE: probabilistic ensemble (defaults)" \
  --label "PE, random shooting" --out "$(dirname "$0")/figures/pets_architectures.png"
