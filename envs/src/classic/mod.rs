//! Exact ports of Gymnasium's five classic-control environments
//! (`gymnasium/envs/classic_control`, Gymnasium 1.x).
//!
//! Each port keeps Gymnasium's constants, integrator, reward, termination,
//! observation bounds and reset distribution, and copies its floating-point
//! operations in order, so that a trajectory matches Gymnasium's bit for bit
//! (checked by `tests/gym_parity.rs` against recorded episodes). The time
//! limits are not part of the envs: [`crate::make`] wraps them in
//! [`crate::wrappers::TimeLimit`] as Gymnasium's registry does.

pub(crate) mod acrobot;
pub(crate) mod cartpole;
pub(crate) mod mountain_car;
pub(crate) mod mountain_car_continuous;
pub(crate) mod pendulum;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use mountain_car::MountainCar;
pub use mountain_car_continuous::MountainCarContinuous;
pub use pendulum::Pendulum;

use crate::error::EnvError;

/// What a picture of the classic envs needs, taken from the envs' own
/// constants (Gymnasium's renderers read the same ones), so a renderer
/// holds no copies of them.
pub mod geometry {
    /// CartPole: the cart's position limit; the picture spans ±it.
    pub const CARTPOLE_X_THRESHOLD: f64 = super::cartpole::X_THRESHOLD;
    /// CartPole: the pole's full length (twice Gymnasium's `length`).
    pub const CARTPOLE_POLE_LENGTH: f64 = 2.0 * super::cartpole::HALF_POLE_LENGTH;
    /// MountainCar (both variants): the track's ends.
    pub const MOUNTAIN_CAR_POSITIONS: (f64, f64) = (
        super::mountain_car::MIN_POSITION,
        super::mountain_car::MAX_POSITION,
    );
    /// MountainCar-v0: the flag's position.
    pub const MOUNTAIN_CAR_GOAL: f64 = super::mountain_car::GOAL_POSITION;
    /// MountainCarContinuous-v0: the flag's position.
    pub const MOUNTAIN_CAR_CONTINUOUS_GOAL: f64 = super::mountain_car_continuous::GOAL_POSITION;
    /// MountainCar: the track's height at `position` (Gymnasium's `_height`).
    pub fn mountain_car_height(position: f64) -> f64 {
        (3.0 * position).sin() * 0.45 + 0.55
    }
    /// Acrobot: the two links' lengths.
    pub const ACROBOT_LINKS: (f64, f64) =
        (super::acrobot::LINK_LENGTH_1, super::acrobot::LINK_LENGTH_2);
}

/// A finite state of `N` values from a slice, or the error naming the NaN
/// or both lengths.
pub(crate) fn fixed_state<const N: usize>(state: &[f64]) -> Result<[f64; N], EnvError> {
    if let Some(index) = state.iter().position(|v| !v.is_finite()) {
        return Err(EnvError::NonFinite {
            what: "state",
            index,
        });
    }
    crate::space::state_values(state)
}

/// Implements [`Env::snapshot`](crate::Env::snapshot) and
/// [`Env::restore`](crate::Env::restore) for a classic env whose whole
/// state is the fields `state: [f64; N]`, `has_state` and `rng` (format
/// `kind` version 1: the reset flag, the state, the generator).
macro_rules! state_flag_rng_snapshot {
    ($kind:literal, $env:ident, $n:literal) => {
        /// The state, whether the env was reset, and its generator.
        fn snapshot(&self) -> Option<Vec<u8>> {
            let mut encoder = Encoder::new($kind, 1);
            encoder.bool(self.has_state).f64_array(&self.state);
            encoder.env_rng(&self.rng);
            Some(encoder.finish())
        }

        fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
            let mut decoder = Decoder::new(snapshot, $kind, 1)?;
            let has_state = decoder.bool("reset flag")?;
            let state = decoder.f64_array::<$n>("state")?;
            let rng = decoder.env_rng()?;
            decoder.finish()?;
            *self = $env {
                state,
                has_state,
                rng,
            };
            Ok(())
        }
    };
}
pub(crate) use state_flag_rng_snapshot;

/// Implements `observation_space`, `action_space`, `observe` and `state` of
/// [`Env`](crate::Env) for an env with statics `OBSERVATION_SPACE` and
/// `ACTION_SPACE` (the classic envs) or, with `fields`, the fields
/// `observation_space` and `action_space` (the grid envs); either way the
/// fields `state` and `has_state` and a `write_obs` method.
macro_rules! spaces_observe_and_state {
    // Spaces in statics `OBSERVATION_SPACE` and `ACTION_SPACE` (the classic envs).
    () => {
        fn observation_space(&self) -> &Space {
            &OBSERVATION_SPACE
        }

        fn action_space(&self) -> &Space {
            &ACTION_SPACE
        }

        fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
            $crate::space::check_ready(&OBSERVATION_SPACE, obs, self.has_state)?;
            self.write_obs(obs);
            Ok(())
        }

        fn state(&self) -> &[f64] {
            &self.state
        }
    };
    // Spaces in fields (the grid envs, sized by their config). The two
    // arms cannot share a body: a macro may not write `self.` for a method
    // another arm defines.
    (fields) => {
        fn observation_space(&self) -> &Space {
            &self.observation_space
        }

        fn action_space(&self) -> &Space {
            &self.action_space
        }

        fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
            $crate::space::check_ready(&self.observation_space, obs, self.has_state)?;
            self.write_obs(obs);
            Ok(())
        }

        fn state(&self) -> &[f64] {
            &self.state
        }
    };
}
pub(crate) use spaces_observe_and_state;

#[cfg(test)]
mod tests {
    use crate::{make_unwrapped, StateDtype};

    #[test]
    fn a_state_holding_nan_is_refused_and_changes_nothing() {
        for id in ["CartPole-v1", "Pendulum-v1", "MountainCar-v0", "Acrobot-v1"] {
            let mut env = make_unwrapped(id).unwrap();
            let mut obs = vec![0.0; env.obs_dim()];
            env.reset(Some(0), &mut obs).unwrap();
            let before = env.state().to_vec();
            let mut bad = before.clone();
            bad[0] = f64::NAN;
            assert!(env.set_state(&bad, StateDtype::F64).is_err(), "{id}");
            assert_eq!(env.state(), &before[..], "{id}");
        }
    }
}
