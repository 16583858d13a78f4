//! `Pendulum-v1`, a port of Gymnasium's `classic_control/pendulum.py`.
//!
//! A frictionless pendulum swings about a fixed pivot; the action is the
//! torque `u`, clipped to `[-2, 2]`. State `(θ, θ̇)` in float64, θ = 0
//! upright; `g = 10`, `m = 1`, `l = 1`, `dt = 0.05`:
//!
//! ```text
//! cost = angle_normalize(θ)² + 0.1·θ̇² + 0.001·u²
//! θ̇'   = clip(θ̇ + (3g/(2l)·sin θ + 3/(m·l²)·u)·dt, −8, 8)
//! θ'   = θ + θ̇'·dt
//! ```
//!
//! with `angle_normalize(x) = ((x + π) mod 2π) − π` and reward `−cost`.
//! Never terminates; registered with a 200-step limit. Reset: θ uniform in
//! `[-π, π]`, θ̇ uniform in `[-1, 1]`. Observation `(cos θ, sin θ, θ̇)` as
//! `f32`, bounded by `±(1, 1, 8)`.
//!
//! Numerics copied from numpy: `u` is a float32 (the clipped float32
//! action), so `0.001·u²` (with `powf`) and `3·u` are float32 products
//! promoted into the float64 sums (NEP 50); `θ²` and `θ̇²` are libm `pow`.

use std::sync::LazyLock;

use crate::classic::{fixed_state, spaces_observe_and_state, state_flag_rng_snapshot};
use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::numerics::{pow2, pow2_f32, python_mod};
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

use std::f64::consts::PI;

const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f32 = 2.0;
const DT: f64 = 0.05;
const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;
/// Reset bounds (`DEFAULT_X`, `DEFAULT_Y` in Gymnasium).
const RESET_HIGH: [f64; 2] = [PI, 1.0];

static OBSERVATION_SPACE: LazyLock<Space> = LazyLock::new(|| {
    Space::bounded(
        vec![-1.0, -1.0, -MAX_SPEED as f32],
        vec![1.0, 1.0, MAX_SPEED as f32],
    )
});
static ACTION_SPACE: LazyLock<Space> =
    LazyLock::new(|| Space::bounded(vec![-MAX_TORQUE], vec![MAX_TORQUE]));

/// `((x + π) mod 2π) − π`: the angle in `[-π, π)`.
fn angle_normalize(x: f64) -> f64 {
    python_mod(x + PI, 2.0 * PI) - PI
}

/// The step's reward from observations ([`crate::task`]): the cost of the
/// angle atan2(sin θ, cos θ) ∈ [−π, π], the speed and the clipped torque
/// (plain products: a planner calls it millions of times, and the step's
/// libm `pow` agrees with them to the last bit or two).
pub(crate) fn reward_rule(obs: &[f32], action: &[f32], _next_obs: &[f32]) -> f64 {
    let theta = f64::from(obs[1]).atan2(f64::from(obs[0]));
    let theta_dot = f64::from(obs[2]);
    let u = f64::from(action[0].clamp(-MAX_TORQUE, MAX_TORQUE));
    -(theta * theta + 0.1 * theta_dot * theta_dot + 0.001 * u * u)
}

/// The inverted-pendulum swing-up task (`Pendulum-v1` without its time limit).
#[derive(Debug, Clone, Default)]
pub struct Pendulum {
    state: [f64; 2],
    has_state: bool,
    rng: EnvRng,
}

impl Pendulum {
    /// A pendulum that needs a `reset` before its first step.
    pub fn new() -> Pendulum {
        Pendulum::default()
    }

    fn write_obs(&self, obs: &mut [f32]) {
        let [theta, theta_dot] = self.state;
        obs[0] = theta.cos() as f32;
        obs[1] = theta.sin() as f32;
        obs[2] = theta_dot as f32;
    }
}

impl Env for Pendulum {
    spaces_observe_and_state!();

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        let rng = self.rng.for_reset(seed);
        for (s, high) in self.state.iter_mut().zip(RESET_HIGH) {
            *s = rng.uniform(-high, high);
        }
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = ACTION_SPACE.continuous_action(&action)?;
        check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
        let [theta, theta_dot] = self.state;
        // np.clip(u, -2.0, 2.0)[0]: a float32 scalar.
        let u = action[0].clamp(-MAX_TORQUE, MAX_TORQUE);
        let torque_cost = 0.001f32 * pow2_f32(u);
        let costs = pow2(angle_normalize(theta)) + 0.1 * pow2(theta_dot) + f64::from(torque_cost);
        // `3.0 / (m * l**2) * u`: a Python float times a float32 is float32.
        let torque_term = (3.0 / (M * (L * L))) as f32 * u;
        let new_theta_dot =
            theta_dot + (3.0 * G / (2.0 * L) * theta.sin() + f64::from(torque_term)) * DT;
        let new_theta_dot = new_theta_dot.clamp(-MAX_SPEED, MAX_SPEED);
        let new_theta = theta + new_theta_dot * DT;
        self.state = [new_theta, new_theta_dot];
        self.write_obs(obs);
        Ok(Step {
            reward: -costs,
            terminated: false,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        self.state = fixed_state(state)?;
        self.has_state = true;
        Ok(())
    }

    state_flag_rng_snapshot!("Pendulum", Pendulum, 2);
}
