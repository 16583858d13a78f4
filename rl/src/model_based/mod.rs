//! Model-based RL with learned dynamics and model-predictive control
//! (PETS, Chua et al. 2018), in one module per job:
//!
//! * [`normalizer`]: per-column standardisation of the model's inputs and
//!   targets;
//! * [`ensemble`]: the dynamics ensemble — deterministic or probabilistic
//!   members, bootstrapped, trained on the MSE or the Gaussian NLL;
//! * [`planner`]: random shooting and the cross-entropy method over action
//!   sequences, on any [`planner::PlanningModel`];
//! * [`imagination`]: the ensemble as such a model, with trajectory
//!   sampling (TS1, TS∞), the env's known reward and termination rules
//!   ([`drl_envs::task`]) and the action coding;
//! * [`pets`]: the learner on the shared loop (`drl train pets`).
//!
//! Tabular Dyna-Q, the other model-based agent, is [`crate::tabular`]'s
//! with its model in [`crate::dyna`].

pub mod ensemble;
pub mod imagination;
pub mod normalizer;
pub mod pets;
pub mod planner;

pub use pets::{Pets, PetsConfig, PetsLearner, RewardModel};
