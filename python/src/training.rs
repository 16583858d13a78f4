//! `drl.train`: one [`drl::run::Run`] per call, its hyperparameters a
//! Python dict turned into TOML values (no command-line text on the way).

use drl::run::{Plan, Request, Run, RunError, RunOptions, StopReason, StopRequest};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::PathBuf;

/// A Python value as the TOML value a config field takes: bool, int,
/// float, str, and lists or dicts of them.
fn toml_value(value: &Bound<'_, PyAny>, key: &str) -> PyResult<drl::toml::Value> {
    use drl::toml::Value;
    // bool before int: Python's bool is an int.
    if value.is_instance_of::<PyBool>() {
        return Ok(Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        let int: i64 = value.extract().map_err(|_| {
            PyValueError::new_err(format!("{key}: {value} does not fit a 64-bit integer"))
        })?;
        return Ok(Value::Integer(int));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(Value::String(value.extract()?));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> = value
            .try_iter()?
            .map(|item| toml_value(&item?, key))
            .collect();
        return Ok(Value::Array(items?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        return Ok(Value::Table(toml_table(dict)?));
    }
    // numpy scalars and the like: whatever converts to a float or an int.
    if let Ok(int) = value
        .call_method0("__index__")
        .and_then(|i| i.extract::<i64>())
    {
        return Ok(Value::Integer(int));
    }
    if let Ok(float) = value
        .call_method0("__float__")
        .and_then(|f| f.extract::<f64>())
    {
        return Ok(Value::Float(float));
    }
    Err(PyTypeError::new_err(format!(
        "{key}: a hyperparameter is a bool, int, float, str, or a list or dict of them, not {}",
        value.get_type().name()?
    )))
}

/// A dict of hyperparameters as a TOML table.
pub fn toml_table(dict: &Bound<'_, PyDict>) -> PyResult<drl::toml::Table> {
    let mut table = drl::toml::Table::new();
    for (key, value) in dict.iter() {
        let key: String = key
            .extract()
            .map_err(|_| PyTypeError::new_err("hyperparameter names are strings"))?;
        let value = toml_value(&value, &key)?;
        table.insert(key, value);
    }
    Ok(table)
}

/// A run's error as the Python exception of its kind.
pub fn run_error(e: RunError) -> PyErr {
    match e {
        RunError::Usage(m) => PyValueError::new_err(m),
        RunError::Failed(m) => PyRuntimeError::new_err(m),
    }
}

/// What `drl.train` asks for.
struct TrainRequest {
    algo: Option<String>,
    env: Option<String>,
    steps: Option<u64>,
    seed: u64,
    options: RunOptions,
    overrides: drl::toml::Table,
}

impl TrainRequest {
    /// Builds the run and trains it; `Ok(false)` when `stop` ended it.
    fn train(self, stop: StopRequest) -> Result<bool, RunError> {
        let plan = Plan::new(&Request {
            algo: self.algo.as_deref(),
            env: self.env.as_deref(),
            seed: Some(self.seed),
            steps: self.steps,
            config: None,
            overrides: self.overrides,
        })?;
        let mut run = Run::create(plan, self.options)?;
        run.set_stop_request(stop);
        let outcome = run.train()?;
        Ok(outcome.stopped != Some(StopReason::Requested))
    }
}

/// Trains `algo` on the registered env `env` into the run directory `out`
/// (a fresh one), with `hyperparameters` (a dict) over the env's preset;
/// `threads` sizes a compute pool of its own for this run. The GIL is
/// released while Rust trains; Ctrl-C (any exception a signal handler
/// raises) stops the run after a final checkpoint and is then raised.
#[pyfunction]
#[pyo3(signature = (algo, env, steps, seed, out, threads, checkpoint_every, eval_every, eval_episodes, tensorboard, hyperparameters))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    algo: Option<String>,
    env: Option<String>,
    steps: Option<u64>,
    seed: u64,
    out: PathBuf,
    threads: Option<usize>,
    checkpoint_every: Option<u64>,
    eval_every: Option<u64>,
    eval_episodes: Option<u64>,
    tensorboard: bool,
    hyperparameters: &Bound<'_, PyDict>,
) -> PyResult<()> {
    let pool = match threads {
        Some(n) => {
            drl::run::check_threads(n).map_err(|e| PyValueError::new_err(e.to_string()))?;
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| {
                        PyRuntimeError::new_err(format!("cannot start {n} threads: {e}"))
                    })?,
            )
        }
        None => None,
    };
    let request = TrainRequest {
        algo,
        env,
        steps,
        seed,
        options: RunOptions {
            checkpoint_every,
            eval_every,
            eval_episodes,
            tensorboard,
            ..RunOptions::new(out)
        },
        overrides: toml_table(hyperparameters)?,
    };
    // Trained on a thread of a compute pool, as `drl train` is (the
    // autograd's side-by-side products need one).
    let stop = StopRequest::new();
    let asked = stop.clone();
    let (finished, interrupted) =
        crate::worker::run_interruptibly(py, pool, &stop, move || request.train(asked))?;
    if let Some(raised) = interrupted {
        return Err(raised);
    }
    match finished.map_err(run_error)? {
        true => Ok(()),
        false => Err(PyKeyboardInterrupt::new_err(
            "interrupted: the run saved its checkpoint",
        )),
    }
}
