//! PETS (Chua, Calandra, McAllister & Levine 2018, "Deep Reinforcement
//! Learning in a Handful of Trials using Probabilistic Dynamics Models"):
//! model-predictive control on a learned ensemble, on the shared loop.
//!
//! 1. For the first `learning_starts` env steps, act uniformly at random.
//! 2. Every `train_freq` env steps from then on, fit the dynamics ensemble
//!    ([`crate::model_based::ensemble`]) on every transition so far:
//!    inputs (s, a), targets Δs = s′ − s (and r, where the reward is
//!    learned), `model_epochs` passes over each member's bootstrap.
//! 3. Act by planning ([`crate::model_based::planner`]): CEM (or random
//!    shooting) over H-step action sequences, each scored by `particles`
//!    trajectories sampled through the ensemble
//!    ([`crate::model_based::imagination`]: TS1 or TS∞), rewarded by the
//!    task's known rule ([`drl_envs::task`]) where there is one; the first
//!    action is taken and the search repeats at the next step.
//!
//! **What "greedy" means for a planner.** PETS adds no exploration noise:
//! a training action and a greedy (evaluation) action are both the first
//! action of the same search on the same model — only the search's own
//! sampling is random. The greedy action runs that search on a planner of
//! its own (its own warm-start plan, reset at each evaluation episode as
//! the training plan is at each training episode, and its own generator),
//! so that evaluating does not disturb training. Given the same model,
//! observation, plan and generator, both choose the same action (a test
//! pins this). A greedy return differs from a training return only by the
//! episode's start state, the model at the time, and the search's draws.
//!
//! Before each refit, the current model is scored on the transitions it
//! has not been trained on yet (those since the last fit): the RMSE of its
//! one-step prediction of s′ (`model_rmse_1step`) and of its open-loop
//! prediction `error_horizon` steps ahead along the actions actually taken
//! (`model_rmse_kstep`), in observation units — how model accuracy moves
//! return is what the architecture study in docs/benchmarks.md reads off
//! them.
//!
//! Chua et al.'s four architectures are settings: D (`ensemble_size = 1`,
//! `probabilistic = false`, `particles = 1`), P (one probabilistic net), DE
//! (a deterministic ensemble) and PE (the default: 5 probabilistic
//! members, TS∞). The defaults are smaller than the paper's (200-wide
//! nets, 500 × 20 particles × horizon 30) so that one action costs a few
//! tens of milliseconds on two cores; the planning-cost table in
//! docs/benchmarks.md has the figures. The horizon is 25: at 15 the search
//! cannot see a swing-up from a start hanging down, and holds the pendulum
//! part-way up at full torque instead (about −7.5 a step).

mod config;
mod data;

pub use config::{PetsConfig, RewardModel};

use super::ensemble::{DynamicsEnsemble, EnsembleSpec, FitSettings};
use super::imagination::{ActionCoding, Imagination, ImaginationBuffers};
use super::planner::{Planner, PlannerKind, PlannerSettings};
use crate::agent::PolicyAction;
use crate::buffers::{Batch, Replay, Transition};
use crate::config::named_config;
use crate::error::Result;
use crate::learner::{crossed, ActionBatch, Context, Learner, Metrics, PolicyQuery, StepBatch};
use crate::persist::Persist;
use crate::trainer::{EnvSource, Trainer};
use drl_envs::task::TaskRules;
use drl_nn::init::{uniform01, Rng};
use drl_nn::Activation;

/// PETS on the shared loop: build one with [`Pets::new`].
pub type Pets = Trainer<PetsLearner>;

/// Model-predictive control on a learned dynamics ensemble.
pub struct PetsLearner {
    config: PetsConfig,
    coding: ActionCoding,
    obs_dim: usize,
    rules: Option<TaskRules>,
    ensemble: DynamicsEnsemble,
    replay: Replay,
    planner: Planner,
    eval_planner: Planner,
    buffers: ImaginationBuffers,
    rng: Rng,
    eval_rng: Rng,
    /// Model fits so far (0: act at random).
    fits: u64,
    /// The last actions, in [−1, 1]ᴰ.
    chosen: Vec<f32>,
    features: Vec<f32>,
    batch: Batch,
}

impl Pets {
    /// PETS on `env`, with the task's rules from the registry where
    /// `reward_model` is `auto` and [`drl_envs::task::task_rules`] knows
    /// the env's id.
    pub fn new(config: PetsConfig, env: EnvSource, seed: u64) -> Result<Pets> {
        let rules = match config.reward_model {
            RewardModel::Auto => drl_envs::task::task_rules(env.id()),
            RewardModel::Learned => None,
        };
        Self::with_rules(config, env, rules, seed)
    }

    /// PETS on `env` with the reward and termination rules `rules` (a
    /// user's env whose reward is known), or a learned reward for `None`.
    pub fn with_rules(
        config: PetsConfig,
        env: EnvSource,
        rules: Option<TaskRules>,
        seed: u64,
    ) -> Result<Pets> {
        crate::config::AlgoConfig::validate(&config)?;
        let (obs_space, action_space) = env.spaces()?;
        let obs_dim = obs_space.flat_dim();
        let coding = ActionCoding::of("pets", env.id(), &action_space)?;
        let features = coding.feature_dim();
        let row = 2 * obs_dim + features + 4;
        let bytes = crate::memory::floats(&[config.buffer_size, row]);
        crate::memory::check("replay buffer", "buffer_size", bytes)?;
        let mut rng = drl_nn::init::rng(seed);
        let ensemble = DynamicsEnsemble::new(
            EnsembleSpec {
                members: config.ensemble_size,
                inputs: obs_dim + features,
                targets: obs_dim + usize::from(rules.is_none()),
                hidden: config.net_arch.clone(),
                activation: Activation::Relu,
                probabilistic: config.probabilistic,
                learning_rate: config.learning_rate,
                weight_decay: config.weight_decay,
            },
            &mut rng,
        )?;
        let settings = PlannerSettings {
            kind: config.planner,
            horizon: config.horizon,
            population: config.population,
            iterations: match config.planner {
                PlannerKind::Cem => config.cem_iterations,
                PlannerKind::Random => 1,
            },
            elite_fraction: config.elite_fraction,
            momentum: config.cem_momentum,
            particles: config.particles,
            action_dim: coding.unit_dim(),
        };
        let learner = PetsLearner {
            replay: Replay::new(config.buffer_size, obs_dim, features, None),
            planner: Planner::new(settings),
            eval_planner: Planner::new(settings),
            buffers: ImaginationBuffers::default(),
            rng: drl_nn::init::rng(seed ^ 0x9e75_0a11),
            eval_rng: drl_nn::init::rng(seed ^ 0x9e75_e7a1),
            fits: 0,
            chosen: Vec::new(),
            features: vec![0.0; features],
            batch: Batch::default(),
            config,
            coding,
            obs_dim,
            rules,
            ensemble,
        };
        Trainer::with_learner(learner, env, seed)
    }
}

impl PetsLearner {
    /// The dynamics ensemble, for inspection.
    pub fn ensemble(&self) -> &DynamicsEnsemble {
        &self.ensemble
    }

    /// Plans from `obs` with the training planner (`eval = false`) or the
    /// evaluation one, into `unit` (`[D]`, in [−1, 1]).
    fn plan(&mut self, obs: &[f32], eval: bool, unit: &mut [f32]) -> Result<()> {
        let mut model = Imagination {
            ensemble: &mut self.ensemble,
            rules: self.rules,
            coding: &self.coding,
            propagation: self.config.propagation,
            obs_dim: self.obs_dim,
            buffers: &mut self.buffers,
        };
        if eval {
            self.eval_planner
                .act(&mut model, obs, &mut self.eval_rng, unit)
        } else {
            self.planner.act(&mut model, obs, &mut self.rng, unit)
        }
    }
}

impl Learner for PetsLearner {
    named_config!("pets", config);

    fn act(&mut self, obs: &[f32], ctx: &Context, actions: &mut ActionBatch) -> Result<()> {
        let d = self.coding.unit_dim();
        let n = obs.len() / self.obs_dim.max(1);
        self.chosen.resize(n * d, 0.0);
        let mut chosen = std::mem::take(&mut self.chosen);
        let result = obs
            .chunks_exact(self.obs_dim)
            .zip(chosen.chunks_exact_mut(d))
            .try_for_each(|(row, unit)| {
                if self.fits == 0 || ctx.global_step < self.config.learning_starts {
                    for u in unit.iter_mut() {
                        *u = (2.0 * uniform01(&mut self.rng) - 1.0) as f32;
                    }
                    Ok(())
                } else {
                    self.plan(row, false, unit)
                }
            });
        self.chosen = chosen;
        result?;
        write_env_actions(&self.coding, &self.chosen, actions);
        Ok(())
    }

    fn observe(&mut self, step: &StepBatch<'_>, _ctx: &Context) -> Result<()> {
        let (o, d) = (self.obs_dim, self.coding.unit_dim());
        for e in 0..step.num_envs() {
            self.coding
                .features(&self.chosen[e * d..(e + 1) * d], &mut self.features);
            self.replay.push(Transition {
                obs: &step.obs[e * o..(e + 1) * o],
                action: &self.features,
                reward: step.rewards[e] as f32,
                next_obs: &step.real_next_obs[e * o..(e + 1) * o],
                terminated: step.terminated[e],
                truncated: step.truncated[e],
                discount: 1.0,
                next_mask: None,
            });
            if step.done(e) {
                self.planner.reset();
            }
        }
        Ok(())
    }

    fn update(&mut self, ctx: &Context, metrics: &mut Metrics) -> Result<()> {
        let c = &self.config;
        let before = ctx.global_step.saturating_sub(1);
        if ctx.global_step < c.learning_starts || !crossed(before, ctx.global_step, c.train_freq) {
            return Ok(());
        }
        // Scored before the refit, on transitions the model has not seen.
        let errors = if self.fits > 0 {
            Some(self.prediction_errors(c.train_freq as usize, c.error_horizon)?)
        } else {
            None
        };
        let settings = FitSettings {
            epochs: self.config.model_epochs,
            batch_size: self.config.model_batch_size,
            validation_fraction: self.config.validation_fraction,
        };
        let (inputs, targets) = self.dataset();
        let report = self
            .ensemble
            .fit(&inputs, &targets, &settings, &mut self.rng)
            .map_err(|e| match e {
                crate::RlError::NonFinite { what, .. } => crate::RlError::NonFinite {
                    what,
                    step: ctx.global_step,
                },
                other => other,
            })?;
        self.fits += 1;
        metrics.push("model_loss", report.train_loss);
        if report.validation_mse.is_finite() {
            metrics.push("model_val_mse", report.validation_mse);
        }
        if let Some((one, k)) = errors {
            for (name, value) in [("model_rmse_1step", one), ("model_rmse_kstep", k)] {
                if value.is_finite() {
                    metrics.push(name, value);
                }
            }
        }
        Ok(())
    }

    /// The evaluation planner's action: the same search without
    /// exploration, warm-started per episode ([`Learner::predict`]'s
    /// greedy action for a planner).
    fn predict(&mut self, query: &PolicyQuery<'_>, _rng: &mut Rng) -> Result<Vec<PolicyAction>> {
        let (obs, episode_start) = query.single("pets", self.obs_dim, false)?;
        if episode_start {
            self.eval_planner.reset();
        }
        let mut unit = vec![0.0; self.coding.unit_dim()];
        self.plan(obs, true, &mut unit)?;
        let mut batch = ActionBatch::default();
        write_env_actions(&self.coding, &unit, &mut batch);
        Ok(vec![match self.coding {
            ActionCoding::Discrete(_) => PolicyAction::Discrete(batch.discrete[0]),
            ActionCoding::Box(_) => PolicyAction::Continuous(batch.continuous),
        }])
    }

    /// The ensemble and its standardizers; the generators, the fit count,
    /// the last actions, both planners' warm starts; the replay buffer.
    fn persist(&mut self) -> Persist<'_> {
        let (store, optimizer, norm) = self.ensemble.parts_mut();
        Persist::new()
            .network("model.", store, Some(optimizer))
            .network("normalizer.", norm, None)
            .states([
                &mut self.rng,
                &mut self.eval_rng,
                &mut self.fits,
                &mut self.chosen,
                &mut self.planner,
                &mut self.eval_planner,
            ])
            .replay(&mut self.replay)
    }

    fn loaded(&mut self, _ctx: &Context) -> Result<()> {
        self.ensemble.parameters_changed()
    }
}

/// The env's actions of the planner's `[N, D]` actions in [−1, 1].
fn write_env_actions(coding: &ActionCoding, unit: &[f32], actions: &mut ActionBatch) {
    let d = coding.unit_dim();
    match coding {
        ActionCoding::Discrete(n) => {
            actions.discrete.clear();
            actions
                .discrete
                .extend(unit.iter().map(|&u| ActionCoding::bin(*n, u)));
        }
        ActionCoding::Box(b) => {
            actions.continuous.resize(unit.len(), 0.0);
            for (u, out) in unit
                .chunks_exact(d)
                .zip(actions.continuous.chunks_exact_mut(d))
            {
                b.to_env(u, out);
            }
        }
    }
}

#[cfg(test)]
mod tests;
