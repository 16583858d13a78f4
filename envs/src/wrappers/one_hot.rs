//! [`OneHot`]: a `Discrete(n)` observation as the one-hot vector `Box(n)`
//! in `[0, 1]`, as SB3 feeds a discrete observation to its networks
//! (`preprocess_obs`). drl's learners see every discrete observation this
//! way: the networks read n inputs, and the tabular agents index their
//! table by the hot position, as they do on the one-hot grid worlds.

use super::{forward_state_and_render, inner_accessors};
use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::space::{check_obs_len, Space};

/// An env with `Discrete(n)` observations seen as one-hot `Box(n)`.
#[derive(Debug, Clone)]
pub struct OneHot<E> {
    env: E,
    space: Space,
    /// The inner env's observation (the state's index), as scratch.
    index: [f32; 1],
}

/// Writes the one-hot vector of state `index` into `obs`.
fn one_hot(index: f32, obs: &mut [f32]) -> Result<(), EnvError> {
    obs.fill(0.0);
    let n = obs.len();
    let slot = obs.get_mut(index as usize).ok_or_else(|| {
        EnvError::InvalidConfig(format!(
            "the env observed state {index}, outside its Discrete({n})"
        ))
    })?;
    *slot = 1.0;
    Ok(())
}

impl<E: Env> OneHot<E> {
    /// `env` with its discrete observations one-hot; an env whose
    /// observations are not `Discrete` is an error.
    pub fn new(env: E) -> Result<OneHot<E>, EnvError> {
        let n = match env.observation_space() {
            Space::Discrete { n } => *n,
            other => {
                return Err(EnvError::InvalidConfig(format!(
                    "OneHot needs Discrete observations, not {}",
                    other.describe()
                )))
            }
        };
        Ok(OneHot {
            env,
            space: Space::bounded(vec![0.0; n], vec![1.0; n]),
            index: [0.0],
        })
    }
}

inner_accessors!(OneHot);

impl<E: Env> Env for OneHot<E> {
    fn observation_space(&self) -> &Space {
        &self.space
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.space, obs)?;
        self.env.reset(seed, &mut self.index)?;
        one_hot(self.index[0], obs)
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        check_obs_len(&self.space, obs)?;
        let step = self.env.step(action, &mut self.index)?;
        one_hot(self.index[0], obs)?;
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.space, obs)?;
        let mut index = [0.0];
        self.env.observe(&mut index)?;
        one_hot(index[0], obs)
    }

    forward_state_and_render!();

    fn snapshot(&self) -> Option<Vec<u8>> {
        self.env.snapshot()
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        // `index` is scratch, overwritten by the next reset or step.
        self.env.restore(snapshot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toy_text::ToyText;

    #[test]
    fn a_discrete_state_is_seen_one_hot() {
        let mut env = OneHot::new(ToyText::cliff_walking(false)).unwrap();
        assert_eq!(env.observation_space().flat_dim(), 48);
        let mut obs = vec![0.0; 48];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(obs.iter().position(|&v| v == 1.0), Some(36));
        assert_eq!(obs.iter().sum::<f32>(), 1.0);
        env.step(Action::Discrete(0), &mut obs).unwrap();
        assert_eq!(obs.iter().position(|&v| v == 1.0), Some(24));
        assert!(OneHot::new(crate::classic::CartPole::default()).is_err());
    }
}
