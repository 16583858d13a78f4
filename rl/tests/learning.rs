//! Seeded learning tests: each agent, on its default task, reaches the
//! return the issue asks for, and the same seed gives the same numbers.

use drl_envs::grid_world::{action_value, value_iteration};
use drl_envs::GridWorld;
use drl_rl::dqn::{Dqn, DqnConfig};
use drl_rl::offpolicy::OffPolicySettings;
use drl_rl::tabular::{TabularAgent, TabularConfig, TdRule};
use drl_rl::{evaluate, evaluate_on, Agent, EnvSource, EpisodeLog, Horizon};

fn env(id: &str) -> EnvSource {
    EnvSource::registered(id).unwrap()
}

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
    let mut agent = TabularAgent::with_rule(
        TdRule::QLearning,
        TabularConfig::default(),
        env("GridWorld-5x5"),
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
        let mut agent =
            TabularAgent::with_rule(rule, TabularConfig::default(), env("GridWorld-5x5"), 1)
                .unwrap();
        agent.train(u64::MAX, &mut EpisodeLog::default()).unwrap();
        assert_eq!(evaluate(&mut agent, 1, 0).unwrap()[0].1, 8, "{rule:?}");
    }
}

#[test]
fn dqn_balances_cartpole_from_its_rl_zoo_preset() {
    let config: DqnConfig = drl_rl::presets::config_for("dqn", &env("CartPole-v1")).unwrap();
    let mut agent = Dqn::new(config, env("CartPole-v1"), 1).unwrap();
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

/// An env that pays 1 every step and is only ever cut by a time limit
/// (never, when `limit` is `None`).
struct ConstantReward {
    t: usize,
    limit: Option<usize>,
    obs_space: drl_envs::Space,
    action_space: drl_envs::Space,
}

impl drl_envs::Env for ConstantReward {
    fn observation_space(&self) -> &drl_envs::Space {
        &self.obs_space
    }
    fn action_space(&self) -> &drl_envs::Space {
        &self.action_space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), drl_envs::EnvError> {
        self.t = 0;
        obs[0] = 1.0;
        Ok(())
    }
    fn step(
        &mut self,
        _action: drl_envs::Action<'_>,
        obs: &mut [f32],
    ) -> Result<drl_envs::Step, drl_envs::EnvError> {
        self.t += 1;
        obs[0] = 1.0;
        Ok(drl_envs::Step {
            reward: 1.0,
            terminated: false,
            truncated: Some(self.t) == self.limit,
        })
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), drl_envs::EnvError> {
        obs[0] = 1.0;
        Ok(())
    }
}

/// SB3's Bellman check: with reward 1 forever and only time-limit cuts, the
/// value of the (single) state is 1/(1 − γ) = 10 for γ = 0.9, because a
/// truncation bootstraps. Treating the cut as termination would give
/// 1/(1 − γ²·…) ≈ 5.3 instead.
#[test]
fn dqn_bootstraps_through_truncation() {
    let env = EnvSource::new("ConstantReward", || ConstantReward {
        t: 0,
        limit: Some(10),
        obs_space: drl_envs::Space::bounded(vec![0.0], vec![1.0]),
        action_space: drl_envs::Space::Discrete { n: 2 },
    });
    let defaults = DqnConfig::default();
    let config = DqnConfig {
        replay: OffPolicySettings {
            gamma: 0.9,
            learning_starts: 100,
            train_freq: 4,
            gradient_steps: 4,
            ..defaults.replay.clone()
        },
        target_update_interval: 100,
        net_arch: vec![16],
        learning_rate: 1e-2,
        total_timesteps: Horizon::Steps(6000),
        ..defaults
    };
    let mut agent = Dqn::new(config, env, 0).unwrap();
    agent.train(6000, &mut EpisodeLog::default()).unwrap();
    let q_values = agent
        .learner_mut()
        .algorithm_mut()
        .q_values(&[1.0])
        .unwrap();
    let q = f64::from(q_values.iter().copied().fold(f32::NEG_INFINITY, f32::max));
    assert!((q - 10.0).abs() < 1.0, "Q = {q}, expected about 10");
}

/// An env that never ends cannot hang an evaluation: each episode is cut at
/// the step cap.
#[test]
fn evaluation_cuts_endless_episodes_at_the_cap() {
    let endless = || ConstantReward {
        t: 0,
        limit: None,
        obs_space: drl_envs::Space::bounded(vec![0.0], vec![1.0]),
        action_space: drl_envs::Space::Discrete { n: 2 },
    };
    let mut agent = Dqn::new(
        DqnConfig::default(),
        EnvSource::new("ConstantReward", endless),
        0,
    )
    .unwrap();
    let results = evaluate_on(&mut agent, &mut endless(), 3, 0, 250).unwrap();
    assert_eq!(results, vec![(250.0, 250); 3]);
}

#[test]
fn the_same_seed_gives_the_same_run() {
    let run = |seed| {
        let mut agent = TabularAgent::with_rule(
            TdRule::Sarsa,
            TabularConfig {
                episodes: 50,
                ..TabularConfig::default()
            },
            env("GridWorld-5x5"),
            seed,
        )
        .unwrap();
        let mut log = EpisodeLog::default();
        agent.train(u64::MAX, &mut log).unwrap();
        log.episodes
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    let dqn = |seed| {
        let mut config = DqnConfig {
            total_timesteps: Horizon::Steps(1500),
            ..DqnConfig::default()
        };
        let replay = &mut config.replay;
        (
            replay.learning_starts,
            replay.train_freq,
            replay.gradient_steps,
        ) = (200, 16, 4);
        let mut agent = Dqn::new(config, env("CartPole-v1"), seed).unwrap();
        let mut log = EpisodeLog::default();
        agent.train(1500, &mut log).unwrap();
        (
            log.episodes,
            agent
                .learner_mut()
                .algorithm_mut()
                .q_values(&[0.0, 0.1, 0.0, -0.1])
                .unwrap()
                .to_vec(),
        )
    };
    assert_eq!(dqn(3), dqn(3));
}
