//! Seeded learning tests of the policy-gradient agents on CartPole-v1
//! (each a few seconds in release), their determinism, continuous actions,
//! checkpoints and errors.

use drl_rl::a2c::{A2c, A2cConfig};
use drl_rl::actor_critic::{ActorCriticConfig, OneStepActorCritic};
use drl_rl::ppo::{Ppo, PpoConfig};
use drl_rl::reinforce::{Baseline, Reinforce, ReinforceConfig};
use drl_rl::{evaluate, Agent, EnvSource, EpisodeLog};

mod common;
use common::Log;

fn cartpole() -> EnvSource {
    EnvSource::registered("CartPole-v1").unwrap()
}
use std::time::Instant;

fn mean(v: &[(f64, usize)]) -> f64 {
    v.iter().map(|e| e.0).sum::<f64>() / v.len() as f64
}

fn run(name: &str, agent: &mut dyn Agent, steps: u64) -> (EpisodeLog, f64) {
    let t0 = Instant::now();
    let mut log = EpisodeLog::default();
    // Trained in ten chunks: the run's length is said first, so the
    // schedules span all of it rather than the first chunk.
    agent.set_run_length(steps);
    let chunk = steps / 10;
    for k in 1..=10 {
        agent.train(k * chunk, &mut log).unwrap();
        eprintln!(
            "{name} {} recent {:?} episodes {} t {:?}",
            agent.global_step(),
            log.recent_mean(20),
            log.episodes.len(),
            t0.elapsed()
        );
    }
    let ret = mean(&evaluate(agent, 10, 100).unwrap());
    eprintln!("{name} eval {ret} in {:?}", t0.elapsed());
    (log, ret)
}

/// PPO from its rl-zoo CartPole preset (what `drl train ppo` starts from)
/// solves CartPole-v1 within 100,000 steps; the CI bar is 195.
#[test]
fn ppo_solves_cartpole_from_its_rl_zoo_preset() {
    let config: PpoConfig = drl_rl::presets::config_for("ppo", &cartpole()).unwrap();
    let mut agent = Ppo::new(config, cartpole(), 1).unwrap();
    let (_, ret) = run("ppo", &mut agent, 100_000);
    assert!(ret >= 475.0, "ppo eval {ret}");
}

/// PPO with CleanRL ppo.py's defaults passes the bar of 195.
#[test]
fn ppo_with_cleanrl_defaults_learns_cartpole() {
    let mut agent = Ppo::new(PpoConfig::cleanrl(), cartpole(), 1).unwrap();
    let (_, ret) = run("ppo-cleanrl", &mut agent, 100_000);
    assert!(ret >= 195.0, "ppo (cleanrl) eval {ret}");
}

/// A2C, 16 envs × 5 steps, RMSprop: ≥ 150 after 200,000 steps.
#[test]
fn a2c_learns_cartpole() {
    let mut agent = A2c::new(A2cConfig::default(), cartpole(), 1).unwrap();
    let (_, ret) = run("a2c", &mut agent, 200_000);
    assert!(ret >= 150.0, "a2c eval {ret}");
}

/// REINFORCE with a learned baseline: the last 20 training episodes beat
/// the first 20 by ≥ 100.
#[test]
fn reinforce_improves_cartpole() {
    let mut agent = Reinforce::new(ReinforceConfig::default(), cartpole(), 1).unwrap();
    let (log, _) = run("reinforce", &mut agent, 50_000);
    let first: f64 = log.episodes[..20].iter().map(|e| e.1).sum::<f64>() / 20.0;
    let last = log.recent_mean(20).unwrap();
    assert!(last >= first + 100.0, "reinforce first {first} last {last}");
}

/// The other two baselines run too (exercise 16.2 compares all three).
#[test]
fn reinforce_runs_with_every_baseline() {
    for baseline in [Baseline::None, Baseline::Mean] {
        let config = ReinforceConfig {
            baseline,
            ..ReinforceConfig::default()
        };
        let mut agent = Reinforce::new(config, cartpole(), 2).unwrap();
        let mut log = EpisodeLog::default();
        agent.train(5_000, &mut log).unwrap();
        assert!(log.episodes.len() > 10, "{baseline}");
    }
}

/// Measuring the gradient's variance reports it for every update of two
/// episodes or more and changes nothing of the run: the same episodes and
/// the same losses as without it.
#[test]
fn reinforce_measures_its_gradient_variance_without_disturbing_the_run() {
    for baseline in [Baseline::None, Baseline::Mean, Baseline::Value] {
        let run = |measure: bool| {
            let config = ReinforceConfig {
                baseline,
                measure_grad_variance: measure,
                ..ReinforceConfig::default()
            };
            let mut agent = Reinforce::new(config, cartpole(), 3).unwrap();
            let mut log = Log::default();
            agent.train(3_000, &mut log).unwrap();
            log
        };
        let (plain, measured) = (run(false), run(true));
        assert_eq!(plain.episodes, measured.episodes, "{baseline}");
        assert!(!measured.updates.is_empty());
        for ((_, without), (_, with)) in plain.updates.iter().zip(&measured.updates) {
            let variance = with.iter().find(|(k, _)| *k == "grad_variance");
            let variance = variance.map(|(_, v)| *v).expect("grad_variance");
            assert!(
                variance.is_finite() && variance > 0.0,
                "{baseline}: {variance}"
            );
            let rest: Vec<_> = with.iter().filter(|(k, _)| *k != "grad_variance").collect();
            assert_eq!(rest, without.iter().collect::<Vec<_>>(), "{baseline}");
        }
    }
}

/// The one-step actor-critic's defaults (16 envs, lr 1e-3 annealed) solve
/// CartPole-v1 within its default 200,000 steps (seed 1, not among the
/// seeds the defaults were chosen on).
#[test]
fn one_step_actor_critic_solves_cartpole() {
    let mut agent = OneStepActorCritic::new(ActorCriticConfig::default(), cartpole(), 1).unwrap();
    let (_, ret) = run("actor-critic", &mut agent, 200_000);
    assert!(ret >= 475.0, "actor-critic eval {ret}");
}

/// The same seed gives the same episodes, agent by agent.
#[test]
fn runs_are_deterministic() {
    for name in ["ppo", "a2c", "reinforce", "actor-critic"] {
        let spec = drl_rl::algo(name).unwrap();
        let episodes = |seed| {
            let mut agent = spec.make("CartPole-v1", seed, &[]).unwrap();
            let mut log = EpisodeLog::default();
            agent.train(4_000, &mut log).unwrap();
            (log.episodes, agent.act(&[0.01, 0.02, 0.03, 0.04]).unwrap())
        };
        assert_eq!(episodes(7), episodes(7), "{name}");
    }
}

/// Gaussian policies on a box action space: every agent trains on
/// Pendulum-v1 (4,000 steps) with finite losses and acts within the bounds.
#[test]
fn continuous_actions_on_pendulum() {
    for name in ["ppo", "a2c", "reinforce", "actor-critic"] {
        let spec = drl_rl::algo(name).unwrap();
        let mut agent = spec.make("Pendulum-v1", 0, &[]).unwrap();
        let mut log = EpisodeLog::default();
        agent.train(4_000, &mut log).unwrap();
        assert!(!log.episodes.is_empty(), "{name}");
        assert!(log.episodes.iter().all(|e| e.1.is_finite()), "{name}");
        match agent.act(&[1.0, 0.0, 0.0]).unwrap() {
            drl_rl::PolicyAction::Continuous(a) => {
                assert_eq!(a.len(), 1);
                assert!((-2.0..=2.0).contains(&a[0]), "{name}: {a:?}");
            }
            other => panic!("{name}: {other:?}"),
        }
    }
}

/// Save and load give back the same greedy policy and step count; bad
/// settings and observation lengths are errors, not panics.
#[test]
fn checkpoints_and_errors() {
    let dir = std::env::temp_dir().join(format!("drl-pg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["ppo", "a2c", "reinforce", "actor-critic"] {
        let spec = drl_rl::algo(name).unwrap();
        let mut agent = spec.make("CartPole-v1", 3, &[]).unwrap();
        agent.train(3_000, &mut drl_rl::Silent).unwrap();
        let path = dir.join(format!("{name}.safetensors"));
        agent.save(&path).unwrap();
        let mut fresh = spec.make("CartPole-v1", 4, &[]).unwrap();
        fresh.load(&path).unwrap();
        assert_eq!(fresh.global_step(), agent.global_step(), "{name}");
        for obs in [[0.0, 0.1, -0.05, 0.2], [0.1, -0.3, 0.02, -0.4]] {
            assert_eq!(fresh.act(&obs).unwrap(), agent.act(&obs).unwrap(), "{name}");
        }
        assert!(agent.act(&[0.0; 3]).is_err(), "{name}");
        assert!(spec
            .make("CartPole-v1", 0, &[("gamma".into(), "1.5".into())])
            .is_err());
        assert!(spec
            .make("CartPole-v1", 0, &[("nope".into(), "1".into())])
            .is_err());
        assert!(spec.make("MountainCar-v0-nope", 0, &[]).is_err());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Tuning aid: `PG_ALGO=ppo PG_SET=k=v,k=v PG_STEPS=100000 cargo test -- --ignored sweep`.
#[test]
#[ignore]
fn sweep() {
    let algo = std::env::var("PG_ALGO").unwrap_or("ppo".into());
    let set = std::env::var("PG_SET").unwrap_or_default();
    let steps: u64 = std::env::var("PG_STEPS")
        .map(|s| s.parse().unwrap())
        .unwrap_or(100_000);
    let overrides: Vec<(String, String)> = set
        .split(',')
        .filter(|s| !s.is_empty())
        .map(|kv| {
            let (k, v) = kv.split_once('=').unwrap();
            (k.to_string(), v.to_string())
        })
        .collect();
    for seed in 1..=5 {
        let spec = drl_rl::algo(&algo).unwrap();
        let mut agent = spec.make("CartPole-v1", seed, &overrides).unwrap();
        agent.set_run_length(steps);
        let t0 = Instant::now();
        let mut log = EpisodeLog::default();
        agent.train(steps, &mut log).unwrap();
        let ret = mean(&evaluate(agent.as_mut(), 10, 100).unwrap());
        eprintln!(
            "SWEEP {algo} {set} seed {seed}: train last20 {:.1} eval {ret:.1} in {:?}",
            log.recent_mean(20).unwrap(),
            t0.elapsed()
        );
    }
}
