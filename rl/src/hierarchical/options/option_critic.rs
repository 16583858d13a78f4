//! The option-critic architecture (Bacon, Harb & Precup 2017, *The
//! Option-Critic Architecture*, AAAI), tabular as in their four-rooms
//! experiment: K options learned end to end from the env's reward, on any
//! env whose observation is a one-hot state and whose actions discrete.
//!
//! Each option ω has an intra-option softmax policy π_ω(a|s) ∝
//! exp(θ_ω(s, a) / T) and a sigmoid termination β_ω(s) = σ(ϑ_ω(s)); the
//! policy over options is ε-greedy on Q_Ω(s, ω). After each step (s, ω,
//! a, r, s′), the paper's Algorithm 1:
//!
//! 1. **Critic** (intra-option Q-learning), one target for both tables:
//!    δ-target g = r + γ (1 − terminal) [(1 − β_ω(s′)) Q_Ω(s′, ω) + β_ω(s′) max_ω′ Q_Ω(s′, ω′)],
//!    Q_Ω(s, ω) ← Q_Ω(s, ω) + α_c (g − Q_Ω(s, ω)),
//!    Q_U(s, ω, a) ← Q_U(s, ω, a) + α_c (g − Q_U(s, ω, a)).
//! 2. **Intra-option policy gradient** with the baseline Q_Ω(s, ω):
//!    θ_ω(s, ·) ← θ_ω(s, ·) + α_θ (Q_U(s, ω, a) − Q_Ω(s, ω)) (e_a − π_ω(·|s))
//!    (∇ log π_ω(a|s) up to the factor 1/T, which the reference code folds
//!    into α_θ, as here).
//! 3. **Termination gradient** at s′ (when not terminal):
//!    ϑ_ω(s′) ← ϑ_ω(s′) − α_ϑ β_ω(s′)(1 − β_ω(s′)) (Q_Ω(s′, ω) − V_Ω(s′) + ξ),
//!    V_Ω(s′) = max_ω′ Q_Ω(s′, ω′), ξ the termination margin.
//! 4. With probability β_ω(s′) (updated) the option ends and a new one is
//!    drawn ε-greedily on Q_Ω(s′, ·); then a′ ~ π_ω(·|s′).
//!
//! Defaults are the four-rooms settings of the paper and its code
//! (`pierrelux`/`jeanharb` `fourrooms`, `transfer.py`): K = 4, α_c = 0.5,
//! α_θ = 0.25, α_ϑ = 0.25, ε = 0.01, γ = 0.99, T = 0.01, the baseline
//! on, all tables zero (β = ½ everywhere at first). The reference code adds
//! no margin (ξ = 0) in four rooms; the paper's ξ = 0.01 is its Atari
//! setting (`termination_margin`). A time-limit truncation bootstraps like
//! any non-terminal step.
//!
//! Greedy acting takes the greedy option on Q_Ω, its most probable action,
//! and ends the option where β_ω(s) > ½;
//! [`crate::Agent::begin_episode`] starts afresh.

use super::{argmax_where, state_of};
use crate::agent::PolicyAction;
use crate::config::{config_struct, named_config};
use crate::error::Result;
use crate::learner::one_hot_states;
use crate::learner::{
    discrete_actions, ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch,
};
use crate::persist::Persist;
use crate::trainer::{EnvSource, Trainer};
use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

config_struct! {
    /// Hyperparameters of the tabular option-critic (Bacon et al. 2017's four rooms).
    pub struct OptionCriticConfig {
        /// The number of options K.
        num_options: usize = 4 => count(crate::config::MAX_ITEMS),
        /// Discount factor γ per step.
        gamma: f64 = 0.99 => unit_interval,
        /// Step size of the critic, Q_Ω and Q_U (the paper: 0.5).
        lr_critic: f64 = 0.5 => unit_interval,
        /// Step size of the intra-option policy gradient (the paper: 0.25).
        lr_intra: f64 = 0.25 => positive,
        /// Step size of the termination gradient (the paper: 0.25).
        lr_term: f64 = 0.25 => positive,
        /// ε of the ε-greedy policy over options (the paper: 0.01).
        epsilon: f64 = 0.01 => unit_interval,
        /// Temperature T of the intra-option softmax policies (in units of θ; the paper: 0.01).
        temperature: f64 = 0.01 => positive,
        /// Subtract the baseline Q_Ω(s, ω) from Q_U(s, ω, a) in the intra-option gradient.
        baseline: bool = true,
        /// Margin ξ added to the advantage in the termination gradient (reward units; Atari: 0.01).
        termination_margin: f64 = 0.0 => non_negative,
        /// Episodes to train (training also stops at the step budget).
        episodes: u64 = 1000 => positive,
    }
}

/// An option-critic agent: the shared loop around [`OptionCriticLearner`].
pub type OptionCritic = Trainer<OptionCriticLearner>;

impl OptionCritic {
    /// Zero-initialised tables for `env`, whose observations must be
    /// one-hot states and whose actions discrete.
    pub fn new(config: OptionCriticConfig, env: EnvSource, seed: u64) -> Result<OptionCritic> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            let states = one_hot_states("option-critic", spaces)?;
            let actions = discrete_actions("option-critic", spaces)?;
            Ok(OptionCriticLearner::new(config, states, actions, seed))
        })
    }
}

/// The tables of option-critic and the step in progress.
#[derive(Debug, Clone)]
pub struct OptionCriticLearner {
    config: OptionCriticConfig,
    states: usize,
    actions: usize,
    options: usize,
    /// Q_Ω(s, ω), `[states, options]`.
    q_omega: Vec<f64>,
    /// Q_U(s, ω, a), `[states, options, actions]`.
    q_u: Vec<f64>,
    /// θ_ω(s, a), the softmax preferences, `[options, states, actions]`.
    theta: Vec<f64>,
    /// ϑ_ω(s), the termination logits, `[options, states]`.
    upsilon: Vec<f64>,
    rng: Rng,
    /// The option in progress (None: a new episode begins at the next act).
    option: Option<usize>,
    /// The cell and action of the step in progress.
    current: (usize, usize),
    /// The next action, drawn when the last step was learned from.
    next_action: Option<usize>,
    probs: Vec<f64>,
    /// This step's TD error, termination probability and whether the option ended.
    stats: Option<(f64, f64, bool)>,
    greedy_option: Option<usize>,
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl OptionCriticLearner {
    /// Zero tables for `states` one-hot states and `actions` actions.
    pub fn new(
        config: OptionCriticConfig,
        states: usize,
        actions: usize,
        seed: u64,
    ) -> OptionCriticLearner {
        let k = config.num_options;
        OptionCriticLearner {
            q_omega: vec![0.0; states * k],
            q_u: vec![0.0; states * k * actions],
            theta: vec![0.0; k * states * actions],
            upsilon: vec![0.0; k * states],
            config,
            states,
            actions,
            options: k,
            rng: drl_nn::init::rng(seed),
            option: None,
            current: (0, 0),
            next_action: None,
            probs: vec![0.0; actions],
            stats: None,
            greedy_option: None,
        }
    }

    /// Q_Ω(s, ·).
    pub fn option_values(&self, state: usize) -> &[f64] {
        &self.q_omega[state * self.options..(state + 1) * self.options]
    }

    /// β_ω(s).
    pub fn termination(&self, option: usize, state: usize) -> f64 {
        sigmoid(self.upsilon[option * self.states + state])
    }

    /// π_ω(·|s), the softmax of θ_ω(s, ·) / T, into `out`.
    pub fn policy(&self, option: usize, state: usize, out: &mut [f64]) {
        let row = (option * self.states + state) * self.actions;
        let theta = &self.theta[row..row + self.actions];
        let t = self.config.temperature;
        let max = theta.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        for (p, &v) in out.iter_mut().zip(theta) {
            *p = ((v - max) / t).exp();
        }
        let total: f64 = out.iter().sum();
        out.iter_mut().for_each(|p| *p /= total);
    }

    fn max_value(&self, state: usize) -> f64 {
        self.option_values(state)
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn choose_option(&mut self, state: usize) -> usize {
        if uniform01(&mut self.rng) < self.config.epsilon {
            return self.rng.random_range(0..self.options);
        }
        argmax_where(self.option_values(state), |_| true)
    }

    fn sample_action(&mut self, option: usize, state: usize) -> usize {
        let mut probs = std::mem::take(&mut self.probs);
        self.policy(option, state, &mut probs);
        let mut mass = uniform01(&mut self.rng);
        let mut action = self.actions - 1;
        for (a, &p) in probs.iter().enumerate() {
            mass -= p;
            if mass < 0.0 {
                action = a;
                break;
            }
        }
        self.probs = probs;
        action
    }
}

impl Learner for OptionCriticLearner {
    named_config!("option-critic", config);

    fn act(&mut self, obs: &[f32], _ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let s = state_of(obs);
        let a = match (self.option, self.next_action.take()) {
            (Some(_), Some(a)) => a,
            _ => {
                // A new episode: an option, and its first action.
                let option = self.choose_option(s);
                self.option = Some(option);
                self.sample_action(option, s)
            }
        };
        self.current = (s, a);
        actions.discrete.clear();
        actions.discrete.push(a);
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let Some(w) = self.option else {
            return Ok(());
        };
        let c = &self.config;
        let (s, a) = self.current;
        let s2 = state_of(step.real_next_obs);
        let (k, n) = (self.options, self.actions);
        let terminal = step.terminated[0];

        // 1. The critic: intra-option Q-learning of Q_Ω and Q_U.
        let beta = self.termination(w, s2);
        let target = if terminal {
            step.rewards[0]
        } else {
            let continuing = (1.0 - beta) * self.option_values(s2)[w] + beta * self.max_value(s2);
            step.rewards[0] + c.gamma * continuing
        };
        let q = &mut self.q_omega[s * k + w];
        let delta = target - *q;
        *q += c.lr_critic * delta;
        let qu = &mut self.q_u[(s * k + w) * n + a];
        *qu += c.lr_critic * (target - *qu);

        // 2. The intra-option policy gradient at (s, ω, a).
        let mut feedback = self.q_u[(s * k + w) * n + a];
        if c.baseline {
            feedback -= self.q_omega[s * k + w];
        }
        let mut probs = std::mem::take(&mut self.probs);
        self.policy(w, s, &mut probs);
        let row = (w * self.states + s) * n;
        for (b, (theta, p)) in self.theta[row..row + n].iter_mut().zip(&probs).enumerate() {
            let indicator = if b == a { 1.0 } else { 0.0 };
            *theta += c.lr_intra * feedback * (indicator - p);
        }
        self.probs = probs;

        // 3. The termination gradient at s′, and 4. the next option and action.
        let mut ended = false;
        if !terminal {
            let advantage = self.option_values(s2)[w] - self.max_value(s2) + c.termination_margin;
            let logit = &mut self.upsilon[w * self.states + s2];
            *logit -= c.lr_term * beta * (1.0 - beta) * advantage;
        }
        let beta_after = self.termination(w, s2);
        if step.done(0) {
            self.option = None;
            self.next_action = None;
        } else {
            let mut option = w;
            if uniform01(&mut self.rng) < beta_after {
                option = self.choose_option(s2);
                ended = true;
            }
            self.option = Some(option);
            self.next_action = Some(self.sample_action(option, s2));
        }
        self.stats = Some((delta, beta_after, ended));
        Ok(())
    }

    fn update(&mut self, _ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        if let Some((delta, beta, ended)) = self.stats.take() {
            metrics.push("td_error", delta);
            metrics.push("termination", beta);
            metrics.push("option_switch", if ended { 1.0 } else { 0.0 });
        }
        Ok(())
    }

    /// The greedy option, kept until it more likely terminates than not,
    /// and its most preferred action.
    fn predict(&mut self, query: &PolicyQuery<'_>, _rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let (obs, episode_start) = query.single("option-critic", self.states, false)?;
        if episode_start {
            self.greedy_option = None;
        }
        let s = state_of(obs);
        let option = match self.greedy_option {
            Some(w) if self.termination(w, s) <= 0.5 => w,
            _ => argmax_where(self.option_values(s), |_| true),
        };
        self.greedy_option = Some(option);
        let row = (option * self.states + s) * self.actions;
        let best = argmax_where(&self.theta[row..row + self.actions], |_| true);
        Ok(vec![PolicyAction::Discrete(best)])
    }

    fn budget_spent(&self, ctx: &Context) -> Option<String> {
        crate::learner::episode_budget_spent(ctx, self.config.episodes)
    }

    /// The four tables in f64, as they learn; the generator, the option in
    /// progress, the step in progress and the next action.
    fn persist(&mut self) -> Persist<'_> {
        let (s, k, a) = (self.states, self.options, self.actions);
        Persist::new()
            .table("q_omega", &[s, k], &mut self.q_omega)
            .table("q_u", &[s, k, a], &mut self.q_u)
            .table("theta", &[k, s, a], &mut self.theta)
            .table("upsilon", &[k, s], &mut self.upsilon)
            .states([
                &mut self.rng,
                &mut self.option,
                &mut self.current,
                &mut self.next_action,
            ])
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.option = None;
        self.next_action = None;
        self.greedy_option = None;
        Ok(())
    }
}
