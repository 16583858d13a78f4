//! Experience storage shared by the off-policy agents.

mod prioritized;
mod replay;
mod sum_tree;

pub use prioritized::{annealed_beta, PrioritizedReplayBuffer, PrioritySettings};
pub use replay::{Batch, ReplayBuffer};
pub use sum_tree::SumTree;
