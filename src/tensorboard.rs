//! A run's TensorBoard log: scalars in TensorBoard's event-file format
//! (written by the `syntaxdot-summary` crate: length-prefixed protobuf
//! records, each with its masked CRC-32C) under the tag names SB3 uses, so
//! a drl run sits beside SB3 and rl-zoo runs in one TensorBoard:
//!
//! | tag | value | when |
//! |---|---|---|
//! | `rollout/ep_rew_mean` | mean return of the last 100 episodes | each episode |
//! | `rollout/ep_len_mean` | mean length of the last 100 episodes | each episode |
//! | `train/<metric>` | each metric of `losses.csv` (`train/loss`, `train/epsilon`, …) | each update report |
//! | `time/fps` | env steps per second since this session started | each update report |
//! | `eval/mean_reward`, `eval/mean_ep_length` | each evaluation of `eval.csv` | each evaluation |
//!
//! Each event is flushed as it is written (the crate's choice), so a
//! crashed run's log is whole up to its last event. The files live in the
//! run's `tensorboard/` directory
//! (`tensorboard --logdir runs/` shows every run); a resumed run adds a new
//! file there, which TensorBoard reads as a continuation.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::Instant;
use syntaxdot_summary::SummaryWriter;

/// The run-directory subdirectory of the event files.
pub const DIR: &str = "tensorboard";

/// Episodes in SB3's `ep_info_buffer` (`stats_window_size`).
pub const WINDOW: usize = 100;

/// Writes one training session's scalars.
pub struct TensorBoard {
    writer: SummaryWriter<BufWriter<File>>,
    dir: PathBuf,
    returns: VecDeque<f64>,
    lengths: VecDeque<f64>,
    started: Instant,
    start_step: u64,
}

impl TensorBoard {
    /// A new event file in `run_dir/tensorboard/`, for a session starting
    /// at `start_step`; `recent` holds the (return, length) of the episodes
    /// before it (a resumed run's), so the windows continue.
    pub fn create(
        run_dir: &Path,
        start_step: u64,
        recent: &[(f64, u64)],
    ) -> io::Result<TensorBoard> {
        let dir = run_dir.join(DIR);
        let writer = SummaryWriter::from_prefix(dir.join("drl"))?;
        let tail = &recent[recent.len().saturating_sub(WINDOW)..];
        Ok(TensorBoard {
            writer,
            dir,
            returns: tail.iter().map(|r| r.0).collect(),
            lengths: tail.iter().map(|r| r.1 as f64).collect(),
            started: Instant::now(),
            start_step,
        })
    }

    /// Where the event files are.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// An episode ended at `global_step`.
    pub fn episode(
        &mut self,
        global_step: u64,
        episode_return: f64,
        length: u64,
    ) -> io::Result<()> {
        if self.returns.len() == WINDOW {
            self.returns.pop_front();
            self.lengths.pop_front();
        }
        self.returns.push_back(episode_return);
        self.lengths.push_back(length as f64);
        let mean = |v: &VecDeque<f64>| v.iter().sum::<f64>() / v.len() as f64;
        let step = global_step as i64;
        self.writer
            .write_scalar("rollout/ep_rew_mean", step, mean(&self.returns) as f32)?;
        self.writer
            .write_scalar("rollout/ep_len_mean", step, mean(&self.lengths) as f32)
    }

    /// An update's metrics at `global_step` under SB3's tags
    /// ([`tag_of`]), and the session's speed.
    pub fn update(&mut self, global_step: u64, metrics: &[(&str, f64)]) -> io::Result<()> {
        let step = global_step as i64;
        for (name, value) in metrics {
            let (tag, sign) = tag_of(name);
            self.writer.write_scalar(tag, step, (sign * value) as f32)?;
        }
        let seconds = self.started.elapsed().as_secs_f64();
        if seconds > 0.0 {
            let fps = global_step.saturating_sub(self.start_step) as f64 / seconds;
            self.writer.write_scalar("time/fps", step, fps as f32)?;
        }
        Ok(())
    }

    /// An evaluation at `global_step`.
    pub fn evaluation(
        &mut self,
        global_step: u64,
        mean_return: f64,
        mean_length: f64,
    ) -> io::Result<()> {
        let step = global_step as i64;
        self.writer
            .write_scalar("eval/mean_reward", step, mean_return as f32)?;
        self.writer
            .write_scalar("eval/mean_ep_length", step, mean_length as f32)
    }
}

/// The TensorBoard tag of an update metric (a `losses.csv` column) and the
/// sign it is written with: SB3's tag where SB3 logs the same quantity
/// (PPO and A2C's `train/policy_gradient_loss`, `train/entropy_loss` as
/// −entropy, `train/clip_fraction`; DQN's `train/loss` and
/// `rollout/exploration_rate`; SAC, TD3 and DDPG's `train/critic_loss`,
/// `train/ent_coef`, `train/ent_coef_loss`), `train/<name>` for the rest.
pub fn tag_of(name: &str) -> (String, f64) {
    let sb3 = match name {
        "policy_loss" => "train/policy_gradient_loss",
        "entropy" => return ("train/entropy_loss".to_string(), -1.0),
        "clipfrac" => "train/clip_fraction",
        "td_loss" => "train/loss",
        "epsilon" => "rollout/exploration_rate",
        "qf_loss" => "train/critic_loss",
        "alpha" => "train/ent_coef",
        "alpha_loss" => "train/ent_coef_loss",
        other => return (format!("train/{other}"), 1.0),
    };
    (sb3.to_string(), 1.0)
}
