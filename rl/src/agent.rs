//! The interface every algorithm offers to the command line and to programs
//! that embed drl: train in chunks, act greedily, save and load.

use crate::config::Hyperparameter;
use crate::error::Result;
use crate::report::Reporter;
use std::path::Path;

/// An action chosen by a policy, owned.
#[derive(Debug, Clone, PartialEq)]
pub enum PolicyAction {
    /// An index into a discrete action space.
    Discrete(usize),
    /// A continuous action vector.
    Continuous(Vec<f32>),
}

impl PolicyAction {
    /// The action as the env's borrowed form.
    pub fn as_env_action(&self) -> drl_envs::Action<'_> {
        match self {
            PolicyAction::Discrete(a) => drl_envs::Action::Discrete(*a),
            PolicyAction::Continuous(v) => drl_envs::Action::Continuous(v),
        }
    }
}

/// A greedy policy over a grid world's cells, for drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPolicy {
    /// Rows of the grid.
    pub rows: usize,
    /// Columns of the grid.
    pub cols: usize,
    /// max_a Q(s, a) per cell, row-major.
    pub values: Vec<f64>,
    /// The greedy action per cell (0 up, 1 right, 2 down, 3 left).
    pub actions: Vec<usize>,
    /// The goal cell (row, col), drawn without an arrow.
    pub goal: (usize, usize),
}

/// A trainable agent bound to one env.
pub trait Agent {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// The env id it trains on.
    fn env_id(&self) -> &str;
    /// Its fully resolved hyperparameters.
    fn hyperparameters(&self) -> Vec<Hyperparameter>;
    /// Env steps taken so far (over all parallel envs).
    fn global_step(&self) -> u64;
    /// Trains until `until_step` env steps in total (or until the reporter
    /// asks to stop), reporting episodes and updates. Returns early with
    /// [`RlError::NonFinite`](crate::RlError::NonFinite) if a loss diverges.
    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()>;
    /// The greedy (deterministic) action for one observation.
    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction>;
    /// Writes the networks, optimizer state and step count atomically.
    fn save(&self, path: &Path) -> Result<()>;
    /// Restores what [`Agent::save`] wrote; errors on a mismatched or corrupt file.
    fn load(&mut self, path: &Path) -> Result<()>;
    /// The greedy policy as a grid, for tabular agents on the grid world.
    fn grid_policy(&self) -> Option<GridPolicy> {
        None
    }
}

/// Where an agent's step counters live beside its checkpoint `path`.
fn progress_path(path: &Path) -> std::path::PathBuf {
    path.with_extension("progress")
}

/// Writes the counters a resumed run needs (`global_step`, `episodes`)
/// beside a checkpoint, atomically.
pub fn save_progress(path: &Path, global_step: u64, episodes: u64) -> Result<()> {
    let text = format!("global_step = {global_step}\nepisodes = {episodes}\n");
    drl_nn::checkpoint::write_atomic(&progress_path(path), text.as_bytes())?;
    Ok(())
}

/// Reads what [`save_progress`] wrote: `(global_step, episodes)`.
pub fn load_progress(path: &Path) -> Result<(u64, u64)> {
    let file = progress_path(path);
    let text = std::fs::read_to_string(&file).map_err(|source| drl_nn::Error::Io {
        path: file.clone(),
        source,
    })?;
    let field = |key: &str| -> Result<u64> {
        text.lines()
            .find_map(|l| {
                l.strip_prefix(key)
                    .and_then(|r| r.trim().strip_prefix('='))
                    .map(|v| v.trim().parse::<u64>())
            })
            .and_then(|v| v.ok())
            .ok_or_else(|| crate::RlError::Config {
                key: key.to_string(),
                message: format!("missing or unreadable in {}", file.display()),
            })
    };
    Ok((field("global_step")?, field("episodes")?))
}

/// Runs `episodes` episodes of the agent's greedy policy on a fresh copy of
/// its env, the first reset seeded by `seed`; returns each episode's
/// (return, length).
pub fn evaluate(agent: &mut dyn Agent, episodes: usize, seed: u64) -> Result<Vec<(f64, usize)>> {
    let mut env = drl_envs::make(agent.env_id())?;
    let mut obs = vec![0.0; env.obs_dim()];
    let mut results = Vec::with_capacity(episodes);
    for e in 0..episodes {
        env.reset(if e == 0 { Some(seed) } else { None }, &mut obs)?;
        let (mut ret, mut len) = (0.0, 0);
        loop {
            let action = agent.act(&obs)?;
            let step = env.step(action.as_env_action(), &mut obs)?;
            ret += step.reward;
            len += 1;
            if step.done() {
                break;
            }
        }
        results.push((ret, len));
    }
    Ok(results)
}
