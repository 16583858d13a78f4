//! `MountainCar-v0`, a port of Gymnasium's `classic_control/mountain_car.py`.
//!
//! An underpowered car in a valley (height `0.45·sin 3x + 0.55`) must rock
//! itself up to the flag at `x = 0.5`. Actions: 0 push left, 1 no push,
//! 2 push right. State `(x, v)` in float64; `force = 0.001`,
//! `gravity = 0.0025`:
//!
//! ```text
//! v' = clip(v + (a − 1)·force − gravity·cos 3x, −0.07, 0.07)
//! x' = clip(x + v', −1.2, 0.6);   v' = 0 if x' = −1.2 and v' < 0
//! ```
//!
//! Terminated when `x' ≥ 0.5` and `v' ≥ 0`; reward −1 per step. Registered
//! with a 200-step limit. Reset: `x` uniform in `[-0.6, -0.4]`, `v = 0`.
//! Observation: the state as `f32`, bounded by `[-1.2, 0.6] × [-0.07, 0.07]`.

use std::sync::LazyLock;

use crate::classic::{fixed_state, spaces_observe_and_state, state_flag_rng_snapshot};
use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

pub(crate) const MIN_POSITION: f64 = -1.2;
pub(crate) const MAX_POSITION: f64 = 0.6;
pub(crate) const MAX_SPEED: f64 = 0.07;
pub(crate) const GOAL_POSITION: f64 = 0.5;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
pub(crate) const RESET_LOW: f64 = -0.6;
pub(crate) const RESET_HIGH: f64 = -0.4;

/// The observation space shared by both mountain cars.
pub(crate) static OBSERVATION_SPACE: LazyLock<Space> = LazyLock::new(|| {
    Space::bounded(
        vec![MIN_POSITION as f32, -MAX_SPEED as f32],
        vec![MAX_POSITION as f32, MAX_SPEED as f32],
    )
});
static ACTION_SPACE: LazyLock<Space> = LazyLock::new(|| Space::Discrete { n: 3 });

/// The mountain-car task with three discrete pushes (`MountainCar-v0`
/// without its time limit).
#[derive(Debug, Clone, Default)]
pub struct MountainCar {
    state: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

impl MountainCar {
    /// A mountain car that needs a `reset` before its first step.
    pub fn new() -> MountainCar {
        MountainCar::default()
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.state[0] as f32;
        obs[1] = self.state[1] as f32;
    }
}

impl Env for MountainCar {
    spaces_observe_and_state!();

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        let position = self.rng.for_reset(seed).uniform(RESET_LOW, RESET_HIGH);
        self.state = [position, 0.0];
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = ACTION_SPACE.discrete_action(&action)?;
        check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
        let [mut position, mut velocity] = self.state;
        let push = (action as f64 - 1.0) * FORCE;
        velocity += push + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= 0.0;
        self.state = [position, velocity];
        self.write_obs(obs);
        Ok(Step {
            reward: -1.0,
            terminated,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        self.state = fixed_state(state)?;
        self.has_state = true;
        Ok(())
    }

    state_flag_rng_snapshot!("MountainCar", MountainCar, 2);
}
