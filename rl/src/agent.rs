//! The interface every algorithm offers to the command line and to programs
//! that embed drl: train in chunks, act greedily, save and load.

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
    /// One index per component of a multi-discrete space (every agent's
    /// action of a multi-agent env seen as one, [`drl_envs::JointEnv`]).
    MultiDiscrete(Vec<usize>),
}

impl PolicyAction {
    /// The action as the env's borrowed form.
    pub fn as_env_action(&self) -> drl_envs::Action<'_> {
        match self {
            PolicyAction::Discrete(a) => drl_envs::Action::Discrete(*a),
            PolicyAction::Continuous(v) => drl_envs::Action::Continuous(v),
            PolicyAction::MultiDiscrete(v) => drl_envs::Action::MultiDiscrete(v),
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

/// A trainable agent bound to its envs: what the command line and
/// programs that embed drl drive. [`crate::Trainer`] implements it for
/// every algorithm.
pub trait Agent {
    /// The algorithm's name, as `drl train` takes it.
    fn algo(&self) -> &'static str;
    /// The name of the envs it trains on.
    fn env_id(&self) -> &str;
    /// Its fully resolved config, as a TOML table (the typed struct
    /// serialized).
    fn config(&self) -> Result<toml::Table>;
    /// Env steps taken so far (over all parallel envs).
    fn global_step(&self) -> u64;
    /// Episodes finished so far (over all parallel envs).
    fn episodes(&self) -> u64;
    /// The run's length in env steps, which schedules whose horizon is
    /// `auto` span. Without a call, the first [`Agent::train`]'s target.
    fn set_run_length(&mut self, steps: u64);
    /// Env steps per update cycle (a whole rollout, or one vector step):
    /// a run's length is best a multiple of it.
    fn steps_per_cycle(&self) -> u64 {
        1
    }
    /// Why it will not train further (a spent episode budget), if so.
    fn budget_spent(&self) -> Option<String> {
        None
    }
    /// Trains until `until_step` env steps in total (or until the reporter
    /// asks to stop, or the budget is spent), reporting episodes and
    /// updates. A run trained in several calls says its whole length first
    /// ([`Agent::set_run_length`]); otherwise the first call's target is
    /// taken as the run's length. Returns early with
    /// [`RlError::NonFinite`](crate::RlError::NonFinite) if a loss diverges.
    fn train(&mut self, until_step: u64, reporter: &mut dyn Reporter) -> Result<()>;
    /// The policy's actions for a batch of observations
    /// ([`PolicyQuery`](crate::PolicyQuery): greedy or drawn, episode
    /// starts, action masks), one per row; training is unaffected.
    fn predict(&mut self, query: &crate::PolicyQuery<'_>) -> Result<Vec<PolicyAction>>;
    /// The greedy (deterministic) action for one observation.
    fn act(&mut self, obs: &[f32]) -> Result<PolicyAction>;

    /// A new episode begins for [`Agent::act`]: agents that keep something
    /// across greedy steps (h-DQN's current goal) start afresh. Evaluation
    /// calls it after every reset; the default does nothing.
    fn begin_episode(&mut self) {}
    /// A fresh env like the ones it trains on (for evaluation).
    fn make_env(&self) -> Result<Box<dyn Env>>;
    /// Where the agents' rows lie in its env's observations, for a
    /// multi-agent env seen as one; None for one agent. Read without
    /// making an env.
    fn env_agents(&self) -> Option<&drl_envs::multi_agent::AgentLayout>;
    /// Writes the networks, optimizer state and counters atomically.
    fn save(&mut self, path: &Path) -> Result<()>;
    /// Writes the networks and counters only (no run state, no replay
    /// buffer): a snapshot of the policy, as `best.safetensors` keeps the
    /// best one seen by evaluation during training. [`Agent::load`] reads it.
    fn save_policy(&mut self, path: &Path) -> Result<()> {
        self.save(path)
    }
    /// Restores what [`Agent::save`] wrote; errors on a mismatched or corrupt file.
    fn load(&mut self, path: &Path) -> Result<()>;
    /// Names the run this agent belongs to (a run directory's `run_id`;
    /// empty for a run directory written before runs had ids): its
    /// checkpoints carry the name, and [`Agent::load`] refuses a
    /// checkpoint of another run (another algorithm, env or seed, or
    /// another run id). An agent never bound loads any checkpoint whose
    /// tensors fit it. The default keeps no name.
    fn bind_to_run(&mut self, run_id: &str) {
        let _ = run_id;
    }
    /// The greedy policy as a grid, for tabular agents on the grid world.
    fn grid_policy(&self) -> Option<GridPolicy> {
        None
    }
    /// After a load: why the run will not continue exactly as if it had
    /// not stopped (envs that cannot be snapshot, an unsaved replay
    /// buffer), if so.
    fn resume_note(&self) -> Option<String> {
        None
    }
}

const GLOBAL_STEP_KEY: &str = "drl.global_step";
const EPISODES_KEY: &str = "drl.episodes";
/// The checkpoint header entry of the observation and reward normalisation
/// statistics.
pub(crate) const NORMALIZER_KEY: &str = "drl.normalizer";

/// The run's counters as the checkpoint header's metadata entries.
pub(crate) fn counter_metadata(global_step: u64, episodes: u64) -> [(&'static str, String); 2] {
    [
        (GLOBAL_STEP_KEY, global_step.to_string()),
        (EPISODES_KEY, episodes.to_string()),
    ]
}

fn not_a_checkpoint(key: &str, path: &Path) -> crate::RlError {
    crate::RlError::Config {
        key: key.to_string(),
        message: format!(
            "missing or unreadable in the header of {}: not a drl training checkpoint",
            path.display()
        ),
    }
}

/// The run's counters `(global_step, episodes)` from a checkpoint's header.
pub(crate) fn read_counters(
    metadata: &std::collections::HashMap<String, String>,
    path: &Path,
) -> Result<(u64, u64)> {
    let counter = |key: &str| -> Result<u64> {
        metadata
            .get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| not_a_checkpoint(key, path))
    };
    Ok((counter(GLOBAL_STEP_KEY)?, counter(EPISODES_KEY)?))
}

/// Floats as header text that reads back bit for bit (Rust prints the
/// shortest decimal that parses to the same f64).
pub(crate) fn encode_floats(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(" ")
}

/// What [`encode_floats`] wrote under `key`.
pub(crate) fn decode_floats(
    metadata: &std::collections::HashMap<String, String>,
    key: &str,
    path: &Path,
) -> Result<Vec<f64>> {
    let text = metadata
        .get(key)
        .ok_or_else(|| not_a_checkpoint(key, path))?;
    text.split_whitespace()
        .map(|v| v.parse::<f64>().map_err(|_| not_a_checkpoint(key, path)))
        .collect()
}

/// The longest evaluation episode, in env steps: the 108,000-frame (30
/// minutes at 60 Hz) cap that Machado et al. (2018) set for Atari. Envs
/// registered with a time limit end long before it; it keeps an evaluation
/// of envs without one (the MinAtar games) finite when the policy never
/// loses.
pub const EVAL_MAX_STEPS: usize = 108_000;

/// The agent's greedy action for `obs`, the current observation of `env`,
/// among the env's legal actions when it masks them; `episode_start` says
/// whether `obs` is an episode's first.
pub fn greedy_in(
    agent: &mut dyn Agent,
    env: &dyn Env,
    obs: &[f32],
    episode_start: bool,
) -> Result<PolicyAction> {
    let Some(mask) = env.action_mask() else {
        return agent.act(obs);
    };
    let start = [episode_start];
    let query = crate::PolicyQuery::greedy(obs, &start).with_masks(mask);
    agent
        .predict(&query)?
        .pop()
        .ok_or_else(|| crate::RlError::Invalid("the policy answered no action".into()))
}

/// Runs `episodes` episodes of the agent's greedy policy on a fresh env
/// like its own ([`Agent::make_env`]), the first reset seeded by `seed` (later resets continue the
/// env's random stream, as in Gymnasium); returns each episode's
/// (return, length). Episodes are cut at [`EVAL_MAX_STEPS`].
pub fn evaluate(agent: &mut dyn Agent, episodes: usize, seed: u64) -> Result<Vec<(f64, usize)>> {
    let mut env = agent.make_env()?;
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
        agent.begin_episode();
        let (mut ret, mut len) = (0.0, 0);
        while len < max_steps {
            let action = greedy_in(agent, env, &obs, len == 0)?;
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
