//! `MountainCarContinuous-v0`, a port of Gymnasium's
//! `classic_control/continuous_mountain_car.py`.
//!
//! The mountain car with a continuous push `a`, clipped to `[-1, 1]` for the
//! dynamics; `power = 0.0015`:
//!
//! ```text
//! v' = min(max(v + force·power − 0.0025·cos 3x, −0.07), 0.07)
//! x' = min(max(x + v', −1.2), 0.6);   v' = 0 if x' = −1.2 and v' < 0
//! ```
//!
//! Terminated when `x' ≥ 0.45` and `v' ≥ 0`; reward `100·[terminated] −
//! 0.1·a²` with the *unclipped* action `a`. Registered with a 999-step limit.
//! Reset: `x` uniform in `[-0.6, -0.4]`, `v = 0`.
//!
//! Numerics copied from numpy (NEP 50): after a step Gymnasium stores the
//! state as float32, and the next step then computes in float32 wherever a
//! float32 meets a Python float: `3·x`, `force·power − 0.0025·cos(3x)` when
//! `force` is the float32 action, `v + …`, `x + v'`, and the comparisons
//! with 0.07, 0.6, −1.2 and 0.45. A clipped action makes `force` the Python
//! float ±1.0, which keeps `force·power − …` in float64. A limit that is hit
//! is assigned as a Python float. The first step after a reset starts from
//! the float64 reset state and so computes in float64.

use std::sync::LazyLock;

use crate::classic::mountain_car::{
    MAX_POSITION, MAX_SPEED, MIN_POSITION, OBSERVATION_SPACE, RESET_HIGH, RESET_LOW,
};
use crate::classic::{fixed_state, spaces_observe_and_state};
use crate::env::{Action, Env, StateDtype, Step};
use crate::error::EnvError;
use crate::numerics::pow2;
use crate::rng::EnvRng;
use crate::snapshot::{Decoder, Encoder};
use crate::space::{check_obs_len, check_ready, Space};

const MIN_ACTION: f32 = -1.0;
const MAX_ACTION: f32 = 1.0;
pub(crate) const GOAL_POSITION: f64 = 0.45;
const POWER: f64 = 0.0015;

static ACTION_SPACE: LazyLock<Space> =
    LazyLock::new(|| Space::bounded(vec![MIN_ACTION], vec![MAX_ACTION]));

/// Whether an observation `(position, velocity)` has reached the goal
/// ([`crate::task`]).
pub(crate) fn termination_rule(next_obs: &[f32]) -> bool {
    f64::from(next_obs[0]) >= GOAL_POSITION && next_obs[1] >= 0.0
}

/// The step's reward from observations ([`crate::task`]): the goal bonus
/// and the cost of the unclipped action.
pub(crate) fn reward_rule(_obs: &[f32], action: &[f32], next_obs: &[f32]) -> f64 {
    let goal_bonus = if termination_rule(next_obs) {
        100.0
    } else {
        0.0
    };
    goal_bonus - pow2(f64::from(action[0])) * 0.1
}

/// How numpy holds a scalar, which decides the precision of arithmetic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// `np.float32`: wins over a Python float.
    F32,
    /// `np.float64`: wins over everything.
    F64,
    /// A Python float: takes the other operand's type.
    Python,
}

/// A float64 value tagged with how numpy holds it.
#[derive(Debug, Clone, Copy)]
struct Scalar {
    value: f64,
    kind: Kind,
}

impl Scalar {
    fn new(value: f64, kind: Kind) -> Scalar {
        Scalar { value, kind }
    }

    fn python(value: f64) -> Scalar {
        Scalar::new(value, Kind::Python)
    }

    /// The type numpy gives `self ∘ other`.
    fn result_kind(self, other: Scalar) -> Kind {
        match (self.kind, other.kind) {
            (Kind::F64, _) | (_, Kind::F64) => Kind::F64,
            (Kind::F32, _) | (_, Kind::F32) => Kind::F32,
            _ => Kind::Python,
        }
    }

    fn binary(self, other: Scalar, op32: fn(f32, f32) -> f32, op64: fn(f64, f64) -> f64) -> Scalar {
        match self.result_kind(other) {
            Kind::F32 => Scalar::new(
                f64::from(op32(self.value as f32, other.value as f32)),
                Kind::F32,
            ),
            kind => Scalar::new(op64(self.value, other.value), kind),
        }
    }

    fn add(self, other: Scalar) -> Scalar {
        self.binary(other, |a, b| a + b, |a, b| a + b)
    }

    fn sub(self, other: Scalar) -> Scalar {
        self.binary(other, |a, b| a - b, |a, b| a - b)
    }

    fn mul(self, other: Scalar) -> Scalar {
        self.binary(other, |a, b| a * b, |a, b| a * b)
    }

    /// A comparison as numpy makes it: in float32 when the operands'
    /// result type is float32.
    fn compare(
        self,
        other: Scalar,
        op32: fn(&f32, &f32) -> bool,
        op64: fn(&f64, &f64) -> bool,
    ) -> bool {
        match self.result_kind(other) {
            Kind::F32 => op32(&(self.value as f32), &(other.value as f32)),
            _ => op64(&self.value, &other.value),
        }
    }

    fn gt(self, other: Scalar) -> bool {
        self.compare(other, f32::gt, f64::gt)
    }

    fn lt(self, other: Scalar) -> bool {
        self.compare(other, f32::lt, f64::lt)
    }

    fn ge(self, other: Scalar) -> bool {
        self.compare(other, f32::ge, f64::ge)
    }

    fn eq(self, other: Scalar) -> bool {
        self.compare(other, f32::eq, f64::eq)
    }
}

/// The mountain-car task with a continuous push (`MountainCarContinuous-v0`
/// without its time limit).
#[derive(Debug, Clone, Default)]
pub struct MountainCarContinuous {
    state: [f64; 2],
    /// Whether Gymnasium would hold the state as float32 (after a step).
    state_is_f32: bool,
    has_state: bool,
    rng: EnvRng,
}

impl MountainCarContinuous {
    /// A mountain car that needs a `reset` before its first step.
    pub fn new() -> MountainCarContinuous {
        MountainCarContinuous::default()
    }

    /// How Gymnasium holds the current state.
    pub fn state_dtype(&self) -> StateDtype {
        if self.state_is_f32 {
            StateDtype::F32
        } else {
            StateDtype::F64
        }
    }

    fn write_obs(&self, obs: &mut [f32]) {
        obs[0] = self.state[0] as f32;
        obs[1] = self.state[1] as f32;
    }
}

impl Env for MountainCarContinuous {
    spaces_observe_and_state!();

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&OBSERVATION_SPACE, obs)?;
        let position = self.rng.for_reset(seed).uniform(RESET_LOW, RESET_HIGH);
        self.state = [position, 0.0];
        self.state_is_f32 = false;
        self.has_state = true;
        self.write_obs(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let action = ACTION_SPACE.continuous_action(&action)?[0];
        check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
        let state_kind = if self.state_is_f32 {
            Kind::F32
        } else {
            Kind::F64
        };
        let mut position = Scalar::new(self.state[0], state_kind);
        let mut velocity = Scalar::new(self.state[1], state_kind);

        // force = min(max(action[0], -1.0), 1.0) with Python's min/max: the
        // float32 action unless a bound wins, which is then a Python float.
        let force = if action < MIN_ACTION {
            Scalar::python(f64::from(MIN_ACTION))
        } else if action > MAX_ACTION {
            Scalar::python(f64::from(MAX_ACTION))
        } else {
            Scalar::new(f64::from(action), Kind::F32)
        };
        let three_x = Scalar::python(3.0).mul(position);
        let gravity_term = Scalar::python(0.0025 * three_x.value.cos());
        let acceleration = force.mul(Scalar::python(POWER)).sub(gravity_term);
        velocity = velocity.add(acceleration);
        if velocity.gt(Scalar::python(MAX_SPEED)) {
            velocity = Scalar::python(MAX_SPEED);
        }
        if velocity.lt(Scalar::python(-MAX_SPEED)) {
            velocity = Scalar::python(-MAX_SPEED);
        }
        position = position.add(velocity);
        if position.gt(Scalar::python(MAX_POSITION)) {
            position = Scalar::python(MAX_POSITION);
        }
        if position.lt(Scalar::python(MIN_POSITION)) {
            position = Scalar::python(MIN_POSITION);
        }
        let zero = Scalar::python(0.0);
        if position.eq(Scalar::python(MIN_POSITION)) && velocity.lt(zero) {
            velocity = zero;
        }
        let terminated = position.ge(Scalar::python(GOAL_POSITION)) && velocity.ge(zero);

        let goal_bonus = if terminated { 100.0 } else { 0.0 };
        // math.pow(action[0], 2) * 0.1 on the unclipped action.
        let reward = goal_bonus - pow2(f64::from(action)) * 0.1;

        self.state = [
            f64::from(position.value as f32),
            f64::from(velocity.value as f32),
        ];
        self.state_is_f32 = true;
        self.write_obs(obs);
        Ok(Step {
            reward,
            terminated,
            truncated: false,
        })
    }

    fn set_state(&mut self, state: &[f64], dtype: StateDtype) -> Result<(), EnvError> {
        let state: [f64; 2] = fixed_state(state)?;
        self.state_is_f32 = dtype == StateDtype::F32;
        self.state = if self.state_is_f32 {
            state.map(|s| f64::from(s as f32))
        } else {
            state
        };
        self.has_state = true;
        Ok(())
    }

    /// The state, whether the env was reset, and its generator (format
    /// `MountainCarContinuous` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("MountainCarContinuous", 1);
        encoder.bool(self.has_state).f64_array(&self.state);
        encoder.bool(self.state_is_f32);
        encoder.env_rng(&self.rng);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "MountainCarContinuous", 1)?;
        let has_state = decoder.bool("reset flag")?;
        let state = decoder.f64_array::<2>("state")?;
        let state_is_f32 = decoder.bool("float32 state flag")?;
        let rng = decoder.env_rng()?;
        decoder.finish()?;
        *self = MountainCarContinuous {
            state,
            state_is_f32,
            has_state,
            rng,
        };
        Ok(())
    }
}
