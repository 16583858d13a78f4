//! Evaluation during training (SB3's `EvalCallback`): every `eval_every`
//! env steps the greedy policy plays `eval_episodes` episodes on an env
//! of its own, seeded apart from the training envs; each evaluation is a
//! row of `eval.csv`, and the best one's policy is kept in
//! `best.safetensors` (written atomically, as checkpoints are).

use super::RunError;
use crate::run_dir::{self, LossLog};
use crate::stats::{self, Summary};
use drl_rl::Agent;
use drl_rl::{evaluate_on, EVAL_MAX_STEPS};
use std::path::{Path, PathBuf};

/// The seeds of evaluation episodes start this far from the run's seed.
const EVAL_SEED_OFFSET: u64 = 1_000_003;

/// Evaluations of one run.
pub struct Evaluator {
    every: u64,
    episodes: usize,
    seed: u64,
    env: Box<dyn crate::envs::Env>,
    log: LossLog,
    best_path: PathBuf,
    best: Option<f64>,
    /// `(global_step, mean return)` of every evaluation, for the plot.
    pub points: Vec<(u64, f64)>,
}

/// One evaluation's figures.
pub struct Figures {
    /// Each episode's return.
    pub returns: Vec<f64>,
    /// Their mean and spread.
    pub summary: Summary,
    /// Mean length of the episodes.
    pub mean_length: f64,
    /// Whether it is the best so far (its policy was kept).
    pub best: bool,
}

impl Evaluator {
    /// Evaluations every `every` env steps of `episodes` episodes for the
    /// run in `dir` seeded `seed`, continuing `eval.csv` after `start` on a
    /// resume.
    pub fn new(
        agent: &dyn Agent,
        dir: &Path,
        (every, episodes, seed): (u64, usize, u64),
        start: Option<u64>,
    ) -> Result<Evaluator, RunError> {
        let path = dir.join(run_dir::EVAL);
        let (log, points) = match start {
            Some(step) => {
                run_dir::repair_torn_tail(&path)?;
                run_dir::truncate_after(&path, step)?;
                let points = if path.exists() {
                    let (_, rows) = run_dir::read_table(&path)?;
                    rows.iter()
                        .filter_map(|r| Some((r.first()?.parse().ok()?, r.get(1)?.parse().ok()?)))
                        .collect()
                } else {
                    Vec::new()
                };
                (LossLog::append(&path)?, points)
            }
            None => (LossLog::create(&path)?, Vec::new()),
        };
        Ok(Evaluator {
            every,
            episodes,
            seed: seed.wrapping_add(EVAL_SEED_OFFSET),
            env: agent.make_env()?,
            log,
            best_path: dir.join(run_dir::BEST),
            best: points.iter().map(|p| p.1).reduce(f64::max),
            points,
        })
    }

    /// The next env step at which to evaluate after `step`.
    pub fn next_after(&self, step: u64) -> u64 {
        (step / self.every + 1) * self.every
    }

    /// Whether an evaluation falls at `step`.
    pub fn due(&self, step: u64) -> bool {
        step > 0 && step.is_multiple_of(self.every)
    }

    /// Evaluates the agent now, logs it and keeps its policy if it is the
    /// best so far.
    pub fn evaluate(&mut self, agent: &mut dyn Agent) -> Result<Figures, RunError> {
        let step = agent.global_step();
        // Each evaluation its own seed, the same after a resume.
        let seed = self.seed.wrapping_add(step / self.every);
        let results = evaluate_on(
            agent,
            self.env.as_mut(),
            self.episodes,
            seed,
            EVAL_MAX_STEPS,
        )
        .map_err(|e| RunError::failed(format!("evaluation at step {step} failed: {e}")))?;
        let returns: Vec<f64> = results.iter().map(|r| r.0).collect();
        let lengths: Vec<f64> = results.iter().map(|r| r.1 as f64).collect();
        let summary = Summary::of(&returns);
        let mean_length = stats::mean(&lengths);
        self.log.push(
            step,
            &[
                ("mean_return", summary.mean),
                ("std_return", summary.std),
                ("mean_length", mean_length),
            ],
        )?;
        self.log.flush()?;
        self.points.push((step, summary.mean));
        let best = self.best.is_none_or(|b| summary.mean > b);
        if best {
            agent
                .save_policy(&self.best_path)
                .map_err(|e| RunError::failed(format!("cannot save the best policy: {e}")))?;
            self.best = Some(summary.mean);
        }
        Ok(Figures {
            returns,
            summary,
            mean_length,
            best,
        })
    }
}
