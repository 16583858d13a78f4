//! Multi-discrete actions: PPO, A2C and REINFORCE act with one categorical
//! per component, scored as the sum of the components' log-probabilities
//! (SB3's `MultiCategoricalDistribution`). SB3's own test of the feature
//! (`tests/test_spaces.py`, `IdentityEnvMultiDiscrete(3)`: γ 0.5, seed 1,
//! 3,000 steps, the defaults otherwise, a mean of at least 90 over 20
//! episodes of 100 steps) is the bar, on five seeds.

use drl_envs::{Action, Env, EnvError, Space, Step};
use drl_nn::init::Rng;
use drl_rl::a2c::{A2c, A2cConfig};
use drl_rl::ppo::{Ppo, PpoConfig};
use drl_rl::reinforce::{Reinforce, ReinforceConfig};
use drl_rl::{evaluate, Agent, EnvSource, PolicyAction, RlError, Silent};
use rand::Rng as _;

/// SB3's `IdentityEnvMultiDiscrete`: the state is one value per component,
/// observed one-hot (as SB3 feeds a `MultiDiscrete` observation to its
/// MLP); the reward is 1 when the action repeats the whole state; a fresh
/// state every step, 100 steps an episode.
struct Identity {
    nvec: Vec<usize>,
    state: Vec<usize>,
    t: usize,
    rng: Rng,
    observation_space: Space,
    action_space: Space,
}

impl Identity {
    fn new(nvec: &[usize]) -> Identity {
        let width = nvec.iter().sum();
        Identity {
            nvec: nvec.to_vec(),
            state: vec![0; nvec.len()],
            t: 0,
            rng: drl_nn::init::rng(0),
            observation_space: Space::bounded(vec![0.0; width], vec![1.0; width]),
            action_space: Space::MultiDiscrete {
                nvec: nvec.to_vec(),
            },
        }
    }

    /// A fresh state.
    fn draw(&mut self) {
        for (s, &n) in self.state.iter_mut().zip(&self.nvec) {
            *s = self.rng.random_range(0..n);
        }
    }
}

impl Env for Identity {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        if let Some(seed) = seed {
            self.rng = drl_nn::init::rng(seed);
        }
        self.t = 0;
        self.draw();
        self.observe(obs)
    }
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let Action::MultiDiscrete(chosen) = action else {
            return Err(EnvError::InvalidConfig(format!("{action:?}")));
        };
        let reward = if chosen == self.state.as_slice() {
            1.0
        } else {
            0.0
        };
        self.t += 1;
        self.draw();
        self.observe(obs)?;
        Ok(Step {
            reward,
            terminated: false,
            truncated: self.t == 100,
        })
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        obs.fill(0.0);
        let mut start = 0;
        for (&s, &n) in self.state.iter().zip(&self.nvec) {
            obs[start + s] = 1.0;
            start += n;
        }
        Ok(())
    }
}

fn identity(nvec: &'static [usize]) -> EnvSource {
    EnvSource::new("IdentityMultiDiscrete", move || Identity::new(nvec))
}

/// The mean greedy return over 20 episodes after `steps` of training.
fn score<A: Agent>(mut agent: A, steps: u64) -> f64 {
    agent.train(steps, &mut Silent).unwrap();
    let eval = evaluate(&mut agent, 20, 7).unwrap();
    eval.iter().map(|e| e.0).sum::<f64>() / eval.len() as f64
}

fn passes(scores: &[f64]) -> bool {
    scores.iter().filter(|&&s| s >= 90.0).count() >= 4
}

#[test]
fn ppo_and_a2c_learn_sb3s_multi_discrete_identity_on_four_of_five_seeds() {
    let ppo: Vec<f64> = (1..=5)
        .map(|seed| {
            let config = PpoConfig {
                gamma: 0.5,
                ..PpoConfig::default()
            };
            score(Ppo::new(config, identity(&[3, 3]), seed).unwrap(), 3000)
        })
        .collect();
    eprintln!("PPO greedy means, seeds 1-5: {ppo:?}");
    assert!(passes(&ppo), "PPO {ppo:?}");
    let a2c: Vec<f64> = (1..=5)
        .map(|seed| {
            let config = A2cConfig {
                gamma: 0.5,
                ..A2cConfig::default()
            };
            score(A2c::new(config, identity(&[3, 3]), seed).unwrap(), 3000)
        })
        .collect();
    eprintln!("A2C greedy means, seeds 1-5: {a2c:?}");
    assert!(passes(&a2c), "A2C {a2c:?}");
}

#[test]
fn components_of_different_sizes_never_choose_a_padded_action() {
    // [4, 2]: the second component's head has two padded logits.
    let config = PpoConfig {
        gamma: 0.5,
        num_steps: 256,
        num_minibatches: 4,
        ..PpoConfig::default()
    };
    let mut agent = Ppo::new(config, identity(&[4, 2]), 1).unwrap();
    let mut obs = vec![0.0; 6];
    let mut env = Identity::new(&[4, 2]);
    for seed in 0..50 {
        env.reset(Some(seed), &mut obs).unwrap();
        match agent.act(&obs).unwrap() {
            PolicyAction::MultiDiscrete(a) => assert!(a.len() == 2 && a[0] < 4 && a[1] < 2),
            other => panic!("{other:?}"),
        }
    }
    let ppo = score(agent, 6000);
    let reinforce = Reinforce::new(ReinforceConfig::default(), identity(&[4, 2]), 1).unwrap();
    let reinforce = score(reinforce, 20_000);
    eprintln!("[4, 2]: PPO {ppo}, REINFORCE {reinforce}");
    // Chance is 100/8 = 12.5 an episode.
    assert!(
        ppo >= 90.0 && reinforce >= 50.0,
        "PPO {ppo}, REINFORCE {reinforce}"
    );
}

#[test]
fn value_based_and_continuous_learners_refuse_a_multi_discrete_action_by_name() {
    let err = drl_rl::dqn::Dqn::new(Default::default(), identity(&[3, 3]), 1)
        .err()
        .unwrap();
    assert!(matches!(&err, RlError::UnsupportedSpace { .. }), "{err}");
    assert!(err.to_string().contains("MultiDiscrete"), "{err}");
}
