//! The one run-length rule, on every path that sets a run's length: a
//! fresh `drl train --steps N`, a `--config` file made by `drl algos
//! --defaults` (which must not pin the length), `--resume --steps N`, and
//! the refusals (resuming to fewer steps than the checkpoint holds, a spent
//! episode budget). Each checks where the schedules end, in `losses.csv`:
//! DQN's ε reaches its final value at `exploration_fraction` of the run,
//! PPO's annealed learning rate falls to 1/iterations of its start at the
//! last update. (`drl bench learning` resolves and builds its runs with
//! the same `Plan` as `drl train`; its own test is in `src/cli/bench.rs`.)

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::drl;

fn scratch(name: &str) -> PathBuf {
    common::scratch("run-length", name)
}

fn ok(out: Output) -> String {
    common::succeeded(out).0
}

/// The last value of column `name` in a run's losses.csv, with its step.
fn last_metric(dir: &Path, name: &str) -> (u64, f64) {
    let text = std::fs::read_to_string(dir.join("losses.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == name).unwrap();
    let row = lines
        .rev()
        .find(|l| !l.split(',').nth(column).unwrap_or("").is_empty())
        .unwrap();
    let cells: Vec<&str> = row.split(',').collect();
    (cells[0].parse().unwrap(), cells[column].parse().unwrap())
}

/// Whether ε is the preset's final 0.04 (up to the schedule's rounding).
fn at_final_epsilon(epsilon: f64) -> bool {
    (epsilon - 0.04).abs() < 1e-12
}

/// DQN, 3,000 steps, a training round every 50 steps from step 100.
const DQN: &[&str] = &[
    "train",
    "dqn",
    "--set",
    "learning_starts=100",
    "--set",
    "train_freq=50",
    "--set",
    "gradient_steps=1",
];

#[test]
fn a_fresh_run_spans_its_schedules_over_its_steps() {
    let dir = scratch("fresh");
    let mut args = DQN.to_vec();
    args.extend(["--steps", "3000", "--out", "run"]);
    ok(drl(&dir, &args));
    let (step, epsilon) = last_metric(&dir.join("run"), "epsilon");
    assert_eq!(step, 3000);
    // rl-zoo's CartPole preset: ε falls to 0.04 over 16 % of the run.
    assert!(at_final_epsilon(epsilon), "{epsilon}");

    ok(drl(
        &dir,
        &["train", "ppo", "--steps", "4096", "--out", "ppo"],
    ));
    let (step, lr) = last_metric(&dir.join("ppo"), "learning_rate");
    assert_eq!(step, 4096);
    // 16 rollouts of 256 steps: the last at 1/16 of lr 1e-3.
    assert!((lr - 1e-3 / 16.0).abs() < 1e-12, "{lr}");
}

#[test]
fn a_config_file_from_algos_defaults_follows_the_steps_given() {
    let dir = scratch("config");
    let defaults = ok(drl(&dir, &["algos", "--defaults", "dqn"]));
    assert!(
        defaults.contains("total_timesteps = \"auto\""),
        "{defaults}"
    );
    std::fs::write(dir.join("dqn.toml"), defaults).unwrap();
    let mut args = DQN.to_vec();
    args.retain(|a| *a != "dqn" && *a != "train");
    let mut full = vec![
        "train", "--config", "dqn.toml", "--steps", "3000", "--out", "run",
    ];
    full.extend(args);
    ok(drl(&dir, &full));
    let (step, epsilon) = last_metric(&dir.join("run"), "epsilon");
    assert_eq!(step, 3000);
    assert!(at_final_epsilon(epsilon), "{epsilon}");
    let config = std::fs::read_to_string(dir.join("run/config.toml")).unwrap();
    assert!(config.contains("steps = 3000\n"), "{config}");
    assert!(
        config.contains("preset = \"rl-zoo dqn CartPole-v1\""),
        "{config}"
    );
}

#[test]
fn a_resumed_run_spans_its_schedules_over_the_new_length() {
    let dir = scratch("resume");
    ok(drl(
        &dir,
        &["train", "ppo", "--steps", "2048", "--out", "run"],
    ));
    let (_, lr) = last_metric(&dir.join("run"), "learning_rate");
    assert!((lr - 1e-3 / 8.0).abs() < 1e-12, "{lr}");
    ok(drl(&dir, &["train", "--resume", "run", "--steps", "4096"]));
    let (step, lr) = last_metric(&dir.join("run"), "learning_rate");
    assert_eq!(step, 4096);
    assert!((lr - 1e-3 / 16.0).abs() < 1e-12, "{lr}");
    // The first rollout after the resume is the 9th of 16: lr at 8/16.
    let text = std::fs::read_to_string(dir.join("run/losses.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "learning_rate").unwrap();
    let row = text.lines().find(|l| l.starts_with("2304,")).unwrap();
    let lr: f64 = row.split(',').nth(column).unwrap().parse().unwrap();
    assert!((lr - 1e-3 * 8.0 / 16.0).abs() < 1e-12, "{lr}");
}

#[test]
fn resuming_to_fewer_steps_than_the_checkpoint_is_refused_and_changes_nothing() {
    let dir = scratch("shorter");
    let mut args = DQN.to_vec();
    args.extend(["--steps", "2000", "--out", "run"]);
    ok(drl(&dir, &args));
    let config = std::fs::read_to_string(dir.join("run/config.toml")).unwrap();
    let out = drl(&dir, &["train", "--resume", "run", "--steps", "1000"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("at step 2000, past --steps 1000"), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("run/config.toml")).unwrap(),
        config
    );
}

#[test]
fn a_spent_episode_budget_is_said_and_resuming_it_is_refused() {
    let dir = scratch("budget");
    let out = ok(drl(
        &dir,
        &[
            "train",
            "q-learning",
            "--set",
            "episodes=30",
            "--steps",
            "100000",
            "--out",
            "run",
        ],
    ));
    assert!(out.contains("its episode budget is spent"), "{out}");
    let resumed = drl(&dir, &["train", "--resume", "run", "--steps", "200000"]);
    assert_eq!(resumed.status.code(), Some(2));
    let err = String::from_utf8_lossy(&resumed.stderr);
    assert!(err.contains("nothing to train"), "{err}");
}

#[test]
fn whole_rollouts_round_the_run_up_and_say_so() {
    let dir = scratch("rounding");
    let out = ok(drl(
        &dir,
        &["train", "ppo", "--steps", "1000", "--out", "run"],
    ));
    assert!(
        out.contains("1024 env steps (--steps 1000 rounded up to whole rollouts of 256 steps)"),
        "{out}"
    );
}

/// Every column of a CSV file but `wall_time_s`.
fn without_wall_time(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_time_s");
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| Some(*i) != wall)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

/// `drl train --resume` continues a run exactly: stopped half way and
/// resumed, it writes the metrics and losses of the run that never
/// stopped (the schedules pinned to the whole run in both).
#[test]
fn a_resumed_run_writes_what_an_uninterrupted_one_does() {
    let dir = scratch("exact");
    for (algo, extra) in [
        ("ppo", vec![]),
        (
            "dqn",
            vec!["--set", "learning_starts=500", "--set", "train_freq=64"],
        ),
    ] {
        let base = |out: &str, steps: &str| {
            let mut args = vec!["train", algo, "--steps", steps, "--out", out];
            args.extend([
                "--set",
                "total_timesteps=4096",
                "--checkpoint-every",
                "1024",
            ]);
            args.extend(extra.iter().copied());
            ok(drl(&dir, &args));
        };
        let whole = format!("{algo}-whole");
        let cut = format!("{algo}-cut");
        base(&whole, "4096");
        base(&cut, "2048");
        let resumed = ok(drl(&dir, &["train", "--resume", &cut, "--steps", "4096"]));
        assert!(resumed.contains("resuming"), "{resumed}");
        for file in ["metrics.csv", "losses.csv"] {
            assert_eq!(
                without_wall_time(&dir.join(&cut).join(file)),
                without_wall_time(&dir.join(&whole).join(file)),
                "{algo}: {file}"
            );
        }
    }
}
