//! Exploration: ε schedules, ε-greedy and Boltzmann action selection, and
//! the action noise of deterministic continuous policies ([`ActionNoise`]).

use drl_nn::init::{standard_normal, uniform01, Rng};
use rand::Rng as _;

pub use crate::schedule::{ExponentialSchedule, LinearSchedule};

crate::config::config_enum! {
    /// How a value-based agent explores (DQN's `exploration`).
    pub enum Exploration {
        /// ε-greedy, ε decayed linearly.
        EpsilonLinear = "epsilon-linear",
        /// ε-greedy, ε decayed exponentially.
        EpsilonExponential = "epsilon-exponential",
        /// Softmax over Q at a constant temperature.
        Boltzmann = "boltzmann",
    }
}

impl Exploration {
    /// ε at `step` when it goes from `start` to `end` over `duration`
    /// steps: linearly, or exponentially with time constant duration/ln 100
    /// (within 1 % of `end` where the linear one arrives); 0 for Boltzmann.
    pub fn epsilon(self, start: f64, end: f64, duration: f64, step: u64) -> f64 {
        match self {
            Exploration::EpsilonLinear => LinearSchedule {
                start,
                end,
                duration,
            }
            .value(step),
            Exploration::EpsilonExponential => ExponentialSchedule {
                start,
                end,
                decay: duration / 100f64.ln(),
            }
            .value(step),
            Exploration::Boltzmann => 0.0,
        }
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

/// The first index of largest value among those `mask` allows (all
/// without a mask; the first index where it allows none).
pub fn masked_argmax(values: &[f32], mask: Option<&[bool]>) -> usize {
    let Some(mask) = mask else {
        return argmax(values);
    };
    let mut best: Option<usize> = None;
    for (i, (&v, &legal)) in values.iter().zip(mask).enumerate() {
        if legal && best.is_none_or(|b| v > values[b]) {
            best = Some(i);
        }
    }
    best.unwrap_or(0)
}

/// With probability ε a uniformly random one of `n` actions, else
/// `greedy()` (evaluated only then: the greedy action may cost a forward
/// pass). One uniform draw decides; a random action costs a second.
pub fn epsilon_greedy<E>(
    epsilon: f64,
    n: usize,
    rng: &mut Rng,
    greedy: impl FnOnce() -> Result<usize, E>,
) -> Result<usize, E> {
    if uniform01(rng) < epsilon {
        Ok(rng.random_range(0..n))
    } else {
        greedy()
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

crate::config::config_enum! {
    /// The kind of [`ActionNoise`], by SB3's rl-zoo names.
    pub enum NoiseType {
        /// Independent Gaussian draws.
        Normal = "normal",
        /// The Ornstein–Uhlenbeck process.
        OrnsteinUhlenbeck = "ornstein-uhlenbeck",
    }
}

/// Noise added to a deterministic policy's action (DDPG, TD3), per
/// component, as SB3's `NormalActionNoise` and
/// `OrnsteinUhlenbeckActionNoise`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ActionNoise {
    /// Independent draws N(0, σ²) at every step.
    Normal {
        /// σ.
        sigma: f64,
    },
    /// The Ornstein–Uhlenbeck process of Lillicrap et al. (2016),
    /// temporally correlated: xₜ₊₁ = xₜ + θ(μ − xₜ)·dt + σ·√dt·ε with μ = 0,
    /// reset to 0 at every episode start (SB3: θ = 0.15, dt = 0.01).
    OrnsteinUhlenbeck {
        /// σ.
        sigma: f64,
        /// The pull θ back to the mean.
        theta: f64,
        /// The time step dt.
        dt: f64,
        /// The current xₜ, one per component.
        state: Vec<f64>,
    },
}

impl ActionNoise {
    /// Noise of `kind` with σ = `sigma`, for `dim` components.
    pub fn new(kind: NoiseType, sigma: f64, dim: usize) -> ActionNoise {
        match kind {
            NoiseType::Normal => ActionNoise::Normal { sigma },
            NoiseType::OrnsteinUhlenbeck => ActionNoise::OrnsteinUhlenbeck {
                sigma,
                theta: 0.15,
                dt: 1e-2,
                state: vec![0.0; dim],
            },
        }
    }

    /// Adds the next noise sample to `action` in place.
    pub fn add(&mut self, rng: &mut Rng, action: &mut [f32]) {
        match self {
            ActionNoise::Normal { sigma } => {
                for a in action.iter_mut() {
                    *a += (*sigma * standard_normal(rng)) as f32;
                }
            }
            ActionNoise::OrnsteinUhlenbeck {
                sigma,
                theta,
                dt,
                state,
            } => {
                for (a, x) in action.iter_mut().zip(state.iter_mut()) {
                    *x += *theta * (0.0 - *x) * *dt + *sigma * dt.sqrt() * standard_normal(rng);
                    *a += *x as f32;
                }
            }
        }
    }

    /// Starts a new episode (the OU process returns to 0).
    pub fn reset(&mut self) {
        if let ActionNoise::OrnsteinUhlenbeck { state, .. } = self {
            state.fill(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exponential_decay_is_within_one_percent_where_the_linear_one_ends() {
        let (start, end, span) = (1.0, 0.04, 1000.0);
        let exponential = |t| Exploration::EpsilonExponential.epsilon(start, end, span, t);
        let linear = |t| Exploration::EpsilonLinear.epsilon(start, end, span, t);
        assert_eq!(exponential(0), start);
        assert!((exponential(1000) - (end + 0.01 * (start - end))).abs() < 1e-12);
        assert!((linear(1000) - end).abs() < 1e-12);
        // Early on the exponential decay explores less than the linear one.
        assert!(exponential(200) < linear(200));
        assert_eq!(Exploration::Boltzmann.epsilon(start, end, span, 0), 0.0);
    }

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
        let pick = |epsilon, rng: &mut Rng| {
            epsilon_greedy(epsilon, q.len(), rng, || Ok::<_, ()>(argmax(&q))).unwrap()
        };
        assert!((0..100).all(|_| pick(0.0, &mut rng) == 1));
        let mut counts = [0usize; 4];
        for _ in 0..40_000 {
            counts[pick(1.0, &mut rng)] += 1;
        }
        assert!(
            counts
                .iter()
                .all(|&c| (c as f64 / 40_000.0 - 0.25).abs() < 0.01),
            "{counts:?}"
        );
    }

    #[test]
    fn ornstein_uhlenbeck_noise_is_correlated_and_resets() {
        let mut rng = drl_nn::init::rng(5);
        let mut ou = ActionNoise::new(NoiseType::OrnsteinUhlenbeck, 0.5, 1);
        let mut xs = Vec::new();
        for _ in 0..5000 {
            let mut a = [0.0f32];
            ou.add(&mut rng, &mut a);
            xs.push(f64::from(a[0]));
        }
        // Lag-1 autocorrelation of an OU process with θ·dt = 0.0015 is ≈ 1.
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let var: f64 = xs.iter().map(|x| (x - m).powi(2)).sum();
        let cov: f64 = xs.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum();
        assert!(cov / var > 0.9, "{}", cov / var);
        ou.reset();
        assert_eq!(ou, ActionNoise::new(NoiseType::OrnsteinUhlenbeck, 0.5, 1));
    }
}
