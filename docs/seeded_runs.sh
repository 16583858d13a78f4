# Shared by the DQN benchmark scripts (sourced): `run NAME "KEY=VALUE ..."
# SEED` trains `drl train dqn` (extra arguments in $TRAIN_ARGS) into
# $out/NAME-sSEED on one thread, then writes its 10-episode greedy
# evaluation to $out/NAME-sSEED.json; a run with its JSON is skipped.
# `run_all` reads NAME|SETS|SEED lines and runs $JOBS (default 2) at a time.
run() {
  local name=$1 sets=$2 seed=$3
  local dir="$out/$name-s$seed"
  [ -f "$dir.json" ] && return 0
  rm -rf "$dir"
  local args=()
  for s in $sets; do args+=(--set "$s"); done
  # shellcheck disable=SC2086
  "$drl" train dqn ${TRAIN_ARGS:-} --seed "$seed" --threads 1 --no-tensorboard "${args[@]}" --out "$dir" > "$dir.log" 2>&1
  "$drl" eval "$dir" --episodes 10 --json | tail -1 > "$dir.json.tmp"
  mv "$dir.json.tmp" "$dir.json"
}
run_all() {
  export -f run
  export out drl TRAIN_ARGS
  xargs -P "${JOBS:-2}" -d '\n' -I{} bash -c 'IFS="|" read -r n s k <<< "{}"; run "$n" "$s" "$k"'
}
