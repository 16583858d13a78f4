//! `drl train` writes TensorBoard event files that TensorBoard itself reads
//! back (its Python `EventAccumulator`, from the package registry): SB3's
//! tags, with the values of the run's CSV files.
//!
//! The reader runs under `$DRL_TENSORBOARD_PYTHON` (a Python with the
//! `tensorboard` package: `.ci/run` makes one); without it the test says so
//! and passes.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

const DRL: &str = env!("CARGO_BIN_EXE_drl");

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn scalars(python: &str, dir: &Path) -> Value {
    let reader = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/read_tensorboard.py");
    let out = Command::new(python)
        .arg(reader)
        .arg(dir)
        .output()
        .expect("the Python reader runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn tensorboard_reads_back_the_runs_scalars_under_sb3s_tags() {
    let Some(python) = std::env::var_os("DRL_TENSORBOARD_PYTHON") else {
        eprintln!("DRL_TENSORBOARD_PYTHON is not set: TensorBoard's reader is not run");
        return;
    };
    let python = python.to_string_lossy().to_string();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tensorboard-run");
    let _ = std::fs::remove_dir_all(&dir);
    let train = |args: &[&str]| {
        let out = Command::new(DRL).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let d = dir.to_str().unwrap();
    train(&[
        "train",
        "dqn",
        "--steps",
        "2000",
        "--eval-every",
        "1000",
        "--eval-episodes",
        "2",
        "--out",
        d,
    ]);
    // A resumed session adds its own file; TensorBoard reads both.
    train(&["train", "--resume", d, "--steps", "3000"]);
    assert_eq!(
        std::fs::read_dir(dir.join("tensorboard")).unwrap().count(),
        2
    );
    let tb = scalars(&python, &dir.join("tensorboard"));

    // rollout/: one point per episode, the mean of the last 100.
    let episodes = csv_rows(&dir.join("metrics.csv"));
    let rewards = tb["rollout/ep_rew_mean"].as_array().unwrap();
    assert_eq!(rewards.len(), episodes.len());
    let returns: Vec<f64> = episodes.iter().map(|r| r[3].parse().unwrap()).collect();
    let last100 = &returns[returns.len().saturating_sub(100)..];
    let want = last100.iter().sum::<f64>() / last100.len() as f64;
    let (step, got) = (
        &rewards[rewards.len() - 1][0],
        rewards[rewards.len() - 1][1].as_f64().unwrap(),
    );
    assert_eq!(
        step.as_u64().unwrap(),
        episodes.last().unwrap()[0].parse::<u64>().unwrap()
    );
    assert!(
        (got - want).abs() < 1e-3 * want.abs().max(1.0),
        "ep_rew_mean {got} vs {want}"
    );
    assert!(tb.get("rollout/ep_len_mean").is_some());

    // eval/: one point per row of eval.csv.
    let evals = csv_rows(&dir.join("eval.csv"));
    let tb_evals = tb["eval/mean_reward"].as_array().unwrap();
    assert_eq!(tb_evals.len(), evals.len());
    for (row, point) in evals.iter().zip(tb_evals) {
        assert_eq!(point[0].as_u64().unwrap(), row[0].parse::<u64>().unwrap());
        let want: f64 = row[1].parse().unwrap();
        assert!(
            (point[1].as_f64().unwrap() - want).abs() < 1e-3,
            "{point:?} vs {row:?}"
        );
    }

    // train/: every column of losses.csv, under SB3's tag where SB3 has
    // one (DQN: train/loss, rollout/exploration_rate); time/fps.
    let header = std::fs::read_to_string(dir.join("losses.csv")).unwrap();
    for tag in ["train/loss", "rollout/exploration_rate"] {
        assert!(tb.get(tag).is_some(), "no {tag}");
    }
    for column in header.lines().next().unwrap().split(',').skip(1) {
        let (tag, _) = drl::tensorboard::tag_of(column);
        assert!(
            tb.get(&tag).is_some(),
            "no {tag} in {:?}",
            tb.as_object().unwrap().keys()
        );
    }
    assert!(tb["time/fps"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p[1].as_f64().unwrap() > 0.0));
}

#[test]
fn no_tensorboard_writes_no_event_files() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tensorboard-off");
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(DRL)
        .args([
            "train",
            "q-learning",
            "--steps",
            "500",
            "--no-tensorboard",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!dir.join("tensorboard").exists());
    assert!(dir.join("metrics.csv").exists());
}
