//! `PickEach-v0`: a small game whose legal moves change, to show action
//! masks (sb3-contrib's `MaskablePPO` setting).
//!
//! Six cells, each picked at most once. An action picks a cell: a fresh one
//! pays +1, and picking all six ends the episode (terminated) with a
//! return of 6; picking a cell a second time pays −1 and ends it at once.
//! The observation is which cells are picked (six 0/1 flags), and
//! [`Env::action_mask`] says which are still free, so a policy that takes
//! masks cannot lose, while one that does not must learn not to repeat
//! itself. No randomness: `reset`'s seed changes nothing.

use crate::snapshot::{Decoder, Encoder};
use crate::{Action, Env, EnvError, Space, Step};

/// The cells of the game.
pub const CELLS: usize = 6;

/// The game's state (see the module doc).
#[derive(Debug, Clone)]
pub struct PickEach {
    picked: [bool; CELLS],
    free: [bool; CELLS],
    started: bool,
    obs_space: Space,
    action_space: Space,
}

impl Default for PickEach {
    fn default() -> PickEach {
        PickEach {
            picked: [false; CELLS],
            free: [true; CELLS],
            started: false,
            obs_space: Space::bounded(vec![0.0; CELLS], vec![1.0; CELLS]),
            action_space: Space::Discrete { n: CELLS },
        }
    }
}

impl Env for PickEach {
    fn observation_space(&self) -> &Space {
        &self.obs_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, _seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        (self.picked, self.free, self.started) = ([false; CELLS], [true; CELLS], true);
        self.observe(obs)
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        if !self.started {
            return Err(EnvError::StepBeforeReset);
        }
        let cell = match action {
            Action::Discrete(a) if a < CELLS => a,
            other => {
                return Err(EnvError::InvalidConfig(format!(
                    "PickEach-v0 takes a cell 0..{CELLS}, not {other:?}"
                )))
            }
        };
        let step = if self.picked[cell] {
            Step {
                reward: -1.0,
                terminated: true,
                truncated: false,
            }
        } else {
            self.picked[cell] = true;
            self.free[cell] = false;
            Step {
                reward: 1.0,
                terminated: self.picked.iter().all(|&p| p),
                truncated: false,
            }
        };
        self.observe(obs)?;
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        if !self.started {
            return Err(EnvError::StepBeforeReset);
        }
        for (o, &p) in obs.iter_mut().zip(&self.picked) {
            *o = f32::from(u8::from(p));
        }
        Ok(())
    }

    fn render(&self) -> Option<String> {
        Some(
            self.picked
                .iter()
                .map(|&p| if p { 'x' } else { '.' })
                .collect(),
        )
    }

    fn action_mask(&self) -> Option<&[bool]> {
        Some(&self.free)
    }

    /// The picked cells and whether the game was reset (format `PickEach`
    /// version 1).
    fn snapshot(&self) -> Option<Vec<u8>> {
        let mut encoder = Encoder::new("PickEach", 1);
        encoder.bools(&self.picked).bool(self.started);
        Some(encoder.finish())
    }

    fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let mut decoder = Decoder::new(snapshot, "PickEach", 1)?;
        let picked = decoder.bools(Some(CELLS), "picked cells")?;
        let started = decoder.bool("reset flag")?;
        decoder.finish()?;
        for (cell, &p) in picked.iter().enumerate() {
            (self.picked[cell], self.free[cell]) = (p, !p);
        }
        self.started = started;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fresh_cells_pay_one_a_repeat_ends_the_game_and_the_mask_follows() {
        let mut env = PickEach::default();
        let mut obs = [0.0f32; CELLS];
        env.reset(None, &mut obs).unwrap();
        assert_eq!(env.action_mask().unwrap(), &[true; CELLS]);
        let step = env.step(Action::Discrete(2), &mut obs).unwrap();
        assert_eq!((step.reward, step.terminated), (1.0, false));
        assert_eq!(obs[2], 1.0);
        assert!(!env.action_mask().unwrap()[2]);
        let snapshot = env.snapshot().unwrap();
        let repeat = env.step(Action::Discrete(2), &mut obs).unwrap();
        assert_eq!((repeat.reward, repeat.terminated), (-1.0, true));

        // Restored, the game goes on from one pick; the other five win it.
        env.restore(&snapshot).unwrap();
        let mut total = 1.0;
        for cell in [0, 1, 3, 4, 5] {
            let step = env.step(Action::Discrete(cell), &mut obs).unwrap();
            total += step.reward;
            assert_eq!(step.terminated, cell == 5);
        }
        assert_eq!(total, 6.0);
        assert_eq!(env.action_mask().unwrap(), &[false; CELLS]);
    }
}
