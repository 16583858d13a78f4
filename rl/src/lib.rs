//! # drl-rl
//!
//! Reinforcement-learning agents on [`drl_nn`] and [`drl_envs`]: one
//! training loop, any env, typed configs, and the math the algorithms
//! share, one place each.
//!
//! * The loop: [`Trainer`] owns the envs ([`EnvSource`]: a registered id
//!   or the user's own env), seeding, the step and episode counters,
//!   reporting, stop requests, the non-finite check, normalisation and the
//!   checkpoint's counters; an algorithm is a [`Learner`] ([`learner`]: how
//!   it acts, what it stores, its update, its checkpoint parts). Every
//!   `Trainer` is an [`Agent`], which the command line drives. The learners
//!   A2C and PPO share are [`on_policy`]'s, those of DDPG, TD3 and SAC
//!   [`offpolicy`]'s; [`memory`] checks a config's sizes before anything
//!   is allocated.
//! * Configs: one serde-typed struct per algorithm ([`config`]), merged
//!   from the defaults, a per-env preset ([`presets`]: rl-baselines3-zoo's
//!   tuned settings, MinAtar's), a config file and overrides; schedules
//!   span the run unless pinned ([`config::Horizon`]).
//! * One module per algorithm, readable top to bottom (config, networks,
//!   update): [`tabular`] (Q-learning, SARSA, Expected SARSA, and Dyna-Q
//!   with its model and planning in [`dyna`]) and [`dqn`];
//!   the policy-gradient family [`reinforce`], [`actor_critic`], [`a2c`]
//!   and [`ppo`] on [`policy`], [`rollout`], [`distributions`] and
//!   [`returns`]; the continuous-control family [`ddpg`], [`td3`] and
//!   [`sac`] on [`offpolicy`] (whose [`offpolicy::OffPolicySettings`], SB3's
//!   `OffPolicyAlgorithm` settings, DQN embeds too); [`multi_agent`]
//!   (IPPO, MAPPO and independent DQN as [`multi_agent::Independent`]
//!   learners around PPO and DQN, and MADDPG) on multi-agent envs seen as
//!   one ([`drl_envs::JointEnv`]); [`hierarchical`] (h-DQN and
//!   hierarchical Q-learning on one two-level hierarchy; hallway options,
//!   SMDP and intra-option Q-learning, option-critic).
//! * Shared math: [`buffers`] (uniform and prioritized replay), [`targets`]
//!   (DQN, Double-DQN and n-step targets, masked by `terminated` only),
//!   [`losses`], [`exploration`] (ε schedules, Boltzmann, action noise),
//!   [`networks`] (an MLP, or the MinAtar CNN on image observations) and
//!   [`acting`] (the one inference cache), [`value_norm`] (MAPPO's
//!   normalised value targets).
//!
//! Randomness comes only from explicitly seeded PCG-64 generators, so a seed
//! means the same run across releases and thread counts; a checkpoint
//! carries every generator, the envs' snapshots and the replay buffer
//! ([`run_state`]), so a resumed run continues as if it had not stopped.
//!
//! The repository's `examples/custom_env.rs` trains PPO and SAC on an env
//! defined in the example, evaluates them, saves them and loads them back.
//!
//! ```
//! use drl_rl::ppo::{Ppo, PpoConfig};
//! use drl_rl::{Agent, EnvSource, Silent};
//!
//! let config = PpoConfig { num_envs: 2, num_steps: 16, ..PpoConfig::default() };
//! let mut agent = Ppo::new(config, EnvSource::registered("CartPole-v1")?, 1)?;
//! agent.train(64, &mut Silent)?;
//! assert_eq!(agent.global_step(), 64);
//! # Ok::<(), drl_rl::RlError>(())
//! ```

#![warn(missing_docs)]

// The algorithms, each with its config and agent type.
pub mod a2c;
pub mod actor_critic;
pub mod ddpg;
pub mod dqn;
pub mod dyna;
pub mod hierarchical;
pub mod model_based;
pub mod multi_agent;
pub mod ppo;
pub mod reinforce;
pub mod sac;
pub mod tabular;
pub mod td3;

// What an algorithm is built from, for one's own.
pub mod buffers;
pub mod config;
pub mod distributions;
pub mod learner;
pub mod networks;
pub mod offpolicy;
pub mod on_policy;
pub mod persist;
pub mod policy;
pub mod returns;
pub mod rollout;
pub mod targets;

// Around the loop.
pub mod interrupt;
pub mod memory;
pub mod presets;
pub mod registry;

mod acting;
mod agent;
mod env_source;
mod error;
mod exploration;
mod losses;
mod report;
mod run_state;
mod schedule;
mod trainer;
mod value_norm;

pub use agent::{
    evaluate, evaluate_on, greedy_in, Agent, GridPolicy, PolicyAction, EVAL_MAX_STEPS,
};
pub use config::{AlgoConfig, Horizon};
pub use error::{Result, RlError};
pub use learner::{Learner, LoopShape, PolicyQuery};
pub use registry::{algo, algos, AlgoSpec};
pub use report::{EpisodeLog, Reporter, Silent};
pub use run_state::REPLAY_SAVE_LIMIT;
pub use trainer::{EnvSource, EnvSpaces, Trainer, REPORT_EVERY};

/// What a program that trains and deploys agents needs, in one `use`:
/// `use drl_rl::prelude::*;`.
pub mod prelude {
    pub use crate::a2c::{A2c, A2cConfig};
    pub use crate::actor_critic::{ActorCriticConfig, OneStepActorCritic};
    pub use crate::ddpg::{Ddpg, DdpgConfig};
    pub use crate::dqn::{Dqn, DqnConfig};
    pub use crate::hierarchical::{Hdqn, HdqnConfig, OptionCritic, OptionCriticConfig};
    pub use crate::model_based::{Pets, PetsConfig};
    pub use crate::multi_agent::{
        Idqn, IdqnConfig, Ippo, IppoConfig, Maddpg, MaddpgConfig, Mappo, MappoConfig,
    };
    pub use crate::offpolicy::OffPolicySettings;
    pub use crate::policy::{HiddenActivation, NetArch, PolicyShape};
    pub use crate::ppo::{Ppo, PpoConfig};
    pub use crate::reinforce::{Reinforce, ReinforceConfig};
    pub use crate::sac::{Sac, SacConfig};
    pub use crate::tabular::{QLearning, Sarsa, TabularConfig};
    pub use crate::td3::{Td3, Td3Config};
    pub use crate::{
        evaluate, Agent, EnvSource, EpisodeLog, Horizon, PolicyAction, PolicyQuery, Reporter,
        Result, RlError, Silent,
    };
}
