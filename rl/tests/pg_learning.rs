//! Seeded learning tests of the policy-gradient agents on CartPole-v1.

use drl_rl::a2c::{A2c, A2cConfig};
use drl_rl::actor_critic::{ActorCriticConfig, OneStepActorCritic};
use drl_rl::ppo::{Ppo, PpoConfig};
use drl_rl::reinforce::{Reinforce, ReinforceConfig};
use drl_rl::{evaluate, Agent, EpisodeLog};
use std::time::Instant;

fn mean(v: &[(f64, usize)]) -> f64 {
    v.iter().map(|e| e.0).sum::<f64>() / v.len() as f64
}

fn run(name: &str, agent: &mut dyn Agent, steps: u64) -> (EpisodeLog, f64) {
    let t0 = Instant::now();
    let mut log = EpisodeLog::default();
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

#[test]
fn ppo_solves_cartpole() {
    let mut agent = Ppo::new(PpoConfig::default(), "CartPole-v1", 1).unwrap();
    let (_, ret) = run("ppo", &mut agent, 100_000);
    assert!(ret >= 195.0);
}

#[test]
fn a2c_learns_cartpole() {
    let mut agent = A2c::new(A2cConfig::default(), "CartPole-v1", 1).unwrap();
    let (_, ret) = run("a2c", &mut agent, 200_000);
    assert!(ret >= 150.0);
}

#[test]
fn reinforce_improves_cartpole() {
    let mut agent = Reinforce::new(ReinforceConfig::default(), "CartPole-v1", 1).unwrap();
    let (log, _) = run("reinforce", &mut agent, 100_000);
    let first: f64 = log.episodes[..20].iter().map(|e| e.1).sum::<f64>() / 20.0;
    let last = log.recent_mean(20).unwrap();
    eprintln!("reinforce first {first} last {last}");
    assert!(last >= first + 100.0);
}

#[test]
fn one_step_actor_critic_runs() {
    let mut agent =
        OneStepActorCritic::new(ActorCriticConfig::default(), "CartPole-v1", 1).unwrap();
    run("ac", &mut agent, 100_000);
}
