//! drl: deep reinforcement learning from scratch in Rust.
//!
//! This umbrella crate re-exports the workspace's library crates so that a
//! program can depend on `drl` alone, and holds what the `drl` command line
//! writes and reads besides the agents themselves:
//!
//! * [`run_dir`]: a run directory's files — the resolved `config.toml`,
//!   `metrics.csv` (one row per episode) and `losses.csv` (one row per update).
//! * [`plots`]: PNG reward curves (one run, or several as a mean ± std band)
//!   and the policy map of a tabular agent on the grid world.
//! * [`draw`]: pictures of env states, and GIF animations of episodes.
//! * [`stats`]: means, standard deviations and moving averages.
//! * [`tensorboard`]: the run's TensorBoard event file, under SB3's tag names.
//! * [`bench_cases`]: the timed network steps, shared by `benches/nn.rs` and `drl bench`.
//! * [`cli`]: the `drl` command line itself (parsed arguments → a run), so
//!   that other front ends (the Python package) run exactly what it runs.

#![warn(missing_docs)]

pub use drl_autograd as autograd;
pub use drl_envs as envs;
pub use drl_nn as nn;
pub use drl_rl as rl;

pub mod bench_cases;
pub mod cli;
pub mod draw;
pub mod plots;
pub mod run_dir;
pub mod stats;
pub mod tensorboard;
