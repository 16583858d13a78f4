//! Seeded learning tests: each agent, on its default task, reaches the
//! return the issue asks for, and the same seed gives the same numbers.

use drl_envs::grid_world::{action_value, value_iteration};
use drl_envs::GridWorld;
use drl_rl::dqn::{Dqn, DqnConfig};
use drl_rl::tabular::{Tabular, TabularConfig, TdRule};
use drl_rl::{evaluate, Agent, EpisodeLog};

fn mean(v: &[(f64, usize)]) -> f64 {
    v.iter().map(|e| e.0).sum::<f64>() / v.len() as f64
}

/// With the chapter's settings (α 0.1, γ 0.9, ε 0.1, 1,000 episodes from the
/// top-left corner) every cell that the greedy policy visits on its way to
/// the goal takes an optimal action by value iteration. (Cells far off that
/// path are seldom explored from a fixed start, so their greedy action may
/// still be poor; the test does not claim them.)
#[test]
fn q_learning_finds_the_optimal_grid_world_policy() {
    let gamma = 0.9;
    let mut agent = Tabular::new(
        TdRule::QLearning,
        TabularConfig::default(),
        "GridWorld-5x5",
        0,
    )
    .unwrap();
    agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
    let world = GridWorld::default();
    let values = value_iteration(&world, gamma, 1e-12, 10_000);
    let greedy = agent.greedy_actions();
    let mut cell = 0;
    let mut path = 0;
    while cell != world.goal_cell() {
        let chosen = action_value(&world, &values, gamma, cell, greedy[cell]);
        assert!(
            (chosen - values[cell]).abs() < 1e-9,
            "cell {cell}: action {} is worth {chosen}, the optimum {}",
            greedy[cell],
            values[cell]
        );
        cell = world.move_target(cell, greedy[cell]);
        path += 1;
        assert!(path <= 8, "the greedy path is longer than a shortest one");
    }
    let returns = evaluate(&mut agent, 1, 0).unwrap();
    assert_eq!(returns[0], (10.0 - 7.0, 8));
}

#[test]
fn sarsa_and_expected_sarsa_reach_the_goal_by_a_shortest_path() {
    for rule in [TdRule::Sarsa, TdRule::ExpectedSarsa] {
        let mut agent = Tabular::new(rule, TabularConfig::default(), "GridWorld-5x5", 1).unwrap();
        agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
        assert_eq!(evaluate(&mut agent, 1, 0).unwrap()[0].1, 8, "{rule:?}");
    }
}

#[test]
fn dqn_balances_cartpole() {
    let config = DqnConfig::default();
    let mut agent = Dqn::new(config, "CartPole-v1", 1).unwrap();
    let mut log = EpisodeLog::default();
    agent.train(50_000, &mut log).unwrap();
    let eval = evaluate(&mut agent, 10, 100).unwrap();
    assert!(
        mean(&eval) >= 195.0,
        "mean evaluation return {} (training tail {:?})",
        mean(&eval),
        log.recent_mean(20)
    );
}
