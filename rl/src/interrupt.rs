//! A stop request seen inside a long update. Between vector steps the
//! trainer asks its [`crate::Reporter`] whether to stop; an update that
//! repeats its work many times (PPO's epochs, DQN's and SAC's gradient
//! steps, PETS's model epochs and CEM rounds, Dyna's planning updates)
//! also asks, through [`check`], between repeats. A stop there abandons
//! the update: the learner is left half-updated, so the run ends without
//! a new checkpoint and its last one — of a whole update — is what is kept.
//! (The probe decides when to say yes: `drl::run::Run`'s lets an update
//! finish if it does so within two seconds of the request.)

use crate::error::{Result, RlError};
use std::cell::RefCell;
use std::sync::Arc;

/// Whether a stop has been requested: a probe the reporter hands the
/// trainer (it may be called from the update's thread at any time).
pub type StopProbe = Arc<dyn Fn() -> bool + Send + Sync>;

thread_local! {
    /// The probe of the update running on this thread, if any.
    static PROBE: RefCell<Option<StopProbe>> = const { RefCell::new(None) };
}

/// Runs `update` with `probe` as this thread's stop probe.
pub(crate) fn during<R>(probe: Option<StopProbe>, update: impl FnOnce() -> R) -> R {
    struct Reset;
    impl Drop for Reset {
        fn drop(&mut self) {
            PROBE.with(|p| p.borrow_mut().take());
        }
    }
    PROBE.with(|p| *p.borrow_mut() = probe);
    let _reset = Reset;
    update()
}

/// Whether the run has been asked to stop (false outside an update).
pub fn requested() -> bool {
    PROBE.with(|p| p.borrow().as_ref().is_some_and(|probe| probe()))
}

/// [`RlError::Interrupted`] once a stop has been requested: call it
/// between the repeats of a long update.
pub fn check() -> Result<()> {
    if requested() {
        Err(RlError::Interrupted)
    } else {
        Ok(())
    }
}
