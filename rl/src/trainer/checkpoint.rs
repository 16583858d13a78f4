//! A trainer's checkpoint: the learner's parts and the counters in the
//! checkpoint file, the run state and the replay buffer beside it
//! ([`crate::run_state`]), and restoring all of them.

use super::Trainer;
use crate::agent;
use crate::error::{Result, RlError};
use crate::learner::Learner;
use crate::report::MetricWindow;
use crate::run_state;
use drl_envs::snapshot::{Decoder, Encoder};
use std::path::Path;

/// The kinds of the run-state and replay files.
const STATE_KIND: &str = "drl-run-state";
const REPLAY_KIND: &str = "drl-replay";

impl<L: Learner> Trainer<L> {
    /// The run state: whether the envs run, their snapshot, the current
    /// observations, the reporting position, and the learner's own.
    fn run_state(&self) -> Vec<u8> {
        let mut out = Encoder::new(STATE_KIND, 1);
        out.bool(self.started).u64(self.window.last_report);
        match self.envs.snapshot().filter(|_| self.started) {
            Some(envs) => out.bool(true).bytes(&envs),
            None => out.bool(false),
        };
        out.f32s(&self.obs);
        self.learner.save_state(&mut out);
        self.window.encode_sums(&mut out);
        out.finish()
    }

    /// Restores what [`Trainer::run_state`] wrote.
    fn restore_run_state(&mut self, bytes: &[u8]) -> Result<()> {
        let mut input = Decoder::new(bytes, STATE_KIND, 1)?;
        let started = input.bool("started")?;
        let last_report = input.u64("last report")?;
        let envs_saved = input.bool("env snapshot")?;
        if envs_saved {
            self.envs.restore(input.bytes("env snapshot")?)?;
        }
        let obs = input.f32s(Some(self.obs.len()), "observations")?;
        self.learner.load_state(&mut input)?;
        // Run states written before the sums were kept end here.
        if !input.at_end() {
            self.window.decode_sums(&mut input)?;
        }
        input.finish()?;
        self.window.last_report = last_report;
        if envs_saved {
            (self.started, self.obs) = (true, obs);
        } else if started {
            // Fresh episodes on a stream of their own, not the run's first.
            self.reset_seed = self.seed.wrapping_add(self.global_step);
            self.resume_note = Some(
                "these envs cannot be snapshot (Box2D): they start fresh episodes".to_string(),
            );
        }
        Ok(())
    }

    /// Writes the networks, optimizers, counters and normalisation
    /// statistics, and beside them the run state and the replay buffer
    /// ([`crate::run_state`]).
    /// The learner's parts, counters and normalisation statistics alone.
    pub(super) fn save_weights(&self, path: &Path) -> Result<()> {
        self.check_finite()?;
        self.learner.save(path, &self.header())
    }

    /// The checkpoint header's entries: counters and normalisation.
    fn header(&self) -> Vec<(&'static str, String)> {
        let mut metadata = agent::counter_metadata(self.global_step, self.episodes).to_vec();
        if let Some(norm) = &self.normalizer {
            metadata.push((
                agent::NORMALIZER_KEY,
                agent::encode_floats(&run_state::encode_normalizer(&norm.state())),
            ));
        }
        metadata
    }

    /// A diverged network is never written over a good checkpoint.
    fn check_finite(&self) -> Result<()> {
        for part in self.learner.parts() {
            let finite = |p: &drl_nn::Param<f32>| p.value().data().iter().all(|v| v.is_finite());
            if !part.store.iter().all(finite) {
                return Err(RlError::NonFinite {
                    what: "parameters",
                    step: self.global_step,
                });
            }
        }
        Ok(())
    }

    pub(super) fn save_checkpoint(&self, path: &Path) -> Result<()> {
        self.check_finite()?;
        let mut metadata = self.header();
        let replay = self
            .learner
            .replay()
            .filter(|r| r.encoded_size() <= run_state::REPLAY_SAVE_LIMIT)
            .map(|r| {
                let mut out = Encoder::new(REPLAY_KIND, 1);
                r.encode(&mut out);
                out.finish()
            });
        let files = run_state::write(path, &self.run_state(), replay.as_deref())?;
        metadata.extend(files.iter().cloned());
        self.learner.save(path, &metadata)?;
        run_state::remove_stale(path, &files);
        Ok(())
    }

    /// Restores what [`Agent::save`](crate::Agent::save) wrote: the run continues as if it had
    /// not stopped when the run state is there and the envs can be
    /// snapshot; otherwise (see [`Agent::resume_note`](crate::Agent::resume_note)) the envs start
    /// fresh episodes, or the replay buffer refills.
    pub(super) fn load_checkpoint(&mut self, path: &Path) -> Result<()> {
        let metadata = drl_nn::checkpoint::read_metadata(path)?;
        let (global_step, episodes) = agent::read_counters(&metadata, path)?;
        let norm_state = match &self.normalizer {
            Some(norm) => {
                let floats = agent::decode_floats(&metadata, agent::NORMALIZER_KEY, path)?;
                Some(
                    run_state::decode_normalizer(&floats, norm.obs_dim(), norm.num_envs())
                        .ok_or_else(|| RlError::Config {
                            key: agent::NORMALIZER_KEY.into(),
                            message: format!(
                                "the normalisation statistics in {} do not fit these envs",
                                path.display()
                            ),
                        })?,
                )
            }
            None => None,
        };
        if let (Some(norm), Some(state)) = (&self.normalizer, &norm_state) {
            // Checked before anything changes.
            norm.clone().set_state(state)?;
        }
        let run_state::Sidecars { state, replay } = run_state::read(path, &metadata)?;
        // The files' checksums, kinds and versions, before anything changes.
        if let Some(bytes) = &state {
            Decoder::new(bytes, STATE_KIND, 1)?;
        }
        if let Some(bytes) = &replay {
            Decoder::new(bytes, REPLAY_KIND, 1)?;
        }
        self.learner.load(path)?;
        if let (Some(norm), Some(state)) = (&mut self.normalizer, norm_state) {
            norm.set_state(&state)?;
        }
        self.global_step = global_step;
        self.episodes = episodes;
        self.window = MetricWindow::starting_at(global_step);
        let ctx = self.context();
        self.learner.loaded(&ctx);
        self.started = false;
        self.resume_note = None;
        match &state {
            Some(bytes) => self.restore_run_state(bytes)?,
            None => {
                self.resume_note = Some(format!(
                "{} holds no run state: the envs start fresh episodes and the generators restart",
                path.display()
            ))
            }
        }
        match (replay, self.learner.replay_mut()) {
            (Some(bytes), Some(buffer)) => {
                buffer.decode(&mut Decoder::new(&bytes, REPLAY_KIND, 1)?)?
            }
            (None, Some(_)) if state.is_some() => {
                self.resume_note = Some(format!(
                    "the replay buffer was not saved (over {} MB): it refills from empty",
                    run_state::REPLAY_SAVE_LIMIT >> 20
                ))
            }
            _ => {}
        }
        Ok(())
    }
}
