//! `CartPole-v1`, a port of Gymnasium's `classic_control/cartpole.py`.
//!
//! A pole on an unactuated hinge balances on a cart that is pushed left
//! (action 0) or right (action 1) with a force of 10 N. State
//! `(x, ẋ, θ, θ̇)` in float64; the equations of Barto, Sutton & Anderson
//! (1983), with `F = ±10`, `g = 9.8`, `m_c = 1`, `m_p = 0.1`, half-length
//! `l = 0.5`, `τ = 0.02`:
//!
//! ```text
//! temp = (F + m_p·l·θ̇²·sin θ) / (m_c + m_p)
//! θ̈    = (g·sin θ − cos θ·temp) / (l·(4/3 − m_p·cos²θ / (m_c + m_p)))
//! ẍ    = temp − m_p·l·θ̈·cos θ / (m_c + m_p)
//! ```
//!
//! integrated by explicit Euler (`x += τ·ẋ`, `ẋ += τ·ẍ`, `θ += τ·θ̇`,
//! `θ̇ += τ·θ̈`). The squares are `np.square`, i.e. `x * x`. Terminated when
//! `|x| > 2.4` or `|θ| > 12°`; reward 1 per step, the terminating step
//! included (0 for steps taken after termination, as Gymnasium). Reset:
//! each component uniform in `[-0.05, 0.05]`. Observation: the state as
//! `f32`, bounded by `±(4.8, ∞, 24°, ∞)`. Registered with a 500-step limit.

use std::sync::LazyLock;

use crate::classic::{fixed_state, spaces_observe_and_state};
use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
pub(crate) const HALF_POLE_LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * HALF_POLE_LENGTH;
const FORCE_MAGNITUDE: f64 = 10.0;
const TAU: f64 = 0.02;
/// `12 * 2 * math.pi / 360`, evaluated left to right as in Python.
const THETA_THRESHOLD_RADIANS: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
pub(crate) const X_THRESHOLD: f64 = 2.4;
const RESET_BOUND: f64 = 0.05;

static OBSERVATION_SPACE: LazyLock<Space> = LazyLock::new(|| {
    let high = [
        (X_THRESHOLD * 2.0) as f32,
        f32::INFINITY,
        (THETA_THRESHOLD_RADIANS * 2.0) as f32,
        f32::INFINITY,
    ];
    Space::bounded(high.iter().map(|h| -h).collect(), high.to_vec())
});
static ACTION_SPACE: LazyLock<Space> = LazyLock::new(|| Space::Discrete { n: 2 });

/// Whether the cart or the pole has left its bounds, spelled as Gymnasium
/// spells it (a NaN state does not terminate).
#[allow(clippy::manual_range_contains)]
fn out_of_bounds(x: f64, theta: f64) -> bool {
    x < -X_THRESHOLD
        || x > X_THRESHOLD
        || theta < -THETA_THRESHOLD_RADIANS
        || theta > THETA_THRESHOLD_RADIANS
}

/// Whether an observation `(x, ẋ, θ, θ̇)` is terminal ([`crate::task`]).
pub(crate) fn termination_rule(next_obs: &[f32]) -> bool {
    out_of_bounds(f64::from(next_obs[0]), f64::from(next_obs[2]))
}

/// The cart-pole balancing task (`CartPole-v1` without its time limit).
#[derive(Debug, Clone, Default)]
pub struct CartPole {
    state: [f64; 4],
    has_state: bool,
    steps_beyond_terminated: Option<u64>,
    rng: EnvRng,
}

impl CartPole {
    /// A cart-pole that needs a `reset` before its first step.
    pub fn new() -> CartPole {
        CartPole::default()
    }

    fn write_obs(&self, obs: &mut [f32]) {
        for (o, s) in obs.iter_mut().zip(&self.state) {
            *o = *s as f32;
        }
    }
}

impl Env for CartPole {
    spaces_observe_and_state!();

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        let rng = self.rng.for_reset(seed);
        for s in &mut self.state {
            *s = rng.uniform(-RESET_BOUND, RESET_BOUND);
        }
        self.has_state = true;
        self.steps_beyond_terminated = None;
        self.write_obs(obs);
        Ok(())
    }

    #[inline]
    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = ACTION_SPACE.discrete_action(&action)?;
        check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == 1 {
            FORCE_MAGNITUDE
        } else {
            -FORCE_MAGNITUDE
        };
        let cos_theta = theta.cos();
        let sin_theta = theta.sin();
        let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sin_theta) / TOTAL_MASS;
        let theta_acc = (GRAVITY * sin_theta - cos_theta * temp)
            / (HALF_POLE_LENGTH * (4.0 / 3.0 - MASS_POLE * (cos_theta * cos_theta) / TOTAL_MASS));
        let x_acc = temp - POLE_MASS_LENGTH * theta_acc * cos_theta / TOTAL_MASS;
        self.state = [
            x + TAU * x_dot,
            x_dot + TAU * x_acc,
            theta + TAU * theta_dot,
            theta_dot + TAU * theta_acc,
        ];
        let [x, _, theta, _] = self.state;
        let terminated = out_of_bounds(x, theta);
        let reward = if !terminated {
            1.0
        } else if let Some(beyond) = self.steps_beyond_terminated.as_mut() {
            *beyond += 1;
            0.0
        } else {
            self.steps_beyond_terminated = Some(0);
            1.0
        };
        self.write_obs(obs);
        Ok(Step {
            reward,
            terminated,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        self.state = fixed_state(state)?;
        self.has_state = true;
        Ok(())
    }

    /// The state, whether the env was reset, and its generator (format
    /// `CartPole` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("CartPole", 1);
        encoder.bool(self.has_state).f64_array(&self.state);
        encoder.opt_u64(self.steps_beyond_terminated);
        encoder.env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "CartPole", 1)?;
        let has_state = decoder.bool("reset flag")?;
        let state = decoder.f64_array::<4>("state")?;
        let steps_beyond_terminated = decoder.opt_u64("steps beyond termination")?;
        let rng = decoder.env_rng()?;
        decoder.finish()?;
        *self = CartPole {
            state,
            has_state,
            steps_beyond_terminated,
            rng,
        };
        Ok(())
    }
}
