//! A Python env as a drl env: `register_env(id, factory)` puts a factory
//! of Gymnasium-style envs into drl's registry, so `drl train` (and every
//! agent) trains on it. Each step calls into Python under the GIL: slower
//! than a Rust env, but any `gymnasium.Env` with a `Discrete` or flat `Box`
//! action space and a `Box` observation space works.
//!
//! The Python side (`drl.register`) hands over an adapter object with
//! `observation_space()` and `action_space()` (the dicts of
//! `drl.spaces.to_dict`), `reset(seed) -> list[float]` and
//! `step(action) -> (list[float], reward, terminated, truncated)`.

use drl::envs::{Action, Env, EnvError, Space, Step};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A space from the dict form.
pub(crate) fn space_from(d: &Bound<'_, PyAny>) -> PyResult<Space> {
    let d = d.cast::<PyDict>()?;
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(key)?.ok_or_else(|| {
            pyo3::exceptions::PyValueError::new_err(format!("a space dict needs {key}"))
        })
    };
    let kind: String = get("kind")?.extract()?;
    Ok(match kind.as_str() {
        "discrete" => Space::Discrete {
            n: get("n")?.extract()?,
        },
        "box" => Space::Box {
            low: get("low")?.extract()?,
            high: get("high")?.extract()?,
            shape: get("shape")?.extract()?,
        },
        "multi_discrete" => Space::MultiDiscrete {
            nvec: get("nvec")?.extract()?,
        },
        other => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "unknown space kind {other}"
            )))
        }
    })
}

/// A drl env stepping a Python adapter.
struct PythonEnv {
    adapter: Py<PyAny>,
    observation_space: Space,
    action_space: Space,
    /// The legal actions after the last reset or step, for an env that
    /// masks them (asked once per reset or step only when its first reset
    /// said it does).
    mask: Option<Vec<bool>>,
}

/// An action as the Python adapter takes it: an int, or a list of floats
/// or ints.
pub(crate) fn py_action(py: Python<'_>, action: Action<'_>) -> PyResult<Py<PyAny>> {
    Ok(match action {
        Action::Discrete(a) => a.into_pyobject(py)?.into_any().unbind(),
        Action::Continuous(v) => v.to_vec().into_pyobject(py)?.into_any().unbind(),
        Action::MultiDiscrete(v) => v.to_vec().into_pyobject(py)?.into_any().unbind(),
    })
}

/// A Python exception raised inside an env, as drl's env error.
pub(crate) fn python_error(e: PyErr) -> EnvError {
    EnvError::InvalidConfig(format!("the Python env raised: {e}"))
}

impl PythonEnv {
    fn new(factory: &Py<PyAny>) -> PyResult<PythonEnv> {
        Python::attach(|py| {
            let adapter = factory.call0(py)?;
            let observation_space = space_from(
                &adapter
                    .call_method0(py, "observation_space")?
                    .into_bound(py),
            )?;
            let action_space =
                space_from(&adapter.call_method0(py, "action_space")?.into_bound(py))?;
            Ok(PythonEnv {
                adapter,
                observation_space,
                action_space,
                mask: None,
            })
        })
    }

    /// Asks the adapter for the legal actions (`action_mask()`: None for
    /// an env that does not mask them).
    fn ask_mask(&mut self) -> Result<(), EnvError> {
        self.mask = Python::attach(|py| {
            self.adapter
                .call_method0(py, "action_mask")
                .and_then(|o| o.extract::<Option<Vec<bool>>>(py))
        })
        .map_err(python_error)?;
        if let (Some(mask), Space::Discrete { n }) = (&self.mask, &self.action_space) {
            if mask.len() != *n {
                return Err(EnvError::InvalidConfig(format!(
                    "the Python env's action mask has {} flags for {n} actions",
                    mask.len()
                )));
            }
        }
        Ok(())
    }

    fn write_obs(values: Vec<f32>, obs: &mut [f32]) -> Result<(), EnvError> {
        if values.len() != obs.len() {
            return Err(EnvError::InvalidConfig(format!(
                "the Python env returned {} observation values for a space of {}",
                values.len(),
                obs.len()
            )));
        }
        obs.copy_from_slice(&values);
        Ok(())
    }
}

impl Env for PythonEnv {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        let values: Vec<f32> = Python::attach(|py| {
            self.adapter
                .call_method1(py, "reset", (seed,))
                .and_then(|o| o.extract(py))
        })
        .map_err(python_error)?;
        Self::write_obs(values, obs)?;
        self.ask_mask()
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let (values, reward, terminated, truncated): (Vec<f32>, f64, bool, bool) =
            Python::attach(|py| {
                self.adapter
                    .call_method1(py, "step", (py_action(py, action)?,))
                    .and_then(|o| o.extract(py))
            })
            .map_err(python_error)?;
        Self::write_obs(values, obs)?;
        if self.mask.is_some() {
            self.ask_mask()?;
        }
        Ok(Step {
            reward,
            terminated,
            truncated,
        })
    }

    fn observe(&self, _obs: &mut [f32]) -> Result<(), EnvError> {
        Err(EnvError::InvalidConfig(
            "a Python env cannot be observed between steps".into(),
        ))
    }

    fn action_mask(&self) -> Option<&[bool]> {
        self.mask.as_deref()
    }
}

/// Registers `factory` (a callable returning an adapter, see the module
/// doc) under `id`, with the time limit `max_episode_steps`.
#[pyfunction]
#[pyo3(signature = (id, factory, max_episode_steps = None, description = "a Python env"))]
pub fn register_env(
    id: &str,
    factory: Py<PyAny>,
    max_episode_steps: Option<usize>,
    description: &str,
) -> PyResult<()> {
    // Build one now, so that a broken factory fails here, not in training;
    // it is the first env the registry hands out, so none is made in vain.
    let first = std::sync::Mutex::new(Some(PythonEnv::new(&factory)?));
    drl::envs::register(id, description, max_episode_steps, move || {
        let made = first
            .lock()
            .ok()
            .and_then(|mut first| first.take())
            .map_or_else(|| PythonEnv::new(&factory), Ok);
        match made {
            Ok(env) => Box::new(env) as Box<dyn Env>,
            Err(e) => broken(e.to_string()),
        }
    })
    .map_err(crate::env_error)
}

/// What a factory that failed after its first success builds: an env
/// whose every call says `why`.
pub(crate) fn broken(why: String) -> Box<dyn Env> {
    Box::new(BrokenEnv(why))
}

/// What a factory that failed after its first success builds: every call
/// says why.
struct BrokenEnv(String);

impl Env for BrokenEnv {
    fn observation_space(&self) -> &Space {
        static EMPTY: std::sync::OnceLock<Space> = std::sync::OnceLock::new();
        EMPTY.get_or_init(|| Space::Discrete { n: 1 })
    }
    fn action_space(&self) -> &Space {
        self.observation_space()
    }
    fn reset(&mut self, _seed: Option<u64>, _obs: &mut [f32]) -> Result<(), EnvError> {
        Err(EnvError::InvalidConfig(self.0.clone()))
    }
    fn step(&mut self, _action: Action<'_>, _obs: &mut [f32]) -> Result<Step, EnvError> {
        Err(EnvError::InvalidConfig(self.0.clone()))
    }
    fn observe(&self, _obs: &mut [f32]) -> Result<(), EnvError> {
        Err(EnvError::InvalidConfig(self.0.clone()))
    }
}

/// The env of a model loaded without it: the spaces it was saved with, so
/// that its agent is rebuilt and its policy answers `predict`, and a clear
/// refusal to be stepped. A reset (which an agent may make as it is built,
/// to look at the env) gives the observation space's point nearest zero.
struct SavedSpaces {
    id: String,
    observation_space: Space,
    action_space: Space,
}

impl SavedSpaces {
    fn refusal(&self) -> EnvError {
        EnvError::InvalidConfig(format!(
            "{} is the env of a model loaded without it: it only carries the saved spaces; \
             load the model with env= to train or evaluate it",
            self.id
        ))
    }
}

impl Env for SavedSpaces {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }
    fn action_space(&self) -> &Space {
        &self.action_space
    }
    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        match &self.observation_space {
            Space::Box { low, high, .. } if low.len() == obs.len() && high.len() == obs.len() => {
                for ((o, &lo), &hi) in obs.iter_mut().zip(low).zip(high) {
                    *o = 0.0f32.max(lo).min(hi);
                }
            }
            _ => obs.fill(0.0),
        }
        Ok(())
    }
    fn step(&mut self, _action: Action<'_>, _obs: &mut [f32]) -> Result<Step, EnvError> {
        Err(self.refusal())
    }
    fn observe(&self, _obs: &mut [f32]) -> Result<(), EnvError> {
        Err(self.refusal())
    }
}

/// Registers under `id` an env that has the spaces `observation_space`
/// and `action_space` (dicts, as `drl.spaces.to_dict` writes them) and
/// refuses to be stepped: the env of a saved model loaded in a process
/// that does not have it.
#[pyfunction]
#[pyo3(signature = (id, observation_space, action_space, max_episode_steps = None))]
pub fn register_saved_spaces(
    id: &str,
    observation_space: &Bound<'_, PyAny>,
    action_space: &Bound<'_, PyAny>,
    max_episode_steps: Option<usize>,
) -> PyResult<()> {
    let observation_space = space_from(observation_space)?;
    let action_space = space_from(action_space)?;
    let owned = id.to_string();
    drl::envs::register(
        id,
        "the spaces of a saved model's env (it cannot be stepped)",
        max_episode_steps,
        move || {
            Box::new(SavedSpaces {
                id: owned.clone(),
                observation_space: observation_space.clone(),
                action_space: action_space.clone(),
            }) as Box<dyn Env>
        },
    )
    .map_err(crate::env_error)
}
