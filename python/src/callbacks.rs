//! The [`drl::run::Callback`]s a model's `learn` adds to its run.
//!
//! * [`Recorder`], always: the step count, the last update's metrics, the
//!   last 100 episodes and evaluation, which `model.num_timesteps` and
//!   `model.logger` read while the run goes on. Pure Rust: no GIL.
//! * [`Bridge`], only when `learn` is given a Python callback: SB3's
//!   callback events, one GIL acquisition and one Python call per vector
//!   step (and per update, evaluation and checkpoint).
//! * [`Progress`], only for `verbose >= 1` or `progress_bar=True`: the
//!   progress and summary lines and the bar, printed through Python (so
//!   that notebooks show them), the GIL taken only to print.

use drl::rl::Agent;
use drl::run::{
    Callback, Control, Episode, Evaluation, Outcome, Result, RunError, RunInfo, StopReason,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::collections::VecDeque;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

/// Episodes `model.logger`'s `rollout/ep_rew_mean` averages (SB3's
/// `ep_info_buffer`).
pub const EPISODE_WINDOW: usize = 100;

/// One finished training episode, as SB3's `Monitor` reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeInfo {
    /// The return.
    pub r: f64,
    /// The length in env steps.
    pub l: u64,
    /// Seconds of training when it ended.
    pub t: f64,
}

/// The last evaluation during training.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluationInfo {
    /// Env steps when it was made.
    pub step: u64,
    /// Mean return.
    pub mean: f64,
    /// Mean episode length.
    pub mean_length: f64,
}

/// What the [`Recorder`] keeps besides the step count.
#[derive(Debug, Default)]
pub struct Recorded {
    /// The last update's metrics, under their TensorBoard (SB3) tags.
    pub metrics: Vec<(String, f64)>,
    /// The last [`EPISODE_WINDOW`] episodes, oldest first.
    pub episodes: VecDeque<EpisodeInfo>,
    /// Episodes finished in the model's runs so far.
    pub total_episodes: u64,
    /// The last evaluation, if any.
    pub evaluation: Option<EvaluationInfo>,
    /// When the current (or last) `learn` began, and at which step.
    pub session: Option<(Instant, u64)>,
    /// When it ended.
    pub ended: Option<Instant>,
}

/// A model's record, shared by the model and its runs' [`Recorder`]s.
#[derive(Debug, Default)]
pub struct Record {
    /// Env steps so far (`model.num_timesteps`).
    pub num_timesteps: AtomicU64,
    recorded: Mutex<Recorded>,
}

impl Record {
    /// The record, locked.
    pub fn lock(&self) -> std::sync::MutexGuard<'_, Recorded> {
        // Only plain data under the lock: a panic elsewhere leaves it whole.
        self.recorded.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Keeps a [`Record`] of the run up to date.
pub struct Recorder(pub Arc<Record>);

impl Callback for Recorder {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        self.0
            .num_timesteps
            .store(info.start_step, Ordering::Relaxed);
        let mut r = self.0.lock();
        r.session = Some((Instant::now(), info.start_step));
        r.ended = None;
        Ok(())
    }

    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        self.0.num_timesteps.store(global_step, Ordering::Relaxed);
        Ok(Control::Continue)
    }

    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        let mut r = self.0.lock();
        if r.episodes.len() == EPISODE_WINDOW {
            r.episodes.pop_front();
        }
        r.episodes.push_back(EpisodeInfo {
            r: episode.episode_return,
            l: episode.length,
            t: episode.wall_time_s,
        });
        r.total_episodes += 1;
        Ok(Control::Continue)
    }

    fn on_update(&mut self, _global_step: u64, metrics: &[(&str, f64)]) -> Result<Control> {
        let mut r = self.0.lock();
        r.metrics.clear();
        for &(name, value) in metrics {
            let (tag, sign) = drl::tensorboard::tag_of(name);
            r.metrics.push((tag, sign * value));
        }
        Ok(Control::Continue)
    }

    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        self.0.lock().evaluation = Some(EvaluationInfo {
            step: evaluation.global_step,
            mean: evaluation.mean_return,
            mean_length: evaluation.mean_length,
        });
        Ok(Control::Continue)
    }

    fn on_training_end(&mut self, agent: &dyn Agent, _outcome: Option<&Outcome>) -> Result<()> {
        self.0
            .num_timesteps
            .store(agent.global_step(), Ordering::Relaxed);
        self.0.lock().ended = Some(Instant::now());
        Ok(())
    }
}

/// Where a Python callback's exception is kept until `learn` raises it.
pub type Raised = Arc<Mutex<Option<PyErr>>>;

/// Keeps the first exception, and fails the run with a note of it.
fn keep(raised: &Raised, e: PyErr) -> RunError {
    let text = e.to_string();
    let mut slot = raised.lock().unwrap_or_else(PoisonError::into_inner);
    slot.get_or_insert(e);
    RunError::failed(format!("a Python callback raised {text}"))
}

/// Python's truth value of a callback's answer as a [`Control`] (SB3 stops
/// on any false answer, `None` included).
fn control(py: Python<'_>, answer: &Py<PyAny>, event: &str) -> PyResult<Control> {
    Ok(if answer.bind(py).is_truthy()? {
        Control::Continue
    } else {
        Control::Stop(format!("a callback's {event} returned False"))
    })
}

/// SB3's callback events, handed to a Python object (the root of
/// `drl.callbacks`' tree): `_drl_training_start(info)`,
/// `_drl_step(num_timesteps, infos)` (`infos`: `None`, or one
/// `(return, length, time)` per episode ended since the last step),
/// `_drl_rollout_end(num_timesteps, metrics)`, `_drl_evaluation(...)`,
/// `_drl_checkpoint(num_timesteps, path)` and `_drl_training_end(reason)`.
pub struct Bridge {
    root: Py<PyAny>,
    per_step: bool,
    checkpoints: bool,
    episodes: Vec<EpisodeInfo>,
    raised: Raised,
}

impl Bridge {
    /// A bridge to `root`; `per_step`: whether any callback of the tree
    /// acts on each step or rollout, `checkpoints`: whether one acts on
    /// checkpoints.
    pub fn new(root: Py<PyAny>, per_step: bool, checkpoints: bool, raised: Raised) -> Bridge {
        Bridge {
            root,
            per_step,
            checkpoints,
            episodes: Vec::new(),
            raised,
        }
    }

    /// Calls `method` on the root with `args`; its exception is kept.
    fn call<'py, A>(
        &self,
        py: Python<'py>,
        method: &str,
        args: A,
    ) -> std::result::Result<Py<PyAny>, RunError>
    where
        A: pyo3::call::PyCallArgs<'py>,
    {
        self.root
            .call_method1(py, method, args)
            .map_err(|e| keep(&self.raised, e))
    }

    fn answer(&self, py: Python<'_>, answer: Py<PyAny>, event: &str) -> Result<Control> {
        control(py, &answer, event).map_err(|e| keep(&self.raised, e))
    }
}

impl Callback for Bridge {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        Python::attach(|py| {
            let d = PyDict::new(py);
            let set = |k: &str, v: Bound<'_, PyAny>| d.set_item(k, v);
            let filled = (|| -> PyResult<()> {
                set("run_dir", info.dir.into_pyobject(py)?.into_any())?;
                set("algo", info.algo.into_pyobject(py)?.into_any())?;
                set("env", info.env.into_pyobject(py)?.into_any())?;
                set("seed", info.seed.into_pyobject(py)?.into_any())?;
                set("start_step", info.start_step.into_pyobject(py)?.into_any())?;
                set("total_timesteps", info.steps.into_pyobject(py)?.into_any())?;
                Ok(())
            })();
            filled.map_err(|e| keep(&self.raised, e))?;
            self.call(py, "_drl_training_start", (d,)).map(|_| ())
        })
    }

    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        if !self.per_step {
            return Ok(Control::Continue);
        }
        Python::attach(|py| {
            let answer = if self.episodes.is_empty() {
                self.call(py, "_drl_step", (global_step, py.None()))?
            } else {
                let infos = PyList::empty(py);
                for e in self.episodes.drain(..) {
                    infos
                        .append((e.r, e.l, e.t))
                        .map_err(|e| keep(&self.raised, e))?;
                }
                self.call(py, "_drl_step", (global_step, infos))?
            };
            self.answer(py, answer, "_on_step")
        })
    }

    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        if self.per_step {
            self.episodes.push(EpisodeInfo {
                r: episode.episode_return,
                l: episode.length,
                t: episode.wall_time_s,
            });
        }
        Ok(Control::Continue)
    }

    fn on_update(&mut self, global_step: u64, metrics: &[(&str, f64)]) -> Result<Control> {
        if !self.per_step {
            return Ok(Control::Continue);
        }
        Python::attach(|py| {
            let d = PyDict::new(py);
            for &(name, value) in metrics {
                let (tag, sign) = drl::tensorboard::tag_of(name);
                d.set_item(tag, sign * value)
                    .map_err(|e| keep(&self.raised, e))?;
            }
            let answer = self.call(py, "_drl_rollout_end", (global_step, d))?;
            self.answer(py, answer, "_on_rollout_end")
        })
    }

    fn on_evaluation(&mut self, evaluation: &Evaluation<'_>) -> Result<Control> {
        Python::attach(|py| {
            let answer = self.call(
                py,
                "_drl_evaluation",
                (
                    evaluation.global_step,
                    evaluation.returns.to_vec(),
                    evaluation.mean_return,
                    evaluation.std_return,
                    evaluation.mean_length,
                ),
            )?;
            self.answer(py, answer, "evaluation")
        })
    }

    fn on_checkpoint(&mut self, agent: &dyn Agent, path: &Path) -> Result<()> {
        if !self.checkpoints {
            return Ok(());
        }
        Python::attach(|py| {
            self.call(py, "_drl_checkpoint", (agent.global_step(), path))
                .map(|_| ())
        })
    }

    fn on_training_end(&mut self, _agent: &dyn Agent, outcome: Option<&Outcome>) -> Result<()> {
        let reason = outcome.and_then(|o| o.stopped.as_ref()).map(stop_text);
        Python::attach(|py| self.call(py, "_drl_training_end", (reason,)).map(|_| ()))
    }
}

/// Why a run stopped, in words.
pub fn stop_text(reason: &StopReason) -> String {
    match reason {
        StopReason::Requested => "interrupted".to_string(),
        StopReason::Callback(why) | StopReason::Budget(why) => why.clone(),
    }
}

/// `1234567` as `1,234,567`.
pub fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// Seconds as `h:mm:ss`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0) as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Episodes in the progress lines' mean return (the command line's).
const RECENT: usize = drl::run::RECENT;

/// The longest a verbose run goes without a progress line, in seconds.
const LINE_EVERY_S: f64 = 15.0;

/// The shortest time between two updates of the progress bar, in seconds.
const BAR_EVERY_S: f64 = 0.1;

/// What `verbose` and `progress_bar` print, through a Python printer with
/// `line(text)`, `start(total, initial)`, `bar(step)` and `close(step)`.
pub struct Progress {
    printer: Py<PyAny>,
    verbose: u8,
    bar: bool,
    lines: bool,
    start_step: u64,
    total: u64,
    next_line: u64,
    started: Instant,
    last_line: Instant,
    last_bar: Instant,
    recent: VecDeque<f64>,
    episodes: u64,
    raised: Raised,
}

impl Progress {
    /// For `verbose` 1 the first and last lines and the run's messages
    /// (evaluations, notes), for 2 also every update's metrics; with
    /// `lines` the progress line at every tenth of the run (and at least
    /// every 15 s); with `bar` the printer's bar, updated at most every
    /// 0.1 s.
    pub fn new(
        printer: Py<PyAny>,
        verbose: u8,
        lines: bool,
        bar: bool,
        raised: Raised,
    ) -> Progress {
        let now = Instant::now();
        Progress {
            printer,
            verbose,
            bar,
            lines,
            start_step: 0,
            total: 0,
            next_line: 0,
            started: now,
            last_line: now,
            last_bar: now,
            recent: VecDeque::with_capacity(RECENT),
            episodes: 0,
            raised,
        }
    }

    fn print(&self, line: &str) -> Result<()> {
        Python::attach(|py| {
            self.printer
                .call_method1(py, "line", (line,))
                .map(|_| ())
                .map_err(|e| keep(&self.raised, e))
        })
    }

    fn mean_return(&self) -> Option<f64> {
        (!self.recent.is_empty())
            .then(|| self.recent.iter().sum::<f64>() / self.recent.len() as f64)
    }

    /// The command line's plain progress line.
    fn progress_line(&self, step: u64) -> String {
        let elapsed = self.started.elapsed().as_secs_f64();
        let done = step.saturating_sub(self.start_step);
        let span = self.total.saturating_sub(self.start_step).max(1);
        let rate = if elapsed > 0.0 {
            done as f64 / elapsed
        } else {
            0.0
        };
        let mut line = format!(
            "step {}/{} ({:.0}%) · {} steps/s · {} episodes",
            thousands(step),
            thousands(self.total),
            100.0 * done as f64 / span as f64,
            thousands(rate as u64),
            thousands(self.episodes)
        );
        if let Some(mean) = self.mean_return() {
            line += &format!(" · mean return {mean:.2} (last {})", self.recent.len());
        }
        line += &format!(" · {} elapsed", clock(elapsed));
        if rate > 0.0 && step < self.total {
            line += &format!(" · {} left", clock((self.total - step) as f64 / rate));
        }
        line
    }

    /// The step after `step` at which the next tenth of the session falls.
    fn tenth_after(&self, step: u64) -> u64 {
        let span = self.total.saturating_sub(self.start_step).max(1);
        let tenth = span.div_ceil(10).max(1);
        let k = step.saturating_sub(self.start_step) / tenth + 1;
        self.start_step + k * tenth
    }
}

impl Callback for Progress {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> Result<()> {
        let now = Instant::now();
        (self.started, self.last_line, self.last_bar) = (now, now, now);
        self.start_step = info.start_step;
        self.total = info.steps;
        self.next_line = self.tenth_after(info.start_step);
        self.episodes = info.history.last().map_or(0, |r| r.episode);
        self.recent = info
            .history
            .iter()
            .rev()
            .take(RECENT)
            .rev()
            .map(|r| r.episode_return)
            .collect();
        if self.bar {
            Python::attach(|py| {
                self.printer
                    .call_method1(py, "start", (info.steps, info.start_step))
                    .map(|_| ())
                    .map_err(|e| keep(&self.raised, e))
            })?;
        }
        if self.verbose >= 1 {
            let from = if info.start_step > 0 {
                format!("from step {} ", thousands(info.start_step))
            } else {
                String::new()
            };
            self.print(&format!(
                "{} on {}: training {from}to step {} (seed {}; run directory {})",
                info.algo,
                info.env,
                thousands(info.steps),
                info.seed,
                info.dir.display()
            ))?;
        }
        Ok(())
    }

    fn on_step(&mut self, global_step: u64) -> Result<Control> {
        if self.bar && self.last_bar.elapsed().as_secs_f64() >= BAR_EVERY_S {
            self.last_bar = Instant::now();
            Python::attach(|py| {
                self.printer
                    .call_method1(py, "bar", (global_step,))
                    .map(|_| ())
                    .map_err(|e| keep(&self.raised, e))
            })?;
        }
        if self.lines
            && (global_step >= self.next_line
                || self.last_line.elapsed().as_secs_f64() >= LINE_EVERY_S)
            && global_step < self.total
        {
            self.last_line = Instant::now();
            self.next_line = self.tenth_after(global_step);
            self.print(&self.progress_line(global_step))?;
        }
        Ok(Control::Continue)
    }

    fn on_episode(&mut self, episode: &Episode<'_>) -> Result<Control> {
        self.episodes = episode.episode;
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(episode.episode_return);
        Ok(Control::Continue)
    }

    fn on_update(&mut self, global_step: u64, metrics: &[(&str, f64)]) -> Result<Control> {
        if self.verbose >= 2 {
            let values: Vec<String> = metrics
                .iter()
                .map(|(name, value)| format!("{name}={value:.4}"))
                .collect();
            self.print(&format!(
                "update at step {}: {}",
                thousands(global_step),
                values.join(", ")
            ))?;
        }
        Ok(Control::Continue)
    }

    fn on_message(&mut self, line: &str) {
        if self.verbose >= 1 {
            // A printer that fails is kept as the run's error at its next event.
            let _ = self.print(line);
        }
    }

    fn on_training_end(&mut self, agent: &dyn Agent, outcome: Option<&Outcome>) -> Result<()> {
        let step = agent.global_step();
        if self.bar {
            Python::attach(|py| {
                self.printer
                    .call_method1(py, "close", (step,))
                    .map(|_| ())
                    .map_err(|e| keep(&self.raised, e))
            })?;
        }
        if self.verbose == 0 {
            return Ok(());
        }
        let Some(outcome) = outcome else {
            return self.print(&format!("training failed at step {}", thousands(step)));
        };
        let elapsed = self.started.elapsed().as_secs_f64();
        let mut line = match &outcome.stopped {
            Some(reason) => format!(
                "stopped at step {} ({})",
                thousands(outcome.global_step),
                stop_text(reason)
            ),
            None => format!("done: step {}", thousands(outcome.global_step)),
        };
        line += &format!(
            " in {:.1} s, {} episodes",
            elapsed,
            thousands(outcome.episodes)
        );
        if let Some(mean) = outcome.recent_mean {
            line += &format!(", mean return {mean:.2} (last {})", outcome.recent_count);
        }
        self.print(&line)
    }
}
