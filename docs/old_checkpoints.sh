#!/usr/bin/env bash
# Writes tests/data/old_checkpoints: one small run per algorithm family,
# trained by the drl binary given as $1 (the version whose checkpoints
# later versions must keep loading), with what that binary's `drl eval`
# reports for it. tests/old_checkpoints.rs replays the evaluations.
#
#   bash docs/old_checkpoints.sh path/to/old/drl [OUT]
set -euo pipefail
DRL=${1:?give the drl binary whose checkpoints to record}
OUT=${2:-tests/data/old_checkpoints}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
run() {
  local name=$1; shift
  "$DRL" train "$@" --out "$WORK/$name" --seed 3 >/dev/null
  mkdir -p "$OUT/$name"
  cp "$WORK/$name"/checkpoint.safetensors* "$WORK/$name/config.toml" "$OUT/$name/"
  "$DRL" eval "$WORK/$name" --episodes 3 --seed 5 --json 2>/dev/null | tail -1 > "$OUT/$name/expected_eval.json"
}
small='net_arch=[16]'
run dqn dqn --env CartPole-v1 --steps 1500 --set buffer_size=2000 --set learning_starts=500 --set "$small" --set train_freq=4 --set gradient_steps=1 --set batch_size=32
run ppo ppo --env CartPole-v1 --steps 2048 --set "$small"
run a2c a2c --env Pendulum-v1 --steps 400 --set "$small"
run reinforce reinforce --env CartPole-v1 --steps 1000 --set "$small"
run actor-critic actor-critic --env CartPole-v1 --steps 1000 --set "$small"
for algo in sac td3 ddpg; do
  run $algo $algo --env Pendulum-v1 --steps 600 --set buffer_size=1000 --set learning_starts=300 --set "$small"
done
run q-learning q-learning --steps 3000
run dyna-q dyna-q --steps 2000
run h-dqn h-dqn --steps 2000 --set buffer_size=1000
run option-critic option-critic --steps 2000
run smdp-q smdp-q --steps 2000
run ippo ippo --env MPE/simple_spread-v3 --steps 2000 --set "$small"
run maddpg maddpg --env MPE/simple_spread-v3 --steps 800 --set buffer_size=300 --set batch_size=32 --set learning_starts=400 --set "$small"
run pets pets --env Pendulum-v1 --steps 400 --set population=50 --set horizon=5
