//! A diverged run is never saved: every number a checkpoint would hold is
//! checked first (here a Q table driven to infinity by rewards of 1e308),
//! so training stops with `NonFinite` and the last good checkpoint stays.

use drl_envs::{Action, Env, EnvError, Space, Step};
use drl_rl::tabular::{QLearning, TabularConfig};
use drl_rl::{Agent, EnvSource, RlError, Silent};

/// Two one-hot states; every step pays `reward` and moves to the other
/// state; cut after 20 steps.
struct Payout {
    reward: f64,
    state: usize,
    t: usize,
    obs_space: Space,
    action_space: Space,
}

impl Payout {
    fn new(reward: f64) -> Payout {
        Payout {
            reward,
            state: 0,
            t: 0,
            obs_space: Space::bounded(vec![0.0; 2], vec![1.0; 2]),
            action_space: Space::Discrete { n: 2 },
        }
    }
}

impl Env for Payout {
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        (self.state, self.t) = (0, 0);
        self.observe(obs)
    }
    fn step(&mut self, _action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        (self.state, self.t) = (1 - self.state, self.t + 1);
        self.observe(obs)?;
        Ok(Step {
            reward: self.reward,
            terminated: false,
            truncated: self.t >= 20,
        })
    }
    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        obs.fill(0.0);
        obs[self.state] = 1.0;
        Ok(())
    }
}

#[test]
fn a_table_driven_to_infinity_stops_the_run_and_is_never_saved() {
    let dir = std::env::temp_dir().join(format!("drl-divergence-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.safetensors");
    let config = TabularConfig {
        alpha: 1.0,
        gamma: 0.99,
        ..TabularConfig::default()
    };
    let env = EnvSource::new("Payout", || Payout::new(1e308));
    let mut agent = QLearning::new(config, env, 1).unwrap();
    // One step: Q holds 1e308, still finite, and is saved.
    agent.train(1, &mut Silent).unwrap();
    agent.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();

    let err = agent.train(200, &mut Silent).unwrap_err();
    assert!(matches!(err, RlError::NonFinite { .. }), "{err}");
    let err = agent.save(&path).unwrap_err();
    assert!(
        matches!(
            err,
            RlError::NonFinite {
                what: "value tables",
                ..
            }
        ),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&path).unwrap(),
        good,
        "the good checkpoint stays"
    );
    std::fs::remove_dir_all(&dir).ok();
}
