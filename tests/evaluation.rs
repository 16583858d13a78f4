//! Evaluation during training: `--eval-every N --eval-episodes K` writes a
//! row of `eval.csv` at every multiple of N, keeps the best policy in
//! `best.safetensors` for `drl eval --best`, continues on `--resume` with
//! the run's own settings, and stays off for short runs by default.

mod common;

use common::{drl, scratch, succeeded};
use std::path::Path;

/// The `global_step` and `mean_return` columns of eval.csv.
fn eval_rows(dir: &Path) -> Vec<(u64, f64)> {
    let text = std::fs::read_to_string(dir.join("eval.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("global_step,mean_return,std_return,mean_length")
    );
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[0].parse().unwrap(), cells[1].parse().unwrap())
        })
        .collect()
}

#[test]
fn evaluations_fall_every_n_steps_and_keep_the_best_policy() {
    let dir = scratch("evaluation", "every");
    let args = [
        "train",
        "ppo",
        "--steps",
        "4096",
        "--eval-every",
        "1024",
        "--eval-episodes",
        "2",
        "--out",
        "run",
    ];
    let (out, _) = succeeded(drl(&dir, &args));
    assert!(out.contains("evaluation at step 1024"), "{out}");
    let run = dir.join("run");
    let rows = eval_rows(&run);
    let steps: Vec<u64> = rows.iter().map(|r| r.0).collect();
    assert_eq!(steps, vec![1024, 2048, 3072, 4096]);
    assert!(run.join("best.safetensors").is_file());
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(
        config.contains("eval_every = 1024\neval_episodes = 2\n"),
        "{config}"
    );

    let (json, _) = succeeded(drl(
        &dir,
        &["eval", "run", "--best", "--episodes", "2", "--json"],
    ));
    assert!(json
        .trim()
        .lines()
        .last()
        .unwrap()
        .contains("\"mean_return\""));

    // Resumed, the run evaluates on with its own settings, after its rows.
    succeeded(drl(&dir, &["train", "--resume", "run", "--steps", "6144"]));
    let steps: Vec<u64> = eval_rows(&run).iter().map(|r| r.0).collect();
    assert_eq!(steps, vec![1024, 2048, 3072, 4096, 5120, 6144]);
}

#[test]
fn short_runs_do_not_evaluate_unless_asked() {
    let dir = scratch("evaluation", "off");
    succeeded(drl(
        &dir,
        &["train", "q-learning", "--steps", "2000", "--out", "run"],
    ));
    assert!(!dir.join("run/eval.csv").exists());
    assert!(!dir.join("run/best.safetensors").exists());
    let out = drl(&dir, &["eval", "run", "--best"]);
    assert_eq!(out.status.code(), Some(2));
}
