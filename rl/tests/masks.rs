//! Action masks: an env that says which actions are legal
//! ([`Env::action_mask`]) is played by PPO, A2C, REINFORCE and DQN among the legal
//! ones only — in training, in greedy evaluation and in `predict`; DQN's
//! targets maximise over the legal next actions — and the learners that do
//! not take masks refuse it before taking a step.

use drl_envs::{Action, Env, EnvError, PickEach, Space, Step};
use drl_rl::a2c::{A2c, A2cConfig};
use drl_rl::actor_critic::{ActorCriticConfig, OneStepActorCritic};
use drl_rl::dqn::{Dqn, DqnConfig};
use drl_rl::offpolicy::OffPolicySettings;
use drl_rl::policy::NetArch;
use drl_rl::ppo::{Ppo, PpoConfig};
use drl_rl::reinforce::{Reinforce, ReinforceConfig};
use drl_rl::{evaluate, Agent, EnvSource, EpisodeLog, PolicyAction, PolicyQuery, RlError};

/// `PickEach-v0` with its mask hidden: the same game for a policy that
/// does not see which moves are legal.
#[derive(Default)]
struct Unmasked(PickEach);

impl Env for Unmasked {
    fn observation_space(&self) -> &Space {
        self.0.observation_space()
    }
    fn action_space(&self) -> &Space {
        self.0.action_space()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.0.reset(seed, obs)
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        self.0.step(action, obs)
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        self.0.observe(obs)
    }
}

fn ppo() -> PpoConfig {
    PpoConfig {
        num_envs: 4,
        num_steps: 64,
        num_minibatches: 4,
        ..PpoConfig::default()
    }
}

/// Every episode of PickEach ends with all six cells picked (return 6) or
/// with a repeat (return below 6): a return of 6 is a game without an
/// illegal move.
fn returns(log: &EpisodeLog) -> Vec<f64> {
    log.episodes.iter().map(|e| e.1).collect()
}

#[test]
fn masked_ppo_never_takes_an_illegal_action_and_beats_unmasked_ppo() {
    let steps = 4096;
    let mut masked = Ppo::new(ppo(), EnvSource::registered("PickEach-v0").unwrap(), 1).unwrap();
    let mut log = EpisodeLog::default();
    masked.train(steps, &mut log).unwrap();
    let with_masks = returns(&log);
    assert!(with_masks.len() > 500, "{} episodes", with_masks.len());
    assert!(
        with_masks.iter().all(|&r| r == 6.0),
        "an illegal move was taken in training"
    );
    let greedy = evaluate(&mut masked, 20, 7).unwrap();
    assert!(greedy.iter().all(|&(r, _)| r == 6.0), "{greedy:?}");

    let mut plain = Ppo::new(
        ppo(),
        EnvSource::new("PickEach-unmasked", Unmasked::default),
        1,
    )
    .unwrap();
    let mut log = EpisodeLog::default();
    plain.train(steps, &mut log).unwrap();
    let without = returns(&log);
    let mean = |r: &[f64]| r.iter().sum::<f64>() / r.len() as f64;
    let last = &without[without.len().saturating_sub(100)..];
    assert!(
        mean(last) < 6.0 && without.iter().any(|&r| r < 6.0),
        "unmasked PPO, last 100 episodes: {}",
        mean(last)
    );

    // predict: a drawn action among the legal ones of a batch.
    let obs = [
        1.0f32, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let masks = [
        false, false, false, true, false, false, true, true, true, true, true, false,
    ];
    for _ in 0..50 {
        let query = PolicyQuery::greedy(&obs, &[false, false])
            .with_masks(&masks)
            .stochastic();
        let actions = masked.predict(&query).unwrap();
        assert_eq!(actions[0], PolicyAction::Discrete(3));
        assert!(matches!(actions[1], PolicyAction::Discrete(a) if a != 5));
    }
}

#[test]
fn a2c_and_reinforce_take_masks_and_learners_without_them_refuse_a_masked_env() {
    let config = A2cConfig {
        num_envs: 4,
        n_steps: 8,
        ..A2cConfig::default()
    };
    let mut a2c = A2c::new(config, EnvSource::registered("PickEach-v0").unwrap(), 2).unwrap();
    let mut log = EpisodeLog::default();
    a2c.train(2000, &mut log).unwrap();
    assert!(returns(&log).iter().all(|&r| r == 6.0));

    let mut config = ReinforceConfig::default();
    config.policy.net_arch = NetArch::Shared(vec![16]);
    let mut reinforce =
        Reinforce::new(config, EnvSource::registered("PickEach-v0").unwrap(), 2).unwrap();
    let mut log = EpisodeLog::default();
    reinforce.train(1500, &mut log).unwrap();
    assert!(returns(&log).iter().all(|&r| r == 6.0));

    let env = EnvSource::registered("PickEach-v0").unwrap();
    let err = OneStepActorCritic::new(ActorCriticConfig::default(), env, 1)
        .err()
        .unwrap();
    assert!(matches!(err, RlError::UnsupportedSpace { .. }), "{err}");
    assert!(err.to_string().contains("masks its actions"), "{err}");
}

#[test]
fn masked_dqn_never_takes_an_illegal_action() {
    let config = DqnConfig {
        replay: OffPolicySettings {
            learning_starts: 200,
            train_freq: 4,
            gradient_steps: 1,
            batch_size: 32,
            buffer_size: 5_000,
            ..DqnConfig::default().replay
        },
        net_arch: vec![32],
        n_step: 2,
        prioritized_replay: true,
        ..DqnConfig::default()
    };
    let mut dqn = Dqn::new(config, EnvSource::registered("PickEach-v0").unwrap(), 3).unwrap();
    let mut log = EpisodeLog::default();
    dqn.train(3_000, &mut log).unwrap();
    assert!(returns(&log).len() > 400);
    assert!(
        returns(&log).iter().all(|&r| r == 6.0),
        "an illegal move in training"
    );
    let greedy = evaluate(&mut dqn, 10, 1).unwrap();
    assert!(greedy.iter().all(|&(r, _)| r == 6.0), "{greedy:?}");
}
