//! `Acrobot-v1`, a port of Gymnasium's `classic_control/acrobot.py`.
//!
//! Two links hang from a pivot; torque −1, 0 or +1 (actions 0, 1, 2) acts on
//! the joint between them. The goal is to swing the tip above the bar:
//! terminated when `−cos θ₁ − cos(θ₁ + θ₂) > 1`; reward −1 per step, 0 on
//! the terminating step. Registered with a 500-step limit.
//!
//! State `(θ₁, θ₂, θ̇₁, θ̇₂)`. Dynamics as in Sutton & Barto's book
//! (`book_or_nips = "book"`), all masses, lengths and inertias 1, centres of
//! mass at 0.5, `g = 9.8`, torque `a`:
//!
//! ```text
//! d₁  = m₁l꜀₁² + m₂(l₁² + l꜀₂² + 2l₁l꜀₂ cos θ₂) + I₁ + I₂
//! d₂  = m₂(l꜀₂² + l₁l꜀₂ cos θ₂) + I₂
//! φ₂  = m₂l꜀₂g cos(θ₁ + θ₂ − π/2)
//! φ₁  = −m₂l₁l꜀₂θ̇₂² sin θ₂ − 2m₂l₁l꜀₂θ̇₂θ̇₁ sin θ₂ + (m₁l꜀₁ + m₂l₁)g cos(θ₁ − π/2) + φ₂
//! θ̈₂  = (a + d₂/d₁·φ₁ − m₂l₁l꜀₂θ̇₁² sin θ₂ − φ₂) / (m₂l꜀₂² + I₂ − d₂²/d₁)
//! θ̈₁  = −(d₂θ̈₂ + φ₁) / d₁
//! ```
//!
//! One classic RK4 step of `dt = 0.2` on the float64 5-vector
//! `(θ₁, θ₂, θ̇₁, θ̇₂, a)`, then `θ` wrapped into `[-π, π]` (Gymnasium's
//! `wrap`, with while loops) and `θ̇₁`, `θ̇₂` bounded to `±4π`, `±9π`.
//! The squares `θ̇₁²`, `θ̇₂²`, `d₂²` are libm `pow` (Python's `**`).
//! Reset: each component uniform in `[-0.1, 0.1]`, rounded to float32 (the
//! reset state is a float32 array). Observation
//! `(cos θ₁, sin θ₁, cos θ₂, sin θ₂, θ̇₁, θ̇₂)` as `f32`.

use std::f64::consts::PI;
use std::sync::LazyLock;

use crate::classic::{fixed_state, spaces_observe_and_state, state_flag_rng_snapshot};
use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::numerics::pow2;
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

const DT: f64 = 0.2;
pub(crate) const LINK_LENGTH_1: f64 = 1.0;
/// Gymnasium's `LINK_LENGTH_2`: only its renderer reads it (the dynamics
/// use the centre of mass).
pub(crate) const LINK_LENGTH_2: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const GRAVITY: f64 = 9.8;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
/// Gymnasium's `AVAIL_TORQUE = [-1.0, 0.0, +1]`.
const AVAILABLE_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];
const RESET_BOUND: f64 = 0.1;

static OBSERVATION_SPACE: LazyLock<Space> = LazyLock::new(|| {
    let high = [1.0, 1.0, 1.0, 1.0, MAX_VEL_1 as f32, MAX_VEL_2 as f32];
    Space::bounded(high.iter().map(|h| -h).collect(), high.to_vec())
});
static ACTION_SPACE: LazyLock<Space> = LazyLock::new(|| Space::Discrete { n: 3 });

/// The time derivative of `(θ₁, θ₂, θ̇₁, θ̇₂, a)` (Gymnasium's `_dsdt`).
fn derivative(s: [f64; 5]) -> [f64; 5] {
    let (m1, m2) = (LINK_MASS_1, LINK_MASS_2);
    let l1 = LINK_LENGTH_1;
    let (lc1, lc2) = (LINK_COM_POS_1, LINK_COM_POS_2);
    let (i1, i2) = (LINK_MOI, LINK_MOI);
    let g = GRAVITY;
    let [theta1, theta2, dtheta1, dtheta2, a] = s;
    // Squares of Python float constants (lc1**2 etc.) are exact.
    let d1 =
        m1 * (lc1 * lc1) + m2 * ((l1 * l1) + (lc2 * lc2) + 2.0 * l1 * lc2 * theta2.cos()) + i1 + i2;
    let d2 = m2 * ((lc2 * lc2) + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * pow2(dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * pow2(dtheta1) * theta2.sin() - phi2)
        / (m2 * (lc2 * lc2) + i2 - pow2(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0]
}

/// `y + h·k`, elementwise.
fn offset(y: [f64; 5], h: f64, k: [f64; 5]) -> [f64; 5] {
    std::array::from_fn(|i| y[i] + h * k[i])
}

/// One RK4 step of length `dt` from `y0` (Gymnasium's `rk4` over `[0, dt]`).
fn rk4_step(y0: [f64; 5], dt: f64) -> [f64; 5] {
    let dt2 = dt / 2.0;
    let k1 = derivative(y0);
    let k2 = derivative(offset(y0, dt2, k1));
    let k3 = derivative(offset(y0, dt2, k2));
    let k4 = derivative(offset(y0, dt, k3));
    let weight = dt / 6.0;
    std::array::from_fn(|i| y0[i] + weight * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap(x, m, M)`: shift by `M − m` until `m ≤ x ≤ M`.
fn wrap(mut x: f64, low: f64, high: f64) -> f64 {
    let span = high - low;
    while x > high {
        x -= span;
    }
    while x < low {
        x += span;
    }
    x
}

/// Gymnasium's `bound(x, m, M)`: `min(max(x, m), M)`.
fn bound(x: f64, low: f64, high: f64) -> f64 {
    let x = if low > x { low } else { x };
    if high < x {
        high
    } else {
        x
    }
}

/// The acrobot swing-up task (`Acrobot-v1` without its time limit).
#[derive(Debug, Clone, Default)]
pub struct Acrobot {
    state: [f64; 4],
    has_state: bool,
    rng: EnvRng,
}

impl Acrobot {
    /// An acrobot that needs a `reset` before its first step.
    pub fn new() -> Acrobot {
        Acrobot::default()
    }

    fn write_obs(&self, obs: &mut [f32]) {
        let [theta1, theta2, dtheta1, dtheta2] = self.state;
        obs[0] = theta1.cos() as f32;
        obs[1] = theta1.sin() as f32;
        obs[2] = theta2.cos() as f32;
        obs[3] = theta2.sin() as f32;
        obs[4] = dtheta1 as f32;
        obs[5] = dtheta2 as f32;
    }
}

impl Env for Acrobot {
    spaces_observe_and_state!();

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        let rng = self.rng.for_reset(seed);
        for s in &mut self.state {
            *s = f64::from(rng.uniform(-RESET_BOUND, RESET_BOUND) as f32);
        }
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = ACTION_SPACE.discrete_action(&action)?;
        check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
        let [theta1, theta2, dtheta1, dtheta2] = self.state;
        let augmented = [theta1, theta2, dtheta1, dtheta2, AVAILABLE_TORQUE[action]];
        let next = rk4_step(augmented, DT);
        self.state = [
            wrap(next[0], -PI, PI),
            wrap(next[1], -PI, PI),
            bound(next[2], -MAX_VEL_1, MAX_VEL_1),
            bound(next[3], -MAX_VEL_2, MAX_VEL_2),
        ];
        let [theta1, theta2, _, _] = self.state;
        let terminated = -theta1.cos() - (theta2 + theta1).cos() > 1.0;
        self.write_obs(obs);
        Ok(Step {
            reward: if terminated { 0.0 } else { -1.0 },
            terminated,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64], _dtype: StateDtype) -> Result<(), EnvError> {
        self.state = fixed_state(state)?;
        self.has_state = true;
        Ok(())
    }

    state_flag_rng_snapshot!("Acrobot", Acrobot, 4);
}
