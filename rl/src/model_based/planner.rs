//! Model-predictive control: choose each action by searching, in a model,
//! for the sequence of the next H actions with the highest predicted
//! return, taking its first action, and searching again at the next step
//! (a receding horizon).
//!
//! A candidate sequence a_{t:t+H} ∈ [−1, 1]^{H×D} is scored by rolling P
//! particles through the model from the current observation and averaging
//! their returns: J(a) = (1/P) Σ_p Σ_h r(s_h^p, a_h, s_{h+1}^p), where a
//! particle stops earning once the task's termination rule says its state
//! is terminal. Every candidate of an iteration goes through the model
//! together: one batched prediction per step of the horizon for all
//! population × particles rows.
//!
//! * **Random shooting** (the chapter's MPC; Nagabandi et al. 2018):
//!   sample `population` sequences uniformly, take the first action of the
//!   best.
//! * **The cross-entropy method** (Rubinstein 1999; as PETS, Chua et al.
//!   2018, and mbrl-lib's `CEMOptimizer`): keep a Gaussian N(μ, σ²) over
//!   sequences, per component. Each of `iterations` rounds samples the
//!   population from it, truncated at 2σ and clipped to [−1, 1] (as iCEM,
//!   Pinneri et al. 2020; PETS shrinks σ near a bound instead, which traps
//!   a plan that reaches one: see [`cem_maximize`]); the `elite_fraction`
//!   best give the elite mean μₑ and
//!   variance σₑ²; then μ ← αμ + (1 − α)μₑ and σ² ← ασ² + (1 − α)σₑ² (α the
//!   `momentum`). The first action of the final μ is taken. μ starts from
//!   the previous step's plan shifted by one step (a warm start, the new
//!   last step at 0), σ² from 1/4 (σ = a quarter of the range).
//!
//! [`PlanningModel`] is what the search needs from a model, so the same
//! planner runs on a learned ensemble ([`crate::model_based::pets`]) or on
//! the true dynamics (the planner's own test).

use crate::error::Result;
use drl_nn::init::{standard_normal, uniform01, Rng};

crate::config::config_enum! {
    /// How the action sequence is searched for.
    pub enum PlannerKind {
        /// The cross-entropy method.
        Cem = "cem",
        /// Random shooting.
        Random = "random",
    }
}

/// What a planner needs of a model: one imagined step of many rows at once.
pub trait PlanningModel {
    /// Values per observation.
    fn obs_dim(&self) -> usize;

    /// A batch of `rows` imagined trajectories begins; row r is particle
    /// r mod `particles` of candidate r / `particles` (a learned ensemble
    /// assigns particles to members here).
    fn begin(&mut self, rows: usize, particles: usize, rng: &mut Rng);

    /// One step of every row of `step`: the next observations, the
    /// rewards and whether each next state is terminal.
    fn step(&mut self, step: ImaginedStep<'_>, rng: &mut Rng) -> Result<()>;
}

/// One imagined step of `rows` rows: what it starts from and where it
/// writes.
#[derive(Debug)]
pub struct ImaginedStep<'a> {
    /// The observations, `[rows, obs_dim]`.
    pub obs: &'a [f32],
    /// The actions in [−1, 1]ᴰ, `[rows, D]`.
    pub actions: &'a [f32],
    /// Out: the next observations, `[rows, obs_dim]`.
    pub next_obs: &'a mut [f32],
    /// Out: the reward of each row's step.
    pub rewards: &'a mut [f64],
    /// Out: whether each row's next state is terminal.
    pub terminal: &'a mut [bool],
}

/// The search's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlannerSettings {
    /// Random shooting or CEM.
    pub kind: PlannerKind,
    /// Steps H of each sequence.
    pub horizon: usize,
    /// Candidate sequences per iteration.
    pub population: usize,
    /// CEM rounds per action (random shooting: one).
    pub iterations: usize,
    /// CEM's fraction of the population kept as elites.
    pub elite_fraction: f64,
    /// CEM's α: the weight of the old mean and variance in each update.
    pub momentum: f64,
    /// Particles P rolled out per candidate.
    pub particles: usize,
    /// Components D per action.
    pub action_dim: usize,
}

/// CEM's initial variance per component: σ = (1 − (−1))/4.
const INITIAL_VARIANCE: f64 = 0.25;

/// The cross-entropy method over vectors in [−1, 1]ⁿ, maximising
/// `objective` (which scores a whole population at once: `[population, n]`
/// candidates into `[population]` scores, drawing from the generator it is
/// handed). Starts from `mean`, leaves the
/// final mean there; `scratch` keeps its buffers between calls.
pub fn cem_maximize(
    settings: &PlannerSettings,
    mean: &mut [f64],
    scratch: &mut CemScratch,
    rng: &mut Rng,
    mut objective: impl FnMut(&[f32], &mut [f64], &mut Rng) -> Result<()>,
) -> Result<()> {
    let n = mean.len();
    let population = settings.population.max(1);
    let elites =
        ((settings.elite_fraction * population as f64).round() as usize).clamp(1, population);
    let alpha = settings.momentum;
    scratch.variance.clear();
    scratch.variance.resize(n, INITIAL_VARIANCE);
    scratch.candidates.resize(population * n, 0.0);
    scratch.scores.resize(population, 0.0);
    for _ in 0..settings.iterations.max(1) {
        crate::interrupt::check()?;
        for candidate in scratch.candidates.chunks_exact_mut(n) {
            for ((c, &m), &v) in candidate.iter_mut().zip(mean.iter()).zip(&scratch.variance) {
                // Draw within 2σ and clip to the bounds. (PETS instead
                // shrinks σ so that μ ± 2σ fits inside them; a plan that
                // reaches a bound then cannot leave it, and the warm start
                // carries it from step to step.)
                *c = (m + v.sqrt() * truncated_normal(rng)).clamp(-1.0, 1.0) as f32;
            }
        }
        objective(&scratch.candidates, &mut scratch.scores, rng)?;
        best_indices(&scratch.scores, elites, &mut scratch.order);
        for (j, (m, v)) in mean.iter_mut().zip(scratch.variance.iter_mut()).enumerate() {
            let values = scratch.order[..elites]
                .iter()
                .map(|&i| f64::from(scratch.candidates[i * n + j]));
            let elite_mean = values.clone().sum::<f64>() / elites as f64;
            let elite_variance =
                values.map(|x| (x - elite_mean).powi(2)).sum::<f64>() / elites as f64;
            *m = alpha * *m + (1.0 - alpha) * elite_mean;
            *v = alpha * *v + (1.0 - alpha) * elite_variance;
        }
    }
    Ok(())
}

/// CEM's reused buffers.
#[derive(Debug, Clone, Default)]
pub struct CemScratch {
    variance: Vec<f64>,
    candidates: Vec<f32>,
    scores: Vec<f64>,
    order: Vec<usize>,
}

/// A standard normal draw within [−2, 2] (rejection, as PETS' truncated
/// normal).
fn truncated_normal(rng: &mut Rng) -> f64 {
    loop {
        let z = standard_normal(rng);
        if z.abs() <= 2.0 {
            return z;
        }
    }
}

/// The indices of the `k` highest scores, best first, into `order` (NaN
/// scores rank last; ties by index).
fn best_indices(scores: &[f64], k: usize, order: &mut Vec<usize>) {
    order.clear();
    order.extend(0..scores.len());
    let key = |i: usize| {
        if scores[i].is_nan() {
            f64::NEG_INFINITY
        } else {
            scores[i]
        }
    };
    order.sort_unstable_by(|&a, &b| key(b).total_cmp(&key(a)).then(a.cmp(&b)));
    order.truncate(k.max(1));
}

/// A receding-horizon planner with its warm start and buffers (a run
/// state keeps the settings and the warm start, not the buffers).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Planner {
    settings: PlannerSettings,
    /// The current plan μ, `[H, D]` (CEM's warm start).
    plan: Vec<f64>,
    #[serde(skip)]
    cem: CemScratch,
    // Rollout buffers, `rows = population × particles`.
    #[serde(skip)]
    obs: Vec<f32>,
    #[serde(skip)]
    next_obs: Vec<f32>,
    #[serde(skip)]
    actions: Vec<f32>,
    #[serde(skip)]
    rewards: Vec<f64>,
    #[serde(skip)]
    terminal: Vec<bool>,
    #[serde(skip)]
    alive: Vec<bool>,
    #[serde(skip)]
    returns: Vec<f64>,
    #[serde(skip)]
    uniform: Vec<f32>,
    #[serde(skip)]
    uniform_scores: Vec<f64>,
}

impl Planner {
    /// A planner with `settings` and no plan yet.
    pub fn new(settings: PlannerSettings) -> Planner {
        Planner {
            plan: vec![0.0; settings.horizon * settings.action_dim],
            settings,
            cem: CemScratch::default(),
            obs: Vec::new(),
            next_obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            terminal: Vec::new(),
            alive: Vec::new(),
            returns: Vec::new(),
            uniform: Vec::new(),
            uniform_scores: Vec::new(),
        }
    }

    /// Its settings.
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// The current plan μ (`[H, D]`), the next search's warm start.
    pub fn plan(&self) -> &[f64] {
        &self.plan
    }

    /// A new episode: forget the warm start.
    pub fn reset(&mut self) {
        self.plan.fill(0.0);
    }

    /// Searches from observation `obs` and writes the first action of the
    /// best sequence, in [−1, 1]ᴰ, into `action`; the plan shifts by one
    /// step for the next call.
    pub fn act(
        &mut self,
        model: &mut dyn PlanningModel,
        obs: &[f32],
        rng: &mut Rng,
        action: &mut [f32],
    ) -> Result<()> {
        let s = self.settings;
        let (h, d) = (s.horizon, s.action_dim);
        match s.kind {
            PlannerKind::Cem => {
                let mut plan = std::mem::take(&mut self.plan);
                let mut cem = std::mem::take(&mut self.cem);
                let result =
                    cem_maximize(&s, &mut plan, &mut cem, rng, |candidates, scores, rng| {
                        self.score(model, obs, candidates, rng, scores)
                    });
                self.plan = plan;
                self.cem = cem;
                result?;
            }
            PlannerKind::Random => {
                let mut uniform = std::mem::take(&mut self.uniform);
                let mut scores = std::mem::take(&mut self.uniform_scores);
                uniform.resize(s.population.max(1) * h * d, 0.0);
                scores.resize(s.population.max(1), 0.0);
                for u in uniform.iter_mut() {
                    *u = (2.0 * uniform01(rng) - 1.0) as f32;
                }
                let result = self.score(model, obs, &uniform, rng, &mut scores);
                best_indices(&scores, 1, &mut self.cem.order);
                let best = self.cem.order[0];
                let best = &uniform[best * h * d..(best + 1) * h * d];
                for (p, &u) in self.plan.iter_mut().zip(best) {
                    *p = f64::from(u);
                }
                self.uniform = uniform;
                self.uniform_scores = scores;
                result?;
            }
        }
        for (a, &p) in action.iter_mut().zip(&self.plan[..d]) {
            *a = p as f32;
        }
        // Shift the plan: step k + 1 becomes step k; the new last step is 0.
        self.plan.copy_within(d.., 0);
        let tail = self.plan.len() - d;
        self.plan[tail..].fill(0.0);
        Ok(())
    }

    /// The mean return over particles of each candidate (`[population, H·D]`)
    /// from `obs`, into `scores` (NaN for a candidate whose rollout was not
    /// finite).
    fn score(
        &mut self,
        model: &mut dyn PlanningModel,
        obs: &[f32],
        candidates: &[f32],
        rng: &mut Rng,
        scores: &mut [f64],
    ) -> Result<()> {
        let s = self.settings;
        let (h, d, p) = (s.horizon, s.action_dim, s.particles.max(1));
        let population = scores.len();
        let rows = population * p;
        let o = model.obs_dim();
        self.obs.clear();
        for _ in 0..rows {
            self.obs.extend_from_slice(obs);
        }
        self.next_obs.resize(rows * o, 0.0);
        self.actions.resize(rows * d, 0.0);
        self.rewards.resize(rows, 0.0);
        self.terminal.resize(rows, false);
        self.alive.clear();
        self.alive.resize(rows, true);
        self.returns.clear();
        self.returns.resize(rows, 0.0);
        model.begin(rows, p, rng);
        for step in 0..h {
            for (r, action) in self.actions.chunks_exact_mut(d).enumerate() {
                let c = r / p;
                action.copy_from_slice(&candidates[(c * h + step) * d..(c * h + step + 1) * d]);
            }
            let step = ImaginedStep {
                obs: &self.obs,
                actions: &self.actions,
                next_obs: &mut self.next_obs,
                rewards: &mut self.rewards,
                terminal: &mut self.terminal,
            };
            model.step(step, rng)?;
            for r in 0..rows {
                if self.alive[r] {
                    self.returns[r] += self.rewards[r];
                    self.alive[r] = !self.terminal[r];
                }
            }
            std::mem::swap(&mut self.obs, &mut self.next_obs);
        }
        for (c, score) in scores.iter_mut().enumerate() {
            let sum: f64 = self.returns[c * p..(c + 1) * p].iter().sum();
            *score = if sum.is_finite() {
                sum / p as f64
            } else {
                f64::NAN
            };
        }
        Ok(())
    }
}
