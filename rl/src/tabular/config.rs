//! The tabular agents' configs: every hyperparameter with its default,
//! the behaviour policies, and the TD rules.

use crate::config::{config_enum, config_struct};

config_struct! {
    /// Hyperparameters of the tabular agents (the chapter's defaults).
    pub struct TabularConfig {
        /// Step size α of the TD update.
        alpha: f64 = 0.1 => unit_interval,
        /// Discount factor γ.
        gamma: f64 = 0.9 => unit_interval,
        /// Episodes to train (training also stops at the step budget).
        episodes: u64 = 1000 => positive,
        /// Behaviour policy: "epsilon-greedy" (constant ε), "linear" or "exponential" (ε decayed over episodes), or "boltzmann".
        exploration: Exploration = Exploration::EpsilonGreedy,
        /// ε of ε-greedy; the final ε of the decaying schedules.
        epsilon: f64 = 0.1 => unit_interval,
        /// ε at the first episode, for the decaying schedules.
        epsilon_start: f64 = 1.0 => unit_interval,
        /// Episodes over which ε decays (linear: to its end; exponential: the time constant).
        epsilon_decay_episodes: f64 = 200.0 => positive,
        /// Temperature T of the Boltzmann policy (in reward units).
        temperature: f64 = 1.0 => positive,
        /// How ε-greedy breaks ties among the greedy actions: "first" (the lowest-numbered) or "random" (uniform among them, as Sutton & Barto's code).
        tie_break: TieBreak = TieBreak::First,
    }
}

config_struct! {
    /// Hyperparameters of Dyna-Q: the planning steps, and the tabular ones
    /// with Sutton & Barto's Example 8.1 defaults (α 0.1, γ 0.95, ε 0.1,
    /// random tie-breaking, the 50 episodes of Figure 8.2).
    pub struct DynaQConfig {
        /// Planning updates on pairs drawn from the model after each real step (n; 0 is plain Q-learning).
        planning_steps: usize = 5 => up_to(crate::config::MAX_REPEATS),
    }
    flatten tabular: TabularConfig = TabularConfig {
        gamma: 0.95,
        episodes: 50,
        tie_break: TieBreak::Random,
        ..TabularConfig::default()
    };
}

config_enum! {
    /// How a tabular agent's ε-greedy policy breaks ties among greedy actions.
    pub enum TieBreak {
        /// The lowest-numbered greedy action.
        First = "first",
        /// One drawn uniformly among the greedy actions.
        Random = "random",
    }
}

config_enum! {
    /// The behaviour policy of a tabular agent.
    pub enum Exploration {
        /// ε-greedy with a constant ε.
        EpsilonGreedy = "epsilon-greedy",
        /// ε-greedy with ε decayed linearly over episodes.
        Linear = "linear",
        /// ε-greedy with ε decayed exponentially over episodes.
        Exponential = "exponential",
        /// Softmax of Q / T.
        Boltzmann = "boltzmann",
    }
}

/// Which TD target the table moves toward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TdRule {
    /// maxₐ′ Q(s′, a′).
    QLearning,
    /// Q(s′, a′) for the next action actually chosen.
    Sarsa,
    /// Σₐ′ π(a′|s′)·Q(s′, a′).
    ExpectedSarsa,
}

impl TdRule {
    /// The algorithm's name, as `drl train` takes it.
    pub fn name(self) -> &'static str {
        match self {
            TdRule::QLearning => "q-learning",
            TdRule::Sarsa => "sarsa",
            TdRule::ExpectedSarsa => "expected-sarsa",
        }
    }
}
