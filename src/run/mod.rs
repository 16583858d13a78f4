//! A training run as a library object: one [`Run`] owns a run directory
//! and everything that happens around the training loop — the lock,
//! `config.toml`, checkpoints and resume, evaluation during training and
//! `best.safetensors`, `metrics.csv` / `losses.csv` / `eval.csv`,
//! TensorBoard (feature `tensorboard`), the reward curve (feature `plots`),
//! videos (feature `video`), stop requests and [`Callback`]s. `drl train`,
//! `drl bench learning`, `drl sweep`'s runs and the Python package are thin
//! callers of it; a Rust program gets the same run:
//!
//! ```no_run
//! use drl::run::{Plan, Request, Run, RunOptions, StopOnRewardThreshold};
//!
//! let plan = Plan::new(&Request { algo: Some("ppo"), env: Some("CartPole-v1"), ..Request::default() })?;
//! let mut options = RunOptions::new("runs/ppo-cartpole");
//! options.eval_every = Some(10_000);
//! let mut run = Run::create(plan, options)?;
//! run.add_callback(StopOnRewardThreshold { threshold: 475.0 });
//! let outcome = run.train()?;
//! println!("{} steps, stopped: {:?}", outcome.global_step, outcome.stopped);
//! # Ok::<(), drl::run::RunError>(())
//! ```
//!
//! The pieces, one job each: [`plan`] (what a run is: algorithm, env,
//! seed, steps and the resolved config, from a request, a config file and
//! a preset), [`callback`] (the events and the two stopping rules of SB3),
//! [`stop`] (stop requests, Ctrl-C once per process), [`evaluation`] (SB3's
//! `EvalCallback`), [`load`](mod@load) (a run read back), [`video`] (episodes as
//! GIFs). The CSV and TensorBoard writers are the run's own rather than
//! callbacks, so that they are flushed before every checkpoint is written
//! and a log is never behind its checkpoint.
//!
//! For the fastest products, call [`Run::train`] from a thread of the
//! compute pool (`rayon::scope(|_| run.train())` around building and
//! training it), as `drl train` does: the autograd's side-by-side products
//! then hand their second half to the other threads cheaply.

pub mod callback;
mod error;
pub mod evaluation;
pub mod load;
pub(crate) mod names;
pub mod plan;
pub mod stop;
#[cfg(feature = "video")]
pub mod video;

pub use callback::{
    Callback, Control, Episode, Evaluation, Outcome, RunInfo, StopOnNoModelImprovement,
    StopOnRewardThreshold, StopReason,
};
pub use error::{Result, RunError};
pub use load::{load, load_agent, load_file, read_run, Checkpoint, LoadedRun};
pub use plan::{Plan, Request};
pub use stop::StopRequest;

use crate::run_dir::{self, EpisodeRow, LossLog, MetricsLog, RunConfig, RunLock};
use drl_rl::{Agent, Reporter, RlError};
use evaluation::Evaluator;
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Episodes in the "recent mean return" of progress lines and [`Outcome`].
pub const RECENT: usize = 20;

/// How long an update under way may still run after a stop request before
/// it is abandoned ([`drl_rl::interrupt`]).
pub const UPDATE_GRACE: std::time::Duration = std::time::Duration::from_secs(2);

/// Runs at least this long evaluate during training unless told otherwise.
const LONG_RUN: u64 = 200_000;

/// Episodes per evaluation when none is given.
pub const DEFAULT_EVAL_EPISODES: u64 = 10;

/// How a run is kept: where, how often it checkpoints and evaluates, and
/// what it writes besides its CSV files.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// The run directory.
    pub dir: PathBuf,
    /// Env steps between checkpoints (`None`: a tenth of the run; a resumed
    /// run's own).
    pub checkpoint_every: Option<u64>,
    /// Env steps between evaluations, 0 for none (`None`: every twentieth
    /// of runs of 200k steps or more, else none; a resumed run's own).
    pub eval_every: Option<u64>,
    /// Episodes per evaluation (`None`: 10, or a resumed run's own).
    pub eval_episodes: Option<u64>,
    /// Write TensorBoard event files (needs the `tensorboard` feature).
    pub tensorboard: bool,
    /// Draw `reward_curve.png` (and a tabular agent's `policy.png`) at
    /// checkpoints and at the end (needs the `plots` feature).
    pub plots: bool,
    /// Env steps between videos of a greedy episode, 0 for none (needs the
    /// `video` feature).
    pub record_every: u64,
}

impl RunOptions {
    /// The defaults for a run in `dir`: checkpoints every tenth, evaluation
    /// only for long runs, TensorBoard and plots where the features are on,
    /// no videos.
    pub fn new(dir: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            dir: dir.into(),
            checkpoint_every: None,
            eval_every: None,
            eval_episodes: None,
            tensorboard: cfg!(feature = "tensorboard"),
            plots: cfg!(feature = "plots"),
            record_every: 0,
        }
    }
}

/// Refuses a compute pool of `threads` threads unless it is 1 to four per
/// core of this machine (more only queue behind one another, and a huge
/// count would spawn threads until the machine runs out).
pub fn check_threads(threads: usize) -> Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let limit = 4 * cores;
    if threads == 0 || threads > limit {
        return Err(RunError::usage(format!(
            "--threads must be between 1 and {limit} (4 per core of this machine's {cores}), got {threads}"
        )));
    }
    Ok(())
}

/// A new run's id: 16 hex digits from the clock, the process and a
/// counter, mixed by SplitMix64's finalizer: distinct for runs started
/// apart in time, in different processes, or one after another in one.
fn new_run_id() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static STARTED: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let mut z = nanos
        ^ u64::from(std::process::id()).rotate_left(40)
        ^ STARTED
            .fetch_add(1, Ordering::Relaxed)
            .wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    format!("{:016x}", z ^ (z >> 31))
}

/// `runs/<algo>-<env>-<seed>-<unix time>`, with a suffix if that exists
/// (a `/` in the env id, as in `MinAtar/Breakout-v1`, becomes `-`).
pub fn default_dir(algo: &str, env: &str, seed: u64) -> PathBuf {
    let env = env.replace('/', "-");
    let time = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    let base = format!("{algo}-{env}-{seed}-{time}");
    let mut dir = Path::new("runs").join(&base);
    let mut n = 2;
    while dir.exists() {
        dir = Path::new("runs").join(format!("{base}-{n}"));
        n += 1;
    }
    dir
}

/// The most episodes one evaluation plays.
pub const MAX_EVAL_EPISODES: u64 = 1_000_000;

/// Refuses a count of evaluation episodes outside 1..=[`MAX_EVAL_EPISODES`].
pub fn check_eval_episodes(episodes: u64) -> Result<()> {
    if episodes == 0 || episodes > MAX_EVAL_EPISODES {
        return Err(RunError::usage(format!(
            "the episodes of an evaluation must be between 1 and {MAX_EVAL_EPISODES}, got {episodes}"
        )));
    }
    Ok(())
}

/// Refuses options the run cannot honour, before anything is written.
fn check_options(options: &RunOptions, env: &str) -> Result<()> {
    if options.checkpoint_every == Some(0) {
        return Err(RunError::usage("--checkpoint-every must be at least 1"));
    }
    if let Some(episodes) = options.eval_episodes {
        check_eval_episodes(episodes)?;
    }
    if options.tensorboard && !cfg!(feature = "tensorboard") {
        return Err(RunError::usage(
            "TensorBoard logs need drl built with its `tensorboard` feature",
        ));
    }
    if options.record_every > 0 {
        #[cfg(feature = "video")]
        crate::draw::Scene::for_env(env)
            .map_err(|e| RunError::usage(format!("--record-every: {e}")))?;
        #[cfg(not(feature = "video"))]
        return Err(RunError::usage(format!(
            "videos of {env} need drl built with its `video` feature"
        )));
    }
    Ok(())
}

/// The files a run writes as it trains.
struct Logs {
    metrics: MetricsLog,
    losses: LossLog,
    #[cfg(feature = "tensorboard")]
    tensorboard: Option<crate::tensorboard::TensorBoard>,
}

impl Logs {
    fn flush(&mut self) -> Result<()> {
        self.metrics.flush()?;
        self.losses.flush()?;
        Ok(())
    }
}

/// A training run bound to its directory (held locked while it lives).
pub struct Run {
    dir: PathBuf,
    _lock: RunLock,
    agent: Box<dyn Agent>,
    config: RunConfig,
    cycle: u64,
    asked_steps: u64,
    start_step: u64,
    resumed: bool,
    saved_at: Option<u64>,
    logs: Logs,
    evaluator: Option<Evaluator>,
    #[cfg(feature = "plots")]
    plots: Option<Plots>,
    record_every: u64,
    history: Vec<EpisodeRow>,
    recent: VecDeque<f64>,
    episodes: u64,
    /// Seconds of training before this session (a resumed run's).
    wall_offset: f64,
    /// When this session's training began.
    session_started: Instant,
    callbacks: Vec<Box<dyn Callback>>,
    stop: StopRequest,
    notes: Vec<String>,
}

/// Checks that `agent` is where the checkpoint at `path` stopped, for a
/// run resumed with the agent in memory.
fn check_in_memory(agent: &dyn Agent, path: &Path) -> Result<()> {
    let metadata = drl_nn::checkpoint::read_metadata(path)
        .map_err(|e| RunError::usage(format!("cannot resume with the agent in memory: {e}")))?;
    let step = metadata
        .get("drl.global_step")
        .and_then(|s| s.parse::<u64>().ok());
    if step != Some(agent.global_step()) {
        return Err(RunError::usage(format!(
            "cannot resume with the agent in memory: it is at step {}, the checkpoint in {} at {}",
            agent.global_step(),
            path.display(),
            step.map_or("an unknown step".into(), |s| s.to_string())
        )));
    }
    Ok(())
}

impl Run {
    /// A fresh run of `plan` in `options.dir`: creates the directory, takes
    /// its lock, writes `config.toml` and the CSV headers. A directory that
    /// already holds a run is refused (continue it with [`Run::resume`]).
    pub fn create(plan: Plan, options: RunOptions) -> Result<Run> {
        check_options(&options, &plan.env)?;
        let built = plan.build(plan.seed)?;
        Run::create_built(plan, built, options)
    }

    /// [`Run::create`] training `agent`, built for `plan`'s algorithm and
    /// env and never trained (its counters at zero), instead of a new one:
    /// its envs are the run's, so none is made again.
    pub fn create_with(plan: Plan, agent: Box<dyn Agent>, options: RunOptions) -> Result<Run> {
        if agent.global_step() != 0 {
            return Err(RunError::usage(format!(
                "a fresh run needs an agent at step 0, not {}",
                agent.global_step()
            )));
        }
        let built = plan.adopt(agent)?;
        Run::create_built(plan, built, options)
    }

    fn create_built(plan: Plan, built: plan::Built, options: RunOptions) -> Result<Run> {
        check_options(&options, &plan.env)?;
        let dir = options.dir.clone();
        std::fs::create_dir_all(&dir)
            .map_err(|e| RunError::usage(format!("cannot create {}: {e}", dir.display())))?;
        // Locked before looking, so that of two runs started on one
        // directory at once, the second is told it is in use.
        let lock = RunLock::acquire(&dir).map_err(RunError::usage)?;
        if dir.join(run_dir::CONFIG).exists() || dir.join(run_dir::CHECKPOINT).exists() {
            return Err(RunError::usage(format!(
                "{} already holds a run; continue it with --resume {0} or choose another --out",
                dir.display()
            )));
        }
        let mut built = built;
        let run_id = new_run_id();
        built.agent.bind_to_run(&run_id);
        Run::start(plan, built, options, lock, (run_id, false), Vec::new())
    }

    /// Continues the run in `dir` from its checkpoint to `steps` env steps
    /// in total (its own when `None`), with `overrides` laid over its
    /// hyperparameters; `options`' unset fields keep the run's own. Its CSV
    /// files are cut back to the checkpoint's step and continued.
    pub fn resume(
        dir: &Path,
        steps: Option<u64>,
        overrides: &toml::Table,
        options: RunOptions,
    ) -> Result<Run> {
        Run::resume_from(dir, (steps, overrides), options, None)
    }

    /// [`Run::resume`] training `agent`, the agent whose state the run's
    /// checkpoint holds, as it is in memory (an SB3-style model's, which
    /// keeps its envs from one `learn` to the next), instead of one
    /// rebuilt from the checkpoint; its step must be the checkpoint's.
    pub fn resume_with(
        dir: &Path,
        agent: Box<dyn Agent>,
        steps: Option<u64>,
        options: RunOptions,
    ) -> Result<Run> {
        Run::resume_from(dir, (steps, &toml::Table::new()), options, Some(agent))
    }

    fn resume_from(
        dir: &Path,
        (steps, overrides): (Option<u64>, &toml::Table),
        options: RunOptions,
        agent: Option<Box<dyn Agent>>,
    ) -> Result<Run> {
        let stored = RunConfig::read(dir).map_err(|e| match e {
            run_dir::RunDirError::Io { path, source }
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                RunError::usage(format!("cannot resume: {} does not exist", path.display()))
            }
            other => RunError::usage(format!("cannot resume: {other}")),
        })?;
        let plan = Plan::resumed(&stored, steps, overrides)?;
        check_options(&options, &plan.env)?;
        let in_memory = agent.is_some();
        let mut built = match agent {
            Some(agent) => plan.adopt(agent)?,
            None => plan.build(plan.seed)?,
        };
        let lock = RunLock::acquire(dir).map_err(RunError::usage)?;
        // A run written before runs had ids takes one now.
        let run_id = stored.run_id.clone().unwrap_or_else(new_run_id);
        built.agent.bind_to_run(&run_id);
        let mut notes = Vec::new();
        let checkpoint = dir.join(run_dir::CHECKPOINT);
        if in_memory {
            check_in_memory(built.agent.as_ref(), &checkpoint)?;
        } else if checkpoint.exists() {
            notes.extend(load_file(built.agent.as_mut(), dir, &checkpoint)?);
        } else {
            notes.push(format!(
                "{} holds no checkpoint yet (the run stopped before its first): starting it from step 0",
                dir.display()
            ));
        }
        notes.extend(built.agent.resume_note());
        let at = built.agent.global_step();
        if at > built.steps {
            return Err(RunError::usage(format!(
                "--resume: the checkpoint in {} is at step {at}, past --steps {}; give --steps of at least {at} to continue it",
                dir.display(),
                built.steps,
            )));
        }
        if let Some(why) = built.agent.budget_spent() {
            return Err(RunError::usage(format!(
                "--resume: nothing to train: {} in {} stopped at step {at}: {why}",
                plan.spec.name,
                dir.display(),
            )));
        }
        let options = RunOptions {
            dir: dir.to_path_buf(),
            checkpoint_every: options.checkpoint_every.or(Some(stored.checkpoint_every)),
            eval_every: options.eval_every.or(Some(stored.eval_every)),
            eval_episodes: options.eval_episodes.or(Some(stored.eval_episodes)),
            ..options
        };
        // A run that never reached its first checkpoint starts over whole:
        // its logs are written again from their headers.
        let resumed = checkpoint.exists();
        Run::start(plan, built, options, lock, (run_id, resumed), notes)
    }

    /// The run of `built`, its id and whether it resumed a checkpoint.
    fn start(
        plan: Plan,
        built: plan::Built,
        options: RunOptions,
        lock: RunLock,
        (run_id, resumed): (String, bool),
        mut notes: Vec<String>,
    ) -> Result<Run> {
        let plan::Built {
            agent,
            steps,
            cycle,
        } = built;
        let dir = options.dir;
        // Checkpoints and evaluations fall between update cycles, so none
        // cuts a rollout; long runs evaluate by default.
        let checkpoint_every = options
            .checkpoint_every
            .unwrap_or((steps / 10).max(1))
            .div_ceil(cycle)
            * cycle;
        let eval_every = options
            .eval_every
            .unwrap_or(if steps >= LONG_RUN { steps / 20 } else { 0 })
            .div_ceil(cycle)
            * cycle;
        let eval_episodes = options.eval_episodes.unwrap_or(DEFAULT_EVAL_EPISODES);
        let config = RunConfig {
            algo: plan.spec.name.to_string(),
            env: plan.env.clone(),
            seed: plan.seed,
            steps,
            checkpoint_every,
            eval_every,
            eval_episodes,
            preset: plan.preset.clone(),
            run_id: Some(run_id),
            hyperparameters: agent.config()?,
        };
        config.write(&dir, plan.spec.docs())?;

        let start_step = agent.global_step();
        let agent_names = agent
            .env_agents()
            .map(|layout| layout.names.clone())
            .unwrap_or_default();
        let metrics_path = dir.join(run_dir::METRICS);
        let losses_path = dir.join(run_dir::LOSSES);
        let (metrics, losses, history) = if resumed {
            for path in [&metrics_path, &losses_path] {
                let dropped = run_dir::repair_torn_tail(path)?;
                if dropped > 0 {
                    notes.push(format!(
                        "dropped the torn last row of {} ({dropped} bytes; every whole row is kept)",
                        path.display()
                    ));
                }
            }
            run_dir::truncate_after(&metrics_path, start_step)?;
            run_dir::truncate_after(&losses_path, start_step)?;
            let history = if metrics_path.exists() {
                run_dir::read_metrics(&metrics_path)
                    .map_err(|e| RunError::usage(format!("cannot resume: {e}")))?
            } else {
                Vec::new()
            };
            (
                MetricsLog::append(&metrics_path, &agent_names)?,
                LossLog::append(&losses_path)?,
                history,
            )
        } else {
            (
                MetricsLog::create(&metrics_path, &agent_names)?,
                LossLog::create(&losses_path)?,
                Vec::new(),
            )
        };
        #[cfg(feature = "tensorboard")]
        let tensorboard = if options.tensorboard {
            let recent: Vec<(f64, u64)> = history
                .iter()
                .map(|r| (r.episode_return, r.episode_length))
                .collect();
            Some(
                crate::tensorboard::TensorBoard::create(&dir, start_step, &recent).map_err(
                    |e| {
                        RunError::failed(format!(
                            "cannot write the TensorBoard log in {}: {e}",
                            dir.join(crate::tensorboard::DIR).display()
                        ))
                    },
                )?,
            )
        } else {
            None
        };
        let evaluator = if eval_every > 0 && eval_episodes > 0 {
            let start = resumed.then_some(start_step);
            let settings = (eval_every, eval_episodes as usize, plan.seed);
            Some(Evaluator::new(agent.as_ref(), &dir, settings, start)?)
        } else {
            None
        };
        Ok(Run {
            _lock: lock,
            config,
            cycle,
            asked_steps: plan.steps,
            start_step,
            resumed,
            saved_at: resumed.then_some(start_step),
            logs: Logs {
                metrics,
                losses,
                #[cfg(feature = "tensorboard")]
                tensorboard,
            },
            #[cfg(feature = "plots")]
            plots: options.plots.then(|| Plots::new(&dir, &history)),
            evaluator,
            record_every: options.record_every,
            recent: history
                .iter()
                .rev()
                .take(RECENT)
                .rev()
                .map(|r| r.episode_return)
                .collect(),
            episodes: history.last().map_or(0, |r| r.episode),
            wall_offset: history.last().map_or(0.0, |r| r.wall_time_s),
            session_started: Instant::now(),
            history,
            callbacks: Vec::new(),
            stop: StopRequest::new(),
            notes,
            agent,
            dir,
        })
    }

    /// Adds a callback; callbacks see each event in the order they were added.
    pub fn add_callback(&mut self, callback: impl Callback + 'static) -> &mut Run {
        self.callbacks.push(Box::new(callback));
        self
    }

    /// The run stops after the vector step in which `stop` is requested
    /// (replacing the run's own request).
    pub fn set_stop_request(&mut self, stop: StopRequest) -> &mut Run {
        self.stop = stop;
        self
    }

    /// The run's stop request: any thread may call [`StopRequest::stop`]
    /// on a clone of it.
    pub fn stop_request(&self) -> StopRequest {
        self.stop.clone()
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The run's config, as its `config.toml` holds it.
    pub fn config(&self) -> &RunConfig {
        &self.config
    }

    /// The agent (its policy for [`Agent::act`], its counters).
    pub fn agent(&self) -> &dyn Agent {
        self.agent.as_ref()
    }

    /// The agent, to act or evaluate with between trainings.
    pub fn agent_mut(&mut self) -> &mut dyn Agent {
        self.agent.as_mut()
    }

    /// The agent, leaving the run (and releasing its lock).
    pub fn into_agent(self) -> Box<dyn Agent> {
        self.agent
    }

    /// The env step this session started from (0, or the checkpoint's).
    pub fn start_step(&self) -> u64 {
        self.start_step
    }

    /// Whether it continues a checkpoint.
    pub fn is_resumed(&self) -> bool {
        self.resumed
    }

    /// Notes from setting the run up (a torn log row dropped, a resume that
    /// will not be exact, a checkpoint without a checksum).
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// "" or a note that the step count was rounded up to whole update
    /// cycles.
    pub fn rounding_note(&self) -> String {
        if self.config.steps == self.asked_steps {
            String::new()
        } else {
            format!(
                " (--steps {} rounded up to whole rollouts of {} steps)",
                self.asked_steps, self.cycle
            )
        }
    }

    /// The path of the reward curve (drawn with the `plots` feature).
    pub fn reward_curve(&self) -> PathBuf {
        self.dir.join(run_dir::REWARD_CURVE)
    }

    /// Trains to the run's last step, checkpointing, evaluating and
    /// logging on the way, until a stop request or a callback stops it, or
    /// the algorithm's budget is spent. Every ending writes a final
    /// checkpoint of a consistent state; a diverged loss is an error that
    /// keeps the last good checkpoint.
    pub fn train(&mut self) -> Result<Outcome> {
        let _watching = self.stop.watch();
        let info = RunInfo {
            dir: &self.dir,
            algo: &self.config.algo,
            env: &self.config.env,
            seed: self.config.seed,
            start_step: self.agent.global_step(),
            steps: self.config.steps,
            history: &self.history,
            evaluations: self.evaluator.as_ref().map_or(&[], |e| &e.points),
        };
        for callback in &mut self.callbacks {
            callback.on_training_start(&info)?;
        }
        // The resumed history has been handed over; only the recent window
        // is kept from here on.
        self.history = Vec::new();
        self.session_started = Instant::now();
        let result = self.train_to_end();
        #[cfg(feature = "plots")]
        self.draw_plots();
        let outcome = result.as_ref().ok();
        let mut end = Ok(());
        for callback in &mut self.callbacks {
            let r = callback.on_training_end(self.agent.as_ref(), outcome);
            end = end.and(r);
        }
        let outcome = result?;
        end?;
        Ok(outcome)
    }

    fn train_to_end(&mut self) -> Result<Outcome> {
        let steps = self.config.steps;
        let checkpoint_every = self.config.checkpoint_every.max(1);
        let mut stopped: Option<StopReason> = None;
        let mut abandoned = false;
        let stop = self.stop.clone();
        let asked = std::sync::OnceLock::<Instant>::new();
        // An update under way when the stop comes may finish within the
        // grace period (and the run then ends with a checkpoint of it); a
        // longer one is abandoned.
        let probe: drl_rl::interrupt::StopProbe = std::sync::Arc::new(move || {
            stop.is_stopped() && asked.get_or_init(Instant::now).elapsed() >= UPDATE_GRACE
        });
        loop {
            let step = self.agent.global_step();
            if step >= steps || stopped.is_some() {
                break;
            }
            let mut boundary = ((step / checkpoint_every + 1) * checkpoint_every).min(steps);
            if let Some(e) = &self.evaluator {
                boundary = boundary.min(e.next_after(step));
            }
            if let Some(k) = step.checked_div(self.record_every) {
                boundary = boundary.min((k + 1) * self.record_every);
            }
            let mut events = Events {
                callbacks: &mut self.callbacks,
                logs: &mut self.logs,
                #[cfg(feature = "plots")]
                plotted: self.plots.as_mut().map(|p| &mut p.rows),
                recent: &mut self.recent,
                episodes: &mut self.episodes,
                agent_returns: Vec::new(),
                wall_offset: self.wall_offset,
                started: self.session_started,
                stop: &self.stop,
                probe: probe.clone(),
                halt: None,
            };
            let result = self.agent.train(boundary, &mut events);
            let halt = events.halt.take();
            self.logs.flush()?;
            if let Some(Halt::Error(e)) = halt {
                return Err(e.context("cannot write the run's logs"));
            }
            match result {
                // Abandoned half way through an update: the last checkpoint,
                // of a whole update, is the one kept.
                Err(RlError::Interrupted) => {
                    self.message(&format!(
                        "stopped inside an update at step {}; the checkpoint of step {} is kept",
                        self.agent.global_step(),
                        self.saved_at.map_or("none".to_string(), |s| s.to_string())
                    ));
                    stopped = Some(StopReason::Requested);
                    abandoned = true;
                    break;
                }
                Err(e) => return Err(self.training_error(e)),
                Ok(()) => {}
            }
            if let Some(Halt::Stop(why)) = halt {
                stopped = Some(StopReason::Callback(why));
            } else if self.stop.is_stopped() {
                stopped = Some(StopReason::Requested);
            }
            if let Some(why) = self.evaluate_if_due()? {
                stopped.get_or_insert(StopReason::Callback(why));
            }
            #[cfg(feature = "video")]
            self.record_if_due(step)?;
            self.save_checkpoint()?;
            if self.agent.global_step() < boundary && stopped.is_none() {
                // The agent ended by its own budget (e.g. an episode count).
                let why = self.agent.budget_spent().unwrap_or_default();
                stopped = Some(StopReason::Budget(why));
            }
        }
        if self.saved_at.is_none() && !abandoned {
            self.save_checkpoint()?;
        }
        let stopped = stopped.or_else(|| {
            self.agent
                .budget_spent()
                .filter(|_| self.agent.global_step() < steps)
                .map(StopReason::Budget)
        });
        Ok(Outcome {
            global_step: self.agent.global_step(),
            steps,
            episodes: self.episodes,
            recent_mean: (!self.recent.is_empty())
                .then(|| self.recent.iter().sum::<f64>() / self.recent.len() as f64),
            recent_count: self.recent.len(),
            stopped,
        })
    }

    /// The error of a failed training chunk: a diverged loss names the last
    /// good checkpoint.
    fn training_error(&self, e: RlError) -> RunError {
        match e {
            RlError::NonFinite { .. } => RunError::failed(format!(
                "{e}; {}",
                match self.saved_at {
                    Some(s) => format!(
                        "the last good checkpoint (step {s}) is kept in {}",
                        self.dir.join(run_dir::CHECKPOINT).display()
                    ),
                    None => "no checkpoint had been written yet".to_string(),
                }
            )),
            other => RunError::failed(format!("training failed: {other}")),
        }
    }

    /// Evaluates if an evaluation falls at the current step; a callback's
    /// reason to stop, if one gave it.
    fn evaluate_if_due(&mut self) -> Result<Option<String>> {
        let at = self.agent.global_step();
        let Some(evaluator) = self.evaluator.as_mut().filter(|e| e.due(at)) else {
            return Ok(None);
        };
        let figures = evaluator.evaluate(self.agent.as_mut())?;
        #[cfg(feature = "tensorboard")]
        if let Some(tb) = self.logs.tensorboard.as_mut() {
            tb.evaluation(at, figures.summary.mean, figures.mean_length)
                .map_err(|e| RunError::failed(format!("cannot write the TensorBoard log: {e}")))?;
        }
        #[cfg(feature = "plots")]
        if let Some(plots) = self.plots.as_mut() {
            plots.evaluations.push((at, figures.summary.mean));
        }
        let evaluation = Evaluation {
            global_step: at,
            mean_return: figures.summary.mean,
            std_return: figures.summary.std,
            mean_length: figures.mean_length,
            returns: &figures.returns,
            best: figures.best,
        };
        self.message(&format!(
            "evaluation at step {at}: mean return {:.2} over {} episodes{}",
            figures.summary.mean,
            figures.returns.len(),
            if figures.best { " (best so far)" } else { "" }
        ));
        let mut stop = None;
        for callback in &mut self.callbacks {
            if let Control::Stop(why) = callback.on_evaluation(&evaluation)? {
                stop.get_or_insert(why);
            }
        }
        Ok(stop)
    }

    /// Records a video if one falls between `before` and now.
    #[cfg(feature = "video")]
    fn record_if_due(&mut self, before: u64) -> Result<()> {
        let now = self.agent.global_step();
        if !drl_rl::learner::crossed(before, now, self.record_every) {
            return Ok(());
        }
        let videos = self.dir.join("videos");
        std::fs::create_dir_all(&videos)
            .map_err(|e| RunError::failed(format!("cannot create {}: {e}", videos.display())))?;
        let path = videos.join(format!("step-{now}.gif"));
        let seed = self.config.seed.wrapping_add(now);
        let frames = video::record_gif(self.agent.as_mut(), &self.config.env, seed, &path)?;
        self.message(&format!(
            "video at step {now}: {} ({frames} frames)",
            path.display()
        ));
        Ok(())
    }

    fn save_checkpoint(&mut self) -> Result<()> {
        let path = self.dir.join(run_dir::CHECKPOINT);
        self.agent
            .save(&path)
            .map_err(|e| RunError::failed(format!("cannot save the checkpoint: {e}")))?;
        self.saved_at = Some(self.agent.global_step());
        for callback in &mut self.callbacks {
            callback.on_checkpoint(self.agent.as_ref(), &path)?;
        }
        #[cfg(feature = "plots")]
        if self.plots.as_ref().is_some_and(Plots::due) {
            self.draw_plots();
        }
        Ok(())
    }

    /// Sends a line to every callback's [`Callback::on_message`].
    fn message(&mut self, line: &str) {
        for callback in &mut self.callbacks {
            callback.on_message(line);
        }
    }

    #[cfg(feature = "plots")]
    fn draw_plots(&mut self) {
        let Some(plots) = self.plots.as_mut() else {
            return;
        };
        let warnings = plots.draw(self.agent.as_ref());
        for line in warnings {
            self.message(&line);
        }
    }
}

/// The reward curve and a tabular agent's policy map.
#[cfg(feature = "plots")]
struct Plots {
    dir: PathBuf,
    rows: Vec<EpisodeRow>,
    evaluations: Vec<(u64, f64)>,
    drawn: Instant,
}

#[cfg(feature = "plots")]
impl Plots {
    /// Redrawn at a checkpoint when older than this.
    const INTERVAL: std::time::Duration = std::time::Duration::from_secs(10);

    fn new(dir: &Path, history: &[EpisodeRow]) -> Plots {
        let evaluations = std::fs::metadata(dir.join(run_dir::EVAL))
            .ok()
            .and_then(|_| run_dir::read_table(&dir.join(run_dir::EVAL)).ok())
            .map(|(_, rows)| {
                rows.iter()
                    .filter_map(|r| Some((r.first()?.parse().ok()?, r.get(1)?.parse().ok()?)))
                    .collect()
            })
            .unwrap_or_default();
        Plots {
            dir: dir.to_path_buf(),
            rows: history.to_vec(),
            evaluations,
            drawn: Instant::now(),
        }
    }

    fn due(&self) -> bool {
        self.drawn.elapsed() >= Self::INTERVAL
    }

    /// Draws both; a failure is only a warning (the run itself is fine).
    fn draw(&mut self, agent: &dyn Agent) -> Vec<String> {
        self.drawn = Instant::now();
        let title = format!("{} on {}", agent.algo(), agent.env_id());
        let mut warnings = Vec::new();
        let curve = self.dir.join(run_dir::REWARD_CURVE);
        if let Err(e) = crate::plots::reward_curve(&curve, &self.rows, &self.evaluations, &title) {
            warnings.push(format!("warning: cannot draw the reward curve: {e}"));
        }
        if let Some(policy) = agent.grid_policy() {
            let path = self.dir.join(run_dir::POLICY);
            if let Err(e) = crate::plots::policy_map(&path, &policy, &title) {
                warnings.push(format!("warning: cannot draw the policy: {e}"));
            }
        }
        warnings
    }
}

/// Why a training chunk was cut short by the run's side.
enum Halt {
    Stop(String),
    Error(RunError),
}

/// What the training loop reports, turned into log rows and callback events.
struct Events<'a> {
    callbacks: &'a mut [Box<dyn Callback>],
    logs: &'a mut Logs,
    /// The reward curve's rows, when it is drawn.
    #[cfg(feature = "plots")]
    plotted: Option<&'a mut Vec<EpisodeRow>>,
    recent: &'a mut VecDeque<f64>,
    episodes: &'a mut u64,
    agent_returns: Vec<f64>,
    wall_offset: f64,
    started: Instant,
    stop: &'a StopRequest,
    /// The same request, for a long update to look at between its repeats.
    probe: drl_rl::interrupt::StopProbe,
    halt: Option<Halt>,
}

impl Events<'_> {
    /// Keeps the first reason to halt.
    fn keep(&mut self, result: Result<Control>) {
        if self.halt.is_some() {
            return;
        }
        match result {
            Ok(Control::Continue) => {}
            Ok(Control::Stop(why)) => self.halt = Some(Halt::Stop(why)),
            Err(e) => self.halt = Some(Halt::Error(e)),
        }
    }

    fn each(&mut self, mut event: impl FnMut(&mut dyn Callback) -> Result<Control>) {
        for i in 0..self.callbacks.len() {
            let result = event(self.callbacks[i].as_mut());
            self.keep(result);
        }
    }
}

impl Reporter for Events<'_> {
    fn agent_returns(&mut self, returns: &[f64]) {
        self.agent_returns.clear();
        self.agent_returns.extend_from_slice(returns);
    }

    fn episode(&mut self, global_step: u64, episode_return: f64, length: usize) {
        *self.episodes += 1;
        let row = EpisodeRow {
            global_step,
            wall_time_s: ((self.wall_offset + self.started.elapsed().as_secs_f64()) * 1000.0)
                .round()
                / 1000.0,
            episode: *self.episodes,
            episode_return,
            episode_length: length as u64,
        };
        let written = self.logs.metrics.push(&row, &self.agent_returns);
        self.keep(written.map(|()| Control::Continue).map_err(RunError::from));
        #[cfg(feature = "tensorboard")]
        if let Some(tb) = self.logs.tensorboard.as_mut() {
            let written = tb.episode(global_step, episode_return, row.episode_length);
            self.keep(
                written
                    .map(|()| Control::Continue)
                    .map_err(|e| RunError::failed(format!("TensorBoard: {e}"))),
            );
        }
        #[cfg(feature = "plots")]
        if let Some(rows) = self.plotted.as_mut() {
            rows.push(row);
        }
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(episode_return);
        let agent_returns = std::mem::take(&mut self.agent_returns);
        let episode = Episode {
            global_step,
            episode: row.episode,
            episode_return,
            length: row.episode_length,
            wall_time_s: row.wall_time_s,
            agent_returns: &agent_returns,
        };
        self.each(|c| c.on_episode(&episode));
        self.agent_returns = agent_returns;
        self.agent_returns.clear();
    }

    fn update(&mut self, global_step: u64, metrics: &[(&str, f64)]) {
        let written = self.logs.losses.push(global_step, metrics);
        self.keep(written.map(|()| Control::Continue).map_err(RunError::from));
        #[cfg(feature = "tensorboard")]
        if let Some(tb) = self.logs.tensorboard.as_mut() {
            let written = tb.update(global_step, metrics);
            self.keep(
                written
                    .map(|()| Control::Continue)
                    .map_err(|e| RunError::failed(format!("TensorBoard: {e}"))),
            );
        }
        self.each(|c| c.on_update(global_step, metrics));
    }

    fn progress(&mut self, global_step: u64) {
        self.each(|c| c.on_step(global_step));
    }

    fn should_stop(&self) -> bool {
        self.halt.is_some() || self.stop.is_stopped()
    }

    fn stop_probe(&self) -> Option<drl_rl::interrupt::StopProbe> {
        Some(self.probe.clone())
    }
}
