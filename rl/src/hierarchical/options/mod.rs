//! Options (Sutton, Precup & Singh 1999, *Between MDPs and semi-MDPs*):
//! temporally extended actions ⟨I, π, β⟩ — an initiation set, a policy and
//! a termination condition — chosen by a policy over options, on the
//! shared training loop (each algorithm is a [`crate::Learner`] run by
//! [`crate::Trainer`]).
//!
//! * [`hallway`]: the eight hallway options of the four-rooms grid, built
//!   from [`drl_envs::FourRooms`]'s geometry ([`HallwayOptions`]).
//! * [`option_q`]: SMDP Q-learning (§3) and intra-option Q-learning (§6)
//!   over the four primitive actions and the eight hallway options
//!   (`drl train smdp-q`, `drl train intra-option-q`).
//! * [`option_critic`]: the tabular option-critic of Bacon, Harb & Precup
//!   2017, which learns its options' policies and terminations
//!   (`drl train option-critic`).
//!
//! **Where the hallway options come from.** SMDP-Q and intra-option Q
//! build [`HallwayOptions`] themselves, so they take `FourRooms-v0` or any
//! env whose id starts with `FourRooms` (a moved goal through
//! [`drl_envs::make_with`] and [`crate::EnvSource::new`]) and whose
//! observation is the one-hot cell of its 104 cells; on any other env they
//! return [`crate::RlError::UnsupportedSpace`]. Option-critic learns its
//! options, so it takes any env with one-hot observations and discrete
//! actions.
//!
//! The tables are f64, as they learn, and a checkpoint holds them at full
//! precision (as [`crate::tabular`]'s Q table).

pub mod hallway;
pub mod option_critic;
pub mod option_q;

pub use hallway::{Choice, HallwayOption, HallwayOptions};
pub use option_critic::{OptionCritic, OptionCriticConfig, OptionCriticLearner};
pub use option_q::{IntraOptionQ, OptionQ, OptionQConfig, OptionQLearner, OptionRule, SmdpQ};

use crate::error::{Result, RlError};
use crate::trainer::EnvSpaces;

/// Checks that the env is a four-rooms grid (its id starts with
/// `FourRooms`, one-hot cells, four moves), whose map the hallway options
/// are planned on.
pub(crate) fn check_four_rooms(algo: &'static str, spaces: &EnvSpaces<'_>) -> Result<()> {
    use drl_envs::four_rooms::{NUM_ACTIONS, NUM_CELLS};
    let states = crate::learner::one_hot_states(algo, spaces)?;
    let actions = crate::learner::discrete_actions(algo, spaces)?;
    if !spaces.id.starts_with("FourRooms") || states != NUM_CELLS || actions != NUM_ACTIONS {
        return Err(RlError::UnsupportedSpace {
            algo,
            env: spaces.id.to_string(),
            space: format!(
                "its action space is {} with observations {} (its hallway options are planned on FourRooms' map: \
                 it takes FourRooms-v0 or an env id starting with FourRooms)",
                spaces.action.describe(),
                spaces.observation.describe()
            ),
        });
    }
    Ok(())
}

/// The state of a one-hot observation.
pub(crate) fn state_of(obs: &[f32]) -> usize {
    obs.iter().position(|&v| v == 1.0).unwrap_or(0)
}

/// The first index of largest value among those `allowed`.
pub(crate) fn argmax_where(values: &[f64], allowed: impl Fn(usize) -> bool) -> usize {
    let mut best: Option<usize> = None;
    for (i, &v) in values.iter().enumerate() {
        if allowed(i) && best.is_none_or(|b| v > values[b]) {
            best = Some(i);
        }
    }
    best.unwrap_or(0)
}
