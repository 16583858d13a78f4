//! drl: deep reinforcement learning from scratch in Rust.
//!
//! This umbrella crate re-exports the workspace's library crates so that a
//! program can depend on `drl` alone, and holds a training run as a library
//! object, with what it writes and reads besides the agents themselves:
//!
//! * [`run`]: [`run::Run`], a run directory and everything around the
//!   training loop (checkpoints, resume, evaluation, logs, callbacks, stop
//!   requests), which the command line, sweeps and the Python package call.
//! * [`run_dir`]: a run directory's files — the resolved `config.toml`,
//!   `metrics.csv` (one row per episode) and `losses.csv` (one row per update).
//! * [`plots`] (feature `plots`): PNG reward curves (one run, or several as
//!   a mean ± std band) and the policy map of a tabular agent on the grid world.
//! * [`draw`] (feature `video`): pictures of env states, and GIF animations of episodes.
//! * [`stats`]: means, standard deviations and moving averages.
//! * [`tensorboard`] (feature `tensorboard`): the run's TensorBoard event
//!   file, under SB3's tag names.
//! * [`cli`] (feature `cli`, on by default): the `drl` command line itself.
//!
//! A program that embeds drl depends on it with `default-features = false`
//! and builds none of the command line's crates (clap, indicatif,
//! plotters, tiny-skia, gif, ctrlc, the TensorBoard writer).

#![warn(missing_docs)]

pub use drl_autograd as autograd;
pub use drl_envs as envs;
pub use drl_nn as nn;
pub use drl_rl as rl;
/// The TOML crate whose tables carry configs ([`run::Request::overrides`]),
/// so that a caller builds them with the same version drl reads.
pub use toml;

/// The timed network steps of `drl bench ops` (and, included by path,
/// `benches/nn.rs`).
#[cfg(feature = "cli")]
mod bench_cases;
#[cfg(feature = "cli")]
pub mod cli;
#[cfg(feature = "video")]
pub mod draw;
#[cfg(feature = "plots")]
pub mod plots;
pub mod run;
pub mod run_dir;
pub mod stats;
#[cfg(feature = "tensorboard")]
pub mod tensorboard;
