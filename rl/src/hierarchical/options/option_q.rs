//! Q-learning over options on the four-rooms grid (Sutton, Precup & Singh
//! 1999): a table Q(s, o) over the twelve choices of [`HallwayOptions`] —
//! the four primitive actions and the eight hallway options.
//!
//! **Behaviour.** In state s the agent picks a choice ε-greedily among
//! those available in s (an option's initiation set holds s; primitives
//! always), and follows it until it terminates (β = 1; a primitive after
//! one step) or the episode ends; then it picks again.
//!
//! **SMDP Q-learning** (§3, `smdp-q`): when option o, started in s, ends
//! in s′ after k steps with discounted return R = r₁ + γ r₂ + … + γᵏ⁻¹ rₖ,
//!
//! Q(s, o) ← Q(s, o) + α [R + γᵏ (1 − terminal) max_{o′ ∈ O(s′)} Q(s′, o′) − Q(s, o)].
//!
//! **Intra-option Q-learning** (§6; Precup 2000, ch. 3, `intra-option-q`):
//! after every primitive step (s, a, r, s′), for every choice o whose
//! policy takes a in s (the primitive a itself, and each hallway option
//! that can start in s and moves a there),
//!
//! Q(s, o) ← Q(s, o) + α [r + γ (1 − terminal) U(s′, o) − Q(s, o)],
//! U(s′, o) = (1 − β_o(s′)) Q(s′, o) + β_o(s′) max_{o′ ∈ O(s′)} Q(s′, o′),
//!
//! so one step teaches every option consistent with it, off-policy.
//!
//! A time-limit truncation bootstraps like any non-terminal step (and ends
//! the option in progress). Defaults are Sutton et al.'s: α = 1/8, γ = 0.9,
//! ε = 0.1. Greedy acting follows the greedy choice until it terminates;
//! [`crate::Agent::begin_episode`] starts afresh.

use super::hallway::HallwayOptions;
use super::{argmax_where, check_four_rooms, state_of};
use crate::agent::PolicyAction;
use crate::config::{config_struct, to_table};
use crate::error::Result;
use crate::learner::{ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use crate::trainer::{EnvSource, Trainer};
use drl_envs::four_rooms::NUM_CELLS;
use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

config_struct! {
    /// Hyperparameters of SMDP and intra-option Q-learning (Sutton et al. 1999's).
    pub struct OptionQConfig {
        /// Step size α of the update (the paper: 1/8).
        alpha: f64 = 0.125 => unit_interval,
        /// Discount factor γ per primitive step (the paper: 0.9).
        gamma: f64 = 0.9 => unit_interval,
        /// ε of the ε-greedy policy over the choices available in a state.
        epsilon: f64 = 0.1 => unit_interval,
        /// Episodes to train (training also stops at the step budget).
        episodes: u64 = 1000 => positive,
    }
}

/// Which update the table learns by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptionRule {
    /// SMDP Q-learning: one update per finished option.
    Smdp,
    /// Intra-option Q-learning: every consistent option after every step.
    IntraOption,
}

impl OptionRule {
    /// The algorithm's name, as `drl train` takes it.
    pub fn name(self) -> &'static str {
        match self {
            OptionRule::Smdp => "smdp-q",
            OptionRule::IntraOption => "intra-option-q",
        }
    }
}

/// An options agent: the shared loop around [`OptionQLearner`].
pub type OptionQ = Trainer<OptionQLearner>;

/// SMDP Q-learning over the hallway options (`drl train smdp-q`):
/// [`SmdpQ::new`].
pub struct SmdpQ;

/// Intra-option Q-learning (`drl train intra-option-q`): [`IntraOptionQ::new`].
pub struct IntraOptionQ;

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl SmdpQ {
    /// A zero-initialised SMDP Q table for `env`, a four-rooms grid.
    pub fn new(config: OptionQConfig, env: EnvSource, seed: u64) -> Result<OptionQ> {
        OptionQ::with_rule(OptionRule::Smdp, config, env, seed)
    }
}

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl IntraOptionQ {
    /// A zero-initialised intra-option Q table for `env`, a four-rooms grid.
    pub fn new(config: OptionQConfig, env: EnvSource, seed: u64) -> Result<OptionQ> {
        OptionQ::with_rule(OptionRule::IntraOption, config, env, seed)
    }
}

impl OptionQ {
    /// A zero-initialised table for `env` learning by `rule`, a four-rooms
    /// grid (see [`super`] for which envs).
    pub fn with_rule(
        rule: OptionRule,
        config: OptionQConfig,
        env: EnvSource,
        seed: u64,
    ) -> Result<OptionQ> {
        crate::config::AlgoConfig::validate(&config)?;
        Trainer::build(env, seed, |spaces| {
            check_four_rooms(rule.name(), spaces)?;
            Ok(OptionQLearner::new(rule, config, seed))
        })
    }
}

/// The option in progress: which, where it started, its discounted return
/// and its length so far.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
struct Running {
    choice: usize,
    start: usize,
    reward: f64,
    steps: u32,
}

/// Q(s, o) over the primitive actions and the hallway options.
#[derive(Debug, Clone)]
pub struct OptionQLearner {
    rule: OptionRule,
    config: OptionQConfig,
    options: HallwayOptions,
    choices: usize,
    /// Q(s, o), row-major `[cells, choices]`.
    q: Vec<f64>,
    rng: Rng,
    running: Option<Running>,
    /// The cell and primitive action of the step in progress.
    current: (usize, usize),
    /// |TD error| summed over this step's updates, and their count.
    td: (f64, u32),
    option_ended: bool,
    greedy_choice: Option<usize>,
}

impl OptionQLearner {
    /// A zero table over FourRooms' 104 cells and twelve choices.
    pub fn new(rule: OptionRule, config: OptionQConfig, seed: u64) -> OptionQLearner {
        let options = HallwayOptions::new();
        let choices = options.num_choices();
        OptionQLearner {
            rule,
            config,
            q: vec![0.0; drl_envs::four_rooms::NUM_CELLS * choices],
            options,
            choices,
            rng: drl_nn::init::rng(seed),
            running: None,
            current: (0, 0),
            td: (0.0, 0),
            option_ended: false,
            greedy_choice: None,
        }
    }

    /// The options it chooses among.
    pub fn options(&self) -> &HallwayOptions {
        &self.options
    }

    /// Q(s, ·) over the choices (primitives first).
    pub fn q_values(&self, cell: usize) -> &[f64] {
        &self.q[cell * self.choices..(cell + 1) * self.choices]
    }

    /// max over the choices available in `cell`.
    fn best_value(&self, cell: usize) -> f64 {
        let q = self.q_values(cell);
        q[argmax_where(q, |o| self.options.available(o, cell))]
    }

    /// The greedy choice among those available in `cell`.
    pub fn greedy_choice(&self, cell: usize) -> usize {
        argmax_where(self.q_values(cell), |o| self.options.available(o, cell))
    }

    fn choose(&mut self, cell: usize) -> usize {
        if uniform01(&mut self.rng) < self.config.epsilon {
            let available: Vec<usize> = (0..self.choices)
                .filter(|&o| self.options.available(o, cell))
                .collect();
            return available[self.rng.random_range(0..available.len())];
        }
        self.greedy_choice(cell)
    }

    fn learn(&mut self, cell: usize, choice: usize, target: f64) {
        let q = &mut self.q[cell * self.choices + choice];
        let delta = target - *q;
        *q += self.config.alpha * delta;
        self.td.0 += delta.abs();
        self.td.1 += 1;
    }
}

impl Learner for OptionQLearner {
    fn algo(&self) -> &'static str {
        self.rule.name()
    }
    fn config(&self) -> Result<toml::Table> {
        to_table(&self.config)
    }

    fn act(&mut self, obs: &[f32], _ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let cell = state_of(obs);
        if self.running.is_none() {
            self.running = Some(Running {
                choice: self.choose(cell),
                start: cell,
                reward: 0.0,
                steps: 0,
            });
        }
        let choice = self.running.map_or(0, |r| r.choice);
        // A running option is inside its initiation set (it terminates on leaving it).
        let action = self.options.action(choice, cell).unwrap_or(0);
        self.current = (cell, action);
        actions.discrete.clear();
        actions.discrete.push(action);
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let Some(mut running) = self.running else {
            return Ok(());
        };
        let (cell, action) = self.current;
        let next = state_of(step.real_next_obs);
        let (r, gamma) = (step.rewards[0], self.config.gamma);
        let not_terminal = if step.terminated[0] { 0.0 } else { 1.0 };
        let best_next = self.best_value(next);
        if self.rule == OptionRule::IntraOption {
            for o in 0..self.choices {
                if self.options.action(o, cell) != Some(action) {
                    continue;
                }
                let beta = self.options.termination(o, next);
                let u = (1.0 - beta) * self.q_values(next)[o] + beta * best_next;
                self.learn(cell, o, r + gamma * not_terminal * u);
            }
        }
        running.reward += gamma.powi(running.steps as i32) * r;
        running.steps += 1;
        let ends = step.done(0) || self.options.termination(running.choice, next) >= 1.0;
        if ends {
            if self.rule == OptionRule::Smdp {
                let discount = gamma.powi(running.steps as i32);
                let target = running.reward + discount * not_terminal * best_next;
                self.learn(running.start, running.choice, target);
            }
            self.running = None;
            self.option_ended = true;
        } else {
            self.running = Some(running);
        }
        Ok(())
    }

    fn update(&mut self, _ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let (sum, count) = std::mem::take(&mut self.td);
        if count > 0 {
            metrics.push("td_error", sum / count as f64);
        }
        if std::mem::take(&mut self.option_ended) {
            metrics.push("epsilon", self.config.epsilon);
        }
        Ok(())
    }

    /// The greedy choice at the current cell, kept while it runs (a
    /// primitive lasts one step), and its action.
    fn predict(&mut self, query: &PolicyQuery<'_>, _rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let (obs, episode_start) = query.single(self.rule.name(), NUM_CELLS, false)?;
        if episode_start {
            self.greedy_choice = None;
        }
        let cell = state_of(obs);
        let choice = match self.greedy_choice {
            Some(o) if self.options.termination(o, cell) < 1.0 => o,
            _ => self.greedy_choice(cell),
        };
        // A primitive lasts one step: choose again at the next.
        self.greedy_choice = (choice >= drl_envs::four_rooms::NUM_ACTIONS).then_some(choice);
        Ok(vec![PolicyAction::Discrete(
            self.options.action(choice, cell).unwrap_or(0),
        )])
    }

    fn budget_spent(&self, ctx: &Context) -> Option<String> {
        crate::learner::episode_budget_spent(ctx, self.config.episodes)
    }

    /// The table in f64, as it learns; the generator, the option in
    /// progress and the step in progress.
    fn persist(&mut self) -> Persist<'_> {
        Persist::new()
            .table("q_table", &[NUM_CELLS, self.choices], &mut self.q)
            .states([&mut self.rng, &mut self.running, &mut self.current])
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.running = None;
        self.greedy_choice = None;
        Ok(())
    }
}
