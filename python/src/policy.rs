//! A trained run's greedy policy, loaded from its run directory.

use drl::rl::{Agent, PolicyAction};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;

/// The greedy policy of a run (`drl.load(run_dir)`): `act(obs)` gives the
/// action `drl eval` would take.
// Unsendable: an agent lives on the Python thread that loaded it.
#[pyclass(module = "drl._drl", unsendable)]
pub struct Policy {
    agent: Box<dyn Agent>,
    env_id: String,
    obs: Vec<f32>,
}

#[pymethods]
impl Policy {
    /// Loads the run in `run_dir` (its last checkpoint, or with `best`
    /// its best evaluation's).
    #[new]
    #[pyo3(signature = (run_dir, best = false))]
    fn new(run_dir: std::path::PathBuf, best: bool) -> PyResult<Policy> {
        let which = if best {
            drl::run::Checkpoint::Best
        } else {
            drl::run::Checkpoint::Last
        };
        let loaded = drl::run::load(&run_dir, which).map_err(crate::training::run_error)?;
        Ok(Policy {
            agent: loaded.agent,
            env_id: loaded.config.env,
            obs: Vec::new(),
        })
    }

    /// The env id the run trained on.
    #[getter]
    fn env_id(&self) -> &str {
        &self.env_id
    }

    /// The greedy action for one observation (any shape; read flat): an
    /// int, or a list of floats or ints.
    fn act(&mut self, py: Python<'_>, obs: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let flat = obs
            .call_method1("__array__", ())
            .and_then(|a| a.call_method0("ravel"))
            .and_then(|a| a.call_method0("tolist"))
            .unwrap_or_else(|_| obs.clone());
        self.obs = flat
            .extract::<Vec<f32>>()
            .map_err(|_| PyValueError::new_err("an observation is an array of numbers"))?;
        let action = self
            .agent
            .act(&self.obs)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        match action {
            PolicyAction::Discrete(a) => a.into_py_any(py),
            PolicyAction::Continuous(v) => v.into_py_any(py),
            PolicyAction::MultiDiscrete(v) => v.into_py_any(py),
        }
    }
}
