//! What a [`crate::run::Run`] tells the code around it, and how that code
//! stops it: SB3's `BaseCallback` events, with its two stopping rules
//! ([`StopOnRewardThreshold`], [`StopOnNoModelImprovement`]).
//!
//! Every event method has a default that does nothing, so a callback
//! writes only the events it needs. The ones that happen while training
//! return a [`Control`]: [`Control::Stop`] ends the run after the current
//! vector step, with a final checkpoint of a consistent state, as a stop
//! request does. An `Err` fails the run (its last checkpoint is kept).
//!
//! ```
//! use drl::run::{Callback, Control, Evaluation, Result};
//!
//! /// Stops once an evaluation's mean return reaches 475.
//! struct Solved;
//!
//! impl Callback for Solved {
//!     fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
//!         Ok(if evaluation.mean_return >= 475.0 {
//!             Control::Stop(format!("solved at step {}", evaluation.global_step))
//!         } else {
//!             Control::Continue
//!         })
//!     }
//! }
//! ```

use super::Result;
use drl_rl::Agent;
use std::path::Path;

/// Whether the run goes on after an event.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Control {
    /// Keep training.
    Continue,
    /// Stop after this vector step (checkpointed), saying why.
    Stop(String),
}

/// The run as it starts (or resumes).
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    /// The run directory.
    pub dir: &'a Path,
    /// The algorithm's name.
    pub algo: &'a str,
    /// The env id.
    pub env: &'a str,
    /// The seed.
    pub seed: u64,
    /// The env step it starts from (0, or a resumed checkpoint's).
    pub start_step: u64,
    /// The env step it trains to.
    pub steps: u64,
    /// The episodes of the run before this session (a resumed run's
    /// `metrics.csv`), oldest first.
    pub history: &'a [crate::run_dir::EpisodeRow],
    /// The evaluations before this session, `(global_step, mean return)`.
    pub evaluations: &'a [(u64, f64)],
}

/// One finished training episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode<'a> {
    /// Env steps so far (over all envs) when it ended.
    pub global_step: u64,
    /// Its number in the run, from 1.
    pub episode: u64,
    /// Its return (the env's own rewards, never normalised).
    pub episode_return: f64,
    /// Its length in env steps.
    pub length: u64,
    /// Seconds of training so far, across resumed sessions.
    pub wall_time_s: f64,
    /// On a multi-agent env, each agent's return (else empty).
    pub agent_returns: &'a [f64],
}

/// One evaluation of the greedy policy during training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation<'a> {
    /// Env steps of training so far.
    pub global_step: u64,
    /// Mean return over its episodes.
    pub mean_return: f64,
    /// Standard deviation of the returns (population).
    pub std_return: f64,
    /// Mean episode length.
    pub mean_length: f64,
    /// Each episode's return.
    pub returns: &'a [f64],
    /// Whether it is the best so far (its policy is now `best.safetensors`).
    pub best: bool,
}

/// Why a run stopped before its last step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StopReason {
    /// A [`crate::run::StopRequest`] (Ctrl-C, another thread) asked it to.
    Requested,
    /// A callback returned [`Control::Stop`] with this reason.
    Callback(String),
    /// The algorithm's own budget is spent (an episode count), as it says.
    Budget(String),
}

/// How a training session ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Env steps reached.
    pub global_step: u64,
    /// The step the run was asked to reach.
    pub steps: u64,
    /// Episodes finished over the whole run.
    pub episodes: u64,
    /// Mean return of the last [`crate::run::RECENT`] episodes, if any ended.
    pub recent_mean: Option<f64>,
    /// Episodes in that mean.
    pub recent_count: usize,
    /// Why it stopped early, if it did.
    pub stopped: Option<StopReason>,
}

/// Events of a run, for logging, progress and stopping rules. Every method
/// defaults to doing nothing.
pub trait Callback {
    /// Training starts (or resumes); nothing has been stepped yet.
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        let _ = info;
        Ok(())
    }

    /// A vector step ended, `global_step` env steps in.
    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        let _ = global_step;
        Ok(Control::Continue)
    }

    /// A training episode ended.
    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        let _ = episode;
        Ok(Control::Continue)
    }

    /// The averaged metrics of the updates since the last report (a report
    /// each time the run passes a multiple of
    /// [`drl_rl::REPORT_EVERY`] env steps, and at each
    /// checkpoint; for an on-policy learner with longer rollouts one per
    /// rollout, SB3's `on_rollout_end`).
    fn on_update(&mut self, global_step: u64, metrics: &[(&str, f64)]) -> Result<Control> {
        let _ = (global_step, metrics);
        Ok(Control::Continue)
    }

    /// An evaluation during training ended.
    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        let _ = evaluation;
        Ok(Control::Continue)
    }

    /// A checkpoint of `agent` was written to `path` (atomically).
    fn on_checkpoint(&mut self, agent: &dyn Agent, path: &Path) -> Result<()> {
        let _ = (agent, path);
        Ok(())
    }

    /// A line worth showing a person: a note on the run's files, an
    /// evaluation's figures, a video written.
    fn on_message(&mut self, line: &str) {
        let _ = line;
    }

    /// Training ended (all steps, a stop, or a failure: `outcome` is `None`
    /// when the session failed), after the final checkpoint.
    fn on_training_end(&mut self, agent: &dyn Agent, outcome: Option<&Outcome>) -> Result<()> {
        let _ = (agent, outcome);
        Ok(())
    }
}

/// Stops the run once an evaluation's mean return reaches a threshold
/// (SB3's `StopTrainingOnRewardThreshold`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopOnRewardThreshold {
    /// The mean evaluation return that ends the run.
    pub threshold: f64,
}

impl Callback for StopOnRewardThreshold {
    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        Ok(if evaluation.mean_return >= self.threshold {
            Control::Stop(format!(
                "the evaluation at step {} reached the reward threshold ({:.2} ≥ {})",
                evaluation.global_step, evaluation.mean_return, self.threshold
            ))
        } else {
            Control::Continue
        })
    }
}

/// Stops the run when more than `max_no_improvement` evaluations in a row
/// have not beaten the best one, counting only after the first
/// `min_evaluations` (SB3's `StopTrainingOnNoModelImprovement`, whose
/// `max_no_improvement_evals` and `min_evals` these are).
#[derive(Debug, Clone, PartialEq)]
pub struct StopOnNoModelImprovement {
    /// Evaluations in a row without a new best that are tolerated.
    pub max_no_improvement: u32,
    /// Evaluations before the count starts.
    pub min_evaluations: u32,
    seen: u32,
    without: u32,
    best: Option<f64>,
}

impl StopOnNoModelImprovement {
    /// Stops at the first evaluation past `max_no_improvement` in a row
    /// without a new best, once `min_evaluations` have been made.
    pub fn new(max_no_improvement: u32, min_evaluations: u32) -> StopOnNoModelImprovement {
        StopOnNoModelImprovement {
            max_no_improvement,
            min_evaluations,
            seen: 0,
            without: 0,
            best: None,
        }
    }
}

impl Callback for StopOnNoModelImprovement {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        // A resumed run's earlier evaluations count, so the rule reads the
        // same whether or not the run was interrupted.
        for &(_, mean) in info.evaluations {
            self.observe(mean);
        }
        Ok(())
    }

    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        self.observe(evaluation.mean_return);
        Ok(
            if self.seen > self.min_evaluations && self.without > self.max_no_improvement {
                Control::Stop(format!(
                    "{} evaluations in a row without a better mean return than {:.2}",
                    self.without,
                    self.best.unwrap_or(f64::NAN)
                ))
            } else {
                Control::Continue
            },
        )
    }
}

impl StopOnNoModelImprovement {
    fn observe(&mut self, mean: f64) {
        self.seen += 1;
        let improved = self.best.is_none_or(|b| mean > b);
        if self.seen > self.min_evaluations {
            self.without = if improved { 0 } else { self.without + 1 };
        }
        if improved {
            self.best = Some(mean);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn evaluation(step: u64, mean: f64) -> Evaluation<'static> {
        Evaluation {
            global_step: step,
            mean_return: mean,
            std_return: 0.0,
            mean_length: 1.0,
            returns: &[],
            best: false,
        }
    }

    #[test]
    fn the_reward_threshold_stops_at_the_first_evaluation_that_reaches_it() {
        let mut rule = StopOnRewardThreshold { threshold: 10.0 };
        let e = |m| rule.clone().on_evaluation(&evaluation(5, m)).unwrap();
        assert_eq!(e(9.99), Control::Continue);
        assert!(matches!(e(10.0), Control::Stop(_)));
        assert!(matches!(
            rule.on_evaluation(&evaluation(5, 11.0)).unwrap(),
            Control::Stop(_)
        ));
    }

    #[test]
    fn no_improvement_counts_only_after_the_first_evaluations_as_sb3_does() {
        let stops = |max, min, means: &[f64]| -> Vec<bool> {
            let mut rule = StopOnNoModelImprovement::new(max, min);
            means
                .iter()
                .map(|&m| {
                    matches!(
                        rule.on_evaluation(&evaluation(0, m)).unwrap(),
                        Control::Stop(_)
                    )
                })
                .collect()
        };
        // SB3 with max 2 and min 1: the first evaluation only sets the
        // best; the stop comes at the third one after it without a new best.
        assert_eq!(
            stops(2, 1, &[5.0, 4.0, 3.0, 2.0]),
            [false, false, false, true]
        );
        // A new best resets the count.
        assert_eq!(
            stops(2, 0, &[1.0, 0.5, 2.0, 1.5, 1.0, 0.9]),
            [false, false, false, false, false, true]
        );
        // Equal is not better.
        assert_eq!(stops(0, 0, &[1.0, 1.0]), [false, true]);
    }
}
