//! drl: deep reinforcement learning from scratch in Rust.
//!
//! This umbrella crate re-exports the workspace's library crates so that a
//! program can depend on `drl` alone.

pub use drl_autograd as autograd;
pub use drl_envs as envs;
pub use drl_nn as nn;
pub use drl_rl as rl;
