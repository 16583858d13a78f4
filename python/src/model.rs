//! `drl._drl.Model`: the Rust half of `drl.PPO`, `drl.DQN`, … and
//! `drl.Model` (`python/drl/model.py` is the other half).
//!
//! A model is an agent that outlives its runs. Built, it is the agent a
//! fresh run of its algorithm, env, seed and hyperparameters starts from
//! (its policy answers `predict` before any training). Each `learn` is a
//! [`Run`] in a run directory:
//!
//! * `reset_num_timesteps=True` (or a model that has not trained yet)
//!   creates a run in a fresh directory; a model that has trained, been
//!   loaded or had its parameters set hands its networks, optimizer state
//!   and normalisation statistics to the new run's agent, with the step
//!   and episode counters at zero, as SB3 continues its policy and
//!   restarts its counters.
//! * `reset_num_timesteps=False` resumes the model's run from its last
//!   checkpoint to `total_timesteps` more steps ([`Run::resume`]): the run
//!   continues as if it had not stopped, so `learn(a)` then
//!   `learn(b, reset_num_timesteps=False)` gives the numbers of
//!   `learn(a + b)` when the schedules do not depend on the run's length
//!   (constant, or their `total_timesteps` given).
//!
//! After a run the model's agent is the run's, at its final checkpoint.
//! Everything runs on the model's [`Worker`]; the Python thread waits with
//! the GIL released.

use crate::callbacks::{Bridge, Progress, Raised, Record, Recorder};
use crate::params::{companion_files, Checkpoint as Weights};
use crate::training::{run_error, toml_table};
use crate::worker::{ThreadState, Worker};
use drl::rl::{Agent, PolicyAction, PolicyQuery};
use drl::run::{
    Checkpoint, Outcome, Plan, Request, Run, RunError, RunOptions, StopReason, StopRequest,
};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

/// The checkpoint file of a run directory.
const CHECKPOINT: &str = "checkpoint.safetensors";
/// The config of a run directory.
const CONFIG: &str = "config.toml";

/// What a model is made from.
#[derive(Debug, Clone)]
struct Spec {
    algo: String,
    env: String,
    seed: u64,
    overrides: drl::toml::Table,
}

impl Spec {
    /// The plan of a fresh run of `steps` (the default length when `None`),
    /// seeded `seed`.
    fn plan(&self, seed: u64, steps: Option<u64>) -> Result<Plan, RunError> {
        Plan::new(&Request {
            algo: Some(&self.algo),
            env: Some(&self.env),
            seed: Some(seed),
            steps,
            config: None,
            overrides: self.overrides.clone(),
        })
    }
}

/// Where the model's agent comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Origin {
    /// Just built: what a fresh run of the spec builds itself.
    Built,
    /// Its parameters were set: a fresh run takes them over.
    Changed,
    /// It is the checkpoint in `run_dir`.
    Run,
}

/// The model on its worker thread.
struct Core {
    spec: Spec,
    /// Hyperparameters laid over the run's own when it is resumed (given
    /// to `load`).
    resume_overrides: drl::toml::Table,
    /// The model's agent; taken only while a `learn` runs it.
    agent: Option<Box<dyn Agent>>,
    origin: Origin,
    run_dir: Option<PathBuf>,
    /// Fresh runs made so far (each after the first is seeded one further).
    fresh_runs: u64,
    /// A directory for the model's temporary files.
    scratch: PathBuf,
    /// The preset its config started from, if any.
    preset: Option<String>,
}

/// The error of a model whose agent a failed `learn` could not give back.
fn lost() -> RunError {
    failed("the model lost its agent in a learn that failed: make or load it again")
}

fn usage(e: impl std::fmt::Display) -> RunError {
    RunError::usage(e.to_string())
}

fn failed(e: impl std::fmt::Display) -> RunError {
    RunError::failed(e.to_string())
}

impl Core {
    /// The model's agent.
    fn agent_mut(&mut self) -> Result<&mut (dyn Agent + 'static), RunError> {
        self.agent.as_deref_mut().ok_or_else(lost)
    }

    /// The model's agent, to read.
    fn agent(&self) -> Result<&dyn Agent, RunError> {
        self.agent.as_deref().ok_or_else(lost)
    }

    /// Hands this agent's networks, optimizer state and normalisation to
    /// `to`, the counters at zero.
    fn hand_over(&mut self, to: &mut dyn Agent) -> Result<(), RunError> {
        let path = self.scratch.join("hand-over.safetensors");
        self.agent_mut()?.save_policy(&path).map_err(failed)?;
        let mut weights = Weights::read(&path).map_err(failed)?;
        weights.as_fresh_start();
        weights.write(&path).map_err(failed)?;
        to.load(&path).map_err(|e| {
            failed(format!(
                "cannot hand the model's parameters to the new run: {e}"
            ))
        })
    }

    /// After a learn that ended without a checkpoint to go back to: an
    /// untrained model's agent built anew from `untrained` (its plan and
    /// seed: the model as it was), else `left`, the agent as the run left
    /// it. Does nothing when the model has its agent.
    fn restore_untrained(
        &mut self,
        untrained: Option<(drl::run::Plan, u64)>,
        left: Option<Box<dyn Agent>>,
    ) -> Result<(), RunError> {
        if self.agent.is_some() {
            return Ok(());
        }
        self.agent = match (untrained, left) {
            (Some((plan, seed)), _) => Some(plan.build(seed)?.agent),
            (None, left) => left,
        };
        Ok(())
    }

    /// Puts the agent back to its run's last checkpoint (after a run that
    /// failed or was stopped inside an update), if there is one.
    fn back_to_checkpoint(&mut self, dir: &Path) -> Result<(), RunError> {
        if dir.join(CHECKPOINT).is_file() {
            self.agent = Some(drl::run::load(dir, Checkpoint::Last)?.agent);
            self.origin = Origin::Run;
            self.run_dir = Some(dir.to_path_buf());
        }
        Ok(())
    }

    fn learn(&mut self, job: LearnJob) -> Result<Outcome, RunError> {
        let options = |dir: PathBuf| RunOptions {
            checkpoint_every: job.checkpoint_every,
            eval_every: Some(job.eval_every),
            eval_episodes: Some(job.eval_episodes),
            tensorboard: job.tensorboard,
            plots: false,
            ..RunOptions::new(dir)
        };
        let continuing = match (&self.run_dir, job.reset) {
            (Some(dir), false) if self.origin == Origin::Run => Some(dir.clone()),
            _ => None,
        };
        // The model's own agent runs when it can (its envs then are made
        // once for all its learns): a fresh model's first run, and a run
        // continued without new hyperparameters. Otherwise the run builds
        // its agent, and a fresh one takes the model's parameters. When a
        // fresh model's agent runs, `untrained` keeps how to build it again:
        // after a failure before the run's first checkpoint, a new build is
        // the model as it was.
        let mut untrained: Option<(drl::run::Plan, u64)> = None;
        let mut run = match continuing {
            Some(dir) if self.resume_overrides.is_empty() => {
                let to = self.agent()?.global_step().saturating_add(job.steps);
                let agent = self.agent.take().ok_or_else(lost)?;
                match Run::resume_with(&dir, agent, Some(to), options(dir.clone())) {
                    Ok(run) => run,
                    Err(e) => {
                        self.back_to_checkpoint(&dir)?;
                        return Err(e);
                    }
                }
            }
            Some(dir) => {
                let to = self.agent()?.global_step().saturating_add(job.steps);
                Run::resume(&dir, Some(to), &self.resume_overrides, options(dir.clone()))?
            }
            None => {
                let seed = self.spec.seed.wrapping_add(self.fresh_runs);
                let plan = self.spec.plan(seed, Some(job.steps))?;
                let run = if self.origin == Origin::Built && self.fresh_runs == 0 {
                    let agent = self.agent.take().ok_or_else(lost)?;
                    untrained = Some((plan.clone(), seed));
                    match Run::create_with(plan, agent, options(job.fresh_dir.clone())) {
                        Ok(run) => run,
                        Err(e) => {
                            self.restore_untrained(untrained, None)?;
                            return Err(e);
                        }
                    }
                } else {
                    let mut run = Run::create(plan, options(job.fresh_dir.clone()))?;
                    self.hand_over(run.agent_mut())?;
                    run
                };
                self.fresh_runs += 1;
                run
            }
        };
        run.set_stop_request(job.stop);
        run.add_callback(Recorder(job.record));
        if let Some(bridge) = job.bridge {
            run.add_callback(bridge);
        }
        if let Some(progress) = job.progress {
            run.add_callback(progress);
        }
        let result = run.train();
        let dir = run.dir().to_path_buf();
        let agent = run.into_agent();
        match result {
            // A stop may abandon an update half way: the model is then
            // the last checkpoint, as a resumed run would be.
            Ok(outcome) if outcome.stopped == Some(StopReason::Requested) => {
                self.back_to_checkpoint(&dir)?;
                self.restore_untrained(untrained, Some(agent))?;
                Ok(outcome)
            }
            Ok(outcome) => {
                self.agent = Some(agent);
                self.origin = Origin::Run;
                self.run_dir = Some(dir);
                Ok(outcome)
            }
            Err(e) => {
                self.back_to_checkpoint(&dir)?;
                self.restore_untrained(untrained, Some(agent))?;
                Err(e)
            }
        }
    }

    /// Writes the agent's checkpoint and the run's config into `dir`;
    /// the names of the files written.
    fn save(&mut self, dir: &Path) -> Result<Vec<String>, RunError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| usage(format!("cannot create {}: {e}", dir.display())))?;
        let path = dir.join(CHECKPOINT);
        self.agent_mut()?
            .save(&path)
            .map_err(|e| failed(format!("cannot save the model: {e}")))?;
        match (&self.run_dir, self.origin) {
            (Some(run), Origin::Run) => {
                std::fs::copy(run.join(CONFIG), dir.join(CONFIG))
                    .map_err(|e| failed(format!("cannot copy the run's {CONFIG}: {e}")))?;
            }
            // A model that has not trained: the config a run of it would
            // write (as `drl::run_dir::RunConfig::read` reads it).
            _ => {
                use drl::toml::Value;
                let plan = self.spec.plan(self.spec.seed, None)?;
                let steps = plan.steps.max(self.agent()?.global_step()).max(1);
                let int = |n: u64| Value::Integer(i64::try_from(n).unwrap_or(i64::MAX));
                let mut config = drl::toml::Table::new();
                config.insert("algo".into(), Value::from(plan.spec.name));
                config.insert("env".into(), Value::from(plan.env.as_str()));
                config.insert("seed".into(), int(plan.seed));
                config.insert("steps".into(), int(steps));
                config.insert("checkpoint_every".into(), int((steps / 10).max(1)));
                config.insert("eval_every".into(), int(0));
                config.insert("eval_episodes".into(), int(drl::run::DEFAULT_EVAL_EPISODES));
                config.insert(
                    "preset".into(),
                    Value::from(plan.preset.as_deref().unwrap_or(drl::run_dir::NO_PRESET)),
                );
                config.insert(
                    "hyperparameters".into(),
                    Value::Table(self.agent()?.config().map_err(failed)?),
                );
                drl::run_dir::write_atomic(&dir.join(CONFIG), config.to_string().as_bytes())
                    .map_err(failed)?;
            }
        }
        let mut files = vec![CONFIG.to_string(), CHECKPOINT.to_string()];
        files.extend(companion_files(&path).map_err(failed)?);
        Ok(files)
    }

    /// The agent's parameters (networks and optimizer state).
    fn parameters(&mut self) -> Result<Weights, RunError> {
        let path = self.scratch.join("parameters.safetensors");
        self.agent_mut()?.save_policy(&path).map_err(failed)?;
        Weights::read(&path).map_err(failed)
    }

    /// Replaces the named parameters (raw bytes of the agent's own dtypes).
    fn set_parameters(
        &mut self,
        values: Vec<(String, Vec<u8>)>,
        exact: bool,
    ) -> Result<(), RunError> {
        match (&self.run_dir, self.origin) {
            // The run's checkpoint itself, so that a resumed run continues
            // with the new parameters and the run state beside them.
            (Some(run), Origin::Run) => {
                let path = run.join(CHECKPOINT);
                let before = std::fs::read(&path).map_err(failed)?;
                let mut weights = Weights::read(&path).map_err(failed)?;
                weights.replace(values, exact).map_err(usage)?;
                weights.write(&path).map_err(failed)?;
                if let Err(e) = self.agent_mut()?.load(&path) {
                    drl::nn::checkpoint::write_atomic(&path, &before).map_err(failed)?;
                    return Err(usage(format!("set_parameters: {e}")));
                }
            }
            _ => {
                let path = self.scratch.join("set-parameters.safetensors");
                self.agent_mut()?.save_policy(&path).map_err(failed)?;
                let mut weights = Weights::read(&path).map_err(failed)?;
                weights.replace(values, exact).map_err(usage)?;
                weights.write(&path).map_err(failed)?;
                self.agent_mut()?
                    .load(&path)
                    .map_err(|e| usage(format!("set_parameters: {e}")))?;
                self.origin = Origin::Changed;
            }
        }
        Ok(())
    }
}

/// What one `learn` asks of the worker.
struct LearnJob {
    steps: u64,
    reset: bool,
    fresh_dir: PathBuf,
    checkpoint_every: Option<u64>,
    eval_every: u64,
    eval_episodes: u64,
    tensorboard: bool,
    stop: StopRequest,
    record: Arc<Record>,
    bridge: Option<Bridge>,
    progress: Option<Progress>,
}

/// Actions of a batch, flat.
enum Actions {
    Discrete(Vec<i64>),
    Continuous(Vec<f32>, usize),
    MultiDiscrete(Vec<i64>, usize),
}

impl Actions {
    fn of(actions: Vec<PolicyAction>) -> Result<Actions, RunError> {
        let Some(first) = actions.first() else {
            return Ok(Actions::Discrete(Vec::new()));
        };
        let mismatch = || failed("the policy answered actions of different kinds");
        Ok(match first {
            PolicyAction::Discrete(_) => Actions::Discrete(
                actions
                    .iter()
                    .map(|a| match a {
                        PolicyAction::Discrete(i) => Ok(*i as i64),
                        _ => Err(mismatch()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            PolicyAction::Continuous(v) => {
                let dim = v.len();
                let mut flat = Vec::with_capacity(dim * actions.len());
                for a in &actions {
                    match a {
                        PolicyAction::Continuous(v) if v.len() == dim => flat.extend_from_slice(v),
                        _ => return Err(mismatch()),
                    }
                }
                Actions::Continuous(flat, dim)
            }
            PolicyAction::MultiDiscrete(v) => {
                let dim = v.len();
                let mut flat = Vec::with_capacity(dim * actions.len());
                for a in &actions {
                    match a {
                        PolicyAction::MultiDiscrete(v) if v.len() == dim => {
                            flat.extend(v.iter().map(|&i| i as i64))
                        }
                        _ => return Err(mismatch()),
                    }
                }
                Actions::MultiDiscrete(flat, dim)
            }
        })
    }
}

/// A TOML value as a Python value.
fn py_value<'py>(py: Python<'py>, value: &drl::toml::Value) -> PyResult<Bound<'py, PyAny>> {
    use drl::toml::Value;
    Ok(match value {
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(f) => f.into_pyobject(py)?.into_any(),
        Value::Boolean(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Datetime(d) => d.to_string().into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(py_value(py, item)?)?;
            }
            list.into_any()
        }
        Value::Table(table) => py_table(py, table)?.into_any(),
    })
}

/// A TOML table as a dict.
fn py_table<'py>(py: Python<'py>, table: &drl::toml::Table) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in table {
        d.set_item(k, py_value(py, v)?)?;
    }
    Ok(d)
}

/// What the Python side learns of a model once built or loaded.
struct Described {
    algo: String,
    env: String,
    seed: u64,
    preset: Option<String>,
    config: drl::toml::Table,
    num_timesteps: u64,
}

fn describe(core: &Core) -> Result<Described, RunError> {
    Ok(Described {
        algo: core.agent()?.algo().to_string(),
        env: core.spec.env.clone(),
        seed: core.spec.seed,
        preset: core.preset.clone(),
        config: core.agent()?.config().map_err(failed)?,
        num_timesteps: core.agent()?.global_step(),
    })
}

/// The Rust half of a model: its worker, which holds the agent, and the
/// record its runs keep.
#[pyclass(module = "drl._drl")]
pub struct Model {
    worker: Worker<Option<Core>>,
    record: Arc<Record>,
    described: Mutex<Described>,
}

fn core(state: &mut Option<Core>) -> Result<&mut Core, RunError> {
    state
        .as_mut()
        .ok_or_else(|| failed("the model was not built"))
}

impl Model {
    fn ask<R: Send + 'static>(
        &self,
        py: Python<'_>,
        job: impl FnOnce(&mut Core) -> Result<R, RunError> + Send + 'static,
    ) -> PyResult<R> {
        self.worker
            .send(move |state: &mut Option<Core>| core(state).and_then(job))?
            .wait(py)?
            .map_err(run_error)
    }

    fn start(
        py: Python<'_>,
        threads: Option<usize>,
        build: impl FnOnce() -> Result<Core, RunError> + Send + 'static,
    ) -> PyResult<Model> {
        if let Some(n) = threads {
            drl::run::check_threads(n).map_err(|e| PyValueError::new_err(e.to_string()))?;
        }
        let worker = Worker::start(threads)?;
        let described = worker
            .send(move |state: &mut Option<Core>| {
                let built = build()?;
                let described = describe(&built)?;
                *state = Some(built);
                Ok::<_, RunError>(described)
            })?
            .wait(py)?
            .map_err(run_error)?;
        let record = Arc::new(Record::default());
        record
            .num_timesteps
            .store(described.num_timesteps, Ordering::Relaxed);
        Ok(Model {
            worker,
            record,
            described: Mutex::new(described),
        })
    }

    /// Reads the model's description again (after a run or a load).
    fn refresh(&self, py: Python<'_>) -> PyResult<()> {
        let fresh = self.ask(py, |core| describe(core))?;
        self.record
            .num_timesteps
            .store(fresh.num_timesteps, Ordering::Relaxed);
        *self.described() = fresh;
        Ok(())
    }

    fn described(&self) -> std::sync::MutexGuard<'_, Described> {
        self.described
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

#[pymethods]
impl Model {
    /// `Model(algo, env, seed, hyperparameters, scratch, threads=None)`:
    /// the agent a fresh run of `algo` on the registered env `env` starts
    /// from, its config the env's preset (if any) under `hyperparameters`;
    /// `scratch` is a directory for the model's temporary files and
    /// `threads` sizes its compute pool.
    #[new]
    #[pyo3(signature = (algo, env, seed, hyperparameters, scratch, threads = None))]
    fn new(
        py: Python<'_>,
        algo: String,
        env: String,
        seed: u64,
        hyperparameters: &Bound<'_, PyDict>,
        scratch: PathBuf,
        threads: Option<usize>,
    ) -> PyResult<Model> {
        let spec = Spec {
            algo,
            env,
            seed,
            overrides: toml_table(hyperparameters)?,
        };
        let model = Model::start(py, threads, move || {
            let plan = spec.plan(seed, None)?;
            let preset = plan.preset.clone();
            let spec = Spec {
                algo: plan.spec.name.to_string(),
                env: plan.env.clone(),
                ..spec
            };
            let agent = plan.build(seed)?.agent;
            Ok(Core {
                spec,
                resume_overrides: drl::toml::Table::new(),
                agent: Some(agent),
                origin: Origin::Built,
                run_dir: None,
                fresh_runs: 0,
                scratch,
                preset,
            })
        })?;
        Ok(model)
    }

    /// `Model.load(run_dir, scratch, env=None, threads=None,
    /// hyperparameters=None)`: the model whose run directory (config.toml
    /// and checkpoint) is `run_dir`; with `env`, its config is first
    /// rewritten to train on that env id; `hyperparameters` are laid over
    /// its own for the runs it makes from now on.
    #[staticmethod]
    #[pyo3(signature = (run_dir, scratch, env = None, threads = None, hyperparameters = None))]
    fn load(
        py: Python<'_>,
        run_dir: PathBuf,
        scratch: PathBuf,
        env: Option<String>,
        threads: Option<usize>,
        hyperparameters: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Model> {
        let overrides = match hyperparameters {
            Some(d) => toml_table(d)?,
            None => drl::toml::Table::new(),
        };
        Model::start(py, threads, move || {
            if let Some(env) = env {
                let mut config = drl::run::read_run(&run_dir)?;
                if config.env != env {
                    let spec = drl::rl::algo(&config.algo).map_err(usage)?;
                    config.env = env;
                    config.write(&run_dir, spec.docs()).map_err(failed)?;
                    let path = run_dir.join(CHECKPOINT);
                    let mut weights = Weights::read(&path).map_err(usage)?;
                    weights.for_another_env();
                    weights.write(&path).map_err(failed)?;
                }
            }
            let loaded = drl::run::load(&run_dir, Checkpoint::Last)?;
            let config = loaded.config;
            // Checked now, so that a bad name or value is refused by load.
            Plan::resumed(&config, None, &overrides)?;
            let mut hyperparameters = config.hyperparameters;
            hyperparameters.extend(overrides.clone());
            Ok(Core {
                preset: config.preset.clone(),
                spec: Spec {
                    algo: config.algo,
                    env: config.env,
                    seed: config.seed,
                    overrides: hyperparameters,
                },
                resume_overrides: overrides,
                agent: Some(loaded.agent),
                origin: Origin::Run,
                run_dir: Some(run_dir),
                fresh_runs: 0,
                scratch,
            })
        })
    }

    /// The algorithm's name.
    #[getter]
    fn algo(&self) -> String {
        self.described().algo.clone()
    }

    /// The env id it trains on.
    #[getter]
    fn env(&self) -> String {
        self.described().env.clone()
    }

    /// The seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.described().seed
    }

    /// The preset its config started from, if any.
    #[getter]
    fn preset(&self) -> Option<String> {
        self.described().preset.clone()
    }

    /// Its resolved hyperparameters (the typed config, as a dict).
    #[getter]
    fn hyperparameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        py_table(py, &self.described().config)
    }

    /// Env steps trained so far; read live while it learns.
    #[getter]
    fn num_timesteps(&self) -> u64 {
        self.record.num_timesteps.load(Ordering::Relaxed)
    }

    /// The run directory of its last `learn` (or of the model loaded).
    fn run_dir(&self, py: Python<'_>) -> PyResult<Option<PathBuf>> {
        self.ask(py, |core| Ok(core.run_dir.clone()))
    }

    /// Trains `steps` more env steps, as the module doc says (a fresh run
    /// goes into `fresh_dir`), with the run options given, the Python
    /// callback tree `callback` (`per_step`: it acts on every step or rollout,
    /// `checkpoints`: on checkpoints) and what `printer` prints
    /// ([`Progress`]); returns `(num_timesteps, why it stopped early or
    /// None, run directory)`. An exception a Python
    /// callback raised is raised again; Ctrl-C stops the run with a final
    /// checkpoint and raises `KeyboardInterrupt`.
    #[pyo3(signature = (steps, reset, fresh_dir, checkpoint_every, eval_every, eval_episodes, tensorboard, callback, per_step, checkpoints, printer, verbose, lines, bar))]
    #[allow(clippy::too_many_arguments)]
    fn learn(
        &self,
        py: Python<'_>,
        steps: u64,
        reset: bool,
        fresh_dir: PathBuf,
        checkpoint_every: Option<u64>,
        eval_every: u64,
        eval_episodes: u64,
        tensorboard: bool,
        callback: Option<Py<PyAny>>,
        per_step: bool,
        checkpoints: bool,
        printer: Py<PyAny>,
        verbose: u8,
        lines: bool,
        bar: bool,
    ) -> PyResult<(u64, Option<String>, PathBuf)> {
        if steps == 0 {
            return Err(PyValueError::new_err("total_timesteps must be at least 1"));
        }
        let raised: Raised = Arc::new(Mutex::new(None));
        let stop = StopRequest::new();
        let job = LearnJob {
            steps,
            reset,
            fresh_dir,
            checkpoint_every,
            eval_every,
            eval_episodes,
            tensorboard,
            stop: stop.clone(),
            record: Arc::clone(&self.record),
            bridge: callback
                .map(|root| Bridge::new(root, per_step, checkpoints, Arc::clone(&raised))),
            progress: (verbose >= 1 || lines || bar)
                .then(|| Progress::new(printer, verbose, lines, bar, Arc::clone(&raised))),
        };
        let pending = self.worker.send(move |state: &mut Option<Core>| {
            let core = core(state)?;
            let python = ThreadState::keep();
            let outcome = core.learn(job);
            drop(python);
            let dir = core.run_dir.clone();
            let steps = core.agent()?.global_step();
            outcome.map(|o| (o, dir, steps))
        })?;
        let (result, interrupted) = pending.wait_interruptibly(py, &stop)?;
        // Whatever the ending, the model is where its worker left it: the
        // run's end, its last checkpoint, or as it was before.
        let refreshed = self.refresh(py);
        let python_error = raised
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take();
        if let Some(e) = python_error.or(interrupted) {
            return Err(e);
        }
        let (outcome, dir, at) = result.map_err(run_error)?;
        refreshed?;
        let reason = outcome.stopped.as_ref().map(crate::callbacks::stop_text);
        Ok((at, reason, dir.unwrap_or_default()))
    }

    /// The policy's actions for a batch of observations `[n, obs_dim]`
    /// (float32), greedy or drawn; `episode_start`: per row, whether it
    /// starts an episode. Discrete actions as int64 `[n]`, continuous as
    /// float32 `[n, dim]`, multi-discrete as int64 `[n, dim]`.
    #[pyo3(signature = (obs, episode_start, deterministic))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        obs: PyReadonlyArray2<'py, f32>,
        episode_start: Option<Vec<bool>>,
        deterministic: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let rows = obs.shape()[0];
        let flat: Vec<f32> = obs.as_slice().map_or_else(
            |_| obs.as_array().iter().copied().collect(),
            <[f32]>::to_vec,
        );
        let starts = episode_start.unwrap_or_else(|| vec![false; rows]);
        if starts.len() != rows {
            return Err(PyValueError::new_err(format!(
                "episode_start has {} entries for {rows} observations",
                starts.len()
            )));
        }
        let actions = self.ask(py, move |core| {
            let query = PolicyQuery::greedy(&flat, &starts);
            let query = if deterministic {
                query
            } else {
                query.stochastic()
            };
            let actions = core.agent_mut()?.predict(&query).map_err(usage)?;
            Actions::of(actions)
        })?;
        Ok(match actions {
            Actions::Discrete(v) => PyArray1::from_vec(py, v).into_any(),
            Actions::Continuous(v, dim) => PyArray1::from_vec(py, v)
                .reshape([rows, dim])
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
                .into_any(),
            Actions::MultiDiscrete(v, dim) => PyArray1::from_vec(py, v)
                .reshape([rows, dim])
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?
                .into_any(),
        })
    }

    /// Writes the model's checkpoint and config into the directory `dir`;
    /// the names of the files written there.
    fn save(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<String>> {
        self.ask(py, move |core| core.save(&dir))
    }

    /// The network parameters (or tables): a list of `(name, dtype, shape,
    /// bytes)` (dtype `"F32"` or `"F64"`, little-endian); optimizer state
    /// stays inside the model.
    #[allow(clippy::type_complexity)]
    fn parameters<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Vec<(String, String, Vec<usize>, Bound<'py, PyBytes>)>> {
        let mut weights = self.ask(py, |core| core.parameters())?;
        weights.tensors.retain(|t| t.is_parameter());
        Ok(tensors_out(py, weights))
    }

    /// Replaces the named parameters, each given as the raw little-endian
    /// bytes of its own dtype and shape; with `exact`, all of them.
    fn set_parameters(
        &self,
        py: Python<'_>,
        values: Vec<(String, Vec<u8>)>,
        exact: bool,
    ) -> PyResult<()> {
        self.ask(py, move |core| core.set_parameters(values, exact))
    }

    /// The last update's metrics under SB3's tags, the recent episodes'
    /// mean return and length (`rollout/ep_rew_mean`, `rollout/ep_len_mean`),
    /// `time/fps`, `time/total_timesteps`, `time/episodes` and the last
    /// evaluation's `eval/mean_reward` and `eval/mean_ep_length`.
    fn logged<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let step = self.record.num_timesteps.load(Ordering::Relaxed);
        let r = self.record.lock();
        for (tag, value) in &r.metrics {
            d.set_item(tag, value)?;
        }
        if !r.episodes.is_empty() {
            let n = r.episodes.len() as f64;
            d.set_item(
                "rollout/ep_rew_mean",
                r.episodes.iter().map(|e| e.r).sum::<f64>() / n,
            )?;
            d.set_item(
                "rollout/ep_len_mean",
                r.episodes.iter().map(|e| e.l as f64).sum::<f64>() / n,
            )?;
        }
        if let Some((started, from)) = r.session {
            let elapsed = r
                .ended
                .map_or_else(|| started.elapsed(), |end| end - started)
                .as_secs_f64();
            if elapsed > 0.0 {
                d.set_item(
                    "time/fps",
                    (step.saturating_sub(from) as f64 / elapsed).floor(),
                )?;
            }
            d.set_item("time/time_elapsed", elapsed)?;
        }
        d.set_item("time/total_timesteps", step)?;
        d.set_item("time/episodes", r.total_episodes)?;
        if let Some(e) = r.evaluation {
            d.set_item("eval/mean_reward", e.mean)?;
            d.set_item("eval/mean_ep_length", e.mean_length)?;
        }
        Ok(d)
    }

    /// The last [`crate::callbacks::EPISODE_WINDOW`] training episodes as
    /// `(return, length, time)`, oldest first (SB3's `ep_info_buffer`).
    fn episodes(&self) -> Vec<(f64, u64, f64)> {
        self.record
            .lock()
            .episodes
            .iter()
            .map(|e| (e.r, e.l, e.t))
            .collect()
    }
}

/// Tensors as `(name, dtype, shape, bytes)` for Python.
#[allow(clippy::type_complexity)]
fn tensors_out(
    py: Python<'_>,
    weights: Weights,
) -> Vec<(String, String, Vec<usize>, Bound<'_, PyBytes>)> {
    weights
        .tensors
        .into_iter()
        .map(|t| {
            let dtype = format!("{:?}", t.dtype);
            (t.name, dtype, t.shape, PyBytes::new(py, &t.data))
        })
        .collect()
}

/// The parameters in the checkpoint file `path` (checked), as
/// [`Model::parameters`] gives them.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn read_parameters(
    py: Python<'_>,
    path: PathBuf,
) -> PyResult<Vec<(String, String, Vec<usize>, Bound<'_, PyBytes>)>> {
    let mut weights = Weights::read(&path).map_err(PyValueError::new_err)?;
    weights.tensors.retain(|t| t.is_parameter());
    Ok(tensors_out(py, weights))
}

/// The files beside the checkpoint `path` that its header names.
#[pyfunction]
pub fn checkpoint_files(path: PathBuf) -> PyResult<Vec<String>> {
    companion_files(&path).map_err(PyValueError::new_err)
}
