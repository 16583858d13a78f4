//! Schedules of a value over a run: ε's decays, and the learning rate
//! annealed to zero that PPO, A2C, DQN and the one-step actor-critic share.

/// ε(t) from `start` to `end` in a straight line over `duration` steps, then
/// constant (CleanRL's `linear_schedule`, SB3's `exploration_fraction`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSchedule {
    /// Value at step 0.
    pub start: f64,
    /// Value from `duration` on.
    pub end: f64,
    /// Steps to go from start to end.
    pub duration: f64,
}

impl LinearSchedule {
    /// The value at `step`.
    pub fn value(&self, step: u64) -> f64 {
        if self.duration <= 0.0 {
            return self.end;
        }
        let frac = (step as f64 / self.duration).min(1.0);
        self.start + frac * (self.end - self.start)
    }
}

/// ε(t) = end + (start − end)·e^(−t/decay): halves its distance to `end`
/// every decay·ln 2 steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExponentialSchedule {
    /// Value at step 0.
    pub start: f64,
    /// The limit.
    pub end: f64,
    /// The time constant, in steps.
    pub decay: f64,
}

impl ExponentialSchedule {
    /// The value at `step`.
    pub fn value(&self, step: u64) -> f64 {
        self.end
            + (self.start - self.end) * (-(step as f64) / self.decay.max(f64::MIN_POSITIVE)).exp()
    }
}

/// A learning rate annealed linearly from `initial` at step 0 to 0 at
/// `horizon` (CleanRL's `anneal_lr`): initial·max(0, 1 − step/horizon).
pub fn annealed_rate(initial: f64, step: u64, horizon: u64) -> f64 {
    (1.0 - step as f64 / horizon as f64).max(0.0) * initial
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_annealed_rate_falls_in_a_line_to_zero_and_stays() {
        assert_eq!(annealed_rate(1e-3, 0, 100), 1e-3);
        assert!((annealed_rate(1e-3, 25, 100) - 7.5e-4).abs() < 1e-18);
        assert_eq!(annealed_rate(1e-3, 100, 100), 0.0);
        assert_eq!(annealed_rate(1e-3, 150, 100), 0.0);
    }
}
