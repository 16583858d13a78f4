//! Checkpoints written by an earlier drl still load and play as they did.
//!
//! Each directory under `$DRL_OLD_CHECKPOINTS_DIR` (default
//! `tests/data/old_checkpoints`) is a run directory as an earlier version
//! wrote it — `config.toml`, `checkpoint.safetensors` and the files beside
//! it — with `expected_eval.json`, what that version's `drl eval DIR
//! --episodes 3 --seed 5 --json` printed. Today's build must load the
//! checkpoint and evaluate to the same returns, episode by episode. (One
//! directory per algorithm family; `docs/old_checkpoints.sh` made them.)

use drl::rl::evaluate;
use drl::rl::multi_agent::evaluate_agents;
use drl::run::{load, Checkpoint};
use std::path::PathBuf;

fn fixtures() -> PathBuf {
    std::env::var_os("DRL_OLD_CHECKPOINTS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/old_checkpoints")
        })
}

#[derive(serde::Deserialize)]
struct Expected {
    algo: String,
    episodes: usize,
    returns: Vec<f64>,
    lengths: Vec<f64>,
}

#[test]
fn every_old_checkpoint_loads_and_evaluates_to_its_recorded_returns() {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(fixtures())
        .expect("the old checkpoints' directory")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.join("expected_eval.json").is_file())
        .collect();
    dirs.sort();
    assert!(
        !dirs.is_empty(),
        "no old checkpoints in {}",
        fixtures().display()
    );
    for dir in dirs {
        let text = std::fs::read_to_string(dir.join("expected_eval.json")).unwrap();
        let expected: Expected = serde_json::from_str(&text).unwrap();
        let mut run = load(&dir, Checkpoint::Last)
            .unwrap_or_else(|e| panic!("{} does not load: {e}", dir.display()));
        assert_eq!(run.agent.algo(), expected.algo, "{}", dir.display());
        let note = run.agent.resume_note().unwrap_or_default();
        assert!(note.contains("unverified"), "{}: {note}", dir.display());
        let agent = run.agent.as_mut();
        // As `drl eval` does: a multi-agent env's return is the team's.
        let agents = agent.make_env().unwrap().agents().map(|l| l.num_agents);
        let (returns, lengths): (Vec<f64>, Vec<f64>) = match agents {
            Some(k) => {
                let eval = evaluate_agents(agent, expected.episodes, 5, &vec![false; k])
                    .unwrap_or_else(|e| panic!("{} does not evaluate: {e}", dir.display()));
                let lengths = eval.lengths.iter().map(|&l| l as f64).collect();
                (eval.team_returns(), lengths)
            }
            None => evaluate(agent, expected.episodes, 5)
                .unwrap_or_else(|e| panic!("{} does not evaluate: {e}", dir.display()))
                .into_iter()
                .map(|(r, l)| (r, l as f64))
                .unzip(),
        };
        assert_eq!(returns, expected.returns, "{}: returns", dir.display());
        assert_eq!(lengths, expected.lengths, "{}: lengths", dir.display());
    }
}
