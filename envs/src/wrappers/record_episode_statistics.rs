//! `RecordEpisodeStatistics`: return, length and wall time of each episode
//! (Gymnasium's `gymnasium.wrappers.RecordEpisodeStatistics`).
//!
//! On the step that ends an episode (`terminated || truncated`) the finished
//! episode's record is available from [`RecordEpisodeStatistics::finished`]
//! (Gymnasium's `info["episode"]`), and is appended to the last
//! `buffer_length` (default 100) returns, lengths and times.

use std::collections::VecDeque;
use std::time::Instant;

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::space::Space;
use crate::wrappers::{forward_state_and_render, inner_accessors};

/// One finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeRecord {
    /// The sum of its rewards (`r`).
    pub episode_return: f64,
    /// Its number of steps (`l`).
    pub length: usize,
    /// Seconds from its reset to its last step (`t`).
    pub wall_time_s: f64,
}

/// Tracks the return and length of the running episode.
#[derive(Debug, Clone)]
pub struct RecordEpisodeStatistics<E> {
    env: E,
    episode_return: f64,
    episode_length: usize,
    episode_start: Instant,
    episode_count: usize,
    finished: Option<EpisodeRecord>,
    buffer_length: usize,
    history: VecDeque<EpisodeRecord>,
}

impl<E: Env> RecordEpisodeStatistics<E> {
    /// Wraps `env`, keeping the last 100 episodes.
    pub fn new(env: E) -> RecordEpisodeStatistics<E> {
        RecordEpisodeStatistics::with_buffer_length(env, 100)
    }

    /// Wraps `env`, keeping the last `buffer_length` episodes.
    pub fn with_buffer_length(env: E, buffer_length: usize) -> RecordEpisodeStatistics<E> {
        RecordEpisodeStatistics {
            env,
            episode_return: 0.0,
            episode_length: 0,
            episode_start: Instant::now(),
            episode_count: 0,
            finished: None,
            buffer_length,
            history: VecDeque::with_capacity(buffer_length),
        }
    }

    /// The episode that the last step finished, if it finished one.
    pub fn finished(&self) -> Option<EpisodeRecord> {
        self.finished
    }

    /// The last `buffer_length` finished episodes, oldest first.
    pub fn history(&self) -> &VecDeque<EpisodeRecord> {
        &self.history
    }

    /// The number of episodes finished so far.
    pub fn episode_count(&self) -> usize {
        self.episode_count
    }

    /// The return of the running episode so far.
    pub fn running_return(&self) -> f64 {
        self.episode_return
    }
}

inner_accessors!(RecordEpisodeStatistics);

impl<E: Env> Env for RecordEpisodeStatistics<E> {
    fn observation_space(&self) -> &Space {
        self.env.observation_space()
    }

    fn action_space(&self) -> &Space {
        self.env.action_space()
    }

    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), EnvError> {
        self.env.reset(seed, obs)?;
        self.episode_start = Instant::now();
        self.episode_return = 0.0;
        self.episode_length = 0;
        self.finished = None;
        Ok(())
    }

    fn step(&mut self, action: Action<'_>, obs: &mut [f32]) -> Result<Step, EnvError> {
        self.finished = None;
        let step = self.env.step(action, obs)?;
        self.episode_return += step.reward;
        self.episode_length += 1;
        if step.done() {
            let record = EpisodeRecord {
                episode_return: self.episode_return,
                length: self.episode_length,
                wall_time_s: self.episode_start.elapsed().as_secs_f64(),
            };
            self.finished = Some(record);
            if self.buffer_length > 0 {
                if self.history.len() == self.buffer_length {
                    self.history.pop_front();
                }
                self.history.push_back(record);
            }
            self.episode_count += 1;
            self.episode_start = Instant::now();
        }
        Ok(step)
    }

    fn observe(&self, obs: &mut [f32]) -> Result<(), EnvError> {
        self.env.observe(obs)
    }

    forward_state_and_render!();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classic::CartPole;
    use crate::wrappers::TimeLimit;

    #[test]
    fn records_return_and_length_of_each_finished_episode() {
        let mut env =
            RecordEpisodeStatistics::with_buffer_length(TimeLimit::new(CartPole::new(), 5), 2);
        let mut obs = [0.0f32; 4];
        for episode in 0..3 {
            env.reset(Some(episode), &mut obs).unwrap();
            let mut steps = 0;
            loop {
                steps += 1;
                let step = env.step(Action::Discrete(steps % 2), &mut obs).unwrap();
                if step.done() {
                    break;
                }
                assert_eq!(env.finished(), None);
            }
            let record = env.finished().unwrap();
            assert_eq!(record.length, steps);
            assert_eq!(record.episode_return, steps as f64);
        }
        assert_eq!(env.episode_count(), 3);
        assert_eq!(env.history().len(), 2);
    }
}
