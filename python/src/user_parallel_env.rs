//! A Python PettingZoo `ParallelEnv` as a drl multi-agent env:
//! `register_parallel_env(id, factory)` puts a factory of them into drl's
//! registry in their joint view ([`JointEnv`]), so that IPPO, MAPPO, IDQN
//! and MADDPG train on a user's multi-agent env as on MPE's. Each step is
//! one call into Python under the GIL (and one more for the global state).
//!
//! The Python side (`drl.pettingzoo.register`) hands over an adapter with
//! `possible_agents() -> list[str]`, `observation_space(i)`,
//! `action_space(i)` and `state_space()` (the dicts of
//! `drl.spaces.to_dict`), `reset(seed) -> (list[float], list[int])` (every
//! possible agent's observation, concatenated in agent order with zeros for
//! absent agents, and the live agents' indices), `step(actions) ->
//! (observations, rewards, terminations, truncations, acted, live)` for
//! one action or None per possible agent, and `state() -> list[float]`.

use crate::user_env::{py_action, python_error, space_from};
use drl::envs::multi_agent::{AgentSteps, JointEnv, ParallelEnv};
use drl::envs::{Action, Env, EnvError, Space};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A drl multi-agent env stepping a Python adapter.
struct PythonParallelEnv {
    adapter: Py<PyAny>,
    names: Vec<String>,
    observation_spaces: Vec<Space>,
    action_spaces: Vec<Space>,
    state_space: Space,
    /// The live agents' indices after the last reset or step.
    live: Vec<usize>,
    /// Every possible agent's last observation, concatenated.
    last_obs: Vec<f32>,
}

/// What the adapter's `step` returns.
type StepResult = (
    Vec<f32>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Vec<bool>,
    Vec<usize>,
);

impl PythonParallelEnv {
    fn new(factory: &Py<PyAny>) -> PyResult<PythonParallelEnv> {
        Python::attach(|py| {
            let adapter = factory.call0(py)?;
            let names: Vec<String> = adapter.call_method0(py, "possible_agents")?.extract(py)?;
            let space = |method: &str, i: Option<usize>| -> PyResult<Space> {
                let d = match i {
                    Some(i) => adapter.call_method1(py, method, (i,))?,
                    None => adapter.call_method0(py, method)?,
                };
                space_from(&d.into_bound(py))
            };
            let observation_spaces = (0..names.len())
                .map(|i| space("observation_space", Some(i)))
                .collect::<PyResult<Vec<_>>>()?;
            let action_spaces = (0..names.len())
                .map(|i| space("action_space", Some(i)))
                .collect::<PyResult<Vec<_>>>()?;
            let state_space = space("state_space", None)?;
            let total = observation_spaces.iter().map(Space::flat_dim).sum();
            Ok(PythonParallelEnv {
                adapter,
                names,
                observation_spaces,
                action_spaces,
                state_space,
                live: Vec::new(),
                last_obs: vec![0.0; total],
            })
        })
    }

    /// Checks and keeps what a reset or step returned.
    fn keep(
        &mut self,
        values: Vec<f32>,
        live: Vec<usize>,
        obs: &mut [f32],
    ) -> Result<(), EnvError> {
        if values.len() != self.last_obs.len() || obs.len() != values.len() {
            return Err(EnvError::InvalidConfig(format!(
                "the Python env returned {} observation values for its agents' {}",
                values.len(),
                self.last_obs.len()
            )));
        }
        if let Some(&bad) = live.iter().find(|&&i| i >= self.names.len()) {
            return Err(EnvError::InvalidConfig(format!(
                "the Python env named agent {bad} live, of {} agents",
                self.names.len()
            )));
        }
        obs.copy_from_slice(&values);
        self.last_obs = values;
        self.live = live;
        Ok(())
    }
}

impl ParallelEnv for PythonParallelEnv {
    fn possible_agents(&self) -> &[String] {
        &self.names
    }

    fn agents(&self) -> &[usize] {
        &self.live
    }

    fn observation_space(&self, agent: usize) -> &Space {
        &self.observation_spaces[agent]
    }

    fn action_space(&self, agent: usize) -> &Space {
        &self.action_spaces[agent]
    }

    fn state_space(&self) -> &Space {
        &self.state_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        let (values, live): (Vec<f32>, Vec<usize>) = Python::attach(|py| {
            self.adapter
                .call_method1(py, "reset", (seed,))
                .and_then(|o| o.extract(py))
        })
        .map_err(python_error)?;
        self.keep(values, live, obs)
    }

    fn step(
        &mut self,
        actions: &[Option<Action<'_>>],
        obs: &mut [f32],
        out: &mut AgentSteps,
    ) -> Result<(), EnvError> {
        let k = self.names.len();
        out.check_len(k)?;
        let (values, rewards, terminations, truncations, acted, live): StepResult =
            Python::attach(|py| {
                let list = actions
                    .iter()
                    .map(|action| match action {
                        None => Ok(py.None()),
                        Some(action) => py_action(py, *action),
                    })
                    .collect::<PyResult<Vec<_>>>()?;
                self.adapter
                    .call_method1(py, "step", (list,))
                    .and_then(|o| o.extract(py))
            })
            .map_err(python_error)?;
        let steps = AgentSteps {
            rewards,
            terminations,
            truncations,
            acted,
        };
        steps.check_len(k)?;
        self.keep(values, live, obs)?;
        *out = steps;
        Ok(())
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        if obs.len() != self.last_obs.len() {
            return Err(EnvError::WrongLength {
                what: "observations",
                expected: self.last_obs.len(),
                got: obs.len(),
            });
        }
        obs.copy_from_slice(&self.last_obs);
        Ok(())
    }

    fn state(&self, state: &mut [f32]) -> Result<(), EnvError> {
        let values: Vec<f32> = Python::attach(|py| {
            self.adapter
                .call_method0(py, "state")
                .and_then(|o| o.extract(py))
        })
        .map_err(python_error)?;
        if values.len() != state.len() {
            return Err(EnvError::InvalidConfig(format!(
                "the Python env's state has {} values for a state space of {}",
                values.len(),
                state.len()
            )));
        }
        state.copy_from_slice(&values);
        Ok(())
    }
}

/// The joint view of a fresh adapter from `factory`.
fn joint(factory: &Py<PyAny>) -> PyResult<JointEnv<PythonParallelEnv>> {
    let env = PythonParallelEnv::new(factory)?;
    JointEnv::new(env).map_err(crate::env_error)
}

/// Registers `factory` (a callable returning an adapter, see the module
/// doc) under `id` in its joint view, with the time limit
/// `max_episode_steps`; returns the joint view's observation and action
/// spaces (dicts).
#[pyfunction]
#[pyo3(signature = (id, factory, max_episode_steps = None, description = "a Python multi-agent env"))]
pub fn register_parallel_env<'py>(
    py: Python<'py>,
    id: &str,
    factory: Py<PyAny>,
    max_episode_steps: Option<usize>,
    description: &str,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    // Build one now, so that a broken factory fails here, not in training;
    // it is the first env the registry hands out, so none is made in vain.
    let first = joint(&factory)?;
    let spaces = (
        crate::space_dict(py, first.observation_space())?,
        crate::space_dict(py, first.action_space())?,
    );
    let first = std::sync::Mutex::new(Some(first));
    drl::envs::register(id, description, max_episode_steps, move || {
        let made = first
            .lock()
            .ok()
            .and_then(|mut first| first.take())
            .map_or_else(|| joint(&factory), Ok);
        match made {
            Ok(env) => Box::new(env) as Box<dyn Env>,
            Err(e) => crate::user_env::broken(e.to_string()),
        }
    })
    .map_err(crate::env_error)?;
    Ok(spaces)
}
