//! `drl train`: the flags become a [`Plan`] and [`RunOptions`], a [`Run`]
//! trains with a progress display and Ctrl-C as its stop request, and the
//! summary is printed.

use super::progress::Progress;
use super::{CliError, TrainArgs};
use crate::run::{
    self, Callback, Control, Episode, Outcome, Plan, Request, Run, RunInfo, RunOptions, StopReason,
    StopRequest,
};
use crate::run_dir::{PartialConfig, RunConfig};
use drl_rl::config::overrides_table;
use std::collections::VecDeque;
use std::path::Path;

/// The seed when none is given (CleanRL's default).
pub const DEFAULT_SEED: u64 = run::plan::DEFAULT_SEED;

/// `--set` after `--num-envs`, as one table of TOML values.
fn overrides(args: &TrainArgs) -> toml::Table {
    let mut set: Vec<(String, String)> = Vec::new();
    if let Some(n) = args.num_envs {
        set.push(("num_envs".to_string(), n.to_string()));
    }
    set.extend(args.set.iter().cloned());
    overrides_table(&set)
}

/// The options the flags give; `file` fills what they leave out on a fresh
/// run (a resumed run keeps its own).
fn options(args: &TrainArgs, dir: &Path, file: Option<&PartialConfig>) -> RunOptions {
    RunOptions {
        checkpoint_every: args
            .checkpoint_every
            .or(file.and_then(|f| f.checkpoint_every)),
        eval_every: args.eval_every.or(file.and_then(|f| f.eval_every)),
        eval_episodes: args.eval_episodes.or(file.and_then(|f| f.eval_episodes)),
        tensorboard: !args.no_tensorboard,
        record_every: args.record_every,
        ..RunOptions::new(dir)
    }
}

/// `--resume DIR`: the flags that name the run must agree with it.
fn resume(args: &TrainArgs, dir: &Path) -> Result<Run, CliError> {
    if args.config.is_some() {
        return Err(CliError::usage(
            "--config cannot be combined with --resume (the run's config.toml is used)",
        ));
    }
    let stored = RunConfig::read(dir)
        .map_err(|e| CliError::usage(format!("cannot resume: {}", not_found(e))))?;
    let same = |flag: &str, given: Option<String>, stored: String| match given {
        Some(g) if g != stored => Err(CliError::usage(format!(
            "--resume: the run in {} has {flag} {stored}, not {g}",
            dir.display()
        ))),
        _ => Ok(()),
    };
    same("algorithm", args.algo.clone(), stored.algo.clone())?;
    same("env", args.env.clone(), stored.env.clone())?;
    same(
        "seed",
        args.seed.map(|s| s.to_string()),
        stored.seed.to_string(),
    )?;
    check_steps(args.steps)?;
    let options = options(args, dir, None);
    Ok(Run::resume(dir, args.steps, &overrides(args), options)?)
}

/// A fresh run from the flags and `--config`.
fn create(args: &TrainArgs) -> Result<Run, CliError> {
    let (plan, file) = Plan::fresh(&Request {
        algo: args.algo.as_deref(),
        env: args.env.as_deref(),
        seed: args.seed,
        steps: args.steps,
        config: args.config.as_deref(),
        overrides: overrides(args),
    })?;
    let dir = match &args.out {
        Some(dir) => dir.clone(),
        None => run::default_dir(plan.spec.name, &plan.env, plan.seed),
    };
    let options = options(args, &dir, Some(&file));
    Ok(Run::create(plan, options)?)
}

fn check_steps(steps: Option<u64>) -> Result<(), CliError> {
    if steps == Some(0) {
        return Err(CliError::usage("--steps must be at least 1"));
    }
    Ok(())
}

/// "… does not exist" for a missing file, else the error.
fn not_found(e: crate::run_dir::RunDirError) -> String {
    match e {
        crate::run_dir::RunDirError::Io { path, source }
            if source.kind() == std::io::ErrorKind::NotFound =>
        {
            format!("{} does not exist", path.display())
        }
        other => other.to_string(),
    }
}

/// The progress display as a callback: steps, episodes, the recent mean
/// return, and the run's messages above the bar.
struct ProgressDisplay {
    progress: Option<Progress>,
    recent: VecDeque<f64>,
}

impl ProgressDisplay {
    fn println(&self, line: &str) {
        match &self.progress {
            Some(p) => p.println(line),
            None => outln!("{line}"),
        }
    }
}

impl Callback for ProgressDisplay {
    fn on_training_start(&mut self, info: &RunInfo<'_>) -> run::Result<()> {
        let tail = &info.history[info.history.len().saturating_sub(run::RECENT)..];
        self.recent = tail.iter().map(|r| r.episode_return).collect();
        self.progress = Some(Progress::new(info.steps, info.start_step));
        Ok(())
    }

    fn on_step(&mut self, global_step: u64) -> run::Result<Control> {
        if let Some(p) = self.progress.as_mut() {
            p.step(global_step);
        }
        Ok(Control::Continue)
    }

    fn on_episode(&mut self, episode: &Episode<'_>) -> run::Result<Control> {
        if self.recent.len() == run::RECENT {
            self.recent.pop_front();
        }
        self.recent.push_back(episode.episode_return);
        let mean = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        if let Some(p) = self.progress.as_mut() {
            p.episode(episode.episode, Some(mean));
        }
        Ok(Control::Continue)
    }

    fn on_message(&mut self, line: &str) {
        self.println(line);
    }

    fn on_training_end(
        &mut self,
        _agent: &dyn drl_rl::Agent,
        _outcome: Option<&Outcome>,
    ) -> run::Result<()> {
        if let Some(p) = self.progress.as_mut() {
            p.finish();
        }
        Ok(())
    }
}

/// Sets the size of the global compute pool.
pub fn set_threads(threads: Option<usize>) -> Result<(), CliError> {
    if let Some(n) = threads {
        crate::run::check_threads(n)?;
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| CliError::failed(format!("cannot start {n} threads: {e}")))?;
    }
    Ok(())
}

/// `drl train`.
pub fn run(args: TrainArgs) -> Result<(), CliError> {
    set_threads(args.threads)?;
    // Trained on a thread of the compute pool, the autograd's side-by-side
    // products hand their second half to the other threads cheaply (see
    // `drl_autograd::worth_a_thread`).
    rayon::scope(|_| train_on_pool(&args))
}

fn train_on_pool(args: &TrainArgs) -> Result<(), CliError> {
    check_steps(args.steps)?;
    let mut run = match &args.resume {
        Some(dir) => resume(args, dir)?,
        None => create(args)?,
    };
    let stop = StopRequest::new().on_ctrl_c().unwrap_or_else(|e| {
        eprintln!("warning: Ctrl-C will not stop cleanly: {e}");
        StopRequest::new()
    });
    run.set_stop_request(stop);
    for note in run.notes() {
        eprintln!("note: {note}");
    }
    print_start(&run);
    run.add_callback(ProgressDisplay {
        progress: None,
        recent: VecDeque::new(),
    });
    let outcome = run.train()?;
    print_end(&run, &outcome)
}

fn print_start(run: &Run) {
    let config = run.config();
    let verb = if run.is_resumed() {
        "resuming"
    } else {
        "training"
    };
    outln!(
        "{verb} {} on {} (seed {}) from step {} to {}{} -> {}",
        config.algo,
        config.env,
        config.seed,
        run.start_step(),
        config.steps,
        run.rounding_note(),
        run.dir().display()
    );
    if let Some(preset) = &config.preset {
        outln!(
            "settings: the {preset} preset (see `drl algos --defaults {} --env {}`)",
            config.algo,
            config.env
        );
    }
}

fn print_end(run: &Run, outcome: &Outcome) -> Result<(), CliError> {
    let rounding = run.rounding_note();
    match outcome.recent_mean {
        Some(mean) => outln!(
            "{} episodes, {} env steps{rounding}; mean return of the last {} episodes: {mean:.2}",
            outcome.episodes,
            outcome.global_step,
            outcome.recent_count
        ),
        None => outln!(
            "no episode finished in {} env steps{rounding}",
            outcome.global_step
        ),
    }
    if let Some(StopReason::Budget(why)) = &outcome.stopped {
        outln!(
            "stopped at step {} of {}: {why}",
            outcome.global_step,
            outcome.steps
        );
    }
    if let Some(StopReason::Callback(why)) = &outcome.stopped {
        outln!("stopped at step {}: {why}", outcome.global_step);
    }
    if run.agent().grid_policy().is_some() {
        outln!(
            "policy: {}",
            run.dir().join(crate::run_dir::POLICY).display()
        );
    }
    if outcome.stopped == Some(StopReason::Requested) {
        outln!(
            "stopped by Ctrl-C at step {}; checkpoint saved; continue with: drl train --resume {}",
            outcome.global_step,
            run.dir().display()
        );
        outln!("reward curve: {}", run.reward_curve().display());
        return Err(CliError::Interrupted);
    }
    outln!("reward curve: {}", run.reward_curve().display());
    Ok(())
}
