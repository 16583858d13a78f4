//! `drl train`: resolve the config, build the agent, train it in chunks
//! between checkpoints while logging episodes and updates, and finish with
//! the reward curve.

use super::evaluation::Evaluator;
use super::plan::{self, Plan, Request};
use super::progress::Progress;
use super::{CliError, TrainArgs};
use crate::plots;
use crate::run_dir::{self, EpisodeRow, LossLog, MetricsLog, RunConfig, RunDirError, RunLock};
use crate::tensorboard::TensorBoard;
use drl_rl::{Agent, Reporter, RlError};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Episodes in the "recent mean return" of the progress display and summary.
pub const RECENT: usize = 20;

/// Runs at least this long evaluate during training unless told otherwise.
const LONG_RUN: u64 = 200_000;

/// The reward curve is redrawn at a checkpoint when it is older than this.
const PLOT_INTERVAL: std::time::Duration = std::time::Duration::from_secs(10);

/// The seed when none is given (CleanRL's default).
pub const DEFAULT_SEED: u64 = plan::DEFAULT_SEED;

/// Everything a run needs, resolved from the command line, a config file
/// or a run being resumed.
struct TrainPlan {
    plan: Plan,
    checkpoint_every: Option<u64>,
    /// Evaluations during training: every N steps (None: the default), K episodes.
    eval: (Option<u64>, u64),
    dir: PathBuf,
    resume: bool,
}

fn read_error(what: &str, e: RunDirError) -> CliError {
    match e {
        RunDirError::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            CliError::usage(format!("{what}: {} does not exist", path.display()))
        }
        other => CliError::usage(format!("{what}: {other}")),
    }
}

impl TrainPlan {
    fn resolve(args: &TrainArgs) -> Result<TrainPlan, CliError> {
        let mut set: Vec<(String, String)> = Vec::new();
        if let Some(n) = args.num_envs {
            set.push(("num_envs".to_string(), n.to_string()));
        }
        set.extend(args.set.iter().cloned());
        let plan = if let Some(dir) = &args.resume {
            if args.config.is_some() {
                return Err(CliError::usage(
                    "--config cannot be combined with --resume (the run's config.toml is used)",
                ));
            }
            let run = RunConfig::read(dir).map_err(|e| read_error("cannot resume", e))?;
            let same = |flag: &str, given: Option<String>, stored: String| match given {
                Some(g) if g != stored => Err(CliError::usage(format!(
                    "--resume: the run in {} has {flag} {stored}, not {g}",
                    dir.display()
                ))),
                _ => Ok(()),
            };
            same("algorithm", args.algo.clone(), run.algo.clone())?;
            same("env", args.env.clone(), run.env.clone())?;
            same(
                "seed",
                args.seed.map(|s| s.to_string()),
                run.seed.to_string(),
            )?;
            TrainPlan {
                plan: Plan::resumed(&run, args.steps, &set)?,
                checkpoint_every: args.checkpoint_every.or(Some(run.checkpoint_every)),
                eval: (
                    args.eval_every.or(Some(run.eval_every)),
                    args.eval_episodes.unwrap_or(run.eval_episodes),
                ),
                dir: dir.clone(),
                resume: true,
            }
        } else {
            let (plan, file) = Plan::fresh(&Request {
                algo: args.algo.as_deref(),
                env: args.env.as_deref(),
                seed: args.seed,
                steps: args.steps,
                config: args.config.as_deref(),
                set,
            })?;
            let dir = match &args.out {
                Some(dir) => dir.clone(),
                None => default_dir(plan.spec.name, &plan.env, plan.seed),
            };
            TrainPlan {
                checkpoint_every: args.checkpoint_every.or(file.checkpoint_every),
                eval: (
                    args.eval_every.or(file.eval_every),
                    args.eval_episodes.or(file.eval_episodes).unwrap_or(10),
                ),
                plan,
                dir,
                resume: false,
            }
        };
        if plan.plan.steps == 0 {
            return Err(CliError::usage("--steps must be at least 1"));
        }
        if plan.checkpoint_every == Some(0) {
            return Err(CliError::usage("--checkpoint-every must be at least 1"));
        }
        Ok(plan)
    }
}

/// `runs/<algo>-<env>-<seed>-<unix time>`, with a suffix if that exists
/// (a `/` in the env id, as in `MinAtar/Breakout-v1`, becomes `-`).
fn default_dir(algo: &str, env: &str, seed: u64) -> PathBuf {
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

/// Turns what a training run reports into CSV rows and progress.
struct RunReporter {
    metrics: MetricsLog,
    /// Each agent's return of the episode about to be reported (multi-agent envs).
    agent_returns: Vec<f64>,
    losses: LossLog,
    rows: Vec<EpisodeRow>,
    recent: VecDeque<f64>,
    episodes: u64,
    wall_offset: f64,
    started: Instant,
    progress: Progress,
    stop: Arc<AtomicBool>,
    error: Option<RunDirError>,
    tensorboard: Option<TensorBoard>,
}

impl RunReporter {
    fn recent_mean(&self) -> Option<f64> {
        (!self.recent.is_empty())
            .then(|| self.recent.iter().sum::<f64>() / self.recent.len() as f64)
    }

    fn flush(&mut self) -> Result<(), CliError> {
        if let Some(e) = self.error.take() {
            return Err(CliError::failed(format!(
                "cannot write the run's logs: {e}"
            )));
        }
        self.metrics.flush()?;
        self.losses.flush()?;
        Ok(())
    }

    fn keep(&mut self, result: run_dir::Result<()>) {
        if let Err(e) = result {
            self.error.get_or_insert(e);
        }
    }

    /// Writes to the TensorBoard log, if there is one; keeps the first error.
    fn tensorboard(&mut self, write: impl FnOnce(&mut TensorBoard) -> std::io::Result<()>) {
        if let Some(tb) = self.tensorboard.as_mut() {
            if let Err(source) = write(tb) {
                let path = tb.dir().to_path_buf();
                self.error.get_or_insert(RunDirError::Io { path, source });
            }
        }
    }
}

impl Reporter for RunReporter {
    fn agent_returns(&mut self, returns: &[f64]) {
        self.agent_returns.clear();
        self.agent_returns.extend_from_slice(returns);
    }

    fn episode(&mut self, global_step: u64, episode_return: f64, length: usize) {
        self.episodes += 1;
        let row = EpisodeRow {
            global_step,
            wall_time_s: ((self.wall_offset + self.started.elapsed().as_secs_f64()) * 1000.0)
                .round()
                / 1000.0,
            episode: self.episodes,
            episode_return,
            episode_length: length as u64,
        };
        let result = self.metrics.push(&row, &self.agent_returns);
        self.agent_returns.clear();
        self.keep(result);
        self.tensorboard(|tb| tb.episode(global_step, episode_return, length as u64));
        self.rows.push(row);
        if self.recent.len() == RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(episode_return);
        let recent = self.recent_mean();
        self.progress.episode(self.episodes, recent);
        self.progress.step(global_step);
    }

    fn update(&mut self, global_step: u64, metrics: &[(&'static str, f64)]) {
        let result = self.losses.push(global_step, metrics);
        self.keep(result);
        self.tensorboard(|tb| tb.update(global_step, metrics));
    }

    fn progress(&mut self, global_step: u64) {
        self.progress.step(global_step);
    }

    fn should_stop(&self) -> bool {
        self.error.is_some() || self.stop.load(Ordering::Relaxed)
    }
}

/// Sets a flag on the first Ctrl-C; exits at once on the second.
fn install_ctrl_c() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let result = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting without a final checkpoint");
            std::process::exit(130);
        }
        eprintln!("\nCtrl-C: stopping after a final checkpoint (press again to quit at once)");
    });
    if let Err(e) = result {
        eprintln!("warning: Ctrl-C will not stop cleanly: {e}");
    }
    stop
}

/// Sets the size of the global compute pool.
pub fn set_threads(threads: Option<usize>) -> Result<(), CliError> {
    if let Some(n) = threads {
        if n == 0 {
            return Err(CliError::usage("--threads must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| CliError::failed(format!("cannot start {n} threads: {e}")))?;
    }
    Ok(())
}

/// Loads `dir`'s checkpoint into `agent`; a missing or corrupt one is a usage error.
pub fn load_checkpoint(agent: &mut dyn Agent, dir: &Path) -> Result<(), CliError> {
    load_file(agent, dir, &dir.join(run_dir::CHECKPOINT))
}

/// Loads the checkpoint file `path` of the run in `dir` into `agent`.
pub fn load_file(agent: &mut dyn Agent, dir: &Path, path: &Path) -> Result<(), CliError> {
    let path = path.to_path_buf();
    if !path.is_file() {
        return Err(CliError::usage(format!(
            "no checkpoint in {}: {} does not exist",
            dir.display(),
            path.display()
        )));
    }
    agent.load(&path).map_err(|e| {
        CliError::usage(format!(
            "cannot load the checkpoint {}: {}",
            path.display(),
            one_line(&e.to_string())
        ))
    })?;
    if !crate::nn::checkpoint::has_checksum(&path).unwrap_or(true) {
        eprintln!(
            "note: {} was written before checkpoints carried a checksum: it loaded, unverified",
            path.display()
        );
    }
    Ok(())
}

fn one_line(text: &str) -> String {
    text.lines().next().unwrap_or("").to_string()
}

/// Draws the reward curve (and the policy map of a tabular agent); a
/// failure is only a warning, the run itself is fine.
fn draw_plots(
    dir: &Path,
    (rows, evals): (&[EpisodeRow], &[(u64, f64)]),
    agent: &dyn Agent,
    progress: Option<&Progress>,
) {
    let title = format!("{} on {}", agent.algo(), agent.env_id());
    let warn = |what: &str, e: &dyn std::fmt::Display| {
        let line = format!("warning: cannot draw {what}: {e}");
        match progress {
            Some(p) => p.println(&line),
            None => eprintln!("{line}"),
        }
    };
    if let Err(e) = plots::reward_curve(&dir.join(run_dir::REWARD_CURVE), rows, evals, &title) {
        warn("the reward curve", &e);
    }
    if let Some(policy) = agent.grid_policy() {
        if let Err(e) = plots::policy_map(&dir.join(run_dir::POLICY), &policy, &title) {
            warn("the policy", &e);
        }
    }
}

/// The evaluations so far, for the plot.
fn evals(evaluator: &Option<Evaluator>) -> &[(u64, f64)] {
    evaluator.as_ref().map_or(&[], |e| &e.points)
}

/// `drl train`.
pub fn run(args: TrainArgs) -> Result<(), CliError> {
    set_threads(args.threads)?;
    // Trained on a thread of the compute pool, the autograd's side-by-side
    // products hand their second half to the other threads cheaply (see
    // `drl_autograd::worth_a_thread`).
    rayon::scope(|_| train_on_pool(args))
}

fn train_on_pool(args: TrainArgs) -> Result<(), CliError> {
    let TrainPlan {
        plan,
        checkpoint_every,
        eval: (eval_every, eval_episodes),
        dir,
        resume,
    } = TrainPlan::resolve(&args)?;
    let stop = install_ctrl_c();
    let built = plan.build(plan.seed)?;
    let rounding = built.rounding_note(plan.steps);
    let (cycle, steps) = (built.cycle, built.steps);
    let mut agent = built.agent;
    // Checkpoints fall between update cycles, so none cuts a rollout.
    let checkpoint_every = checkpoint_every
        .unwrap_or((steps / 10).max(1))
        .div_ceil(cycle)
        * cycle;
    // Evaluations fall between update cycles too; long runs evaluate by default.
    let eval_every = eval_every
        .unwrap_or(if steps >= LONG_RUN { steps / 20 } else { 0 })
        .div_ceil(cycle)
        * cycle;
    let checkpoint = dir.join(run_dir::CHECKPOINT);
    if !resume {
        std::fs::create_dir_all(&dir)
            .map_err(|e| CliError::usage(format!("cannot create {}: {e}", dir.display())))?;
    }
    // Held to the end of the run: a second run on this directory is refused.
    let _lock = RunLock::acquire(&dir).map_err(CliError::usage)?;
    if resume {
        if checkpoint.exists() {
            load_checkpoint(agent.as_mut(), &dir)?;
        } else {
            eprintln!(
                "note: {} holds no checkpoint yet (the run stopped before its first): starting it from step 0",
                dir.display()
            );
        }
        if let Some(note) = agent.resume_note() {
            eprintln!("note: {note}");
        }
        if agent.global_step() > steps {
            return Err(CliError::usage(format!(
                "--resume: the checkpoint in {} is at step {}, past --steps {steps}; give --steps of at least {} to continue it",
                dir.display(),
                agent.global_step(),
                agent.global_step()
            )));
        }
        if let Some(why) = agent.budget_spent() {
            return Err(CliError::usage(format!(
                "--resume: nothing to train: {} in {} stopped at step {}: {why}",
                plan.spec.name,
                dir.display(),
                agent.global_step()
            )));
        }
    } else if dir.join(run_dir::CONFIG).exists() || checkpoint.exists() {
        return Err(CliError::usage(format!(
            "{} already holds a run; continue it with --resume {0} or choose another --out",
            dir.display()
        )));
    }
    let config = RunConfig {
        algo: plan.spec.name.to_string(),
        env: plan.env.clone(),
        seed: plan.seed,
        steps,
        checkpoint_every,
        eval_every,
        eval_episodes,
        preset: plan.preset.clone(),
        hyperparameters: agent.config()?,
    };
    config.write(&dir, plan.spec.docs())?;

    let metrics_path = dir.join(run_dir::METRICS);
    let losses_path = dir.join(run_dir::LOSSES);
    let start_step = agent.global_step();
    let agent_names = agent
        .make_env()?
        .agents()
        .map(|layout| layout.names.clone())
        .unwrap_or_default();
    let (metrics, losses, rows) = if resume {
        for path in [&metrics_path, &losses_path] {
            let dropped = run_dir::repair_torn_tail(path)?;
            if dropped > 0 {
                eprintln!(
                    "note: dropped the torn last row of {} ({dropped} bytes; every whole row is kept)",
                    path.display()
                );
            }
        }
        run_dir::truncate_after(&metrics_path, start_step)?;
        run_dir::truncate_after(&losses_path, start_step)?;
        let rows = if metrics_path.exists() {
            run_dir::read_metrics(&metrics_path).map_err(|e| read_error("cannot resume", e))?
        } else {
            Vec::new()
        };
        (
            MetricsLog::append(&metrics_path, &agent_names)?,
            LossLog::append(&losses_path)?,
            rows,
        )
    } else {
        (
            MetricsLog::create(&metrics_path, &agent_names)?,
            LossLog::create(&losses_path)?,
            Vec::new(),
        )
    };

    let verb = if resume { "resuming" } else { "training" };
    outln!(
        "{verb} {} on {} (seed {}) from step {start_step} to {steps}{rounding} -> {}",
        plan.spec.name,
        plan.env,
        plan.seed,
        dir.display()
    );
    if let Some(preset) = &plan.preset {
        outln!(
            "settings: the {preset} preset (see `drl algos --defaults {} --env {}`)",
            plan.spec.name,
            plan.env
        );
    }
    let tensorboard = if args.no_tensorboard {
        None
    } else {
        let recent: Vec<(f64, u64)> = rows
            .iter()
            .map(|r| (r.episode_return, r.episode_length))
            .collect();
        Some(TensorBoard::create(&dir, start_step, &recent).map_err(|e| {
            CliError::failed(format!(
                "cannot write the TensorBoard log in {}: {e}",
                dir.join(crate::tensorboard::DIR).display()
            ))
        })?)
    };
    let mut reporter = RunReporter {
        tensorboard,
        agent_returns: Vec::new(),
        metrics,
        losses,
        recent: rows
            .iter()
            .rev()
            .take(RECENT)
            .rev()
            .map(|r| r.episode_return)
            .collect(),
        episodes: rows.last().map_or(0, |r| r.episode),
        wall_offset: rows.last().map_or(0.0, |r| r.wall_time_s),
        rows,
        started: Instant::now(),
        progress: Progress::new(steps, start_step),
        stop: stop.clone(),
        error: None,
    };
    let mut evaluator = if eval_every > 0 && eval_episodes > 0 {
        let start = resume.then_some(start_step);
        let settings = (eval_every, eval_episodes as usize, plan.seed);
        Some(Evaluator::new(agent.as_ref(), &dir, settings, start)?)
    } else {
        None
    };
    let record_every = args.record_every;
    if record_every > 0 {
        crate::draw::Scene::for_env(&plan.env)
            .map_err(|e| CliError::usage(format!("--record-every: {e}")))?;
    }
    let mut saved_at = resume.then_some(start_step);
    let mut last_plot = Instant::now();
    loop {
        let step = agent.global_step();
        if step >= steps || reporter.should_stop() {
            break;
        }
        let mut boundary = ((step / checkpoint_every + 1) * checkpoint_every).min(steps);
        if let Some(e) = &evaluator {
            boundary = boundary.min(e.next_after(step));
        }
        if let Some(k) = step.checked_div(record_every) {
            boundary = boundary.min((k + 1) * record_every);
        }
        let result = agent.train(boundary, &mut reporter);
        reporter.flush()?;
        if let Err(e) = result {
            reporter.progress.finish();
            draw_plots(
                &dir,
                (&reporter.rows, evals(&evaluator)),
                agent.as_ref(),
                None,
            );
            return Err(match e {
                RlError::NonFinite { .. } => CliError::failed(format!(
                    "{e}; {}",
                    match saved_at {
                        Some(s) => format!(
                            "the last good checkpoint (step {s}) is kept in {}",
                            checkpoint.display()
                        ),
                        None => "no checkpoint had been written yet".to_string(),
                    }
                )),
                other => CliError::failed(format!("training failed: {other}")),
            });
        }
        if let Some(e) = evaluator.as_mut().filter(|e| e.due(agent.global_step())) {
            let figures = e.evaluate(agent.as_mut())?;
            let at = agent.global_step();
            reporter.tensorboard(|tb| tb.evaluation(at, figures.mean, figures.mean_length));
            let line = format!(
                "evaluation at step {}: mean return {:.2} over {} episodes{}",
                agent.global_step(),
                figures.mean,
                eval_episodes,
                if figures.best { " (best so far)" } else { "" }
            );
            reporter.progress.println(&line);
        }
        let now = agent.global_step();
        if drl_rl::learner::crossed(step, now, record_every) {
            let videos = dir.join("videos");
            std::fs::create_dir_all(&videos).map_err(|e| {
                CliError::failed(format!("cannot create {}: {e}", videos.display()))
            })?;
            let path = videos.join(format!("step-{now}.gif"));
            let seed = plan.seed.wrapping_add(now);
            let frames = super::eval::record_gif(agent.as_mut(), &plan.env, seed, &path)?;
            reporter.progress.println(&format!(
                "video at step {now}: {} ({frames} frames)",
                path.display()
            ));
        }
        agent
            .save(&checkpoint)
            .map_err(|e| CliError::failed(format!("cannot save the checkpoint: {e}")))?;
        saved_at = Some(agent.global_step());
        if last_plot.elapsed() >= PLOT_INTERVAL {
            draw_plots(
                &dir,
                (&reporter.rows, evals(&evaluator)),
                agent.as_ref(),
                Some(&reporter.progress),
            );
            last_plot = Instant::now();
        }
        if agent.global_step() < boundary && !reporter.should_stop() {
            // The agent ended by its own budget (e.g. an episode count).
            break;
        }
    }
    reporter.progress.finish();
    reporter.flush()?;
    if saved_at.is_none() {
        agent
            .save(&checkpoint)
            .map_err(|e| CliError::failed(format!("cannot save the checkpoint: {e}")))?;
    }
    draw_plots(
        &dir,
        (&reporter.rows, evals(&evaluator)),
        agent.as_ref(),
        None,
    );
    let curve = dir.join(run_dir::REWARD_CURVE);
    match reporter.recent_mean() {
        Some(mean) => outln!(
            "{} episodes, {} env steps{rounding}; mean return of the last {} episodes: {mean:.2}",
            reporter.episodes,
            agent.global_step(),
            reporter.recent.len()
        ),
        None => outln!(
            "no episode finished in {} env steps{rounding}",
            agent.global_step()
        ),
    }
    if let Some(why) = agent.budget_spent() {
        if agent.global_step() < steps {
            outln!("stopped at step {} of {steps}: {why}", agent.global_step());
        }
    }
    if agent.grid_policy().is_some() {
        outln!("policy: {}", dir.join(run_dir::POLICY).display());
    }
    if stop.load(Ordering::SeqCst) {
        outln!(
            "stopped by Ctrl-C at step {}; checkpoint saved; continue with: drl train --resume {}",
            agent.global_step(),
            dir.display()
        );
        outln!("reward curve: {}", curve.display());
        return Err(CliError::Interrupted);
    }
    outln!("reward curve: {}", curve.display());
    Ok(())
}
