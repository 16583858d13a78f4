//! Asking runs to stop from outside the loop: a [`StopRequest`] any thread
//! may set, and Ctrl-C as one such source, installed once per process so
//! that any number of runs (one after another, or side by side) stop on it.
//!
//! A run checks its request after every vector step and ends with a final
//! checkpoint of that consistent state.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// A flag that asks a run to stop; clones share it.
#[derive(Debug, Clone, Default)]
pub struct StopRequest {
    flag: Arc<AtomicBool>,
    /// Whether Ctrl-C counts as this request (see [`StopRequest::on_ctrl_c`]).
    ctrl_c: Option<u64>,
}

/// Ctrl-C presses since the process's handler was installed.
static CTRL_C_PRESSES: AtomicU64 = AtomicU64::new(0);
/// Runs in this process that watch Ctrl-C right now.
static WATCHING: AtomicU64 = AtomicU64::new(0);
/// Presses since the watching runs began (a second one means "now").
static PRESSED_WHILE_WATCHING: AtomicU64 = AtomicU64::new(0);

impl StopRequest {
    /// A request not yet made.
    pub fn new() -> StopRequest {
        StopRequest::default()
    }

    /// Asks every run that holds this request (or a clone) to stop.
    pub fn stop(&self) {
        self.flag.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was asked for: by [`StopRequest::stop`], or by a
    /// Ctrl-C pressed since [`StopRequest::on_ctrl_c`].
    pub fn is_stopped(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
            || self
                .ctrl_c
                .is_some_and(|since| CTRL_C_PRESSES.load(Ordering::Relaxed) > since)
    }

    /// This request also counts Ctrl-C from now on (the process's handler
    /// is installed on the first call: the first press asks every watching
    /// run to stop after a final checkpoint, a second press while one is
    /// stopping exits at once with status 130). Errors if the process's
    /// handler cannot be installed (another library owns SIGINT).
    #[cfg(feature = "ctrl-c")]
    pub fn on_ctrl_c(mut self) -> std::result::Result<StopRequest, String> {
        install_ctrl_c()?;
        self.ctrl_c = Some(CTRL_C_PRESSES.load(Ordering::SeqCst));
        Ok(self)
    }

    /// Whether this request was made by Ctrl-C (rather than by
    /// [`StopRequest::stop`]).
    pub fn by_ctrl_c(&self) -> bool {
        !self.flag.load(Ordering::Relaxed)
            && self
                .ctrl_c
                .is_some_and(|since| CTRL_C_PRESSES.load(Ordering::Relaxed) > since)
    }

    /// Marks a run watching this request as started; the guard unmarks it.
    pub(crate) fn watch(&self) -> Watching {
        if self.ctrl_c.is_some() {
            WATCHING.fetch_add(1, Ordering::SeqCst);
        }
        Watching {
            counted: self.ctrl_c.is_some(),
        }
    }
}

/// A run that watches Ctrl-C, while it trains.
pub(crate) struct Watching {
    counted: bool,
}

impl Drop for Watching {
    fn drop(&mut self) {
        if self.counted && WATCHING.fetch_sub(1, Ordering::SeqCst) == 1 {
            // The last watching run ended: the next press is a first one.
            PRESSED_WHILE_WATCHING.store(0, Ordering::SeqCst);
        }
    }
}

#[cfg(feature = "ctrl-c")]
fn install_ctrl_c() -> std::result::Result<(), String> {
    use std::sync::OnceLock;
    static INSTALLED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    INSTALLED
        .get_or_init(|| {
            ctrlc::set_handler(move || {
                CTRL_C_PRESSES.fetch_add(1, Ordering::SeqCst);
                if WATCHING.load(Ordering::SeqCst) == 0 {
                    return;
                }
                if PRESSED_WHILE_WATCHING.fetch_add(1, Ordering::SeqCst) >= 1 {
                    eprintln!("\nsecond Ctrl-C: exiting without a final checkpoint");
                    std::process::exit(130);
                }
                eprintln!(
                    "\nCtrl-C: stopping after a final checkpoint (press again to quit at once)"
                );
            })
            .map_err(|e| e.to_string())
        })
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_reaches_every_clone_and_only_them() {
        let a = StopRequest::new();
        let b = a.clone();
        let other = StopRequest::new();
        assert!(!b.is_stopped());
        a.stop();
        assert!(b.is_stopped() && a.is_stopped());
        assert!(!other.is_stopped());
        assert!(!b.by_ctrl_c());
    }
}
