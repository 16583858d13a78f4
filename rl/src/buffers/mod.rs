//! Experience storage shared by the off-policy agents: the uniform ring
//! buffer, prioritized replay on a sum tree, and [`Replay`], either one
//! behind one interface.

mod prioritized;
mod replay;
mod sum_tree;

pub use prioritized::{annealed_beta, PrioritizedReplayBuffer, PrioritySettings};
pub use replay::{Batch, ReplayBuffer, Transition};
pub use sum_tree::SumTree;

use drl_nn::init::Rng;

/// A uniform or a prioritized replay buffer, chosen by a config switch.
#[derive(serde::Serialize, serde::Deserialize)]
pub enum Replay {
    /// Uniform sampling.
    Uniform(ReplayBuffer),
    /// Proportional prioritized sampling.
    Prioritized(PrioritizedReplayBuffer),
}

impl Replay {
    /// `capacity` transitions of `obs_dim` and `action_dim` values; by
    /// priority when `priorities` are given.
    pub fn new(
        capacity: usize,
        obs_dim: usize,
        action_dim: usize,
        priorities: Option<PrioritySettings>,
    ) -> Replay {
        match priorities {
            Some(p) => Replay::Prioritized(PrioritizedReplayBuffer::new(
                capacity, obs_dim, action_dim, p,
            )),
            None => Replay::Uniform(ReplayBuffer::new(capacity, obs_dim, action_dim)),
        }
    }

    /// Transitions held.
    pub fn len(&self) -> usize {
        match self {
            Replay::Uniform(b) => b.len(),
            Replay::Prioritized(b) => b.len(),
        }
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Stores one transition.
    pub fn push(&mut self, t: Transition<'_>) {
        match self {
            Replay::Uniform(b) => b.push(t),
            Replay::Prioritized(b) => b.push(t),
        };
    }

    /// A minibatch of `batch_size` into `batch`; `beta` is the importance
    /// weights' exponent under prioritized sampling (unused otherwise).
    pub fn sample(&self, batch_size: usize, beta: f64, rng: &mut Rng, batch: &mut Batch) {
        match self {
            Replay::Uniform(b) => b.sample(batch_size, rng, batch),
            Replay::Prioritized(b) => b.sample(batch_size, beta, rng, batch),
        }
    }
}
