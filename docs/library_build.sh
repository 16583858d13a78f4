#!/usr/bin/env bash
# What a Rust program that embeds drl builds: a fresh crate depending on
# this checkout with `default-features = false` (README, "What a library
# user builds"), built clean in release into a target directory of its
# own. Prints the wall time, the number of crates built, and whether any
# command-line crate is among them.
#
#   bash docs/library_build.sh            # default-features = false
#   FEATURES='"tensorboard"' bash docs/library_build.sh
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$WORK/embed/src"
cat > "$WORK/embed/Cargo.toml" <<EOF
[package]
name = "embed"
version = "0.1.0"
edition = "2021"

[dependencies]
drl = { path = "$ROOT", default-features = false, features = [${FEATURES:-}] }
EOF
cat > "$WORK/embed/src/main.rs" <<'EOF'
use drl::rl::prelude::*;

fn main() -> Result<()> {
    let config = PpoConfig { num_envs: 2, num_steps: 16, ..PpoConfig::default() };
    let mut agent = Ppo::new(config, EnvSource::registered("CartPole-v1")?, 1)?;
    agent.train(64, &mut Silent)?;
    println!("trained {} steps", agent.global_step());
    Ok(())
}
EOF
# The checkout's versions, so that the figure is this tree's.
cp "$ROOT/Cargo.lock" "$WORK/embed/"
cd "$WORK/embed"
start=$(date +%s.%N)
CARGO_TARGET_DIR="$WORK/target" cargo build --release --quiet
end=$(date +%s.%N)
CARGO_TARGET_DIR="$WORK/target" cargo run --release --quiet
crates=$(cargo tree -e normal --prefix none | sed 's/ (\*)//' | sort -u | wc -l)
echo "clean release build: $(echo "$end - $start" | bc) s on $(nproc) cores, $crates crates"
if cargo tree -e normal --prefix none | grep -E '^(clap|plotters|tiny-skia|gif|indicatif|ctrlc|syntaxdot-summary|ab_glyph) '; then
  echo "it builds command-line crates (above)"
else
  echo "none of the command line's crates (clap, plotters, tiny-skia, gif, indicatif, ctrlc, syntaxdot-summary, ab_glyph)"
fi
