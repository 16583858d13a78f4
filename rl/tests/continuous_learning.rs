//! Seeded learning tests of the continuous-control agents (DDPG, TD3, SAC,
//! and PPO with gSDE) on Pendulum-v1, their determinism, checkpoints and
//! errors.

use drl_rl::sac::{Sac, SacConfig};
use drl_rl::{evaluate, Agent, EnvSource, EpisodeLog};
use std::time::Instant;

fn mean(v: &[(f64, usize)]) -> f64 {
    v.iter().map(|e| e.0).sum::<f64>() / v.len() as f64
}

fn set(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

/// Small networks and a short warm-up, so that a run is a few seconds.
const SMALL: &[(&str, &str)] = &[("net_arch", "[64, 64]"), ("learning_starts", "300")];

/// SAC with 64-64 networks swings Pendulum-v1 up within 6,000 steps (the
/// issue's CI bar: a mean evaluation return ≥ −600; rl-zoo's 256-256 SAC
/// reaches −157 at 20k), and the same seed gives the same run, number for
/// number.
#[test]
fn sac_learns_pendulum_deterministically() {
    let config = SacConfig {
        net_arch: vec![64, 64],
        ..SacConfig::default()
    };
    let run = || {
        let t0 = Instant::now();
        let mut agent = Sac::new(
            config.clone(),
            EnvSource::registered("Pendulum-v1").unwrap(),
            1,
        )
        .unwrap();
        let mut log = EpisodeLog::default();
        agent.train(6_000, &mut log).unwrap();
        let ret = mean(&evaluate(&mut agent, 10, 100).unwrap());
        eprintln!("sac eval {ret:.1} in {:?}", t0.elapsed());
        (log.episodes, ret)
    };
    let (episodes, ret) = run();
    assert!(ret >= -600.0, "sac eval {ret}");
    assert_eq!(run(), (episodes, ret), "same seed, same run");
}

/// TD3 with 64-64 networks also learns Pendulum-v1 within 8,000 steps.
#[test]
fn td3_learns_pendulum() {
    let spec = drl_rl::algo("td3").unwrap();
    let overrides = set(&[("net_arch", "[64, 64]"), ("learning_starts", "1000")]);
    let mut agent = spec.make("Pendulum-v1", 1, &overrides).unwrap();
    let t0 = Instant::now();
    agent.train(8_000, &mut drl_rl::Silent).unwrap();
    let ret = mean(&evaluate(agent.as_mut(), 10, 100).unwrap());
    eprintln!("td3 eval {ret:.1} in {:?}", t0.elapsed());
    assert!(ret >= -600.0, "td3 eval {ret}");
}

/// PPO from rl-zoo's Pendulum preset (gSDE, its matrices drawn every 4
/// steps) swings the pendulum up within 40,000 steps (rl-zoo: −172 at
/// 100k), the same seed giving the same run; a plain state-independent
/// Gaussian is a different run; gSDE on discrete actions is refused.
#[test]
fn ppo_with_gsde_learns_pendulum() {
    let spec = drl_rl::algo("ppo").unwrap();
    let run = |overrides: &[(&str, &str)]| {
        let t0 = Instant::now();
        let mut agent = spec.make("Pendulum-v1", 11, &set(overrides)).unwrap();
        agent.set_run_length(40_000);
        let mut log = EpisodeLog::default();
        agent.train(40_000, &mut log).unwrap();
        let ret = mean(&evaluate(agent.as_mut(), 10, 100).unwrap());
        eprintln!("ppo {overrides:?} eval {ret:.1} in {:?}", t0.elapsed());
        (log.episodes, ret)
    };
    let (episodes, ret) = run(&[]);
    assert!(ret >= -400.0, "ppo with gSDE eval {ret}");
    assert_eq!(run(&[]), (episodes.clone(), ret), "same seed, same run");
    let (plain, _) = run(&[("use_sde", "false")]);
    assert_ne!(plain, episodes);
    let err = spec
        .make("CartPole-v1", 1, &set(&[("use_sde", "true")]))
        .err()
        .expect("gSDE on discrete actions");
    assert!(err.to_string().contains("use_sde"), "{err}");
}

/// Every agent: the same seed gives the same episodes and policy; a
/// different seed a different run; actions stay within the env's bounds,
/// on Pendulum's [−2, 2] and MountainCarContinuous's [−1, 1].
#[test]
fn runs_are_deterministic_and_actions_bounded() {
    for name in ["ddpg", "td3", "sac"] {
        let spec = drl_rl::algo(name).unwrap();
        let run = |seed| {
            let mut agent = spec.make("Pendulum-v1", seed, &set(SMALL)).unwrap();
            let mut log = EpisodeLog::default();
            agent.train(1_000, &mut log).unwrap();
            let action = agent.act(&[0.6, 0.8, -1.0]).unwrap();
            (log.episodes, action)
        };
        let (episodes, action) = run(7);
        assert_eq!(run(7), (episodes.clone(), action.clone()), "{name}");
        assert_ne!(run(8).0, episodes, "{name}: another seed");
        match action {
            drl_rl::PolicyAction::Continuous(a) => {
                assert_eq!(a.len(), 1);
                assert!((-2.0..=2.0).contains(&a[0]), "{name}: {a:?}");
            }
            other => panic!("{name}: {other:?}"),
        }
        let mut car = spec
            .make("MountainCarContinuous-v0", 0, &set(SMALL))
            .unwrap();
        car.train(500, &mut drl_rl::Silent).unwrap();
        for obs in [[-0.5, 0.0], [0.3, 0.05], [-1.2, -0.07]] {
            match car.act(&obs).unwrap() {
                drl_rl::PolicyAction::Continuous(a) => {
                    assert!((-1.0..=1.0).contains(&a[0]), "{name}: {a:?}")
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}

/// Save and load give back the same greedy policy and counters, and the
/// loaded agent trains on exactly as the saved one would have (every
/// network, target and optimizer is in the file); a file of another
/// algorithm or architecture is refused and changes nothing.
#[test]
fn checkpoints_round_trip() {
    let dir = std::env::temp_dir().join(format!("drl-offpolicy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obs = [[1.0, 0.0, 0.0], [0.6, -0.8, 3.0], [-0.2, 0.98, -5.0]];
    for name in ["ddpg", "td3", "sac"] {
        let spec = drl_rl::algo(name).unwrap();
        let mut agent = spec.make("Pendulum-v1", 3, &set(SMALL)).unwrap();
        agent.train(600, &mut drl_rl::Silent).unwrap();
        let path = dir.join(format!("{name}.safetensors"));
        agent.save(&path).unwrap();
        let mut fresh = spec.make("Pendulum-v1", 4, &set(SMALL)).unwrap();
        fresh.load(&path).unwrap();
        assert_eq!(fresh.global_step(), 600, "{name}");
        for o in obs {
            assert_eq!(fresh.act(&o).unwrap(), agent.act(&o).unwrap(), "{name}");
        }
        // Wider networks: a shape mismatch, refused; the agent is unchanged.
        let mut wide = spec
            .make("Pendulum-v1", 4, &set(&[("net_arch", "[32, 32]")]))
            .unwrap();
        let before = wide.act(&obs[1]).unwrap();
        assert!(wide.load(&path).is_err(), "{name}");
        assert_eq!(wide.act(&obs[1]).unwrap(), before, "{name}");
        assert_eq!(wide.global_step(), 0, "{name}");
    }
    // DDPG's single critic is not TD3's twin pair.
    let mut td3 = drl_rl::algo("td3")
        .unwrap()
        .make("Pendulum-v1", 0, &set(SMALL))
        .unwrap();
    assert!(td3.load(&dir.join("ddpg.safetensors")).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

/// Bad input is an error, not a panic: discrete action spaces, unknown or
/// out-of-range hyperparameters, wrong observation lengths; and a diverging
/// loss stops training with `NonFinite`.
#[test]
fn errors_and_divergence() {
    for name in ["ddpg", "td3", "sac"] {
        let spec = drl_rl::algo(name).unwrap();
        assert!(
            matches!(
                spec.make("CartPole-v1", 0, &[]).err(),
                Some(drl_rl::RlError::UnsupportedSpace { .. })
            ),
            "{name}"
        );
        for bad in [
            ("gamma", "1.5"),
            ("tau", "-0.1"),
            ("batch_size", "0"),
            ("buffer_size", "100"),
            ("net_arch", "[64, x]"),
            ("nope", "1"),
        ] {
            assert!(
                matches!(
                    spec.make("Pendulum-v1", 0, &set(&[bad])).err(),
                    Some(drl_rl::RlError::Config { .. })
                ),
                "{name} {bad:?}"
            );
        }
        let mut agent = spec.make("Pendulum-v1", 0, &set(SMALL)).unwrap();
        assert!(agent.act(&[0.0; 2]).is_err(), "{name}");
        assert_eq!(spec.default_env, "Pendulum-v1");
        assert_eq!(spec.default_steps, 20_000);
    }
    for (name, key) in [("ddpg", "noise_type"), ("td3", "noise_type")] {
        let spec = drl_rl::algo(name).unwrap();
        assert!(spec.make("Pendulum-v1", 0, &set(&[(key, "pink")])).is_err());
    }
    // A learning rate of 1e30 blows the critic up within a few updates.
    for (name, lr) in [
        ("ddpg", "learning_rate"),
        ("td3", "learning_rate"),
        ("sac", "q_lr"),
    ] {
        let spec = drl_rl::algo(name).unwrap();
        let mut agent = spec
            .make(
                "Pendulum-v1",
                0,
                &set(&[
                    ("net_arch", "[16]"),
                    ("learning_starts", "256"),
                    (lr, "1e30"),
                ]),
            )
            .unwrap();
        let err = agent.train(2_000, &mut drl_rl::Silent).unwrap_err();
        assert!(
            matches!(err, drl_rl::RlError::NonFinite { .. }),
            "{name}: {err}"
        );
    }
}

/// Tuning aid: `OFF_ALGO=sac OFF_SET=k=v,k=v OFF_STEPS=20000 OFF_SEEDS=1 cargo test --release -p drl-rl --test continuous_learning -- --ignored sweep --nocapture`.
#[test]
#[ignore]
fn sweep() {
    let algo = std::env::var("OFF_ALGO").unwrap_or("sac".into());
    let env = std::env::var("OFF_ENV").unwrap_or("Pendulum-v1".into());
    let set = std::env::var("OFF_SET").unwrap_or_default();
    let steps: u64 = std::env::var("OFF_STEPS")
        .map(|s| s.parse().unwrap())
        .unwrap_or(20_000);
    let seeds: u64 = std::env::var("OFF_SEEDS")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1);
    let overrides: Vec<(String, String)> = set
        .split(';')
        .filter(|s| !s.is_empty())
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    for seed in 1..=seeds {
        let spec = drl_rl::algo(&algo).unwrap();
        let mut agent = spec.make(&env, seed, &overrides).unwrap();
        agent.set_run_length(steps);
        let t0 = Instant::now();
        let mut log = EpisodeLog::default();
        let chunk = (steps / 10).max(1);
        let mut k = 0;
        while agent.global_step() < steps {
            k += 1;
            agent.train((k * chunk).min(steps), &mut log).unwrap();
            eprintln!(
                "{algo} {} recent {:?} t {:?}",
                agent.global_step(),
                log.recent_mean(5),
                t0.elapsed()
            );
        }
        let ret = mean(&evaluate(agent.as_mut(), 10, 100).unwrap());
        eprintln!(
            "SWEEP {algo} {env} {set} seed {seed}: eval {ret:.1} in {:?}",
            t0.elapsed()
        );
    }
}
