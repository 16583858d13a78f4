//! Gymnasium's own tabular envs, trained as a user would: Q-learning on
//! FrozenLake (its `Discrete(16)` observations seen one-hot, the table
//! indexed by the hot state), and PPO and DQN on the same env through the
//! same one-hot view.

use drl_rl::dqn::{Dqn, DqnConfig};
use drl_rl::ppo::{Ppo, PpoConfig};
use drl_rl::tabular::{Exploration, QLearning, TabularConfig, TieBreak};
use drl_rl::{evaluate, Agent, EnvSource, Silent};

/// The fraction of `episodes` greedy episodes that reach the goal (return 1).
fn success<A: Agent>(agent: &mut A, episodes: usize) -> f64 {
    let eval = evaluate(agent, episodes, 11).unwrap();
    eval.iter().filter(|e| e.0 == 1.0).count() as f64 / eval.len() as f64
}

fn q_learning(episodes: u64) -> TabularConfig {
    TabularConfig {
        alpha: 0.1,
        gamma: 0.99,
        episodes,
        exploration: Exploration::Linear,
        epsilon: 0.05,
        epsilon_start: 1.0,
        epsilon_decay_episodes: episodes as f64 / 2.0,
        tie_break: TieBreak::Random,
        ..TabularConfig::default()
    }
}

fn lake(slippery: bool) -> EnvSource {
    let slippery = if slippery { "true" } else { "false" };
    EnvSource::new("FrozenLake-v1", move || {
        drl_envs::make_with("FrozenLake-v1", &[("is_slippery", slippery)]).unwrap()
    })
}

#[test]
fn q_learning_crosses_the_still_lake_always_and_the_slippery_one_most_times() {
    let mut still = QLearning::new(q_learning(2_000), lake(false), 1).unwrap();
    still.train(u64::MAX, &mut Silent).unwrap();
    assert_eq!(success(&mut still, 100), 1.0);

    let mut slippery = QLearning::new(q_learning(20_000), lake(true), 1).unwrap();
    slippery.train(u64::MAX, &mut Silent).unwrap();
    let rate = success(&mut slippery, 1000);
    eprintln!(
        "slippery FrozenLake-v1: greedy success {rate} (Gymnasium's threshold 0.70, optimum 0.74)"
    );
    assert!(rate >= 0.70, "greedy success {rate}");
}

#[test]
fn neural_agents_read_the_discrete_state_one_hot() {
    let registered = EnvSource::registered("FrozenLake-v1").unwrap();
    let (obs, _) = registered.spaces().unwrap();
    assert_eq!(obs.flat_dim(), 16);
    let mut ppo = Ppo::new(PpoConfig::default(), lake(false), 1).unwrap();
    ppo.train(20_000, &mut Silent).unwrap();
    assert_eq!(success(&mut ppo, 20), 1.0);
    let config = DqnConfig {
        exploration_fraction: 0.5,
        ..DqnConfig::default()
    };
    let mut dqn = Dqn::new(config, lake(false), 1).unwrap();
    dqn.train(20_000, &mut Silent).unwrap();
    assert_eq!(success(&mut dqn, 20), 1.0);
}

#[test]
fn q_learning_learns_to_deliver_every_taxi_passenger() {
    let config = TabularConfig {
        alpha: 0.5,
        ..q_learning(5_000)
    };
    let taxi = EnvSource::registered("Taxi-v4").unwrap();
    let mut agent = QLearning::new(config, taxi, 1).unwrap();
    agent.train(u64::MAX, &mut Silent).unwrap();
    let eval = evaluate(&mut agent, 200, 3).unwrap();
    let mean = eval.iter().map(|e| e.0).sum::<f64>() / eval.len() as f64;
    let worst = eval.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
    let longest = eval.iter().map(|e| e.1).max().unwrap_or(0);
    eprintln!("Taxi-v4: worst greedy return {worst}, longest episode {longest} steps");
    eprintln!("Taxi-v4: greedy mean return {mean} (Gymnasium's threshold 8, optimum 8.46)");
    // Every greedy episode delivers (a return of 3 or more is a delivery
    // within 18 steps); the mean (7.8 at seed 1) is below Gymnasium's
    // threshold of 8, as the table is not yet optimal everywhere.
    assert!(
        worst >= 0.0 && mean >= 7.5,
        "greedy mean return {mean}, worst {worst}"
    );
}
