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

use crate::agent::{load_checkpoint, save_checkpoint, Agent, GridPolicy, PolicyAction};
use crate::config::{out_of_range, Hyperparameter, Hyperparameters};
use crate::error::{Result, RlError};
use crate::exploration::{ExponentialSchedule, LinearSchedule};
use crate::report::Reporter;
use drl_autograd::Tensor;
use drl_envs::{Action, Env, Space};
use drl_nn::init::{uniform01, Rng};
use drl_nn::ParamStore;
use rand::Rng as _;
use std::path::Path;

crate::config_struct! {
    /// Hyperparameters of the tabular agents (the chapter's defaults).
    pub struct TabularConfig {
        /// Step size α of the TD update.
        alpha: f64 = 0.1,
        /// Discount factor γ.
        gamma: f64 = 0.9,
        /// Episodes to train (training also stops at the step budget).
        episodes: u64 = 1000,
        /// Behaviour policy: "epsilon-greedy" (constant ε), "linear" or "exponential" (ε decayed over episodes), or "boltzmann".
        exploration: String = "epsilon-greedy".to_string(),
        /// ε of ε-greedy; the final ε of the decaying schedules.
        epsilon: f64 = 0.1,
        /// ε at the first episode, for the decaying schedules.
        epsilon_start: f64 = 1.0,
        /// Episodes over which ε decays (linear: to its end; exponential: the time constant).
        epsilon_decay_episodes: f64 = 200.0,
        /// Temperature T of the Boltzmann policy (in reward units).
        temperature: f64 = 1.0,
    }
}

impl TabularConfig {
    fn check(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.alpha) {
            return Err(out_of_range(
                "alpha",
                format!("must be in [0, 1], got {}", self.alpha),
            ));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(out_of_range(
                "gamma",
                format!("must be in [0, 1], got {}", self.gamma),
            ));
        }
        for (key, v) in [
            ("epsilon", self.epsilon),
            ("epsilon_start", self.epsilon_start),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(out_of_range(key, format!("must be in [0, 1], got {v}")));
            }
        }
        if self.temperature <= 0.0 {
            return Err(out_of_range("temperature", "must be positive"));
        }
        match self.exploration.as_str() {
            "epsilon-greedy" | "linear" | "exponential" | "boltzmann" => Ok(()),
            other => Err(out_of_range(
                "exploration",
                format!("`{other}` is not one of epsilon-greedy, linear, exponential, boltzmann"),
            )),
        }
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
    fn name(self) -> &'static str {
        match self {
            TdRule::QLearning => "q-learning",
            TdRule::Sarsa => "sarsa",
            TdRule::ExpectedSarsa => "expected-sarsa",
        }
    }
}

/// A Q-table agent.
pub struct Tabular {
    rule: TdRule,
    config: TabularConfig,
    env_id: String,
    env: Box<dyn Env>,
    seed: u64,
    states: usize,
    actions: usize,
    /// Q(s, a), row-major `[states, actions]`.
    q: Vec<f64>,
    rng: Rng,
    global_step: u64,
    episodes: u64,
    obs: Vec<f32>,
    probs: Vec<f64>,
}

impl Tabular {
    /// A zero-initialised table for `env_id`, whose observations must be
    /// one-hot states and whose actions discrete.
    pub fn new(rule: TdRule, config: TabularConfig, env_id: &str, seed: u64) -> Result<Tabular> {
        config.check()?;
        let env = drl_envs::make(env_id)?;
        let actions = match env.action_space() {
            Space::Discrete { n } => *n,
            other => {
                return Err(RlError::UnsupportedSpace {
                    algo: rule.name(),
                    env: env_id.to_string(),
                    space: other.describe(),
                })
            }
        };
        let states = env.obs_dim();
        let one_hot = matches!(env.observation_space(), Space::Box { low, high, .. }
            if low.iter().all(|&v| v == 0.0) && high.iter().all(|&v| v == 1.0));
        if !one_hot {
            return Err(RlError::UnsupportedSpace {
                algo: rule.name(),
                env: env_id.to_string(),
                space: format!(
                    "observations {} (tabular agents need one-hot states)",
                    env.observation_space().describe()
                ),
            });
        }
        Ok(Tabular {
            rule,
            config,
            env_id: env_id.to_string(),
            env,
            seed,
            states,
            actions,
            q: vec![0.0; states * actions],
            rng: drl_nn::init::rng(seed),
            global_step: 0,
            episodes: 0,
            obs: vec![0.0; states],
            probs: vec![0.0; actions],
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

    fn state_of(&self, obs: &[f32]) -> usize {
        obs.iter().position(|&v| v == 1.0).unwrap_or(0)
    }

    /// ε for the episode about to start.
    fn epsilon(&self) -> f64 {
        let c = &self.config;
        match c.exploration.as_str() {
            "linear" => LinearSchedule {
                start: c.epsilon_start,
                end: c.epsilon,
                duration: c.epsilon_decay_episodes,
            }
            .value(self.episodes),
            "exponential" => ExponentialSchedule {
                start: c.epsilon_start,
                end: c.epsilon,
                decay: c.epsilon_decay_episodes,
            }
            .value(self.episodes),
            _ => c.epsilon,
        }
    }

    /// The behaviour policy π(·|s) into `self.probs`.
    fn policy(&mut self, state: usize, epsilon: f64) {
        let q = &self.q[state * self.actions..(state + 1) * self.actions];
        if self.config.exploration == "boltzmann" {
            let max = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            for (p, &v) in self.probs.iter_mut().zip(q) {
                *p = ((v - max) / self.config.temperature).exp();
            }
            let total: f64 = self.probs.iter().sum();
            self.probs.iter_mut().for_each(|p| *p /= total);
        } else {
            let best = greedy(q);
            let uniform = epsilon / self.actions as f64;
            for (a, p) in self.probs.iter_mut().enumerate() {
                *p = uniform + if a == best { 1.0 - epsilon } else { 0.0 };
            }
        }
    }

    fn choose(&mut self, state: usize, epsilon: f64) -> usize {
        if self.config.exploration != "boltzmann" {
            // ε-greedy without materialising π: one uniform draw decides.
            if uniform01(&mut self.rng) < epsilon {
                return self.rng.random_range(0..self.actions);
            }
            return greedy(self.q_values(state));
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

    fn run_episode(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()> {
        let seed = (self.episodes == 0).then_some(self.seed);
        let mut obs = std::mem::take(&mut self.obs);
        self.env.reset(seed, &mut obs)?;
        let epsilon = self.epsilon();
        let mut s = self.state_of(&obs);
        let mut a = self.choose(s, epsilon);
        let (mut ret, mut len) = (0.0, 0usize);
        loop {
            let step = self.env.step(Action::Discrete(a), &mut obs)?;
            self.global_step += 1;
            ret += step.reward;
            len += 1;
            let s2 = self.state_of(&obs);
            let a2 = self.choose(s2, epsilon);
            let bootstrap = match self.rule {
                TdRule::QLearning => self
                    .q_values(s2)
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max),
                TdRule::Sarsa => self.q_values(s2)[a2],
                TdRule::ExpectedSarsa => {
                    self.policy(s2, epsilon);
                    self.probs
                        .iter()
                        .zip(self.q_values(s2))
                        .map(|(p, q)| p * q)
                        .sum()
                }
            };
            let not_terminal = if step.terminated { 0.0 } else { 1.0 };
            let target = step.reward + self.config.gamma * not_terminal * bootstrap;
            let q = &mut self.q[s * self.actions + a];
            *q += self.config.alpha * (target - *q);
            if !q.is_finite() {
                self.obs = obs;
                return Err(RlError::NonFinite {
                    what: "Q value",
                    step: self.global_step,
                });
            }
            reporter.progress(self.global_step);
            if step.done() || self.global_step >= until_step {
                break;
            }
            (s, a) = (s2, a2);
        }
        self.obs = obs;
        self.episodes += 1;
        reporter.episode(self.global_step, ret, len);
        reporter.update(self.global_step, &[("epsilon", epsilon)]);
        Ok(())
    }

    fn store(&self) -> Result<ParamStore<f64>> {
        let mut store = ParamStore::new();
        store.add(
            "q_table",
            Tensor::from_vec(&[self.states, self.actions], self.q.clone())?,
        )?;
        Ok(store)
    }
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

impl Agent for Tabular {
    fn algo(&self) -> &'static str {
        self.rule.name()
    }
    fn env_id(&self) -> &str {
        &self.env_id
    }
    fn hyperparameters(&self) -> Vec<Hyperparameter> {
        self.config.hyperparameters()
    }
    fn global_step(&self) -> u64 {
        self.global_step
    }
    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()> {
        while self.global_step < until_step
            && self.episodes < self.config.episodes
            && !reporter.should_stop()
        {
            self.run_episode(until_step, reporter)?;
        }
        Ok(())
    }
    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction> {
        if obs.len() != self.states {
            return Err(RlError::Env(drl_envs::EnvError::WrongObservationLength {
                expected: self.states,
                got: obs.len(),
            }));
        }
        Ok(PolicyAction::Discrete(greedy(
            self.q_values(self.state_of(obs)),
        )))
    }
    fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(path, &self.store()?, None, self.global_step, self.episodes)
    }
    fn load(&mut self, path: &Path) -> Result<()> {
        let mut store = self.store()?;
        let (step, episodes) = load_checkpoint(path, &mut store, None)?;
        self.q
            .copy_from_slice(store.iter().next().map(|p| p.value().data()).unwrap_or(&[]));
        self.global_step = step;
        self.episodes = episodes;
        Ok(())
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
}

fn make(
    rule: TdRule,
    env_id: &str,
    seed: u64,
    overrides: &[(String, String)],
) -> Result<Box<dyn Agent>> {
    let mut config = TabularConfig::default();
    config.apply(overrides)?;
    Ok(Box::new(Tabular::new(rule, config, env_id, seed)?))
}

/// Builds a Q-learning agent (for the registry).
pub fn make_q_learning(
    env_id: &str,
    seed: u64,
    overrides: &[(String, String)],
) -> Result<Box<dyn Agent>> {
    make(TdRule::QLearning, env_id, seed, overrides)
}

/// Builds a SARSA agent (for the registry).
pub fn make_sarsa(
    env_id: &str,
    seed: u64,
    overrides: &[(String, String)],
) -> Result<Box<dyn Agent>> {
    make(TdRule::Sarsa, env_id, seed, overrides)
}

/// Builds an Expected SARSA agent (for the registry).
pub fn make_expected_sarsa(
    env_id: &str,
    seed: u64,
    overrides: &[(String, String)],
) -> Result<Box<dyn Agent>> {
    make(TdRule::ExpectedSarsa, env_id, seed, overrides)
}
