//! The interface every algorithm offers to the command line and to programs
//! that embed drl: train in chunks, act greedily, save and load.

use crate::config::Hyperparameter;
use crate::error::Result;
use crate::report::Reporter;
use drl_envs::Env;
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

const GLOBAL_STEP_KEY: &str = "drl.global_step";
const EPISODES_KEY: &str = "drl.episodes";

/// Writes an agent's checkpoint: the parameters of `store`, the optimizer's
/// state if there is one, and the run's counters (`global_step`, `episodes`)
/// in the safetensors header — one file, written atomically, so weights and
/// counters can never come from different moments.
pub fn save_checkpoint<S: drl_autograd::Scalar>(
    path: &Path,
    store: &drl_nn::ParamStore<S>,
    optimizer: Option<&dyn drl_nn::Optimizer<S>>,
    global_step: u64,
    episodes: u64,
) -> Result<()> {
    let counters = counter_metadata(global_step, episodes);
    drl_nn::checkpoint::save_with_metadata(path, store, optimizer, &counters)?;
    Ok(())
}

/// The run's counters as the checkpoint header's metadata entries.
fn counter_metadata(global_step: u64, episodes: u64) -> [(&'static str, String); 2] {
    [
        (GLOBAL_STEP_KEY, global_step.to_string()),
        (EPISODES_KEY, episodes.to_string()),
    ]
}

/// Reads what [`save_checkpoint`] wrote into `store` (and `optimizer`) and
/// returns `(global_step, episodes)`. Nothing changes unless the whole file
/// checks out.
pub fn load_checkpoint<S: drl_autograd::Scalar>(
    path: &Path,
    store: &mut drl_nn::ParamStore<S>,
    optimizer: Option<&mut dyn drl_nn::Optimizer<S>>,
) -> Result<(u64, u64)> {
    let counters = read_counters(path)?;
    match optimizer {
        Some(opt) => drl_nn::checkpoint::load_with_optimizer(path, store, opt)?,
        None => drl_nn::checkpoint::load(path, store)?,
    }
    Ok(counters)
}

/// [`save_checkpoint`] for an agent of several networks, each with its
/// optimizer (actor, critics, targets, an entropy coefficient): every
/// [`Part`](drl_nn::checkpoint::Part) under its prefix, and the counters, in
/// one atomic file.
pub fn save_checkpoint_parts(
    path: &Path,
    parts: &[drl_nn::checkpoint::Part<'_, f32>],
    global_step: u64,
    episodes: u64,
) -> Result<()> {
    let counters = counter_metadata(global_step, episodes);
    drl_nn::checkpoint::save_parts(path, parts, &counters)?;
    Ok(())
}

/// Reads what [`save_checkpoint_parts`] wrote into `parts`; returns
/// `(global_step, episodes)`. Nothing changes unless the whole file checks out.
pub fn load_checkpoint_parts(
    path: &Path,
    parts: &mut [drl_nn::checkpoint::PartMut<'_, f32>],
) -> Result<(u64, u64)> {
    let counters = read_counters(path)?;
    drl_nn::checkpoint::load_parts(path, parts)?;
    Ok(counters)
}

/// The run's counters from a checkpoint's header.
fn read_counters(path: &Path) -> Result<(u64, u64)> {
    let metadata = drl_nn::checkpoint::read_metadata(path)?;
    let counter = |key: &str| -> Result<u64> {
        metadata
            .get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| crate::RlError::Config {
                key: key.to_string(),
                message: format!(
                    "missing or unreadable in the header of {}: not a drl training checkpoint",
                    path.display()
                ),
            })
    };
    Ok((counter(GLOBAL_STEP_KEY)?, counter(EPISODES_KEY)?))
}

/// The longest evaluation episode, in env steps: the 108,000-frame (30
/// minutes at 60 Hz) cap that Machado et al. (2018) set for Atari. Envs
/// registered with a time limit end long before it; it keeps an evaluation
/// of envs without one (the MinAtar games) finite when the policy never
/// loses.
pub const EVAL_MAX_STEPS: usize = 108_000;

/// Runs `episodes` episodes of the agent's greedy policy on a fresh copy of
/// its env, the first reset seeded by `seed` (later resets continue the
/// env's random stream, as in Gymnasium); returns each episode's
/// (return, length). Episodes are cut at [`EVAL_MAX_STEPS`].
pub fn evaluate(agent: &mut dyn Agent, episodes: usize, seed: u64) -> Result<Vec<(f64, usize)>> {
    let mut env = drl_envs::make(agent.env_id())?;
    evaluate_on(agent, env.as_mut(), episodes, seed, EVAL_MAX_STEPS)
}

/// [`evaluate`] on a given env, each episode cut after `max_steps` steps.
pub fn evaluate_on(
    agent: &mut dyn Agent,
    env: &mut dyn Env,
    episodes: usize,
    seed: u64,
    max_steps: usize,
) -> Result<Vec<(f64, usize)>> {
    let mut obs = vec![0.0; env.obs_dim()];
    let mut results = Vec::with_capacity(episodes);
    for e in 0..episodes {
        env.reset(if e == 0 { Some(seed) } else { None }, &mut obs)?;
        let (mut ret, mut len) = (0.0, 0);
        while len < max_steps {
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

#[cfg(test)]
mod tests {
    use super::*;
    use drl_autograd::Tensor;
    use drl_nn::ParamStore;

    fn store(v: f32) -> ParamStore<f32> {
        let mut s = ParamStore::new();
        s.add("w", Tensor::from_vec(&[2], vec![v, -v]).unwrap())
            .unwrap();
        s
    }

    #[test]
    fn counters_travel_in_the_checkpoint_itself() {
        let dir = std::env::temp_dir().join(format!("drl-agent-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("checkpoint.safetensors");
        save_checkpoint(&path, &store(1.5), None, 1234, 56).unwrap();
        let mut loaded = store(0.0);
        assert_eq!(
            load_checkpoint(&path, &mut loaded, None).unwrap(),
            (1234, 56)
        );
        assert_eq!(loaded.get("w").unwrap().value().data(), &[1.5, -1.5]);

        // Plain weights without a run's counters are refused, untouched.
        drl_nn::checkpoint::save(&path, &store(9.0)).unwrap();
        let mut kept = store(2.0);
        assert!(matches!(
            load_checkpoint(&path, &mut kept, None),
            Err(crate::RlError::Config { .. })
        ));
        assert_eq!(kept.get("w").unwrap().value().data(), &[2.0, -2.0]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
