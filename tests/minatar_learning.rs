//! Learning on pixels, in CI: PPO with the MinAtar CNN and its MinAtar
//! preset (`[ppo.images]` in rl/presets.toml, which `drl train ppo --env
//! MinAtar/Breakout-v1` picks) beats the random policy on Breakout by a
//! clear margin after 80,000 frames (about 20 s in release). The random
//! policy's mean return with the env's sticky actions (0.1) comes from the
//! MinAtar statistics under `$DRL_PARITY_DIR` (in the public
//! `minatar_stats.json`, 0.36 over 100 episodes: the `minatar` package's
//! own episodes, which `tests/minatar_parity.rs` reproduces).

mod common;

use drl::envs::minatar::MinAtarConfig;
use drl::envs::{make, Env};
use drl::rl::{algo, Agent, EpisodeLog};

/// Greedy episodes on fresh envs seeded 1000, 1001, …; an episode still
/// running after `cap` steps counts with the return it has.
fn greedy_returns(agent: &mut dyn Agent, episodes: u64, cap: usize) -> Vec<f64> {
    let mut env = make(agent.env_id()).unwrap();
    let mut obs = vec![0.0; env.obs_dim()];
    (0..episodes)
        .map(|e| {
            env.reset(Some(1000 + e), &mut obs).unwrap();
            let mut total = 0.0;
            for _ in 0..cap {
                let action = agent.act(&obs).unwrap();
                let step = env.step(action.as_env_action(), &mut obs).unwrap();
                total += step.reward;
                if step.done() {
                    break;
                }
            }
            total
        })
        .collect()
}

#[test]
fn ppo_beats_the_random_policy_on_minatar_breakout() {
    // The random policy's mean return on Breakout with the env's sticky
    // actions, from whichever MinAtar statistics the data set holds.
    let sticky = MinAtarConfig::default().sticky_action_prob;
    let docs = common::json_docs_where(&common::parity_dir(), |doc| {
        doc["games"]
            .as_object()
            .is_some_and(|games| games.values().any(|g| g["random_policy"].is_object()))
    });
    let random = docs.iter().find_map(|(path, doc)| {
        let records = doc["games"]["breakout"]["random_policy"].as_object()?;
        records.iter().find_map(|(key, record)| {
            let p: f64 = key.trim_start_matches("sticky_action_prob=").parse().ok()?;
            let mean = record["mean_return"].as_f64()?;
            (p == sticky).then(|| {
                eprintln!(
                    "random policy: {} {key}: mean return {mean}",
                    path.display()
                );
                mean
            })
        })
    });
    let Some(random) = random else {
        // A note when the data set has MinAtar statistics of other games or
        // settings, a failure when it has none at all.
        common::skip_or_fail(
            &common::parity_dir(),
            &format!(
                "random-policy record of MinAtar Breakout with sticky_action_prob={sticky} \
                 (the baseline this test beats)"
            ),
            !docs.is_empty(),
        );
        return;
    };

    let spec = algo("ppo").unwrap();
    let steps = 80_000;
    let mut agent = spec.make("MinAtar/Breakout-v1", 1, &[]).unwrap();
    agent.set_run_length(steps);
    assert_eq!(
        agent.config().unwrap()["net_arch"].to_string(),
        "[128]",
        "the MinAtar settings were picked"
    );
    let mut log = EpisodeLog::default();
    agent.train(steps, &mut log).unwrap();
    let returns = greedy_returns(agent.as_mut(), 30, 5_000);
    let mean = returns.iter().sum::<f64>() / returns.len() as f64;
    eprintln!(
        "ppo on MinAtar/Breakout-v1 after {steps} frames: greedy mean {mean:.2} over 30 episodes, last 20 training episodes {:?}, random {random}",
        log.recent_mean(20)
    );
    // A clear margin: at least 1.0 above the random policy's mean (0.36 in
    // the public set), i.e. about four times its return.
    assert!(
        mean >= random + 1.0,
        "greedy mean return {mean} is not 1.0 above the random policy's {random}"
    );
}

/// `drl train dqn|a2c|ppo --env MinAtar/Breakout-v1` builds each agent with
/// its MinAtar settings and CNN; each trains, acts, and survives a
/// checkpoint round trip (DQN's centered-RMSprop state included).
#[test]
fn every_cnn_agent_trains_on_minatar_and_checkpoints() {
    let dir = std::env::temp_dir().join(format!("drl-minatar-agents-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // (algorithm, overrides, one setting its MinAtar preset must show)
    type Case = (
        &'static str,
        &'static [(&'static str, &'static str)],
        &'static str,
    );
    let cases: [Case; 3] = [
        (
            "dqn",
            &[("learning_starts", "100"), ("batch_size", "8")],
            "optimizer = \"rmsprop\"",
        ),
        ("a2c", &[], "n_steps = 5"),
        (
            "ppo",
            &[("num_steps", "16"), ("num_envs", "2")],
            "gamma = 0.999",
        ),
    ];
    for (name, overrides, expected) in cases {
        let overrides: Vec<(String, String)> = overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        let spec = algo(name).unwrap();
        let mut agent = spec
            .make("MinAtar/SpaceInvaders-v1", 2, &overrides)
            .unwrap();
        let settings: Vec<String> = agent
            .config()
            .unwrap()
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        assert!(
            settings.iter().any(|s| s == expected),
            "{name}: {settings:?}"
        );
        agent.train(400, &mut EpisodeLog::default()).unwrap();
        let obs = vec![0.0; 600];
        let before = agent.act(&obs).unwrap();
        let path = dir.join(format!("{name}.safetensors"));
        agent.save(&path).unwrap();
        let mut restored = spec
            .make("MinAtar/SpaceInvaders-v1", 3, &overrides)
            .unwrap();
        restored.load(&path).unwrap();
        assert_eq!(restored.global_step(), agent.global_step());
        assert_eq!(
            restored.act(&obs).unwrap(),
            before,
            "{name}: same greedy action"
        );
        assert!(
            agent.act(&obs[..599]).is_err(),
            "{name}: a short observation"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
