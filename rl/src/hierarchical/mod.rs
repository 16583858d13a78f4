//! Hierarchical RL on the one training loop: a high-level policy that picks
//! goals and a low-level policy that acts toward them, over a semi-Markov
//! decision process of temporally extended choices.
//!
//! * [`hierarchy`]: Kulkarni et al. 2016's two levels — a meta-controller
//!   over goals, a controller over actions with intrinsic reward — on any
//!   [`q_level::Level`];
//! * [`hdqn`]: h-DQN (two DQNs, [`q_level`]) and hierarchical Q-learning
//!   (two Q tables, [`tabular_level`]);
//! * [`options`]: options over the four-rooms grid — Sutton et al.'s
//!   hallway options with SMDP and intra-option Q-learning, and the
//!   option-critic of Bacon et al. 2017.

pub mod hdqn;
pub mod hierarchy;
pub mod options;
pub mod q_level;
pub mod tabular_level;

pub use hdqn::{Hdqn, HdqnConfig, HierarchicalQ, HierarchicalQConfig};
pub use hierarchy::{Hierarchy, HierarchySettings};
pub use options::{
    HallwayOptions, IntraOptionQ, OptionCritic, OptionCriticConfig, OptionQ, OptionQConfig,
    OptionRule, SmdpQ,
};
