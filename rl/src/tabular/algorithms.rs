//! The tabular algorithms by name, each with the one constructor every
//! algorithm has: `X::new(config, env, seed)`.

use super::{DynaQConfig, Tabular, TabularAgent, TabularConfig, TdRule};
use crate::dyna::Planner;
use crate::error::Result;
use crate::trainer::{EnvSource, Trainer};

/// Tabular Q-learning (`drl train q-learning`): [`QLearning::new`].
pub struct QLearning;

/// Tabular SARSA (`drl train sarsa`): [`Sarsa::new`].
pub struct Sarsa;

/// Tabular Expected SARSA (`drl train expected-sarsa`): [`ExpectedSarsa::new`].
pub struct ExpectedSarsa;

/// Dyna-Q (`drl train dyna-q`): [`DynaQ::new`].
pub struct DynaQ;

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl QLearning {
    /// A zero-initialised Q-learning table for `env`.
    pub fn new(config: TabularConfig, env: EnvSource, seed: u64) -> Result<TabularAgent> {
        TabularAgent::with_rule(TdRule::QLearning, config, env, seed)
    }
}

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl Sarsa {
    /// A zero-initialised SARSA table for `env`.
    pub fn new(config: TabularConfig, env: EnvSource, seed: u64) -> Result<TabularAgent> {
        TabularAgent::with_rule(TdRule::Sarsa, config, env, seed)
    }
}

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl ExpectedSarsa {
    /// A zero-initialised Expected-SARSA table for `env`.
    pub fn new(config: TabularConfig, env: EnvSource, seed: u64) -> Result<TabularAgent> {
        TabularAgent::with_rule(TdRule::ExpectedSarsa, config, env, seed)
    }
}

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl DynaQ {
    /// Dyna-Q: a zero-initialised Q-learning table for `env` that plans
    /// with a model ([`crate::dyna`]).
    pub fn new(config: DynaQConfig, env: EnvSource, seed: u64) -> Result<TabularAgent> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            let mut table = Tabular::new(TdRule::QLearning, config.tabular, spaces, seed)?;
            let planner = Planner::new(config.planning_steps, table.states, table.actions, seed);
            table.planner = Some(planner);
            Ok(table)
        })
    }
}
