//! drl's multi-agent envs (MPE) with PettingZoo's Parallel API semantics,
//! stepped from Python (`drl.pettingzoo.parallel_env` wraps it as a
//! `pettingzoo.ParallelEnv`).

use crate::{env_error, space_dict, ActionBuffer};
use drl::draw::{Canvas, Scene};
use drl::envs::multi_agent::Entity;
use drl::envs::{AgentSteps, Space};
use numpy::{PyArray1, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// What one step gives, per possible agent: observation, reward,
/// termination, truncation, and whether it acted.
type StepRows<'py> = (
    Vec<Bound<'py, PyArray1<f32>>>,
    Vec<f64>,
    Vec<bool>,
    Vec<bool>,
    Vec<bool>,
);

/// One drl multi-agent env.
#[pyclass(module = "drl._drl", unsendable)]
pub struct ParallelEnv {
    id: String,
    env: Box<dyn drl::envs::ParallelEnv>,
    scene: Option<Scene>,
    canvas: Option<Canvas>,
    entities: Vec<Entity>,
    obs: Vec<f32>,
    offsets: Vec<usize>,
    actions: Vec<ActionBuffer>,
    action_spaces: Vec<Space>,
    out: AgentSteps,
}

#[pymethods]
impl ParallelEnv {
    /// `ParallelEnv(id, options=None)`: a registered multi-agent id
    /// (`MPE/...`), with PettingZoo's keyword arguments as text pairs.
    #[new]
    #[pyo3(signature = (id, options = None))]
    fn new(id: &str, options: Option<Vec<(String, String)>>) -> PyResult<ParallelEnv> {
        let options = options.unwrap_or_default();
        let env =
            drl::envs::make_parallel_with(id, &crate::option_pairs(&options)).map_err(env_error)?;
        let n = env.num_agents();
        let mut offsets = vec![0];
        for i in 0..n {
            offsets.push(offsets[i] + env.observation_space(i).flat_dim());
        }
        Ok(ParallelEnv {
            id: id.to_string(),
            scene: Scene::for_env(id).ok(),
            canvas: None,
            entities: Vec::new(),
            obs: vec![0.0; env.total_obs_dim()],
            offsets,
            actions: vec![ActionBuffer::default(); n],
            action_spaces: (0..n).map(|i| env.action_space(i).clone()).collect(),
            out: AgentSteps::new(n),
            env,
        })
    }

    /// Every agent's name, in order.
    #[getter]
    fn possible_agents(&self) -> Vec<String> {
        self.env.possible_agents().to_vec()
    }

    /// The live agents' names.
    #[getter]
    fn agents(&self) -> Vec<String> {
        let names = self.env.possible_agents();
        self.env
            .agents()
            .iter()
            .map(|&i| names[i].clone())
            .collect()
    }

    /// Agent `i`'s observation space, as a dict.
    fn observation_space<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check(i)?;
        space_dict(py, self.env.observation_space(i))
    }

    /// Agent `i`'s action space, as a dict.
    fn action_space<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        self.check(i)?;
        space_dict(py, self.env.action_space(i))
    }

    /// The global state's space, as a dict.
    fn state_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        space_dict(py, self.env.state_space())
    }

    /// Starts an episode; every possible agent's first observation.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> PyResult<Vec<Bound<'py, PyArray1<f32>>>> {
        let (env, obs) = (&mut self.env, &mut self.obs);
        py.detach(|| env.reset(seed, obs)).map_err(env_error)?;
        Ok(self.rows(py))
    }

    /// One step on `actions`, one entry per possible agent (None for an
    /// agent that is not live).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<Option<Bound<'py, PyAny>>>,
    ) -> PyResult<StepRows<'py>> {
        let n = self.env.num_agents();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "{} actions for {n} possible agents",
                actions.len()
            )));
        }
        for (i, action) in actions.iter().enumerate() {
            if let Some(a) = action {
                self.actions[i].read(&self.action_spaces[i], a)?;
            }
        }
        let chosen: Vec<Option<drl::envs::Action<'_>>> = actions
            .iter()
            .enumerate()
            .map(|(i, a)| {
                a.as_ref()
                    .map(|_| self.actions[i].action(&self.action_spaces[i]))
            })
            .collect();
        let (env, obs, out) = (&mut self.env, &mut self.obs, &mut self.out);
        py.detach(|| env.step(&chosen, obs, out))
            .map_err(env_error)?;
        Ok((
            self.rows(py),
            self.out.rewards.clone(),
            self.out.terminations.clone(),
            self.out.truncations.clone(),
            self.out.acted.clone(),
        ))
    }

    /// The global state (PettingZoo's `state()`).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let mut state = vec![0.0; self.env.state_space().flat_dim()];
        self.env.state(&mut state).map_err(env_error)?;
        Ok(PyArray1::from_vec(py, state))
    }

    /// Whether the env can be drawn (`render`).
    #[getter]
    fn can_render(&self) -> bool {
        self.scene.is_some()
    }

    /// The picture of the current state (every body on the plane),
    /// `[height, width, 3]` `uint8`, as the run's GIFs draw it.
    fn render<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        self.env.entities(&mut self.entities);
        let mut state = Vec::with_capacity(self.entities.len() * Entity::WIDTH);
        for entity in &self.entities {
            entity.encode(&mut state);
        }
        crate::draw_state(py, &self.id, self.scene, &mut self.canvas, &state)
    }
}

impl ParallelEnv {
    fn check(&self, i: usize) -> PyResult<()> {
        if i < self.env.num_agents() {
            Ok(())
        } else {
            Err(PyValueError::new_err(format!(
                "agent {i} of {}",
                self.env.num_agents()
            )))
        }
    }

    fn rows<'py>(&self, py: Python<'py>) -> Vec<Bound<'py, PyArray1<f32>>> {
        self.offsets
            .windows(2)
            .map(|w| PyArray1::from_slice(py, &self.obs[w[0]..w[1]]))
            .collect()
    }
}
