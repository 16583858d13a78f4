//! Parity of drl's toy-text envs (FrozenLake, CliffWalking) with
//! Gymnasium 1.4.0: every `*.jsonl` file under `$DRL_TOYTEXT_PARITY_DIR`
//! (default `tests/data/toy_text`, recorded by its
//! `make_toy_text_parity.py`), whatever the files are called. Each line is
//! one episode of `gymnasium.make(env_id, **kwargs)`: its reset seed (null
//! for a reset that continues the generator of the episode before it on
//! the same env), the first observation, and per step the action, the
//! observation, the reward and both flags. drl's env, made with the same
//! keyword arguments and reset the same way, must give every one of them
//! exactly: the transition tables and the draws from numpy's PCG64 are
//! Gymnasium's.

mod common;

use drl::envs::{make_with, Action, Env};
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Debug, Deserialize)]
struct Episode {
    env_id: String,
    kwargs: BTreeMap<String, serde_json::Value>,
    seed: Option<u64>,
    initial_obs: usize,
    actions: Vec<usize>,
    observations: Vec<usize>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
}

fn episodes() -> Vec<Episode> {
    let dir = common::toy_text_dir();
    let files = common::files_ending_with(&dir, ".jsonl");
    assert!(
        !files.is_empty(),
        "no toy-text episodes under {}",
        dir.display()
    );
    let mut all = Vec::new();
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let episode = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("{}:{}: {e}", file.display(), n + 1));
            all.push(episode);
        }
    }
    all
}

/// A keyword argument as the text `make_with` takes.
fn option_text(value: &serde_json::Value) -> String {
    match value {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

#[test]
fn every_recorded_episode_is_gymnasiums_step_for_step() {
    let episodes = episodes();
    let mut env: Option<(String, Box<dyn Env>)> = None;
    let mut checked = 0;
    for (i, e) in episodes.iter().enumerate() {
        let key = format!("{} {:?}", e.env_id, e.kwargs);
        // A seeded episode starts a fresh env; an unseeded one continues
        // the env (and generator) of the episode before it.
        if e.seed.is_some() || env.as_ref().map(|(k, _)| k != &key).unwrap_or(true) {
            let texts: Vec<(String, String)> = e
                .kwargs
                .iter()
                .map(|(k, v)| (k.clone(), option_text(v)))
                .collect();
            let options: Vec<(&str, &str)> = texts
                .iter()
                .map(|(k, v)| (k.as_str(), v.as_str()))
                .collect();
            let made = make_with(&e.env_id, &options)
                .unwrap_or_else(|err| panic!("episode {i}: {}: {err}", e.env_id));
            env = Some((key.clone(), made));
        }
        let (_, env) = env.as_mut().unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(e.seed, &mut obs).unwrap();
        assert_eq!(obs[0] as usize, e.initial_obs, "episode {i} ({key}): reset");
        for (t, &a) in e.actions.iter().enumerate() {
            let step = env.step(Action::Discrete(a), &mut obs).unwrap();
            let got = (
                obs[0] as usize,
                step.reward,
                step.terminated,
                step.truncated,
            );
            let want = (
                e.observations[t],
                e.rewards[t],
                e.terminated[t],
                e.truncated[t],
            );
            assert_eq!(got, want, "episode {i} ({key}), step {t}, action {a}");
            checked += 1;
        }
    }
    assert!(checked > 0, "no steps in the toy-text episodes");
    eprintln!(
        "{} episodes, {checked} steps equal Gymnasium's",
        episodes.len()
    );
}
