//! Dyna-Q on Sutton & Barto's Dyna maze (Example 8.1): planning finds the
//! 14-step path in a few episodes where plain Q-learning needs dozens or
//! more, and the same seed gives the same run.

use drl_envs::dyna_maze::{self, cell_index, DynaMaze};
use drl_rl::tabular::{DynaQ, DynaQConfig, TabularAgent};
use drl_rl::{Agent, EnvSource, EpisodeLog};

fn maze() -> EnvSource {
    EnvSource::registered("DynaMaze-v0").unwrap()
}

fn dyna_q(planning_steps: usize, episodes: u64, seed: u64) -> TabularAgent {
    let mut config = DynaQConfig {
        planning_steps,
        ..DynaQConfig::default()
    };
    config.tabular.episodes = episodes;
    DynaQ::new(config, maze(), seed).unwrap()
}

/// The greedy policy's steps from the start to the goal, None if it does
/// not get there within 100 steps.
fn greedy_path(agent: &TabularAgent) -> Option<usize> {
    let greedy = agent.greedy_actions();
    let (mut cell, goal) = (cell_index(dyna_maze::START), cell_index(dyna_maze::GOAL));
    for steps in 1..=100 {
        cell = DynaMaze::move_target(cell, greedy[cell]);
        if cell == goal {
            return Some(steps);
        }
    }
    None
}

/// The first episode after which the greedy path is a shortest one (runs
/// are deterministic, so the run of k episodes is the first k of a longer
/// one).
fn episodes_to_shortest_path(planning_steps: usize, seed: u64, most: u64) -> Option<u64> {
    (1..=most).find(|&k| {
        let mut agent = dyna_q(planning_steps, k, seed);
        agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
        greedy_path(&agent) == Some(dyna_maze::SHORTEST_PATH)
    })
}

#[test]
fn the_defaults_are_the_books() {
    let c = DynaQConfig::default();
    assert_eq!(c.planning_steps, 5);
    assert_eq!(
        (c.tabular.alpha, c.tabular.gamma, c.tabular.epsilon),
        (0.1, 0.95, 0.1)
    );
    assert_eq!(c.tabular.episodes, 50);
    let spec = drl_rl::algo("dyna-q").unwrap();
    assert_eq!(spec.default_env, "DynaMaze-v0");
    let agent = spec
        .make("DynaMaze-v0", 0, &[("planning_steps".into(), "50".into())])
        .unwrap();
    assert_eq!(agent.algo(), "dyna-q");
    assert_eq!(
        agent.config().unwrap()["planning_steps"].as_integer(),
        Some(50)
    );
}

#[test]
fn each_real_step_is_recorded_in_the_model() {
    let mut agent = dyna_q(5, 50, 0);
    agent.train(3, &mut EpisodeLog::default()).unwrap();
    let model = agent.learner().planner().unwrap().model();
    let start = cell_index(dyna_maze::START);
    assert_eq!(model.observed_states()[0], start);
    let tried: usize = (0..dyna_maze::NUM_CELLS)
        .map(|s| (0..4).filter(|&a| model.outcome(s, a).is_some()).count())
        .sum();
    assert!((1..=3).contains(&tried), "{tried}");
    for s in 0..dyna_maze::NUM_CELLS {
        for a in 0..4 {
            if let Some(o) = model.outcome(s, a) {
                assert_eq!(o.next_state, DynaMaze::move_target(s, a));
                assert_eq!((o.reward, o.terminated), (0.0, false));
            }
        }
    }
}

/// The states whose greedy value is above zero.
fn valued_states(agent: &TabularAgent) -> usize {
    (0..dyna_maze::NUM_CELLS)
        .filter(|&s| agent.learner().q_values(s).iter().any(|&v| v > 0.0))
        .count()
}

/// Sutton & Barto §8.2: without planning each episode adds about one step
/// to the policy (the first exactly one: Q((1, 8), up) = α·1); with n = 50
/// the second episode already gives nearly every state a value.
#[test]
fn without_planning_each_episode_extends_the_values_by_about_one_step() {
    let trained = |n, episodes| {
        let mut agent = dyna_q(n, episodes, 0);
        agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
        agent
    };
    let first = trained(0, 1);
    assert_eq!(valued_states(&first), 1);
    let below_goal = cell_index((1, 8));
    assert_eq!(first.learner().q_values(below_goal)[dyna_maze::UP], 0.1);
    assert!(valued_states(&trained(0, 2)) <= 3);
    let planned = valued_states(&trained(50, 2));
    assert!(planned >= 40, "{planned} of 46 states valued");
}

/// Figure 8.2's point, on one seed: with n = 50 the greedy path is the
/// 14-step one after two episodes and stays so; without planning, after
/// fifty times as many episodes, the greedy path is still the 16-step one
/// over the top of the maze.
#[test]
fn planning_finds_the_shortest_path_in_far_fewer_episodes() {
    let seed = 0;
    let with = episodes_to_shortest_path(50, seed, 50).expect("n = 50 finds it");
    assert!(with <= 3, "n = 50 took {with} episodes");
    let trained = |n, episodes| {
        let mut agent = dyna_q(n, episodes, seed);
        agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
        greedy_path(&agent)
    };
    assert_eq!(trained(50, 50), Some(dyna_maze::SHORTEST_PATH));
    assert_eq!(episodes_to_shortest_path(0, seed, 50 * with), None);
    assert_eq!(trained(0, 50 * with), Some(16));
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let run = |seed| {
        let mut agent = dyna_q(5, 10, seed);
        let mut log = EpisodeLog::default();
        agent.train(u64::MAX, &mut log).unwrap();
        (log.episodes, agent.learner().q_values(0).to_vec())
    };
    assert_eq!(run(4), run(4));
    assert_ne!(run(4).0, run(5).0);
}
