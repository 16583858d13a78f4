//! Wrappers, as Gymnasium's `gymnasium.wrappers`.
//!
//! Each wraps any [`Env`](crate::Env) (including `Box<dyn Env>`) and is an
//! `Env` itself, so they stack like Gymnasium's:
//! `NormalizeReward::new(NormalizeObservation::new(make("Pendulum-v1")?), 0.99)`.
//! A wrapper forwards `state`/`set_state`/`render` to the env it wraps and
//! gives it back with `into_inner`. Its [`snapshot`](crate::Env::snapshot)
//! is its own fields (running statistics, counters, stacked frames)
//! followed by the wrapped env's snapshot, and None when that one is None.
//!
//! | wrapper | Gymnasium | what it does |
//! |---|---|---|
//! | [`TimeLimit`] | `TimeLimit` | `truncated` on step `max_episode_steps` |
//! | [`RecordEpisodeStatistics`] | `RecordEpisodeStatistics` | return, length and wall time of each finished episode |
//! | [`NormalizeObservation`] | `NormalizeObservation` | observations scaled by running mean/variance |
//! | [`NormalizeReward`] | `NormalizeReward` | rewards scaled by the running std of the discounted return |
//! | [`FrameStack`] | `FrameStackObservation` | the last `k` observations, oldest first |
//! | [`ClipAction`] | `ClipAction` | continuous actions clipped to the env's bounds |
//! | [`RescaleAction`] | `RescaleAction` | continuous actions mapped affinely from new bounds |
//!
//! [`VecNormalize`] (SB3's `VecNormalize`) is no wrapper but the arithmetic
//! of one for a whole [`VecEnv`](crate::VecEnv) batch: observation and
//! reward normalisation with one set of statistics, over slices the trainer
//! passes in.

mod action;
mod frame_stack;
mod normalize;
mod one_hot;
mod record_episode_statistics;
mod running_mean_std;
mod time_limit;
mod vec_normalize;

pub use action::{ClipAction, RescaleAction};
pub use frame_stack::{FramePadding, FrameStack};
pub use normalize::{NormalizeObservation, NormalizeReward};
pub use one_hot::OneHot;
pub use record_episode_statistics::{EpisodeRecord, RecordEpisodeStatistics};
pub use running_mean_std::RunningMeanStd;
pub use time_limit::TimeLimit;
pub use vec_normalize::{NormalizeSettings, VecNormalize, VecNormalizeState};

/// Implements `state`, `set_state` and `render` of [`Env`](crate::Env) by
/// forwarding to the field `env`.
macro_rules! forward_state_and_render {
    () => {
        fn state(&self) -> &[f64] {
            self.env.state()
        }

        fn set_state(
            &mut self,
            state: &[f64],
            dtype: $crate::StateDtype,
        ) -> Result<(), $crate::EnvError> {
            self.env.set_state(state, dtype)
        }

        fn render(&self) -> Option<String> {
            self.env.render()
        }

        fn action_mask(&self) -> Option<&[bool]> {
            self.env.action_mask()
        }
    };
}
pub(crate) use forward_state_and_render;

/// Implements `observation_space`, `reset` and `observe` of
/// [`Env`](crate::Env) by forwarding to the field `env`, for wrappers that
/// leave observations alone.
macro_rules! forward_observations {
    () => {
        fn observation_space(&self) -> &$crate::Space {
            self.env.observation_space()
        }

        fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), $crate::EnvError> {
            self.env.reset(seed, obs)
        }

        fn observe(&self, obs: &mut [f32]) -> Result<(), $crate::EnvError> {
            self.env.observe(obs)
        }
    };
}
pub(crate) use forward_observations;

/// Implements `inner`, `inner_mut` and `into_inner` for a wrapper whose
/// wrapped env is the field `env`.
macro_rules! inner_accessors {
    ($wrapper:ident) => {
        impl<E> $wrapper<E> {
            /// The wrapped env.
            pub fn inner(&self) -> &E {
                &self.env
            }

            /// The wrapped env, mutably.
            pub fn inner_mut(&mut self) -> &mut E {
                &mut self.env
            }

            /// Unwraps, giving back the wrapped env.
            pub fn into_inner(self) -> E {
                self.env
            }
        }
    };
}
pub(crate) use inner_accessors;
