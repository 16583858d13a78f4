//! `NormalizeObservation` and `NormalizeReward`, as Gymnasium's
//! (`gymnasium/wrappers/stateful_observation.py`, `stateful_reward.py`).
//!
//! * `NormalizeObservation`: after every reset and step, the observation
//!   `o` updates float32 running statistics and is replaced by
//!   `(o − mean) / sqrt(var + ε)`, in float32, `ε = 1e-8`. The observation
//!   space becomes unbounded. Gymnasium does not clip; [`with_clip`]
//!   (NormalizeObservation::with_clip) adds the clip CleanRL and SB3 apply
//!   after it.
//! * `NormalizeReward`: keeps `G ← G·γ·(1 − terminated) + r` (never reset,
//!   not even by `reset`, as in Gymnasium), updates float64 running
//!   statistics of `G`, and returns `r / sqrt(var + ε)` (not centred),
//!   `γ = 0.99`, `ε = 1e-8` by default; no clip unless asked for.
//!
//! Both update their statistics only while `update_running_mean` is on.

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::Space;
use crate::wrappers::{
    forward_observations, forward_state_and_render, inner_accessors, RunningMeanStd,
};

/// Normalises observations by their running mean and variance.
#[derive(Debug, Clone)]
pub struct NormalizeObservation<E> {
    env: E,
    observation_space: Space,
    stats: RunningMeanStd<f32>,
    epsilon: f32,
    clip: Option<f32>,
    update_running_mean: bool,
}

impl<E: Env> NormalizeObservation<E> {
    /// Wraps `env` with `ε = 1e-8` and no clip.
    pub fn new(env: E) -> NormalizeObservation<E> {
        let shape = match env.observation_space() {
            Space::Box { shape, .. } => shape.clone(),
            other => vec![other.flat_dim()],
        };
        let dim = env.obs_dim();
        NormalizeObservation {
            env,
            observation_space: Space::Box {
                low: vec![f32::NEG_INFINITY; dim],
                high: vec![f32::INFINITY; dim],
                shape,
            },
            stats: RunningMeanStd::new(dim),
            epsilon: 1e-8,
            clip: None,
            update_running_mean: true,
        }
    }

    /// Also clips each normalised component to `[-clip, clip]` (not part of
    /// Gymnasium's wrapper).
    pub fn with_clip(mut self, clip: f32) -> NormalizeObservation<E> {
        self.clip = Some(clip);
        self
    }

    /// Freezes (`false`) or resumes (`true`) the statistics.
    pub fn set_update_running_mean(&mut self, update: bool) {
        self.update_running_mean = update;
    }

    /// The running statistics.
    pub fn stats(&self) -> &RunningMeanStd<f32> {
        &self.stats
    }

    fn normalize(&self, obs: &mut [f32]) {
        let epsilon = self.epsilon;
        for ((o, mean), var) in obs.iter_mut().zip(self.stats.mean()).zip(self.stats.var()) {
            let mut normalized = (*o - mean) / (var + epsilon).sqrt();
            if let Some(clip) = self.clip {
                normalized = normalized.clamp(-clip, clip);
            }
            *o = normalized;
        }
    }

    fn update_and_normalize(&mut self, obs: &mut [f32]) {
        if self.update_running_mean {
            self.stats.update(obs);
        }
        self.normalize(obs);
    }
}

inner_accessors!(NormalizeObservation);

impl<E: Env> Env for NormalizeObservation<E> {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.env.reset(seed, obs)?;
        self.update_and_normalize(obs);
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let step = self.env.step(action, obs)?;
        self.update_and_normalize(obs);
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        self.env.observe(obs)?;
        self.normalize(obs);
        Ok(())
    }

    forward_state_and_render!();

    /// The running statistics, whether they update, the clip (checked on
    /// restore), then the inner env's snapshot (format
    /// `NormalizeObservation` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let inner = self.env.snapshot()?;
        let mut encoder = Encoder::new("NormalizeObservation", 1);
        encoder
            .f32s(self.stats.mean())
            .f32s(self.stats.var())
            .f64(self.stats.count())
            .bool(self.update_running_mean);
        match self.clip {
            Some(clip) => encoder.bool(true).f32(clip),
            None => encoder.bool(false),
        };
        Some(encoder.finish_with(&inner))
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "NormalizeObservation", 1)?;
        let dim = self.stats.mean().len();
        let mean = decoder.f32s(Some(dim), "running mean")?;
        let var = decoder.f32s(Some(dim), "running variance")?;
        let count = decoder.f64("running count")?;
        let update_running_mean = decoder.bool("update flag")?;
        let clip = if decoder.bool("clip flag")? {
            Some(decoder.f32("clip")?)
        } else {
            None
        };
        check_same(&decoder, "clip", clip, self.clip)?;
        self.env.restore(decoder.rest())?;
        self.stats = RunningMeanStd::from_parts(mean, var, count);
        self.update_running_mean = update_running_mean;
        Ok(())
    }
}

/// Scales rewards by the running standard deviation of the discounted return.
#[derive(Debug, Clone)]
pub struct NormalizeReward<E> {
    env: E,
    stats: RunningMeanStd<f64>,
    discounted_return: f64,
    gamma: f64,
    epsilon: f64,
    clip: Option<f64>,
    update_running_mean: bool,
}

impl<E: Env> NormalizeReward<E> {
    /// Wraps `env` with discount `gamma` (Gymnasium's default is 0.99),
    /// `ε = 1e-8`, no clip. `gamma` outside `[0, 1]` is an error.
    pub fn new(env: E, gamma: f64) -> Result<NormalizeReward<E>, EnvError> {
        if !(0.0..=1.0).contains(&gamma) {
            return Err(EnvError::InvalidConfig(format!(
                "NormalizeReward gamma must be in [0, 1], got {gamma}"
            )));
        }
        Ok(NormalizeReward {
            env,
            stats: RunningMeanStd::new(1),
            discounted_return: 0.0,
            gamma,
            epsilon: 1e-8,
            clip: None,
            update_running_mean: true,
        })
    }

    /// Also clips each scaled reward to `[-clip, clip]` (CleanRL's
    /// `TransformReward(clip(r, -10, 10))`; not part of Gymnasium's wrapper).
    pub fn with_clip(mut self, clip: f64) -> NormalizeReward<E> {
        self.clip = Some(clip);
        self
    }

    /// Freezes (`false`) or resumes (`true`) the statistics.
    pub fn set_update_running_mean(&mut self, update: bool) {
        self.update_running_mean = update;
    }

    /// The running statistics of the discounted return.
    pub fn stats(&self) -> &RunningMeanStd<f64> {
        &self.stats
    }
}

inner_accessors!(NormalizeReward);

impl<E: Env> Env for NormalizeReward<E> {
    forward_observations!();

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        let mut step = self.env.step(action, obs)?;
        let not_terminated = if step.terminated { 0.0 } else { 1.0 };
        self.discounted_return = self.discounted_return * self.gamma * not_terminated + step.reward;
        if self.update_running_mean {
            self.stats.update(&[self.discounted_return]);
        }
        let mut reward = step.reward / (self.stats.var()[0] + self.epsilon).sqrt();
        if let Some(clip) = self.clip {
            reward = reward.clamp(-clip, clip);
        }
        step.reward = reward;
        Ok(step)
    }

    forward_state_and_render!();

    /// The running statistics, the discounted return, whether the
    /// statistics update, γ and the clip (both checked on restore), then
    /// the inner env's snapshot (format `NormalizeReward` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let inner = self.env.snapshot()?;
        let mut encoder = Encoder::new("NormalizeReward", 1);
        encoder
            .f64(self.stats.mean()[0])
            .f64(self.stats.var()[0])
            .f64(self.stats.count())
            .f64(self.discounted_return)
            .bool(self.update_running_mean)
            .f64(self.gamma);
        match self.clip {
            Some(clip) => encoder.bool(true).f64(clip),
            None => encoder.bool(false),
        };
        Some(encoder.finish_with(&inner))
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "NormalizeReward", 1)?;
        let mean = decoder.f64("running mean")?;
        let var = decoder.f64("running variance")?;
        let count = decoder.f64("running count")?;
        let discounted_return = decoder.f64("discounted return")?;
        let update_running_mean = decoder.bool("update flag")?;
        let gamma = decoder.f64("gamma")?;
        check_same(&decoder, "gamma", gamma, self.gamma)?;
        let clip = if decoder.bool("clip flag")? {
            Some(decoder.f64("clip")?)
        } else {
            None
        };
        check_same(&decoder, "clip", clip, self.clip)?;
        self.env.restore(decoder.rest())?;
        self.stats = RunningMeanStd::from_parts(vec![mean], vec![var], count);
        self.discounted_return = discounted_return;
        self.update_running_mean = update_running_mean;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::{CartPole, Pendulum};

    #[test]
    fn normalized_observations_have_about_zero_mean_and_unit_variance() {
        let mut env = NormalizeObservation::new(Pendulum::new());
        let mut obs = [0.0f32; 3];
        env.reset(Some(0), &mut obs).unwrap();
        let mut samples = Vec::new();
        for i in 0..5000 {
            let torque = [((i % 7) as f32 - 3.0) * 0.6];
            env.step(Action::Continuous(&torque), &mut obs).unwrap();
            if i >= 1000 {
                samples.push(obs[2]);
            }
        }
        let n = samples.len() as f32;
        let mean = samples.iter().sum::<f32>() / n;
        let var = samples.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / n;
        assert!(mean.abs() < 0.3, "mean {mean}");
        assert!((var - 1.0).abs() < 0.3, "var {var}");
    }

    #[test]
    fn first_observation_is_scaled_by_the_prior_statistics() {
        // One update from (mean 0, var 1, count 1e-4) with sample x gives
        // mean x·1/(1+1e-4) and var (1e-4 + x²·1e-4/(1+1e-4))/(1+1e-4).
        let mut env = NormalizeObservation::new(CartPole::new());
        let mut raw = [0.0f32; 4];
        CartPole::new().reset(Some(3), &mut raw).unwrap();
        let mut obs = [0.0f32; 4];
        env.reset(Some(3), &mut obs).unwrap();
        let total = (1.0f64 + 1e-4) as f32;
        let x = raw[0];
        let mean = x * 1.0 / total;
        let var = (1e-4f32 + 0.0 + x * x * 1e-4f32 / total) / total;
        assert_eq!(obs[0], (x - mean) / (var + 1e-8).sqrt());
    }

    #[test]
    fn clip_bounds_normalized_observations() {
        let mut env = NormalizeObservation::new(Pendulum::new()).with_clip(0.5);
        let mut obs = [0.0f32; 3];
        env.reset(Some(1), &mut obs).unwrap();
        for _ in 0..50 {
            env.step(Action::Continuous(&[2.0]), &mut obs).unwrap();
            assert!(obs.iter().all(|o| o.abs() <= 0.5));
        }
    }

    #[test]
    fn rewards_are_divided_by_the_return_std() {
        let mut env = NormalizeReward::new(CartPole::new(), 0.99).unwrap();
        let mut obs = [0.0f32; 4];
        env.reset(Some(0), &mut obs).unwrap();
        let step = env.step(Action::Discrete(0), &mut obs).unwrap();
        // G = 1; var = (1e-4 + 1·1e-4/(1+1e-4)) / (1+1e-4).
        let total = 1.0 + 1e-4;
        let var = (1e-4 + 0.0 + 1e-4 / total) / total;
        assert_eq!(step.reward, 1.0 / (var + 1e-8f64).sqrt());
    }

    #[test]
    fn reward_gamma_outside_unit_interval_is_rejected() {
        assert!(matches!(
            NormalizeReward::new(CartPole::new(), 1.5),
            Err(EnvError::InvalidConfig(_))
        ));
    }

    #[test]
    fn frozen_statistics_stay_put() {
        let mut env = NormalizeReward::new(CartPole::new(), 0.99).unwrap();
        env.set_update_running_mean(false);
        let mut obs = [0.0f32; 4];
        env.reset(Some(0), &mut obs).unwrap();
        let step = env.step(Action::Discrete(0), &mut obs).unwrap();
        assert_eq!(env.stats().count(), 1e-4);
        assert_eq!(step.reward, 1.0 / (1.0f64 + 1e-8).sqrt());
    }
}
