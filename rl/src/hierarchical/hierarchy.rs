//! The two-level hierarchy h-DQN and hierarchical Q-learning share
//! (Kulkarni et al. 2016), over an env whose observation is a one-hot
//! state (goal g is "be in state g"):
//!
//! * the **meta-controller** Q₂(s, g) picks a goal in state s, ε₂-greedily
//!   with ε₂ annealed from 1 to 0.1 over `meta_exploration_steps` env steps
//!   (the paper: 50,000), and learns from the semi-Markov transition of the
//!   whole attempt: (s₀, g, F = Σ extrinsic rewards, s_N), target
//!   F + γ·max_g′ Q₂(s_N, g′);
//! * the **controller** Q₁((s, g), a) acts toward g, ε₁,g-greedily with
//!   ε₁,g = max(0.1, min(ε₂'s schedule, 1 − success rate of g over its
//!   last `success_window` attempts)): annealed per goal by its success
//!   rate, as the paper does, and by time, so that a goal rarely reached
//!   under random actions (s6) is still tried under the learned policy;
//!   it learns from the intrinsic reward r = 1 when it reaches g (which
//!   ends the attempt), else 0.
//!
//! An attempt ends when the goal is reached or the episode ends. Each
//! level is a [`Level`]: a DQN ([`super::q_level::QLevel`], h-DQN) or a Q
//! table ([`super::tabular_level::TabularLevel`], hierarchical Q-learning).
//! Greedy acting keeps the current goal until it is reached or a new
//! episode begins ([`crate::Agent::begin_episode`]).

use super::q_level::Level;
use crate::agent::PolicyAction;
use crate::config::config_struct;
use crate::error::Result;
use crate::exploration::LinearSchedule;
use crate::learner::{crossed, ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use drl_nn::init::Rng;
use std::collections::VecDeque;

config_struct! {
    /// The hierarchy's own settings: when it learns and how each level explores.
    pub struct HierarchySettings {
        /// Env steps before the first updates.
        learning_starts: u64 = 1_000,
        /// Env steps between target-network copies (deep levels).
        target_update_interval: u64 = 1_000 => positive,
        /// The meta-controller's ε at the start.
        meta_initial_epsilon: f64 = 1.0 => unit_interval,
        /// The meta-controller's ε after the annealing.
        meta_final_epsilon: f64 = 0.1 => unit_interval,
        /// Env steps over which the meta-controller's ε anneals (the paper: 50,000).
        meta_exploration_steps: u64 = 50_000,
        /// The floor of the controller's per-goal ε (it also follows the meta-controller's schedule).
        controller_min_epsilon: f64 = 0.1 => unit_interval,
        /// Attempts per goal in the controller's success rate.
        success_window: usize = 100 => count(crate::config::MAX_ITEMS),
    }
}

/// The goal being attempted.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
struct Attempt {
    goal: usize,
    start: Vec<f32>,
    extrinsic: f64,
}

/// A meta-controller and a controller of level type `L` and the attempt
/// in progress (see the module doc).
pub struct Hierarchy<L> {
    algo: &'static str,
    config: toml::Table,
    settings: HierarchySettings,
    goals: usize,
    meta: L,
    controller: L,
    rng: Rng,
    attempt: Option<Attempt>,
    action: usize,
    /// The outcome of the last `success_window` attempts at each goal.
    successes: Vec<VecDeque<bool>>,
    greedy_goal: Option<usize>,
    input: Vec<f32>,
    next_input: Vec<f32>,
}

impl<L: Level> Hierarchy<L> {
    /// The two levels `meta` (over `goals` goals) and `controller`, run
    /// as `algo` with `config` (serialized) and the hierarchy's `settings`.
    pub fn new(
        (algo, config): (&'static str, toml::Table),
        settings: HierarchySettings,
        (meta, controller): (L, L),
        seed: u64,
    ) -> Hierarchy<L> {
        let goals = meta.choices();
        Hierarchy {
            algo,
            config,
            settings,
            goals,
            meta,
            controller,
            rng: drl_nn::init::rng(seed.wrapping_add(0x9e37)),
            successes: vec![VecDeque::new(); goals],
            attempt: None,
            action: 0,
            greedy_goal: None,
            input: Vec::new(),
            next_input: Vec::new(),
        }
    }

    /// The meta-controller's ε at env step `step`.
    pub fn meta_epsilon(&self, step: u64) -> f64 {
        let c = &self.settings;
        LinearSchedule {
            start: c.meta_initial_epsilon,
            end: c.meta_final_epsilon,
            duration: c.meta_exploration_steps as f64,
        }
        .value(step)
    }

    /// The controller's ε for goal `g` at env step `step`: 1 − its recent
    /// success rate, at most the annealed schedule, floored.
    pub fn controller_epsilon(&self, g: usize, step: u64) -> f64 {
        let record = &self.successes[g];
        let rate = if record.is_empty() {
            0.0
        } else {
            record.iter().filter(|s| **s).count() as f64 / record.len() as f64
        };
        (1.0 - rate)
            .min(self.meta_epsilon(step))
            .max(self.settings.controller_min_epsilon)
    }

    /// `[obs | one-hot goal]`, the controller's input, into `out`.
    fn with_goal(obs: &[f32], goal: usize, goals: usize, out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(obs);
        out.extend((0..goals).map(|i| if i == goal { 1.0 } else { 0.0 }));
    }

    fn record(&mut self, goal: usize, reached: bool) {
        let record = &mut self.successes[goal];
        if record.len() == self.settings.success_window {
            record.pop_front();
        }
        record.push_back(reached);
    }
}

impl<L: Level> Learner for Hierarchy<L> {
    fn algo(&self) -> &'static str {
        self.algo
    }

    fn config(&self) -> Result<toml::Table> {
        Ok(self.config.clone())
    }

    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        if self.attempt.is_none() {
            let epsilon = self.meta_epsilon(ctx.global_step);
            let goal = self.meta.choose(obs, epsilon, &mut self.rng)?;
            self.attempt = Some(Attempt {
                goal,
                start: obs.to_vec(),
                extrinsic: 0.0,
            });
        }
        let goal = self.attempt.as_ref().map_or(0, |a| a.goal);
        Hierarchy::<L>::with_goal(obs, goal, self.goals, &mut self.input);
        let epsilon = self.controller_epsilon(goal, ctx.global_step);
        self.action = self
            .controller
            .choose(&self.input, epsilon, &mut self.rng)?;
        actions.discrete.clear();
        actions.discrete.push(self.action);
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let Some(attempt) = self.attempt.as_mut() else {
            return Ok(());
        };
        let goal = attempt.goal;
        attempt.extrinsic += step.rewards[0];
        let reached = step.real_next_obs[goal] > 0.5;
        let done = step.done(0);
        Hierarchy::<L>::with_goal(step.real_next_obs, goal, self.goals, &mut self.next_input);
        let intrinsic = if reached { 1.0 } else { 0.0 };
        let ends_attempt = reached || step.terminated[0];
        self.controller.push(
            &self.input,
            self.action,
            intrinsic,
            &self.next_input,
            ends_attempt,
        );
        if reached || done {
            let attempt = self.attempt.take().expect("an attempt is in progress");
            self.meta.push(
                &attempt.start,
                goal,
                attempt.extrinsic,
                step.real_next_obs,
                step.terminated[0],
            );
            self.record(goal, reached);
        }
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let step = ctx.global_step;
        if step < self.settings.learning_starts {
            return Ok(());
        }
        if let Some((loss, q)) = self.controller.learn(&mut self.rng)? {
            metrics.push("controller_loss", loss);
            metrics.push("controller_q", q);
        }
        if let Some((loss, q)) = self.meta.learn(&mut self.rng)? {
            metrics.push("meta_loss", loss);
            metrics.push("meta_q", q);
        }
        if crossed(step - 1, step, self.settings.target_update_interval) {
            self.meta.sync_target();
            self.controller.sync_target();
        }
        metrics.push("meta_epsilon", self.meta_epsilon(step));
        let mean_epsilon = (0..self.goals)
            .map(|g| self.controller_epsilon(g, step))
            .sum::<f64>()
            / self.goals as f64;
        metrics.push("controller_epsilon", mean_epsilon);
        Ok(())
    }

    /// The meta-controller's greedy goal until it is reached or the
    /// episode ends, and the controller's greedy action toward it.
    fn predict(&mut self, query: &PolicyQuery<'_>, _rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let (obs, episode_start) = query.single(self.algo, self.goals, false)?;
        if episode_start {
            self.greedy_goal = None;
        }
        let goal = match self.greedy_goal {
            Some(g) if obs[g] < 0.5 => g,
            _ => self.meta.greedy(obs)?,
        };
        self.greedy_goal = Some(goal);
        Hierarchy::<L>::with_goal(obs, goal, self.goals, &mut self.input);
        Ok(vec![PolicyAction::Discrete(
            self.controller.greedy(&self.input)?,
        )])
    }

    /// Both levels; the generator, the attempt in progress, the last
    /// action and the success records.
    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .with(self.meta.persist("meta.", "meta_target."))
            .with(self.controller.persist("controller.", "controller_target."))
            .states([
                &mut self.rng,
                &mut self.attempt,
                &mut self.action,
                &mut self.successes,
            ])
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.meta.loaded();
        self.controller.loaded();
        self.greedy_goal = None;
        Ok(())
    }
}
