//! `FrameStack`: the last `k` observations side by side (Gymnasium's
//! `FrameStackObservation`).
//!
//! The observation becomes `[k, …frame shape]` (flattened row-major),
//! oldest first, newest last. Image frames `[C, H, W]` stack along the
//! channels instead, to `[k·C, H, W]` — the same values in the same order,
//! shaped as a convolution takes them (the Nature-DQN input: four 1×84×84
//! frames as 4×84×84). After a reset the `k − 1` older slots hold copies of
//! the reset observation (`padding_type="reset"`, Gymnasium's default) or
//! zeros ([`FramePadding::Zero`]).

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::{check_obs_len, Space};
use crate::wrappers::{forward_state_and_render, inner_accessors};

/// What fills the older slots after a reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FramePadding {
    /// Copies of the reset observation (Gymnasium's default).
    Reset,
    /// Zeros.
    Zero,
}

/// Stacks the last `stack_size` observations.
#[derive(Debug, Clone)]
pub struct FrameStack<E> {
    env: E,
    stack_size: usize,
    frame_dim: usize,
    padding: FramePadding,
    observation_space: Space,
    /// `[stack_size, frame_dim]`, oldest first.
    frames: Vec<f32>,
    has_frames: bool,
}

impl<E: Env> FrameStack<E> {
    /// Wraps `env`, stacking `stack_size ≥ 1` observations.
    pub fn new(
        env: E,
        stack_size: usize,
        padding: FramePadding,
    ) -> Result<FrameStack<E>, EnvError> {
        if stack_size == 0 {
            return Err(EnvError::InvalidConfig(
                "FrameStack stack_size must be at least 1, got 0".to_string(),
            ));
        }
        let (low, high, shape) = match env.observation_space() {
            Space::Box { low, high, shape } => (low.clone(), high.clone(), shape.clone()),
            other => {
                return Err(EnvError::InvalidConfig(format!(
                    "FrameStack needs a Box observation space, got {}",
                    other.describe()
                )))
            }
        };
        let frame_dim = low.len();
        let shape = match shape.as_slice() {
            [channels, height, width] => vec![stack_size * channels, *height, *width],
            _ => std::iter::once(stack_size).chain(shape).collect(),
        };
        let observation_space = Space::Box {
            low: low.repeat(stack_size),
            high: high.repeat(stack_size),
            shape,
        };
        Ok(FrameStack {
            env,
            stack_size,
            frame_dim,
            padding,
            observation_space,
            frames: vec![0.0; stack_size * frame_dim],
            has_frames: false,
        })
    }

    /// The number of stacked observations.
    pub fn stack_size(&self) -> usize {
        self.stack_size
    }

    /// Shifts the stack one frame older and writes the newest frame from
    /// the last `frame_dim` values of `obs` into it; then copies the stack to `obs`.
    fn push_newest(&mut self, obs: &mut [f32]) {
        let d = self.frame_dim;
        self.frames.copy_within(d.., 0);
        let newest = self.frames.len() - d;
        self.frames[newest..].copy_from_slice(&obs[obs.len() - d..]);
        obs.copy_from_slice(&self.frames);
    }
}

inner_accessors!(FrameStack);

impl<E: Env> Env for FrameStack<E> {
    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        let d = self.frame_dim;
        let newest = obs.len() - d;
        self.env.reset(seed, &mut obs[newest..])?;
        let (older, newest_frame) = self.frames.split_at_mut(newest);
        newest_frame.copy_from_slice(&obs[newest..]);
        for frame in older.chunks_exact_mut(d) {
            match self.padding {
                FramePadding::Reset => frame.copy_from_slice(newest_frame),
                FramePadding::Zero => frame.fill(0.0),
            }
        }
        obs.copy_from_slice(&self.frames);
        self.has_frames = true;
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        let newest = obs.len() - self.frame_dim;
        let step = self.env.step(action, &mut obs[newest..])?;
        self.push_newest(obs);
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        check_obs_len(&self.observation_space, obs)?;
        if !self.has_frames {
            return Err(EnvError::StepBeforeReset);
        }
        obs.copy_from_slice(&self.frames);
        Ok(())
    }

    forward_state_and_render!();

    /// The stack size, frame length and padding (checked on restore), the
    /// stacked frames and whether there are any yet, then the inner env's
    /// snapshot (format `FrameStack` version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let inner = self.env.snapshot()?;
        let mut encoder = Encoder::new("FrameStack", 1);
        encoder
            .usize(self.stack_size)
            .usize(self.frame_dim)
            .bool(self.padding == FramePadding::Zero)
            .f32s(&self.frames)
            .bool(self.has_frames);
        Some(encoder.finish_with(&inner))
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "FrameStack", 1)?;
        let stack_size = decoder.usize("stack size")?;
        check_same(&decoder, "stack_size", stack_size, self.stack_size)?;
        let frame_dim = decoder.usize("frame length")?;
        check_same(&decoder, "frame length", frame_dim, self.frame_dim)?;
        let padding = if decoder.bool("padding")? {
            FramePadding::Zero
        } else {
            FramePadding::Reset
        };
        check_same(&decoder, "padding", padding, self.padding)?;
        let frames = decoder.f32s(Some(self.frames.len()), "frames")?;
        let has_frames = decoder.bool("frames flag")?;
        self.env.restore(decoder.rest())?;
        self.frames = frames;
        self.has_frames = has_frames;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::MountainCar;

    #[test]
    fn stacks_oldest_first_with_reset_padding() {
        let mut env = FrameStack::new(MountainCar::new(), 3, FramePadding::Reset).unwrap();
        assert_eq!(env.obs_dim(), 6);
        let mut obs = [0.0f32; 6];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(obs[0..2], obs[4..6]);
        assert_eq!(obs[2..4], obs[4..6]);
        let reset_frame = [obs[4], obs[5]];
        env.step(Action::Discrete(2), &mut obs).unwrap();
        let first = [obs[4], obs[5]];
        env.step(Action::Discrete(2), &mut obs).unwrap();
        assert_eq!(obs[0..2], reset_frame);
        assert_eq!(obs[2..4], first);
        assert_ne!(obs[4..6], first);
    }

    #[test]
    fn zero_padding_fills_older_slots_with_zeros() {
        let mut env = FrameStack::new(MountainCar::new(), 2, FramePadding::Zero).unwrap();
        let mut obs = [1.0f32; 4];
        env.reset(Some(0), &mut obs).unwrap();
        assert_eq!(obs[0..2], [0.0, 0.0]);
        assert_ne!(obs[2], 0.0);
    }

    #[test]
    fn image_frames_stack_along_the_channels() {
        use crate::minatar::{Game, MinAtar};
        let mut env = FrameStack::new(
            MinAtar::with_defaults(Game::Breakout),
            4,
            FramePadding::Reset,
        )
        .unwrap();
        match env.observation_space() {
            Space::Box { shape, .. } => assert_eq!(shape, &[16, 10, 10]),
            other => panic!("{other:?}"),
        }
        let mut obs = vec![0.0f32; 1600];
        env.reset(Some(0), &mut obs).unwrap();
        let reset_frame = obs[1200..].to_vec();
        env.step(Action::Discrete(1), &mut obs).unwrap();
        // Channels 0–3 hold the oldest frame, 12–15 the newest.
        assert_eq!(obs[..400], reset_frame[..]);
        assert_eq!(obs[800..1200], reset_frame[..]);
        assert_ne!(obs[1200..], reset_frame[..]);
    }

    #[test]
    fn flat_frames_stack_as_rows() {
        let env = FrameStack::new(MountainCar::new(), 3, FramePadding::Reset).unwrap();
        match env.observation_space() {
            Space::Box { shape, .. } => assert_eq!(shape, &[3, 2]),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn empty_stack_is_rejected() {
        assert!(matches!(
            FrameStack::new(MountainCar::new(), 0, FramePadding::Reset),
            Err(EnvError::InvalidConfig(_))
        ));
    }
}
