//! `drl._drl`: the Rust half of drl's Python package.
//!
//! * [`Env`]: one of drl's registered envs, stepped from Python
//!   (`drl.make` wraps it as a `gymnasium.Env`).
//! * [`VecEnv`]: `num_envs` of them whose batch Rust writes into numpy
//!   arrays in place, with Gymnasium 1.x's autoreset modes
//!   (`drl.make_vec` wraps it as a `gymnasium.vector.VectorEnv`).
//! * `train`: one [`drl::run::Run`] (`drl.train`), the GIL released.
//! * [`Model`]: an agent that outlives its runs (`drl.PPO`, `drl.DQN`, …,
//!   `drl.Model`): `learn` again and again, batched `predict`, save and
//!   load, parameters as arrays, callbacks ([`model`], [`callbacks`]), all
//!   of it on a thread of the model's own compute pool ([`worker`]).
//! * `register_env`: a Python env factory as a drl env id, so every agent
//!   trains on a user's `gymnasium.Env` (stepped through Python), and
//!   `register_saved_spaces`, the env of a model loaded without it;
//!   `register_parallel_env`, a user's PettingZoo `ParallelEnv` in its
//!   joint view, for the multi-agent algorithms.
//! * [`Policy`]: a trained run's greedy policy (`drl.load`).
//! * [`ParallelEnv`]: the multi-agent envs with PettingZoo's Parallel API
//!   semantics (`drl.pettingzoo.parallel_env`).
//!
//! Errors are Python exceptions carrying drl's own message: `ValueError`
//! for bad input (an unknown id, an action out of range), `RuntimeError`
//! when the work fails.

mod callbacks;
mod model;
mod parallel_env;
mod params;
mod policy;
mod training;
mod user_env;
mod user_parallel_env;
mod vec_env;
mod worker;

use drl::draw::{Canvas, Scene};
use drl::envs::{Action, EnvError, Space};
use numpy::{PyArray1, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub use model::Model;
pub use parallel_env::ParallelEnv;
pub use policy::Policy;
pub use vec_env::VecEnv;

/// An env error as Python's `ValueError`, with drl's message.
pub(crate) fn env_error(e: EnvError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A space as a dict the Python side turns into a Gymnasium space:
/// `{"kind": "discrete", "n"}`, `{"kind": "box", "low", "high", "shape"}`
/// or `{"kind": "multi_discrete", "nvec"}`.
pub(crate) fn space_dict<'py>(py: Python<'py>, space: &Space) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match space {
        Space::Discrete { n } => {
            d.set_item("kind", "discrete")?;
            d.set_item("n", *n)?;
        }
        Space::Box { low, high, shape } => {
            d.set_item("kind", "box")?;
            d.set_item("low", PyArray1::from_slice(py, low))?;
            d.set_item("high", PyArray1::from_slice(py, high))?;
            d.set_item("shape", shape.clone())?;
        }
        Space::MultiDiscrete { nvec } => {
            d.set_item("kind", "multi_discrete")?;
            d.set_item("nvec", nvec.clone())?;
        }
    }
    Ok(d)
}

/// The shape of a space's elements as numpy holds them.
/// Keyword arguments as the `(key, value)` text pairs drl's `make_with`
/// and `make_parallel_with` take.
pub(crate) fn option_pairs(options: &[(String, String)]) -> Vec<(&str, &str)> {
    options
        .iter()
        .map(|(k, v)| (k.as_str(), v.as_str()))
        .collect()
}

pub(crate) fn element_shape(space: &Space) -> Vec<usize> {
    match space {
        Space::Box { shape, .. } => shape.clone(),
        Space::Discrete { .. } => vec![],
        Space::MultiDiscrete { nvec } => vec![nvec.len()],
    }
}

/// An action read from Python for a space: an integer (a numpy integer
/// too) for `Discrete`, a sequence or array of numbers for a box, of
/// integers for `MultiDiscrete`.
#[derive(Debug, Default, Clone)]
pub(crate) struct ActionBuffer {
    discrete: usize,
    continuous: Vec<f32>,
    indices: Vec<usize>,
}

impl ActionBuffer {
    /// Reads `value` as an action of `space`.
    pub(crate) fn read(&mut self, space: &Space, value: &Bound<'_, PyAny>) -> PyResult<()> {
        match space {
            Space::Discrete { .. } => {
                let a: i64 = value
                    .extract()
                    .map_err(|_| PyValueError::new_err("a discrete action is one integer"))?;
                self.discrete = usize::try_from(a)
                    .map_err(|_| PyValueError::new_err(format!("action {a} is negative")))?;
            }
            Space::Box { .. } => {
                self.continuous = value
                    .extract::<Vec<f32>>()
                    .or_else(|_| value.extract::<f32>().map(|x| vec![x]))
                    .or_else(|_| {
                        value
                            .call_method0("tolist")
                            .and_then(|l| l.extract::<Vec<f32>>())
                    })
                    .map_err(|_| PyValueError::new_err("a box action is a sequence of numbers"))?;
            }
            Space::MultiDiscrete { .. } => {
                self.indices = value
                    .extract::<Vec<usize>>()
                    .or_else(|_| {
                        value
                            .call_method0("tolist")
                            .and_then(|l| l.extract::<Vec<usize>>())
                    })
                    .map_err(|_| {
                        PyValueError::new_err("a multi-discrete action is a sequence of integers")
                    })?;
            }
        }
        Ok(())
    }

    /// The action last read, for `space`.
    pub(crate) fn action(&self, space: &Space) -> Action<'_> {
        match space {
            Space::Discrete { .. } => Action::Discrete(self.discrete),
            Space::Box { .. } => Action::Continuous(&self.continuous),
            Space::MultiDiscrete { .. } => Action::MultiDiscrete(&self.indices),
        }
    }
}

/// One drl env, as `drl.make` steps it.
// Unsendable: an env lives on the Python thread that made it (drl's envs
// are `Send` but not `Sync`); its steps still release the GIL.
#[pyclass(module = "drl._drl", unsendable)]
pub struct Env {
    id: String,
    options: Vec<(String, String)>,
    env: Box<dyn drl::envs::Env>,
    obs: Vec<f32>,
    obs_shape: Vec<usize>,
    action_space: Space,
    action: ActionBuffer,
    scene: Option<Scene>,
    canvas: Option<Canvas>,
}

#[pymethods]
impl Env {
    /// `Env(id, options=None)`: the env `id` with its time limit, built with
    /// Gymnasium keyword arguments given as `(key, value)` text pairs.
    #[new]
    #[pyo3(signature = (id, options = None))]
    fn new(id: &str, options: Option<Vec<(String, String)>>) -> PyResult<Env> {
        let options = options.unwrap_or_default();
        let env = drl::envs::make_with(id, &option_pairs(&options)).map_err(env_error)?;
        let obs_shape = element_shape(env.observation_space());
        let action_space = env.action_space().clone();
        Ok(Env {
            action_space,
            id: id.to_string(),
            options,
            obs: vec![0.0; env.obs_dim()],
            obs_shape,
            env,
            action: ActionBuffer::default(),
            scene: Scene::for_env(id).ok(),
            canvas: None,
        })
    }

    /// The env id.
    #[getter]
    fn id(&self) -> &str {
        &self.id
    }

    /// The observation space, as a dict (see `drl.spaces`).
    #[getter]
    fn observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_dict(py, self.env.observation_space())
    }

    /// The action space, as a dict.
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_dict(py, self.env.action_space())
    }

    /// The Gymnasium keyword arguments it was built with, as text pairs.
    #[getter]
    fn options(&self) -> Vec<(String, String)> {
        self.options.clone()
    }

    /// The time limit, if the env has one.
    #[getter]
    fn max_episode_steps(&self) -> PyResult<Option<usize>> {
        Ok(drl::envs::env_info(&self.id)
            .map_err(env_error)?
            .max_episode_steps)
    }

    /// Whether `render()` can draw this env.
    #[getter]
    fn can_render(&self) -> bool {
        self.scene.is_some()
    }

    /// Starts an episode (`seed`: the env's generator becomes
    /// `PCG64(SeedSequence(seed))`, as Gymnasium's); the first observation.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let (env, obs) = (&mut self.env, &mut self.obs);
        py.detach(|| env.reset(seed, obs)).map_err(env_error)?;
        self.observation(py)
    }

    /// One step: `(observation, reward, terminated, truncated)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f32>>, f64, bool, bool)> {
        self.action.read(&self.action_space, action)?;
        let (env, obs) = (&mut self.env, &mut self.obs);
        let chosen = self.action.action(&self.action_space);
        let step = py.detach(|| env.step(chosen, obs)).map_err(env_error)?;
        Ok((
            self.observation(py)?,
            step.reward,
            step.terminated,
            step.truncated,
        ))
    }

    /// The picture of the current state, `[height, width, 3]` `uint8`.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        picture(
            py,
            &self.id,
            self.scene,
            &mut self.canvas,
            &*self.env,
            &self.obs,
        )
    }
}

/// The picture of `env`'s current state (its last observation `obs`), by
/// the scene of the env `id`, as `[height, width, 3]` `uint8`; `canvas` is
/// made at the scene's size on first use and reused.
pub(crate) fn picture<'py>(
    py: Python<'py>,
    id: &str,
    scene: Option<Scene>,
    canvas: &mut Option<Canvas>,
    env: &dyn drl::envs::Env,
    obs: &[f32],
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let state: Vec<f64> = match scene {
        Some(scene) if scene.draws_observation() => obs.iter().map(|&v| f64::from(v)).collect(),
        _ => env.state().to_vec(),
    };
    draw_state(py, id, scene, canvas, &state)
}

/// The picture of `state` (what the scene of the env `id` draws) as
/// `[height, width, 3]` `uint8`; `canvas` is made at the scene's size on
/// first use and reused.
pub(crate) fn draw_state<'py>(
    py: Python<'py>,
    id: &str,
    scene: Option<Scene>,
    canvas: &mut Option<Canvas>,
    state: &[f64],
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let scene = scene.ok_or_else(|| PyValueError::new_err(format!("{id} cannot be drawn")))?;
    let (w, h) = scene.size();
    let canvas = canvas.get_or_insert_with(|| Canvas::new(w, h));
    scene.draw(state, None, canvas);
    let rgb: Vec<u8> = canvas
        .rgba()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    PyArray1::from_vec(py, rgb)
        .reshape([h, w, 3])
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

impl Env {
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let flat = PyArray1::from_slice(py, &self.obs);
        let array = flat
            .reshape(self.obs_shape.clone())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        debug_assert_eq!(array.len(), self.obs.len());
        Ok(array)
    }
}

/// The ids of every registered env.
#[pyfunction]
fn env_ids() -> Vec<&'static str> {
    drl::envs::registered().into_iter().map(|i| i.id).collect()
}

/// Whether `id` is one of drl's own envs (rather than registered in this
/// process); an unknown id is a `ValueError`.
#[pyfunction]
fn env_builtin(id: &str) -> PyResult<bool> {
    Ok(drl::envs::env_info(id).map_err(env_error)?.builtin)
}

/// `(max_episode_steps, reward_threshold)` of the env `id`, as
/// Gymnasium's `EnvSpec` names them (None where it has none).
#[pyfunction]
fn env_limits(id: &str) -> PyResult<(Option<usize>, Option<f64>)> {
    let info = drl::envs::env_info(id).map_err(env_error)?;
    Ok((info.max_episode_steps, info.reward_threshold))
}

/// The Python module.
#[pymodule]
fn _drl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_class::<Policy>()?;
    m.add_class::<ParallelEnv>()?;
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(model::read_parameters, m)?)?;
    m.add_function(wrap_pyfunction!(env_limits, m)?)?;
    m.add_function(wrap_pyfunction!(model::checkpoint_files, m)?)?;
    m.add_function(wrap_pyfunction!(user_env::register_saved_spaces, m)?)?;
    m.add_function(wrap_pyfunction!(env_builtin, m)?)?;
    m.add_function(wrap_pyfunction!(training::train, m)?)?;
    m.add_function(wrap_pyfunction!(env_ids, m)?)?;
    m.add_function(wrap_pyfunction!(user_env::register_env, m)?)?;
    m.add_function(wrap_pyfunction!(
        user_parallel_env::register_parallel_env,
        m
    )?)?;
    Ok(())
}
