//! Resuming exactly: for every algorithm, a run to N steps and a run to
//! N/2 that is saved, loaded into a fresh agent and continued to N give
//! the same episodes, the same update metrics and the same final policy,
//! number for number (networks, targets, optimizers, generators, env
//! snapshots, partial windows and the replay buffer all travel in the
//! checkpoint and the files beside it).

mod common;

use common::Log;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("drl-resume-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// (algorithm, env, steps N, overrides).
type Case = (&'static str, &'static str, u64, Vec<(String, String)>);

/// Small budgets that still run several updates on each side of the cut.
fn cases() -> Vec<Case> {
    let set = |pairs: &[(&str, &str)]| -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    };
    vec![
        ("q-learning", "GridWorld-5x5", 2_000, vec![]),
        ("sarsa", "GridWorld-5x5", 2_000, vec![]),
        (
            "dyna-q",
            "DynaMaze-v0",
            3_000,
            set(&[("planning_steps", "10"), ("episodes", "1000")]),
        ),
        (
            "dqn",
            "CartPole-v1",
            3_000,
            set(&[
                ("learning_starts", "500"),
                ("train_freq", "50"),
                ("gradient_steps", "2"),
                ("n_step", "3"),
                ("prioritized_replay", "true"),
                ("net_arch", "[32]"),
            ]),
        ),
        (
            "pets",
            "Pendulum-v1",
            700,
            set(&[
                ("learning_starts", "200"),
                ("train_freq", "200"),
                ("population", "20"),
                ("model_epochs", "3"),
            ]),
        ),
        (
            "pets",
            "CartPole-v1",
            500,
            set(&[
                ("learning_starts", "100"),
                ("train_freq", "100"),
                ("population", "20"),
                ("model_epochs", "3"),
            ]),
        ),
        ("reinforce", "CartPole-v1", 3_000, vec![]),
        ("actor-critic", "CartPole-v1", 2_000, vec![]),
        ("a2c", "CartPole-v1", 3_200, vec![]),
        ("ppo", "CartPole-v1", 4_096, vec![]),
        (
            "ppo",
            "Pendulum-v1",
            4_096,
            set(&[("normalize_obs", "true"), ("normalize_reward", "true")]),
        ),
        // gSDE drawn once per rollout (the presets' use_sde): the cut falls
        // inside a rollout, so the held exploration matrices must travel.
        (
            "a2c",
            "Pendulum-v1",
            1_000,
            set(&[("sde_sample_freq", "0")]),
        ),
        (
            "ppo",
            "MountainCarContinuous-v0",
            1_000,
            set(&[("num_steps", "48"), ("sde_sample_freq", "0")]),
        ),
        (
            "ddpg",
            "MountainCarContinuous-v0",
            1_200,
            set(&[("learning_starts", "300"), ("net_arch", "[32]")]),
        ),
        (
            "td3",
            "Pendulum-v1",
            1_200,
            set(&[("learning_starts", "300"), ("net_arch", "[32]")]),
        ),
        (
            "sac",
            "Pendulum-v1",
            1_200,
            set(&[("learning_starts", "300"), ("net_arch", "[32]")]),
        ),
        (
            "h-dqn",
            "StochasticMDP-v0",
            2_000,
            set(&[
                ("learning_starts", "300"),
                ("target_update_interval", "250"),
            ]),
        ),
        ("hierarchical-q", "StochasticMDP-v0", 2_000, vec![]),
        (
            "mappo",
            "MPE/simple_spread-v3",
            1_600,
            set(&[("num_envs", "4"), ("num_steps", "25")]),
        ),
        (
            "ippo",
            "MPE/simple_tag-v3",
            1_600,
            set(&[
                ("num_envs", "4"),
                ("num_steps", "25"),
                ("parameter_sharing", "false"),
            ]),
        ),
        (
            "idqn",
            "MPE/simple_spread-v3",
            1_200,
            set(&[("learning_starts", "300"), ("parameter_sharing", "false")]),
        ),
        (
            "maddpg",
            "MPE/simple_spread_continuous-v3",
            1_200,
            set(&[
                ("learning_starts", "300"),
                ("batch_size", "64"),
                ("update_every", "50"),
            ]),
        ),
    ]
}

/// Runs `case` to its N steps whole and cut at `cut` (saved, loaded into
/// a fresh agent, continued), and checks the two agree number for number.
fn resumes_exactly((name, env, steps, set): &Case, cut: u64, dir: &std::path::Path) {
    // The final policies are compared on a first observation of the env.
    let probe = |agent: &dyn drl_rl::Agent| -> Vec<f32> {
        let mut env = agent.make_env().unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(Some(7), &mut obs).unwrap();
        obs
    };
    let spec = drl_rl::algo(name).unwrap();
    let make = || {
        let mut agent = spec.make(env, 3, set).unwrap();
        agent.set_run_length(*steps);
        agent
    };
    // Uninterrupted (but trained in the same two calls).
    let mut whole = make();
    let mut whole_log = Log::default();
    whole.train(cut, &mut whole_log).unwrap();
    whole.train(*steps, &mut whole_log).unwrap();

    // Stopped at the cut, saved, loaded into a fresh agent, continued.
    let mut first = make();
    let mut log = Log::default();
    first.train(cut, &mut log).unwrap();
    let path = dir.join(format!("{name}-{}.safetensors", env.replace('/', "-")));
    first.save(&path).unwrap();
    drop(first);
    let mut resumed = make();
    resumed.load(&path).unwrap();
    assert_eq!(resumed.resume_note(), None, "{name} on {env}");
    resumed.train(*steps, &mut log).unwrap();

    let at = format!("{name} on {env}, cut at {cut}");
    assert_eq!(log.episodes, whole_log.episodes, "{at}: episodes");
    assert_eq!(log.updates, whole_log.updates, "{at}: updates");
    assert!(!log.updates.is_empty(), "{at}: no update ran");
    let obs = probe(whole.as_ref());
    assert_eq!(
        resumed.act(&obs).unwrap(),
        whole.act(&obs).unwrap(),
        "{at}: final policy"
    );
    assert_eq!(resumed.global_step(), whole.global_step(), "{at}");
    assert_eq!(resumed.episodes(), whole.episodes(), "{at}");
}

#[test]
fn a_resumed_run_continues_as_if_it_had_not_stopped() {
    let dir = scratch("all");
    for case in cases() {
        resumes_exactly(&case, case.2 / 2, &dir);
    }
    std::fs::remove_dir_all(&dir).ok();
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 12,
        ..proptest::prelude::ProptestConfig::default()
    })]
    /// Wherever a run is cut — inside a rollout, an n-step window, an
    /// episode, a warm-up — every learner's state round-trips through its
    /// serialized form and the run goes on bit for bit.
    #[test]
    fn a_run_cut_anywhere_resumes_bit_for_bit(which in 0usize..64, fraction in 0.02f64..0.98) {
        let cases = cases();
        let case = &cases[which % cases.len()];
        let dir = scratch(&format!("cut-{which}"));
        resumes_exactly(case, ((case.2 as f64 * fraction) as u64).max(1), &dir);
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// The files beside a checkpoint are named by their checksums; a save
/// removes those of earlier saves, and a damaged one is refused without
/// changing the agent.
#[test]
fn run_state_files_are_kept_in_step_with_their_checkpoint() {
    let dir = scratch("files");
    let spec = drl_rl::algo("dqn").unwrap();
    let set = vec![("learning_starts".to_string(), "100".to_string())];
    let mut agent = spec.make("CartPole-v1", 1, &set).unwrap();
    let path = dir.join("checkpoint.safetensors");
    for until in [300, 600] {
        agent.train(until, &mut drl_rl::Silent).unwrap();
        agent.save(&path).unwrap();
    }
    let beside: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "checkpoint.safetensors")
        .collect();
    assert_eq!(
        beside.len(),
        2,
        "one run state and one replay file: {beside:?}"
    );
    assert!(beside
        .iter()
        .any(|n| n.starts_with("checkpoint.safetensors.state-")));
    assert!(beside
        .iter()
        .any(|n| n.starts_with("checkpoint.safetensors.replay-")));

    // Damage the run state: the load is refused and the agent untouched.
    let state = dir.join(beside.iter().find(|n| n.contains(".state-")).unwrap());
    let mut bytes = std::fs::read(&state).unwrap();
    let last = bytes.len() / 2;
    bytes[last] ^= 0xff;
    std::fs::write(&state, bytes).unwrap();
    let mut fresh = spec.make("CartPole-v1", 1, &set).unwrap();
    let before = fresh.act(&[0.0, 0.1, 0.0, -0.1]).unwrap();
    let err = fresh.load(&path).unwrap_err().to_string();
    assert!(err.contains("checksum"), "{err}");
    assert_eq!(fresh.global_step(), 0);
    assert_eq!(fresh.act(&[0.0, 0.1, 0.0, -0.1]).unwrap(), before);

    // A missing one is refused too.
    std::fs::remove_file(&state).unwrap();
    assert!(fresh.load(&path).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
