//! Tabular TD control: Q-learning, SARSA and Expected SARSA (Sutton & Barto
//! 2018, chapter 6), on envs whose observation is a one-hot state.
//!
//! After each step (s, a, r, s′) with next action a′ chosen by the behaviour
//! policy π, the table moves toward a target:
//!
//! * Q-learning (Watkins 1989): y = r + γ(1 − terminated)·maxₐ′ Q(s′, a′)
//! * SARSA (Rummery & Niranjan 1994): y = r + γ(1 − terminated)·Q(s′, a′)
//! * Expected SARSA (van Seijen et al. 2009): y = r + γ(1 − terminated)·Σₐ′ π(a′|s′)·Q(s′, a′)
//!
//! and Q(s, a) ← Q(s, a) + α·(y − Q(s, a)). A time-limit truncation
//! bootstraps like any non-terminal step. The behaviour policy is ε-greedy
//! (ε constant, or decayed linearly or exponentially over episodes) or
//! Boltzmann with a temperature — exercise 16.1 compares them. Defaults are
//! the chapter's: α 0.1, γ 0.9, ε 0.1, 1,000 episodes.
//!
//! Dyna-Q (`drl train dyna-q`, [`DynaQConfig`]) is the Q-learning table
//! with a model and `planning_steps` planning updates after every real step
//! ([`crate::dyna`]); its next action is chosen after planning, as in the
//! book's loop.

use crate::agent::{GridPolicy, PolicyAction};
use crate::config::to_table;
use crate::dyna::{Outcome, Planner};
use crate::error::{Result, RlError};
use crate::exploration::{ExponentialSchedule, LinearSchedule};
use crate::learner::{
    discrete_actions, ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch,
};
use crate::persist::Persist;
use crate::trainer::{EnvSource, EnvSpaces, Trainer};
use drl_envs::Space;
use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

mod algorithms;
mod config;

pub use algorithms::{DynaQ, ExpectedSarsa, QLearning, Sarsa};
pub use config::{DynaQConfig, Exploration, TabularConfig, TdRule, TieBreak};

/// A tabular agent: the shared loop around a [`Tabular`] Q table (one env).
pub type TabularAgent = Trainer<Tabular>;

/// The name `drl train` takes for Dyna-Q.
const DYNA_Q: &str = "dyna-q";

impl TabularAgent {
    /// A zero-initialised table for `env` learning by `rule`, whose
    /// observations must be one-hot states and whose actions discrete.
    pub fn with_rule(
        rule: TdRule,
        config: TabularConfig,
        env: EnvSource,
        seed: u64,
    ) -> Result<TabularAgent> {
        Trainer::build(env, seed, |spaces| Tabular::new(rule, config, spaces, seed))
    }

    /// The greedy action in every state.
    pub fn greedy_actions(&self) -> Vec<usize> {
        self.learner().greedy_actions()
    }
}

/// A Q table and its TD rule.
pub struct Tabular {
    rule: TdRule,
    config: TabularConfig,
    env_id: String,
    states: usize,
    actions: usize,
    /// Q(s, a), row-major `[states, actions]`.
    q: Vec<f64>,
    rng: Rng,
    probs: Vec<f64>,
    /// ε of the episode in progress.
    epsilon: f64,
    /// The state and action of the step in progress.
    current: (usize, usize),
    /// The next action, chosen when the last step was learned from (SARSA's a′).
    next_action: Option<usize>,
    episode_ended: bool,
    td_error: Option<f64>,
    /// Dyna-Q's model and planning, when this table is Dyna-Q's.
    planner: Option<Planner>,
}

impl Tabular {
    /// A zero-initialised table for observations of `obs_space` (one-hot
    /// states) and the discrete `action_space` of the env `env_id`.
    pub fn new(
        rule: TdRule,
        config: TabularConfig,
        spaces: &EnvSpaces<'_>,
        seed: u64,
    ) -> Result<Tabular> {
        crate::config::AlgoConfig::validate(&config)?;
        let actions = discrete_actions(rule.name(), spaces)?;
        let (obs_space, env_id) = (spaces.observation, spaces.id);
        let states = obs_space.flat_dim();
        // A flat box of zeros and ones; images of 0/1 cells (MinAtar) are not states.
        let one_hot = matches!(obs_space, Space::Box { low, high, shape }
            if shape.len() == 1
                && low.iter().all(|&v| v == 0.0)
                && high.iter().all(|&v| v == 1.0));
        if !one_hot {
            return Err(RlError::UnsupportedSpace {
                algo: rule.name(),
                env: env_id.to_string(),
                space: format!(
                    "its observations are {} (tabular agents need one-hot states)",
                    obs_space.describe()
                ),
            });
        }
        Ok(Tabular {
            rule,
            config,
            env_id: env_id.to_string(),
            states,
            actions,
            q: vec![0.0; states * actions],
            rng: drl_nn::init::rng(seed),
            probs: vec![0.0; actions],
            epsilon: 0.0,
            current: (0, 0),
            next_action: None,
            episode_ended: false,
            td_error: None,
            planner: None,
        })
    }

    /// Q(s, ·).
    pub fn q_values(&self, state: usize) -> &[f64] {
        &self.q[state * self.actions..(state + 1) * self.actions]
    }

    /// The greedy action in every state.
    pub fn greedy_actions(&self) -> Vec<usize> {
        (0..self.states).map(|s| greedy(self.q_values(s))).collect()
    }

    /// Dyna-Q's model and planning, None for the other rules.
    pub fn planner(&self) -> Option<&Planner> {
        self.planner.as_ref()
    }

    fn state_of(&self, obs: &[f32]) -> usize {
        obs.iter().position(|&v| v == 1.0).unwrap_or(0)
    }

    /// ε for an episode starting after `episodes` finished ones.
    fn epsilon_at(&self, episodes: u64) -> f64 {
        let c = &self.config;
        match c.exploration {
            Exploration::Linear => LinearSchedule {
                start: c.epsilon_start,
                end: c.epsilon,
                duration: c.epsilon_decay_episodes,
            }
            .value(episodes),
            Exploration::Exponential => ExponentialSchedule {
                start: c.epsilon_start,
                end: c.epsilon,
                decay: c.epsilon_decay_episodes,
            }
            .value(episodes),
            Exploration::EpsilonGreedy | Exploration::Boltzmann => c.epsilon,
        }
    }

    /// The behaviour policy π(·|s) into `self.probs`.
    fn policy(&mut self, state: usize, epsilon: f64) {
        let q = &self.q[state * self.actions..(state + 1) * self.actions];
        if self.config.exploration == Exploration::Boltzmann {
            let max = max_value(q);
            for (p, &v) in self.probs.iter_mut().zip(q) {
                *p = ((v - max) / self.config.temperature).exp();
            }
            let total: f64 = self.probs.iter().sum();
            self.probs.iter_mut().for_each(|p| *p /= total);
        } else {
            let uniform = epsilon / self.actions as f64;
            let best = max_value(q);
            let (first, ties) = (greedy(q), q.iter().filter(|&&v| v == best).count());
            for (a, (p, &v)) in self.probs.iter_mut().zip(q).enumerate() {
                let greedy_mass = match self.config.tie_break {
                    TieBreak::First => f64::from(u8::from(a == first)),
                    TieBreak::Random => f64::from(u8::from(v == best)) / ties as f64,
                };
                *p = uniform + (1.0 - epsilon) * greedy_mass;
            }
        }
    }

    fn choose(&mut self, state: usize, epsilon: f64) -> usize {
        if self.config.exploration != Exploration::Boltzmann {
            // ε-greedy without materialising π: one uniform draw decides.
            if uniform01(&mut self.rng) < epsilon {
                return self.rng.random_range(0..self.actions);
            }
            return match self.config.tie_break {
                TieBreak::First => greedy(self.q_values(state)),
                TieBreak::Random => {
                    let q = &self.q[state * self.actions..(state + 1) * self.actions];
                    let best = max_value(q);
                    let ties = q.iter().filter(|&&v| v == best).count();
                    // One draw only where there is a choice.
                    let pick = if ties > 1 {
                        self.rng.random_range(0..ties)
                    } else {
                        0
                    };
                    q.iter()
                        .enumerate()
                        .filter(|&(_, &v)| v == best)
                        .nth(pick)
                        .map_or(0, |(a, _)| a)
                }
            };
        }
        self.policy(state, epsilon);
        let mut mass = uniform01(&mut self.rng);
        for (a, &p) in self.probs.iter().enumerate() {
            mass -= p;
            if mass < 0.0 {
                return a;
            }
        }
        self.actions - 1
    }
}

/// maxₐ Q(s, a) of one row of the table.
pub(crate) fn max_value(q: &[f64]) -> f64 {
    q.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// The first action of largest value.
fn greedy(q: &[f64]) -> usize {
    let mut best = 0;
    for (a, &v) in q.iter().enumerate() {
        if v > q[best] {
            best = a;
        }
    }
    best
}

impl Learner for Tabular {
    fn algo(&self) -> &'static str {
        match self.planner {
            Some(_) => DYNA_Q,
            None => self.rule.name(),
        }
    }
    fn config(&self) -> Result<toml::Table> {
        match &self.planner {
            Some(planner) => to_table(&DynaQConfig {
                planning_steps: planner.steps,
                tabular: self.config.clone(),
            }),
            None => to_table(&self.config),
        }
    }

    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let s = self.state_of(obs);
        let a = match self.next_action.take() {
            Some(a) => a,
            None => {
                // A new episode: its ε, and its first action.
                self.epsilon = self.epsilon_at(ctx.episodes);
                self.choose(s, self.epsilon)
            }
        };
        self.current = (s, a);
        actions.discrete.clear();
        actions.discrete.push(a);
        Ok(())
    }

    /// Chooses a′ in s′, then Q(s, a) ← Q(s, a) + α·(y − Q(s, a)); Dyna-Q
    /// then records the outcome in its model, plans, and only then chooses a′.
    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let (s, a) = self.current;
        let s2 = self.state_of(step.real_next_obs);
        let a2 = match self.planner {
            None => Some(self.choose(s2, self.epsilon)),
            Some(_) => None,
        };
        let bootstrap = match self.rule {
            TdRule::QLearning => max_value(self.q_values(s2)),
            TdRule::Sarsa => self.q_values(s2)[a2.expect("SARSA does not plan")],
            TdRule::ExpectedSarsa => {
                self.policy(s2, self.epsilon);
                self.probs
                    .iter()
                    .zip(self.q_values(s2))
                    .map(|(p, q)| p * q)
                    .sum()
            }
        };
        let not_terminal = if step.terminated[0] { 0.0 } else { 1.0 };
        let target = step.rewards[0] + self.config.gamma * not_terminal * bootstrap;
        let q = &mut self.q[s * self.actions + a];
        self.td_error = Some(target - *q);
        *q += self.config.alpha * (target - *q);
        if let Some(planner) = &mut self.planner {
            let outcome = Outcome {
                reward: step.rewards[0],
                next_state: s2,
                terminated: step.terminated[0],
            };
            planner.record(s, a, outcome);
            planner.plan(&mut self.q, self.config.alpha, self.config.gamma)?;
        }
        self.episode_ended = step.done(0);
        self.next_action = match a2 {
            _ if self.episode_ended => None,
            Some(a2) => Some(a2),
            None => Some(self.choose(s2, self.epsilon)),
        };
        Ok(())
    }

    fn update(&mut self, _ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        if let Some(delta) = self.td_error.take() {
            metrics.push("td_error", delta);
        }
        if std::mem::take(&mut self.episode_ended) {
            metrics.push("epsilon", self.epsilon);
        }
        Ok(())
    }

    fn budget_spent(&self, ctx: &Context) -> Option<String> {
        crate::learner::episode_budget_spent(ctx, self.config.episodes)
    }

    fn grid_policy(&self) -> Option<GridPolicy> {
        let side = (self.states as f64).sqrt() as usize;
        if side * side != self.states || !self.env_id.starts_with("GridWorld") {
            return None;
        }
        let goal = drl_envs::GridWorld::default().goal_cell();
        Some(GridPolicy {
            rows: side,
            cols: side,
            values: (0..self.states)
                .map(|s| {
                    self.q_values(s)
                        .iter()
                        .copied()
                        .fold(f64::NEG_INFINITY, f64::max)
                })
                .collect(),
            actions: self.greedy_actions(),
            goal: (goal / side, goal % side),
        })
    }

    /// The greedy action, or one the behaviour policy draws (ε-greedy or
    /// Boltzmann at the current ε) from `rng`.
    fn predict(&mut self, query: &PolicyQuery<'_>, rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let mut out = Vec::new();
        for (obs, _) in query.rows(self.algo(), self.states, true)? {
            let s = self.state_of(obs);
            let action = if query.deterministic {
                greedy(self.q_values(s))
            } else {
                // The behaviour policy's own draw, on the caller's generator.
                std::mem::swap(&mut self.rng, rng);
                let action = self.choose(s, self.epsilon);
                std::mem::swap(&mut self.rng, rng);
                action
            };
            out.push(PolicyAction::Discrete(action));
        }
        Ok(out)
    }

    /// The table in f64, as it learns.
    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .table("q_table", &[self.states, self.actions], &mut self.q)
            .states([
                &mut self.rng,
                &mut self.epsilon,
                &mut self.current,
                &mut self.next_action,
                &mut self.planner,
            ])
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.next_action = None;
        Ok(())
    }
}
