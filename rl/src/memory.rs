//! Sizes checked before anything is allocated: a config whose replay
//! buffer, rollout, networks or envs would not fit in the machine's memory
//! — or whose sizes overflow — is a config error naming the setting and
//! the figure, instead of an abort or a machine swapping to a halt.

use crate::error::{Result, RlError};

/// Bytes of `dims` f32 values multiplied together, or `None` on overflow.
pub fn floats(dims: &[usize]) -> Option<u64> {
    dims.iter()
        .try_fold(4u64, |acc, &d| acc.checked_mul(u64::try_from(d).ok()?))
}

/// Parameters of an MLP of layer `sizes` (weights and biases), or `None`
/// on overflow.
pub fn mlp_params(sizes: &[usize]) -> Option<u64> {
    sizes.windows(2).try_fold(0u64, |acc, w| {
        let (a, b) = (u64::try_from(w[0]).ok()?, u64::try_from(w[1]).ok()?);
        acc.checked_add(a.checked_add(1)?.checked_mul(b)?)
    })
}

/// The memory this process may still take, from `/proc/meminfo`'s
/// `MemAvailable` (None where there is no such file).
pub fn available() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

thread_local! {
    /// The build in progress on this thread: the bytes its checks have
    /// counted so far, and the memory available when it began (`None`: no
    /// build is counting).
    static PLANNED: std::cell::Cell<Option<(u64, Option<u64>)>> = const { std::cell::Cell::new(None) };
}

/// While it lives, every [`check`] on this thread counts toward one total
/// — the actor, the critic, the replay buffer and the envs of one run
/// together — measured against the memory available when it began (so
/// that what the build has already allocated is not counted twice), and a
/// check fails once the total would not fit. Nested guards join the outer
/// one's total.
pub struct Budget {
    outer: bool,
}

impl Budget {
    /// Starts counting (or joins the count in progress).
    pub fn begin() -> Budget {
        let outer = PLANNED.with(|p| {
            let starts = p.get().is_none();
            if starts {
                p.set(Some((0, available())));
            }
            starts
        });
        Budget { outer }
    }
}

impl Drop for Budget {
    fn drop(&mut self) {
        if self.outer {
            PLANNED.with(|p| p.set(None));
        }
    }
}

fn gib(bytes: u64) -> String {
    format!("{:.1} GiB", bytes as f64 / f64::from(1u32 << 30))
}

/// Checks that `bytes` of `what` (set by the config key `key`) can be
/// allocated: no overflow, and no more than the memory available (with
/// what the build in progress has counted, under a [`Budget`]). Counts
/// them toward that build's total.
pub fn check(what: &str, key: &str, bytes: Option<u64>) -> Result<()> {
    let total = fits(what, key, bytes)?;
    PLANNED.with(|p| {
        if let Some((_, free)) = p.get() {
            p.set(Some((total, free)));
        }
    });
    Ok(())
}

/// [`check`] without counting: whether `bytes` more would fit, for a
/// builder that checks the sum of its parts before allocating any of them
/// (each part then counts itself).
pub fn check_ahead(what: &str, key: &str, bytes: Option<u64>) -> Result<()> {
    fits(what, key, bytes).map(|_| ())
}

/// The build's total with `bytes` more, if that fits.
fn fits(what: &str, key: &str, bytes: Option<u64>) -> Result<u64> {
    let too_big = |message: String| RlError::Config {
        key: key.to_string(),
        message,
    };
    let overflow = || too_big(format!("the {what} would overflow memory sizes"));
    let bytes = bytes.ok_or_else(overflow)?;
    let (before, free) = PLANNED
        .with(std::cell::Cell::get)
        .unwrap_or_else(|| (0, available()));
    let total = before.checked_add(bytes).ok_or_else(overflow)?;
    match free {
        Some(free) if total > free => Err(too_big(if before > 0 {
            format!(
                "the {what} would take about {}, with the rest of the run {}, and this machine has {} available",
                gib(bytes),
                gib(total),
                gib(free)
            )
        } else {
            format!(
                "the {what} would take about {}, and this machine has {} available",
                gib(bytes),
                gib(free)
            )
        })),
        _ => Ok(total),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_overflow_to_none_and_huge_ones_are_refused() {
        assert_eq!(floats(&[10, 3]), Some(120));
        assert_eq!(floats(&[usize::MAX, 2]), None);
        assert_eq!(mlp_params(&[4, 64, 2]), Some(5 * 64 + 65 * 2));
        assert_eq!(mlp_params(&[4, usize::MAX]), None);
        assert!(check("replay buffer", "buffer_size", floats(&[1 << 20, 4])).is_ok());
        let e = check("replay buffer", "buffer_size", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("buffer_size") && e.contains("overflow"), "{e}");
        if available().is_some() {
            let e = check("replay buffer", "buffer_size", Some(u64::MAX))
                .unwrap_err()
                .to_string();
            assert!(e.contains("available"), "{e}");
        }
    }
}
