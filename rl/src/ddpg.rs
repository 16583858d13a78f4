//! DDPG (Lillicrap, Hunt, Pritzel, Heess, Erez, Tassa, Silver & Wierstra
//! 2016, "Continuous control with deep reinforcement learning"): deep
//! deterministic policy gradient, as CleanRL's `ddpg_continuous_action.py`
//! and SB3's `DDPG`.
//!
//! A deterministic actor μ_φ(s) ∈ [−1, 1]ᴰ, one critic Q_θ and target
//! copies φ′, θ′. Each gradient step on a replayed minibatch:
//!
//! 1. Target: y = r + γ(1 − terminated)·Q_θ′(s′, μ_φ′(s′)) (bootstrapped on
//!    truncation).
//! 2. Critic loss L(θ) = mean (Q_θ(s, a) − y)², one Adam step.
//! 3. Every `policy_frequency` critic steps (1: every step, as the paper
//!    and SB3; CleanRL uses 2), the deterministic policy gradient
//!    (Silver et al. 2014): an Adam step on J(φ) = −mean Q_θ(s, μ_φ(s)),
//!    then soft target updates θ′ ← τθ + (1 − τ)θ′, φ′ ← τφ + (1 − τ)φ′
//!    (τ 0.005).
//!
//! Exploration adds Gaussian noise (σ = `exploration_noise`) or the paper's
//! Ornstein–Uhlenbeck process (`noise_type = "ornstein-uhlenbeck"`) to
//! μ_φ(s), clipped to [−1, 1].
//!
//! This is TD3's update ([`crate::td3`]) with one critic, no target policy
//! smoothing and no delay, which is how SB3 builds DDPG; the code lives
//! there once. The names are CleanRL's; the defaults are SB3's DDPG (lr
//! 1e-3, γ 0.99, 1M buffer, 100 warm-up steps, batch 256, τ 0.005, one
//! gradient step per env step) with CleanRL's Gaussian exploration noise 0.1
//! (SB3 adds none unless asked, and a deterministic policy without noise
//! does not explore) and CleanRL's 256-256 networks; the paper's (and the
//! chapter's) 400-300 are `--set net_arch=[400,300]`. On the envs
//! rl-baselines3-zoo tunes (Pendulum-v1: γ 0.98, 200k buffer, 10k warm-up
//! steps) a run starts from its settings ([`crate::presets`]).

use crate::config::{config_struct, to_table};
use crate::error::Result;
use crate::exploration::NoiseType;
use crate::offpolicy::OffPolicySettings;
use crate::td3::{DeterministicSettings, Td3};
use crate::trainer::EnvSource;

config_struct! {
    /// Hyperparameters of DDPG (CleanRL's names; SB3's defaults, CleanRL's noise).
    pub struct DdpgConfig {
        /// Adam's step size for the actor and the critic (CleanRL: 3e-4).
        learning_rate: f64 = 1e-3 => positive,
        /// σ of the exploration noise, in [−1, 1] action units.
        exploration_noise: f64 = 0.1 => non_negative,
        /// The exploration noise: "normal" or "ornstein-uhlenbeck" (SB3's rl-zoo names).
        noise_type: NoiseType = NoiseType::Normal,
        /// Critic steps per actor and target update (CleanRL: 2).
        policy_frequency: u64 = 1 => positive,
        /// Hidden widths of the actor and of the critic (ReLU; the paper: [400, 300]).
        net_arch: Vec<usize> = vec![256, 256] => positive,
    }
    flatten replay: OffPolicySettings = OffPolicySettings::default();
}

/// DDPG: the TD3 learner with one critic, no smoothing, no delay. Its
/// agent is a [`Td3`] (the same type) built by [`Ddpg::new`].
pub struct Ddpg;

// The algorithm's name is a namespace for its one constructor, like every
// other algorithm's; the agent it builds is a shared type.
#[allow(clippy::new_ret_no_self)]
impl Ddpg {
    /// A DDPG agent on `env` (a bounded box action space).
    pub fn new(config: DdpgConfig, env: EnvSource, seed: u64) -> Result<Td3> {
        crate::config::AlgoConfig::validate(&config)?;
        Td3::with_settings(
            DeterministicSettings {
                algo: "ddpg",
                config: to_table(&config)?,
                loop_settings: config.replay.clone(),
                learning_rate: config.learning_rate,
                tau: config.replay.tau,
                n_critics: 1,
                policy_noise: 0.0,
                noise_clip: 0.0,
                exploration_noise: config.exploration_noise,
                noise_type: config.noise_type,
                policy_frequency: config.policy_frequency,
                net_arch: config.net_arch.clone(),
            },
            env,
            seed,
        )
    }
}
