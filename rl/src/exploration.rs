//! Exploration: ε schedules, ε-greedy and Boltzmann action selection.

use drl_nn::init::{uniform01, Rng};
use rand::Rng as _;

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

/// The index of the largest value (the first of ties).
pub fn argmax(values: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in values.iter().enumerate() {
        if v > values[best] {
            best = i;
        }
    }
    best
}

/// With probability ε a uniformly random action, else the greedy one.
pub fn epsilon_greedy(q: &[f32], epsilon: f64, rng: &mut Rng) -> usize {
    if uniform01(rng) < epsilon {
        rng.random_range(0..q.len())
    } else {
        argmax(q)
    }
}

/// Samples a ∝ exp(Q(a)/T), the Boltzmann (softmax) policy with
/// temperature T > 0: high T explores uniformly, T → 0 is greedy.
pub fn boltzmann(q: &[f32], temperature: f64, rng: &mut Rng) -> usize {
    let max = q.iter().copied().fold(f32::NEG_INFINITY, f32::max) as f64;
    let weight = |v: f32| ((v as f64 - max) / temperature).exp();
    let total: f64 = q.iter().map(|&v| weight(v)).sum();
    let mut mass = uniform01(rng) * total;
    for (i, &v) in q.iter().enumerate() {
        mass -= weight(v);
        if mass < 0.0 {
            return i;
        }
    }
    q.len() - 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_start_and_end_where_they_say() {
        let lin = LinearSchedule {
            start: 1.0,
            end: 0.05,
            duration: 100.0,
        };
        assert_eq!(lin.value(0), 1.0);
        assert!((lin.value(50) - 0.525).abs() < 1e-12);
        assert!((lin.value(1000) - 0.05).abs() < 1e-12);
        let exp = ExponentialSchedule {
            start: 1.0,
            end: 0.1,
            decay: 10.0,
        };
        assert_eq!(exp.value(0), 1.0);
        assert!((exp.value(10) - (0.1 + 0.9 / std::f64::consts::E)).abs() < 1e-12);
    }

    #[test]
    fn boltzmann_frequencies_follow_the_softmax() {
        let mut rng = drl_nn::init::rng(3);
        let q = [0.0f32, 1.0, 2.0];
        let mut counts = [0usize; 3];
        let n = 60_000;
        for _ in 0..n {
            counts[boltzmann(&q, 1.0, &mut rng)] += 1;
        }
        let z: f64 = q.iter().map(|&v| (v as f64).exp()).sum();
        for (a, &c) in counts.iter().enumerate() {
            let p = (q[a] as f64).exp() / z;
            assert!(
                (c as f64 / n as f64 - p).abs() < 0.01,
                "action {a}: {c} of {n} vs p {p}"
            );
        }
    }

    #[test]
    fn epsilon_zero_is_greedy_and_one_is_uniform() {
        let mut rng = drl_nn::init::rng(4);
        let q = [0.0f32, 5.0, 1.0, 2.0];
        assert!((0..100).all(|_| epsilon_greedy(&q, 0.0, &mut rng) == 1));
        let mut counts = [0usize; 4];
        for _ in 0..40_000 {
            counts[epsilon_greedy(&q, 1.0, &mut rng)] += 1;
        }
        assert!(
            counts
                .iter()
                .all(|&c| (c as f64 / 40_000.0 - 0.25).abs() < 0.01),
            "{counts:?}"
        );
    }
}
