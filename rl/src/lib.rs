//! # drl-rl
//!
//! Reinforcement-learning agents on [`drl_nn`] and [`drl_envs`], and the math
//! they share, one place each:
//!
//! * [`buffers`]: the uniform replay buffer and prioritized replay (sum tree).
//! * [`targets`]: DQN, Double-DQN and n-step bootstrap targets, masked by
//!   `terminated` only (a time-limit cut bootstraps).
//! * [`exploration`]: ε-greedy schedules (linear, exponential) and Boltzmann.
//! * One module per algorithm, readable top to bottom: its config struct
//!   (every hyperparameter with its default), its networks, its loop —
//!   [`tabular`] (Q-learning, SARSA, Expected SARSA) and [`dqn`]; the
//!   policy-gradient family [`reinforce`], [`actor_critic`], [`a2c`] and
//!   [`ppo`] on the shared [`distributions`], [`returns`] and [`rollout`];
//!   the continuous-control family [`ddpg`], [`td3`] and [`sac`] on the
//!   shared [`offpolicy`] loop (action rescaling, replay, critics).
//! * [`networks`]: the network of an agent from its observations — an MLP,
//!   or the MinAtar CNN on image observations `[C, H, W]` — for DQN, A2C and
//!   PPO alike.
//! * [`Agent`], [`Reporter`] and [`registry`]: how the command line drives them.
//!
//! Randomness comes only from explicitly seeded PCG-64 generators, so a seed
//! means the same run across releases and thread counts.

#![warn(missing_docs)]

pub mod a2c;
pub mod actor_critic;
pub mod agent;
pub mod buffers;
pub mod config;
pub mod ddpg;
pub mod distributions;
pub mod dqn;
mod error;
pub mod exploration;
pub mod networks;
pub mod offpolicy;
pub mod ppo;
pub mod registry;
pub mod reinforce;
pub mod report;
pub mod returns;
pub mod rollout;
pub mod sac;
pub mod tabular;
pub mod targets;
pub mod td3;

pub use agent::{evaluate, evaluate_on, Agent, GridPolicy, PolicyAction};
pub use config::{Hyperparameter, Hyperparameters};
pub use error::{Result, RlError};
pub use registry::{algo, algos, AlgoSpec};
pub use report::{EpisodeLog, Reporter, Silent};
