//! `num_envs` drl envs stepped as one batch, written into numpy arrays in
//! place, with Gymnasium 1.x's three autoreset modes:
//!
//! * `next_step` (Gymnasium's default): an env that ended an episode on
//!   step t is reset on step t + 1, whose action it ignores; that step
//!   returns the first observation, reward 0 and both flags false.
//! * `same_step`: an env that ends an episode is reset on that step; its
//!   row holds the first observation of the next episode and the last one
//!   is in the `final_obs` array (rows marked by `final_mask`).
//! * `disabled`: nothing is reset; `reset(mask=...)` resets chosen envs.
//!
//! Copy i is seeded with `seed + i` by `reset(seed)`, as Gymnasium's vector
//! envs. The batch is stepped with the GIL released, on rayon's pool when a
//! batch step takes longer than 20 µs (measured on the first ten steps; the
//! fork-join costs about 6 µs here), sequentially otherwise; every env owns
//! its generator, so the results do not depend on it.

use crate::{element_shape, env_error, space_dict};
use drl::draw::{Canvas, Scene};
use drl::envs::{Action, Env, EnvError, Space, Step};
use numpy::{PyArray1, PyArray3, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::time::Instant;

/// Gymnasium's `AutoresetMode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Autoreset {
    NextStep,
    SameStep,
    Disabled,
}

/// A batch step slower than this goes to rayon's pool.
const PARALLEL_ABOVE_SECONDS: f64 = 20e-6;
/// Batch steps timed before choosing.
const TIMED_STEPS: usize = 10;

/// One env of the batch and its row's results.
struct Slot {
    env: Box<dyn Env>,
    obs: Vec<f32>,
    final_obs: Vec<f32>,
    step: Step,
    finished: bool,
    needs_reset: bool,
}

impl Slot {
    /// Steps (or, in `next_step` mode after an episode's end, resets).
    fn advance(&mut self, mode: Autoreset, action: Action<'_>) -> Result<(), EnvError> {
        self.finished = false;
        if mode == Autoreset::NextStep && self.needs_reset {
            self.env.reset(None, &mut self.obs)?;
            self.step = Step {
                reward: 0.0,
                terminated: false,
                truncated: false,
            };
            self.needs_reset = false;
            return Ok(());
        }
        self.step = self.env.step(action, &mut self.obs)?;
        if self.step.done() {
            match mode {
                Autoreset::NextStep => self.needs_reset = true,
                Autoreset::SameStep => {
                    self.final_obs.copy_from_slice(&self.obs);
                    self.finished = true;
                    self.env.reset(None, &mut self.obs)?;
                }
                Autoreset::Disabled => {}
            }
        }
        Ok(())
    }
}

/// The actions of one batch step.
enum Actions<'a> {
    Discrete(&'a [i64]),
    Continuous(&'a [f32], usize),
}

/// drl envs as one batch (`drl.make_vec`).
#[pyclass(module = "drl._drl", unsendable)]
pub struct VecEnv {
    id: String,
    slots: Vec<Slot>,
    scene: Option<Scene>,
    canvas: Option<Canvas>,
    mode: Autoreset,
    obs_shape: Vec<usize>,
    observation_space: Space,
    action_space: Space,
    parallel: Option<bool>,
    timings: Vec<f64>,
    // The last step's actions, copied out of numpy so the GIL can go.
    discrete_actions: Vec<i64>,
    continuous_actions: Vec<f32>,
    // The arrays handed to Python, filled in place by every call.
    obs: Py<PyArrayDyn<f32>>,
    final_obs: Py<PyArrayDyn<f32>>,
    final_mask: Py<PyArray1<bool>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
}

#[pymethods]
impl VecEnv {
    /// `VecEnv(id, num_envs, autoreset_mode="next_step", options=None,
    /// parallel=None)`: `parallel` forces the pool on or off (None: by
    /// measurement).
    #[new]
    #[pyo3(signature = (id, num_envs, autoreset_mode = "next_step", options = None, parallel = None))]
    fn new(
        py: Python<'_>,
        id: &str,
        num_envs: usize,
        autoreset_mode: &str,
        options: Option<Vec<(String, String)>>,
        parallel: Option<bool>,
    ) -> PyResult<VecEnv> {
        let mode = match autoreset_mode {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            "disabled" => Autoreset::Disabled,
            other => {
                return Err(PyValueError::new_err(format!(
                    "autoreset_mode must be next_step, same_step or disabled, not {other}"
                )))
            }
        };
        let max = drl::rl::config::MAX_ENVS;
        if num_envs == 0 || num_envs as u64 > max {
            return Err(PyValueError::new_err(format!(
                "num_envs must be between 1 and {max}, got {num_envs}"
            )));
        }
        let options = options.unwrap_or_default();
        let pairs = crate::option_pairs(&options);
        let mut slots = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            let env = drl::envs::make_with(id, &pairs).map_err(env_error)?;
            let dim = env.obs_dim();
            slots.push(Slot {
                env,
                obs: vec![0.0; dim],
                final_obs: vec![0.0; dim],
                step: Step {
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                },
                finished: false,
                needs_reset: false,
            });
        }
        let observation_space = slots[0].env.observation_space().clone();
        let action_space = slots[0].env.action_space().clone();
        let obs_shape = element_shape(&observation_space);
        let batch_shape: Vec<usize> = std::iter::once(num_envs).chain(obs_shape.clone()).collect();
        let zeros = |py| -> PyResult<Py<PyArrayDyn<f32>>> {
            Ok(PyArrayDyn::<f32>::zeros(py, batch_shape.clone(), false).unbind())
        };
        Ok(VecEnv {
            id: id.to_string(),
            scene: Scene::for_env(id).ok(),
            canvas: None,
            obs: zeros(py)?,
            final_obs: zeros(py)?,
            final_mask: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            rewards: PyArray1::from_vec(py, vec![0.0; num_envs]).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            truncated: PyArray1::from_vec(py, vec![false; num_envs]).unbind(),
            slots,
            mode,
            obs_shape,
            observation_space,
            action_space,
            parallel,
            timings: Vec::new(),
            discrete_actions: Vec::with_capacity(num_envs),
            continuous_actions: Vec::new(),
        })
    }

    /// The number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Whether its envs can be drawn (`render`).
    #[getter]
    fn can_render(&self) -> bool {
        self.scene.is_some()
    }

    /// The picture of env `i`'s current state, `[height, width, 3]` `uint8`.
    fn render<'py>(&mut self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let n = self.slots.len();
        let slot = self
            .slots
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("env {i} of {n} envs")))?;
        crate::picture(
            py,
            &self.id,
            self.scene,
            &mut self.canvas,
            &*slot.env,
            &slot.obs,
        )
    }

    /// One env's observation space, as a dict.
    #[getter]
    fn single_observation_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_dict(py, &self.observation_space)
    }

    /// One env's action space, as a dict.
    #[getter]
    fn single_action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_dict(py, &self.action_space)
    }

    /// The observation shape of one env.
    #[getter]
    fn single_observation_shape(&self) -> Vec<usize> {
        self.obs_shape.clone()
    }

    /// Resets the envs (those where `mask` is true, if given); env i with
    /// seed `seed + i` if a seed is given (or `seeds[i]`); the observation array.
    #[pyo3(signature = (seed = None, seeds = None, mask = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        seeds: Option<Vec<Option<u64>>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f32>>> {
        let n = self.slots.len();
        if seeds.as_ref().is_some_and(|s| s.len() != n)
            || mask.as_ref().is_some_and(|m| m.len() != n)
        {
            return Err(PyValueError::new_err(format!(
                "seeds and mask need one entry per env ({n})"
            )));
        }
        // Env i takes `seed + i`: every one of them must be a seed.
        if let Some(s) = seed.filter(|s| s.checked_add(n as u64 - 1).is_none()) {
            return Err(PyValueError::new_err(format!(
                "seed {s} + {} (the last of {n} envs) is beyond 2**64 - 1",
                n - 1
            )));
        }
        let slots = &mut self.slots;
        py.detach(|| -> Result<(), EnvError> {
            for (i, slot) in slots.iter_mut().enumerate() {
                if mask.as_ref().is_some_and(|m| !m[i]) {
                    continue;
                }
                let s = match &seeds {
                    Some(list) => list[i],
                    None => seed.map(|s| s + i as u64),
                };
                slot.env.reset(s, &mut slot.obs)?;
                slot.needs_reset = false;
                slot.finished = false;
                slot.step = Step {
                    reward: 0.0,
                    terminated: false,
                    truncated: false,
                };
            }
            Ok(())
        })
        .map_err(env_error)?;
        self.publish(py)?;
        Ok(self.obs.bind(py).clone())
    }

    /// One batch step on integer actions (`Discrete` spaces), one per env.
    fn step_discrete<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'py, i64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut held = std::mem::take(&mut self.discrete_actions);
        held.clear();
        held.extend_from_slice(actions.as_slice()?);
        let out = self.step_batch(py, Actions::Discrete(&held));
        self.discrete_actions = held;
        out
    }

    /// One batch step on box actions, `[num_envs, action_dim]` float32.
    fn step_continuous<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let width = actions.as_array().ncols();
        let mut held = std::mem::take(&mut self.continuous_actions);
        held.clear();
        held.extend_from_slice(actions.as_slice()?);
        let out = self.step_batch(py, Actions::Continuous(&held, width));
        self.continuous_actions = held;
        out
    }
}

impl VecEnv {
    /// Steps every env with the GIL released, then writes the results into
    /// the arrays; returns `(obs, rewards, terminated, truncated,
    /// final_obs, final_mask)`.
    fn step_batch<'py>(
        &mut self,
        py: Python<'py>,
        actions: Actions<'_>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.slots.len();
        let width = match (&self.action_space, &actions) {
            (Space::Discrete { .. }, Actions::Discrete(a)) if a.len() == n => 1,
            (Space::Box { low, .. }, Actions::Continuous(a, w))
                if *w == low.len() && a.len() == n * w =>
            {
                *w
            }
            _ => {
                return Err(PyValueError::new_err(format!(
                    "expected one {} action per env ({n})",
                    self.action_space.describe()
                )))
            }
        };
        if let Actions::Discrete(a) = &actions {
            if let Some(i) = a.iter().position(|&x| x < 0) {
                return Err(PyValueError::new_err(format!(
                    "action {} of env {i} is negative",
                    a[i]
                )));
            }
        }
        let mode = self.mode;
        let parallel = self.parallel.unwrap_or(false);
        let slots = &mut self.slots;
        let actions = &actions;
        let started = Instant::now();
        py.detach(|| -> Result<(), EnvError> {
            let act = |i: usize, slot: &mut Slot| -> Result<(), EnvError> {
                match actions {
                    Actions::Discrete(a) => slot.advance(mode, Action::Discrete(a[i] as usize)),
                    Actions::Continuous(a, _) => {
                        slot.advance(mode, Action::Continuous(&a[i * width..(i + 1) * width]))
                    }
                }
            };
            if parallel {
                slots
                    .par_iter_mut()
                    .enumerate()
                    .try_for_each(|(i, s)| act(i, s))
            } else {
                slots
                    .iter_mut()
                    .enumerate()
                    .try_for_each(|(i, s)| act(i, s))
            }
        })
        .map_err(env_error)?;
        self.choose_parallelism(started.elapsed().as_secs_f64(), parallel);
        self.publish(py)?;
        let out = (
            self.obs.bind(py).clone(),
            self.rewards.bind(py).clone(),
            self.terminated.bind(py).clone(),
            self.truncated.bind(py).clone(),
            self.final_obs.bind(py).clone(),
            self.final_mask.bind(py).clone(),
        );
        Ok(out.into_pyobject(py)?.into_any())
    }

    /// Without a setting, times the first sequential batch steps and goes
    /// parallel when they are slow enough to pay for the fork-join.
    fn choose_parallelism(&mut self, seconds: f64, was_parallel: bool) {
        if self.parallel.is_some() || was_parallel || self.slots.len() < 2 {
            return;
        }
        self.timings.push(seconds);
        if self.timings.len() >= TIMED_STEPS {
            let mut sorted = self.timings.clone();
            sorted.sort_by(f64::total_cmp);
            let median = sorted[sorted.len() / 2];
            self.parallel = Some(median > PARALLEL_ABOVE_SECONDS);
        }
    }

    /// Copies the Rust-side rows into the numpy arrays (in place).
    fn publish(&self, py: Python<'_>) -> PyResult<()> {
        let dim = self.slots.first().map_or(0, |s| s.obs.len());
        let mut obs = self.obs.bind(py).readwrite();
        let mut final_obs = self.final_obs.bind(py).readwrite();
        let mut mask = self.final_mask.bind(py).readwrite();
        let mut rewards = self.rewards.bind(py).readwrite();
        let mut terminated = self.terminated.bind(py).readwrite();
        let mut truncated = self.truncated.bind(py).readwrite();
        let (obs, final_obs) = (obs.as_slice_mut()?, final_obs.as_slice_mut()?);
        let (mask, rewards) = (mask.as_slice_mut()?, rewards.as_slice_mut()?);
        let (terminated, truncated) = (terminated.as_slice_mut()?, truncated.as_slice_mut()?);
        for (i, slot) in self.slots.iter().enumerate() {
            obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.obs);
            if slot.finished {
                final_obs[i * dim..(i + 1) * dim].copy_from_slice(&slot.final_obs);
            }
            mask[i] = slot.finished;
            rewards[i] = slot.step.reward;
            terminated[i] = slot.step.terminated;
            truncated[i] = slot.step.truncated;
        }
        Ok(())
    }
}
