//! h-DQN (Kulkarni, Narasimhan, Saeedi & Tenenbaum 2016, "Hierarchical
//! Deep Reinforcement Learning: Integrating Temporal Abstraction and
//! Intrinsic Motivation").
//!
//! Two DQNs ([`QLevel`]) on two time scales in the hierarchy of
//! [`super::hierarchy`]: both take a DQN step per env step once
//! `learning_starts` is passed, with Adam at `learning_rate` (the paper:
//! 2.5e-4) and target networks copied every `target_update_interval` env
//! steps. [`HierarchicalQ`] is the same hierarchy on two Q tables
//! ([`TabularLevel`]), for teaching.

use super::hierarchy::{Hierarchy, HierarchySettings};
use super::q_level::{Level, LevelSettings, QLevel};
use super::tabular_level::TabularLevel;
use crate::config::{config_struct, to_table, AlgoConfig};
use crate::error::Result;
use crate::trainer::{EnvSource, Trainer};

config_struct! {
    /// Hyperparameters of h-DQN (Kulkarni et al. 2016's experiment 1).
    pub struct HdqnConfig {
        /// Adam's step size, both levels (the paper: 2.5e-4).
        learning_rate: f64 = 2.5e-4 => positive,
        /// Discount γ, both levels.
        gamma: f64 = 0.99 => unit_interval,
        /// Hidden widths of both Q networks (ReLU).
        net_arch: Vec<usize> = vec![64, 64] => positive,
        /// Transitions each level's replay holds.
        buffer_size: usize = 50_000 => positive,
        /// Transitions per gradient step.
        batch_size: usize = 32 => count(crate::config::MAX_ITEMS),
    }
    flatten hierarchy: HierarchySettings = HierarchySettings::default();
    also batch_fits_buffer;
}

impl HdqnConfig {
    fn batch_fits_buffer(&self) -> Result<()> {
        crate::config::batch_fits(self.batch_size, self.buffer_size)
    }
}

config_struct! {
    /// Hyperparameters of hierarchical Q-learning: h-DQN's hierarchy on two Q tables.
    pub struct HierarchicalQConfig {
        /// Step size α of both tables' Q-learning updates.
        alpha: f64 = 0.1 => positive,
        /// Discount γ, both levels.
        gamma: f64 = 0.99 => unit_interval,
    }
    flatten hierarchy: HierarchySettings = HierarchySettings { learning_starts: 0, ..HierarchySettings::default() };
}

/// An h-DQN agent: the shared loop around the hierarchy of two DQNs.
pub type Hdqn = Trainer<Hierarchy<QLevel>>;

impl Hdqn {
    /// A fresh agent on `env`, whose observations must be one-hot states
    /// and whose actions discrete.
    pub fn new(config: HdqnConfig, env: EnvSource, seed: u64) -> Result<Hdqn> {
        let settings = config.hierarchy.clone();
        hierarchy_agent("h-dqn", &config, settings, (env, seed), |goals, actions| {
            let mut rng = drl_nn::init::rng(seed);
            let level = LevelSettings {
                hidden: config.net_arch.clone(),
                learning_rate: config.learning_rate,
                gamma: config.gamma,
                buffer_size: config.buffer_size,
                batch_size: config.batch_size,
            };
            let meta = QLevel::new(level.clone(), goals, goals, &mut rng)?;
            let controller = QLevel::new(level, 2 * goals, actions, &mut rng)?;
            Ok((meta, controller))
        })
    }
}

/// A hierarchical Q-learning agent: the same hierarchy on two Q tables.
pub type HierarchicalQ = Trainer<Hierarchy<TabularLevel>>;

impl HierarchicalQ {
    /// A fresh agent on `env` (one-hot state observations, discrete actions).
    pub fn new(config: HierarchicalQConfig, env: EnvSource, seed: u64) -> Result<HierarchicalQ> {
        let settings = config.hierarchy.clone();
        let (alpha, gamma) = (config.alpha, config.gamma);
        hierarchy_agent(
            "hierarchical-q",
            &config,
            settings,
            (env, seed),
            |goals, actions| {
                let meta = TabularLevel::new(&[goals], goals, alpha, gamma)?;
                let controller = TabularLevel::new(&[goals, goals], actions, alpha, gamma)?;
                Ok((meta, controller))
            },
        )
    }
}

/// The hierarchy `algo` on envs from `env` (one-hot state observations,
/// discrete actions), after `config` is checked: `levels(goals, actions)`
/// builds the meta-controller and the controller for that many goals (the
/// env's states) and actions.
fn hierarchy_agent<L: Level>(
    algo: &'static str,
    config: &impl AlgoConfig,
    settings: HierarchySettings,
    (env, seed): (EnvSource, u64),
    levels: impl FnOnce(usize, usize) -> Result<(L, L)>,
) -> Result<Trainer<Hierarchy<L>>> {
    config.validate()?;
    let table = to_table(config)?;
    Trainer::build(env, seed, |spaces| {
        let actions = crate::learner::discrete_actions(algo, spaces)?;
        let goals = crate::learner::one_hot_states(algo, spaces)?;
        let levels = levels(goals, actions)?;
        Ok(Hierarchy::new((algo, table), settings, levels, seed))
    })
}
