//! Reading a finished (or stopped) run back: its config and its agent with
//! a checkpoint loaded, as `drl eval`, the Python package and a resumed
//! [`crate::run::Run`] do.

use super::plan::Plan;
use super::{Result, RunError};
use crate::run_dir::{self, RunConfig, RunDirError};
use drl_rl::Agent;
use std::path::Path;

/// Which of a run's saved policies to load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Checkpoint {
    /// The last checkpoint (`checkpoint.safetensors`).
    #[default]
    Last,
    /// The best evaluation's policy during training (`best.safetensors`).
    Best,
}

impl Checkpoint {
    /// The file's name in the run directory.
    pub fn file_name(self) -> &'static str {
        match self {
            Checkpoint::Last => run_dir::CHECKPOINT,
            Checkpoint::Best => run_dir::BEST,
        }
    }
}

/// A run directory's config; a missing or bad one is a usage error.
pub fn read_run(dir: &Path) -> Result<RunConfig> {
    if !dir.is_dir() {
        let why = if dir.exists() {
            "it is a file; give the directory that holds config.toml"
        } else {
            "it does not exist"
        };
        return Err(RunError::usage(format!(
            "{} is not a run directory ({why})",
            dir.display()
        )));
    }
    RunConfig::read(dir).map_err(|e| match e {
        RunDirError::Io { path, source } if source.kind() == std::io::ErrorKind::NotFound => {
            RunError::usage(format!(
                "{} is not a run directory: {} does not exist",
                dir.display(),
                path.display()
            ))
        }
        other => RunError::usage(format!("cannot read the run's config: {other}")),
    })
}

/// A run read back from its directory.
pub struct LoadedRun {
    /// Its agent, the checkpoint loaded.
    pub agent: Box<dyn Agent>,
    /// Its config.toml.
    pub config: RunConfig,
    /// A note on the checkpoint (written before checksums: loaded,
    /// unverified), if any.
    pub note: Option<String>,
}

/// The run in `dir`: its config and its agent with `which` checkpoint
/// loaded, ready to act greedily or to be evaluated.
pub fn load(dir: &Path, which: Checkpoint) -> Result<LoadedRun> {
    let config = read_run(dir)?;
    let (agent, note) = load_agent(dir, &config, which)?;
    Ok(LoadedRun {
        agent,
        config,
        note,
    })
}

/// Builds the agent of the run `run` (read from `dir`) and loads `which`
/// checkpoint into it; with [`load_file`]'s note.
pub fn load_agent(
    dir: &Path,
    run: &RunConfig,
    which: Checkpoint,
) -> Result<(Box<dyn Agent>, Option<String>)> {
    let rebuild = |e: RunError| RunError::usage(format!("cannot rebuild the run's agent: {e}"));
    let plan = Plan::resumed(run, None, &toml::Table::new()).map_err(rebuild)?;
    let mut agent = plan.build(run.seed).map_err(rebuild)?.agent;
    agent.bind_to_run(run.run_id.as_deref().unwrap_or(""));
    let note = load_file(agent.as_mut(), dir, &dir.join(which.file_name()))?;
    Ok((agent, note))
}

/// Loads the checkpoint file `path` of the run in `dir` into `agent`; a
/// missing or corrupt one is a usage error. Returns a note when the file
/// predates checksums (it loaded, unverified).
pub fn load_file(agent: &mut dyn Agent, dir: &Path, path: &Path) -> Result<Option<String>> {
    if path.is_dir() {
        return Err(RunError::usage(format!(
            "{} is a directory, not a checkpoint file",
            path.display()
        )));
    }
    if !path.is_file() {
        return Err(RunError::usage(format!(
            "no checkpoint in {}: {} does not exist",
            dir.display(),
            path.display()
        )));
    }
    agent.load(path).map_err(|e| {
        RunError::usage(format!(
            "cannot load the checkpoint {}: {}",
            path.display(),
            one_line(&e.to_string())
        ))
    })?;
    let unverified = !drl_nn::checkpoint::has_checksum(path).unwrap_or(true);
    Ok(unverified.then(|| {
        format!(
            "{} was written before checkpoints carried a checksum: it loaded, unverified",
            path.display()
        )
    }))
}

/// The first line of a message.
pub(crate) fn one_line(text: &str) -> String {
    text.lines().next().unwrap_or("").to_string()
}
