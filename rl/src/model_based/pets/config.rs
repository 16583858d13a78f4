//! PETS's hyperparameters, their ranges, and the bound on one search's
//! work.

use crate::config::config_struct;
use crate::error::Result;
use crate::model_based::imagination::Propagation;
use crate::model_based::planner::PlannerKind;

crate::config::config_enum! {
    /// Where an imagined step's reward comes from.
    pub enum RewardModel {
        /// The env's known rule where [`drl_envs::task::task_rules`] has one, else learned.
        Auto = "auto",
        /// Always learned by the ensemble (an extra target column).
        Learned = "learned",
    }
}

config_struct! {
    /// Hyperparameters of PETS (defaults: the Pendulum-v1 run of
    /// docs/benchmarks.md; Chua et al.'s names where they have one).
    pub struct PetsConfig {
        /// The search: "cem" (the cross-entropy method) or "random" (random shooting).
        planner: PlannerKind = PlannerKind::Cem,
        /// Steps H of each planned action sequence.
        horizon: usize = 25 => count(crate::config::MAX_ITEMS),
        /// Candidate sequences per search iteration.
        population: usize = 100 => count(crate::config::MAX_ITEMS),
        /// CEM iterations per action (random shooting uses one).
        cem_iterations: usize = 5 => count(crate::config::MAX_REPEATS),
        /// CEM's fraction of the population kept as elites.
        elite_fraction: f64 = 0.1 => fraction,
        /// CEM's α: the weight of the old mean and variance in each update.
        cem_momentum: f64 = 0.1 => unit_interval,
        /// Trajectories sampled per candidate.
        particles: usize = 5 => count(crate::config::MAX_ITEMS),
        /// Trajectory sampling: "tsinf" (one member per particle) or "ts1" (a fresh member per step).
        propagation: Propagation = Propagation::TsInf,
        /// Members of the dynamics ensemble (1: a single network).
        ensemble_size: usize = 5 => count(crate::config::MAX_ITEMS),
        /// Gaussian members trained on the NLL (true) or point predictions on the MSE (false).
        probabilistic: bool = true,
        /// Hidden widths of each member (ReLU).
        net_arch: Vec<usize> = vec![64, 64] => positive,
        /// Adam's step size for the model.
        learning_rate: f64 = 1e-3 => positive,
        /// Adam's L2 weight decay on the model.
        weight_decay: f64 = 5e-5 => non_negative,
        /// Passes over each member's bootstrap per refit.
        model_epochs: usize = 20 => count(crate::config::MAX_REPEATS),
        /// Rows per member per model gradient step.
        model_batch_size: usize = 64 => count(crate::config::MAX_ITEMS),
        /// Fraction of the data held out for the validation loss.
        validation_fraction: f64 = 0.1 => unit_interval,
        /// Env steps of uniform random actions before the first model.
        learning_starts: u64 = 200 => positive,
        /// Env steps between refits of the model.
        train_freq: u64 = 200 => positive,
        /// Transitions kept (the oldest are forgotten).
        buffer_size: usize = 100_000 => positive,
        /// The imagined reward: "auto" (the env's rule where known) or "learned".
        reward_model: RewardModel = RewardModel::Auto,
        /// Steps ahead of the open-loop prediction error `model_rmse_kstep`.
        error_horizon: usize = 25 => count(crate::config::MAX_ITEMS),
    }
    also search_is_bounded;
}

/// The most imagined trajectories one search step rolls out at once
/// (population × particles rows of one batched prediction).
const MAX_IMAGINED_ROWS: u64 = 1 << 20;

/// The most imagined env steps one action may cost (population × particles
/// × horizon × CEM iterations; the defaults cost 62,500, about 25 ms).
const MAX_IMAGINED_STEPS_PER_ACTION: u64 = 1_000_000_000;

impl PetsConfig {
    fn search_is_bounded(&self) -> Result<()> {
        let rows = (self.population as u64).saturating_mul(self.particles as u64);
        if rows > MAX_IMAGINED_ROWS {
            return Err(crate::config::out_of_range(
                "population",
                format!(
                    "population × particles = {rows} imagined trajectories at once, more than {MAX_IMAGINED_ROWS}"
                ),
            ));
        }
        let rounds = match self.planner {
            PlannerKind::Cem => self.cem_iterations as u64,
            PlannerKind::Random => 1,
        };
        let steps = rows
            .saturating_mul(self.horizon as u64)
            .saturating_mul(rounds);
        if steps > MAX_IMAGINED_STEPS_PER_ACTION {
            return Err(crate::config::out_of_range(
                "horizon",
                format!(
                    "population × particles × horizon × cem_iterations = {steps} imagined steps per action, more than {MAX_IMAGINED_STEPS_PER_ACTION}"
                ),
            ));
        }
        Ok(())
    }
}
