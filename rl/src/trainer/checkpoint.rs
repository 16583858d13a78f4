//! A trainer's checkpoint: what the learner lists ([`Learner::persist`])
//! and the counters, written and read here alone. Networks and tables go
//! in the checkpoint file; the run state (the loop's own and the learner's
//! serde values) and the replay buffers beside it ([`crate::run_state`]).

use super::Trainer;
use crate::agent;
use crate::error::{Result, RlError};
use crate::learner::Learner;
use crate::persist::{Persist, Persistent, Table};
use crate::report::MetricWindow;
use crate::run_state;
use drl_autograd::Tensor;
use drl_envs::snapshot::{Decoder, Encoder};
use drl_nn::checkpoint::Part;
use drl_nn::ParamStore;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The kinds of the run-state and replay files.
const STATE_KIND: &str = "drl-run-state";
const REPLAY_KIND: &str = "drl-replay";
/// Their format: 2 since learner state is serde data. Files of format 1
/// (hand-written fields, before 2026-12-25) are recognised and not read:
/// such a run resumes with fresh episodes, as one without a run state.
const FORMAT: u16 = 2;

/// The header entry naming the run a checkpoint is of: its algorithm, env
/// and seed (what hand-editing config.toml would change).
const RUN_KEY: &str = "drl.run";
/// The header entry of the run directory's id (two runs of one algorithm,
/// env and seed are still two runs).
const RUN_ID_KEY: &str = "drl.run_id";

/// The loop's part of the run state, then the learner's values.
#[derive(Serialize, Deserialize)]
struct RunState {
    /// Whether the envs had been reset.
    started: bool,
    /// The envs' snapshot, where they can be snapshot.
    envs: Option<Vec<u8>>,
    /// The observations the next actions are chosen on.
    obs: Vec<f32>,
    /// The update metrics summed since the last report.
    window: MetricWindow,
    /// The learner's [`Persist::state`] values, in order.
    learner: Vec<Vec<u8>>,
}

/// What a run-state or replay file holds: this format's payload, or the
/// news that it is of the earlier one.
enum Sidecar<'a> {
    Current(&'a [u8]),
    Earlier,
}

fn open<'a>(bytes: &'a [u8], kind: &'static str) -> Result<Sidecar<'a>> {
    match Decoder::new(bytes, kind, FORMAT) {
        Ok(mut input) => Ok(Sidecar::Current(input.bytes(kind)?)),
        Err(e) => match Decoder::new(bytes, kind, 1) {
            Ok(_) => Ok(Sidecar::Earlier),
            Err(_) => Err(e.into()),
        },
    }
}

fn parse<T: serde::de::DeserializeOwned>(payload: &[u8]) -> Result<T> {
    postcard::from_bytes(payload).map_err(|e| RlError::Config {
        key: "drl.run_state".into(),
        message: format!("the saved run state does not decode: {e}"),
    })
}

fn wrap(kind: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Encoder::new(kind, FORMAT);
    out.bytes(payload);
    out.finish()
}

/// The tables as one f64 store, named as the checkpoint names them.
fn table_store(tables: &[Table<'_>]) -> Result<ParamStore<f64>> {
    let mut store = ParamStore::new();
    for t in tables {
        store.add(t.name, Tensor::from_vec(&t.shape, t.values.to_vec())?)?;
    }
    Ok(store)
}

/// Writes the networks (or the tables) and `metadata` in one atomic file.
fn write_weights(persist: &Persist<'_>, path: &Path, metadata: &[(&str, String)]) -> Result<()> {
    if persist.tables.is_empty() {
        let parts: Vec<Part<'_, f32>> = persist
            .networks
            .iter()
            .map(|p| Part {
                prefix: p.prefix,
                store: &*p.store,
                optimizer: p.optimizer.as_deref(),
            })
            .collect();
        drl_nn::checkpoint::save_parts(path, &parts, metadata)?;
    } else if persist.networks.is_empty() {
        let store = table_store(&persist.tables)?;
        drl_nn::checkpoint::save_with_metadata(path, &store, None, metadata)?;
    } else {
        return Err(RlError::Invalid(
            "a learner keeps both f32 networks and f64 tables: a checkpoint holds one kind".into(),
        ));
    }
    Ok(())
}

/// Reads what [`write_weights`] wrote; nothing changes unless the whole
/// file checks out.
fn read_weights(persist: &mut Persist<'_>, path: &Path) -> Result<()> {
    if persist.tables.is_empty() {
        drl_nn::checkpoint::load_parts(path, &mut persist.networks)?;
    } else {
        let mut store = table_store(&persist.tables)?;
        drl_nn::checkpoint::load(path, &mut store)?;
        for (table, param) in persist.tables.iter_mut().zip(store.iter()) {
            table.values.clone_from(&param.value().data().to_vec());
        }
    }
    Ok(())
}

impl<L: Learner> Trainer<L> {
    /// The networks, tables and counters alone (no run state, no replay).
    pub(super) fn save_weights(&mut self, path: &Path) -> Result<()> {
        self.check_finite()?;
        let header = self.header();
        write_weights(&self.learner.persist(), path, &header)
    }

    /// The checkpoint header's entries: counters and normalisation.
    fn header(&self) -> Vec<(&'static str, String)> {
        let mut metadata = agent::counter_metadata(self.global_step, self.episodes).to_vec();
        metadata.push((RUN_KEY, self.run_name()));
        if let Some(id) = self.run_id.as_ref().filter(|id| !id.is_empty()) {
            metadata.push((RUN_ID_KEY, id.clone()));
        }
        if let Some(norm) = &self.normalizer {
            metadata.push((
                agent::NORMALIZER_KEY,
                agent::encode_floats(&run_state::encode_normalizer(&norm.state())),
            ));
        }
        metadata
    }

    /// The run this trainer is: "ppo on CartPole-v1, seed 3".
    fn run_name(&self) -> String {
        format!(
            "{} on {}, seed {}",
            self.learner.algo(),
            self.source.id(),
            self.seed
        )
    }

    /// For a trainer bound to a run ([`Agent::bind_to_run`](crate::Agent::bind_to_run)):
    /// refuses a checkpoint (header `metadata`, at `path`) of another run,
    /// and gives the note for one written before checkpoints named their
    /// run. An unbound trainer (a library's agent) loads any checkpoint
    /// whose tensors fit it.
    fn check_run(
        &self,
        metadata: &std::collections::HashMap<String, String>,
        path: &Path,
    ) -> Result<Option<String>> {
        let Some(run_id) = &self.run_id else {
            return Ok(None);
        };
        let another = |what: String| RlError::Config {
            key: RUN_KEY.into(),
            message: format!("{} is a checkpoint of another run: {what}", path.display()),
        };
        let ours = self.run_name();
        match metadata.get(RUN_KEY) {
            Some(theirs) if *theirs != ours => {
                return Err(another(format!("{theirs}, not {ours}")));
            }
            Some(_) => {}
            None => {
                return Ok(Some(format!(
                    "{} was written before checkpoints named their run: that it is this run's is unverified",
                    path.display()
                )))
            }
        }
        match metadata.get(RUN_ID_KEY) {
            Some(theirs) if !run_id.is_empty() && theirs != run_id => Err(another(format!(
                "it was written by run {theirs}, this directory is run {run_id}"
            ))),
            _ => Ok(None),
        }
    }

    /// A diverged run is never written over a good checkpoint: every
    /// number a checkpoint holds is checked — parameters, optimizer state,
    /// f64 tables, normalisation statistics.
    fn check_finite(&mut self) -> Result<()> {
        let finite = |values: &[f32]| values.iter().all(|v| v.is_finite());
        let persist = self.learner.persist();
        let mut diverged = None;
        for part in &persist.networks {
            if !part.store.iter().all(|p| finite(p.value().data())) {
                diverged = Some("parameters");
            }
            let state = part.optimizer.as_ref().map(|o| o.state());
            if state.is_some_and(|s| !s.buffers.iter().all(|(_, b)| b.iter().all(|v| finite(v)))) {
                diverged = Some("optimizer state");
            }
        }
        if !persist
            .tables
            .iter()
            .all(|t| t.values.iter().all(|v| v.is_finite()))
        {
            diverged = Some("value tables");
        }
        let norm = self
            .normalizer
            .as_ref()
            .map(|n| run_state::encode_normalizer(&n.state()));
        if norm.is_some_and(|floats| !floats.iter().all(|v| v.is_finite())) {
            diverged = Some("normalisation statistics");
        }
        match diverged {
            Some(what) => Err(RlError::NonFinite {
                what,
                step: self.global_step,
            }),
            None => Ok(()),
        }
    }

    /// Writes the networks, optimizers, counters and normalisation
    /// statistics, and beside them the run state and the replay buffers
    /// ([`crate::run_state`]).
    pub(super) fn save_checkpoint(&mut self, path: &Path) -> Result<()> {
        self.check_finite()?;
        let mut metadata = self.header();
        let envs = self.envs.snapshot().filter(|_| self.started);
        let persist = self.learner.persist();
        let state = RunState {
            started: self.started,
            envs,
            obs: self.obs.clone(),
            window: std::mem::take(&mut self.window),
            learner: persist.state_bytes()?,
        };
        let state_bytes = state.to_bytes();
        self.window = state.window;
        let replay_len: usize = persist
            .replays
            .iter()
            .map(|r| r.encoded_len())
            .sum::<Result<usize>>()?;
        let replay = if persist.replays.is_empty() || replay_len > run_state::REPLAY_SAVE_LIMIT {
            None
        } else {
            let buffers: Vec<Vec<u8>> = persist
                .replays
                .iter()
                .map(|r| r.to_bytes())
                .collect::<Result<_>>()?;
            Some(wrap(REPLAY_KIND, &buffers.to_bytes()?))
        };
        let files = run_state::write(path, &wrap(STATE_KIND, &state_bytes?), replay.as_deref())?;
        metadata.extend(files.iter().cloned());
        write_weights(&persist, path, &metadata)?;
        run_state::remove_stale(path, &files);
        Ok(())
    }

    /// Restores what [`Agent::save`](crate::Agent::save) wrote: the run
    /// continues as if it had not stopped when the run state is there and
    /// the envs can be snapshot; otherwise (see
    /// [`Agent::resume_note`](crate::Agent::resume_note)) the envs start
    /// fresh episodes, or the replay buffer refills.
    pub(super) fn load_checkpoint(&mut self, path: &Path) -> Result<()> {
        let metadata = drl_nn::checkpoint::read_metadata(path)?;
        let (global_step, episodes) = agent::read_counters(&metadata, path)?;
        let unverified = self.check_run(&metadata, path)?;
        let norm_state = match &self.normalizer {
            Some(norm) => {
                let floats = agent::decode_floats(&metadata, agent::NORMALIZER_KEY, path)?;
                let state = run_state::decode_normalizer(&floats, norm.obs_dim(), norm.num_envs())
                    .ok_or_else(|| RlError::Config {
                        key: agent::NORMALIZER_KEY.into(),
                        message: format!(
                            "the normalisation statistics in {} do not fit these envs",
                            path.display()
                        ),
                    })?;
                // Checked before anything changes.
                norm.clone().set_state(&state)?;
                Some(state)
            }
            None => None,
        };
        // The files' checksums, kinds, formats and contents, before
        // anything changes.
        let sidecars = run_state::read(path, &metadata)?;
        let state: Option<Option<RunState>> = match &sidecars.state {
            Some(bytes) => match open(bytes, STATE_KIND)? {
                Sidecar::Current(payload) => Some(Some(parse(payload)?)),
                Sidecar::Earlier => Some(None),
            },
            None => None,
        };
        let replays: Option<Vec<Vec<u8>>> = match &sidecars.replay {
            Some(bytes) => match open(bytes, REPLAY_KIND)? {
                Sidecar::Current(payload) => Some(parse(payload)?),
                Sidecar::Earlier => None,
            },
            None => None,
        };
        if let Some(Some(state)) = &state {
            if state.obs.len() != self.obs.len() {
                return Err(RlError::Config {
                    key: "drl.run_state".into(),
                    message: format!(
                        "the run state beside {} holds {} observation values, these envs {}",
                        path.display(),
                        state.obs.len(),
                        self.obs.len()
                    ),
                });
            }
        }

        let mut persist = self.learner.persist();
        let learner_state = match &state {
            Some(Some(state)) => Some(persist.decode_state(&state.learner)?),
            _ => None,
        };
        let buffers = match &replays {
            Some(saved) => Some(persist.decode_replays(saved)?),
            None => None,
        };
        read_weights(&mut persist, path)?;
        let keeps_replay = !persist.replays.is_empty();

        // Everything checked out: from here on the learner changes.
        if let (Some(norm), Some(state)) = (&mut self.normalizer, norm_state) {
            norm.set_state(&state)?;
        }
        self.global_step = global_step;
        self.episodes = episodes;
        self.window = MetricWindow::starting_at(global_step);
        let ctx = self.context();
        self.learner.loaded(&ctx)?;
        self.started = false;
        self.resume_note = None;
        match (state, learner_state) {
            (Some(Some(state)), Some(values)) => {
                self.learner.persist().assign_state(values)?;
                self.restore_run_state(state)?;
            }
            (Some(_), _) => {
                self.resume_note = Some(format!(
                    "the run state beside {} was written by an earlier drl: the envs start fresh episodes and the generators restart",
                    path.display()
                ))
            }
            (None, _) => {
                self.resume_note = Some(format!(
                    "{} holds no run state: the envs start fresh episodes and the generators restart",
                    path.display()
                ))
            }
        }
        match buffers {
            Some(buffers) => self.learner.persist().assign_replays(buffers)?,
            None if keeps_replay && self.resume_note.is_none() => {
                self.resume_note = Some(format!(
                    "the replay buffer was not saved (over {} MB): it refills from empty",
                    run_state::REPLAY_SAVE_LIMIT >> 20
                ))
            }
            None => {}
        }
        if let Some(note) = unverified {
            self.resume_note = Some(match self.resume_note.take() {
                Some(earlier) => format!("{earlier}; {note}"),
                None => note,
            });
        }
        Ok(())
    }

    /// Puts the loop where the run state says.
    fn restore_run_state(&mut self, state: RunState) -> Result<()> {
        self.window = state.window;
        match state.envs {
            Some(envs) => {
                self.envs.restore(&envs)?;
                (self.started, self.obs) = (true, state.obs);
            }
            None if state.started => {
                // Fresh episodes on a stream of their own, not the run's first.
                self.reset_seed = self.seed.wrapping_add(self.global_step);
                self.resume_note = Some(
                    "these envs cannot be snapshot (Box2D): they start fresh episodes".to_string(),
                );
            }
            None => {}
        }
        Ok(())
    }
}
