//! A checkpoint's tensors as named arrays, and a checkpoint rewritten with
//! some of them replaced: `model.get_parameters()` / `set_parameters()`.
//!
//! drl's checkpoints are safetensors files whose names and shapes are a
//! PyTorch `state_dict`'s (`drl::nn::checkpoint`): parameters under their
//! store names, optimizer state under `…optim/…`, counters and
//! normalisation statistics in the header. A rewritten file keeps every
//! header entry and carries a fresh checksum, so that the agent's own
//! loader verifies and reads it as one of its own.

use drl::nn::checkpoint::{
    checksum_of, CHECKSUM_ALGORITHM, CHECKSUM_ALGORITHM_KEY, CHECKSUM_KEY, OPTIM_PREFIX,
};
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use std::collections::HashMap;
use std::path::Path;

/// One tensor of a checkpoint: its raw little-endian bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    /// Its name in the checkpoint.
    pub name: String,
    /// Its element type.
    pub dtype: Dtype,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its data, `shape`'s product elements of `dtype`.
    pub data: Vec<u8>,
}

impl Tensor {
    /// Whether it is a network parameter (or a table's values) rather than
    /// optimizer state (`…optim/…`).
    pub fn is_parameter(&self) -> bool {
        !self.name.contains(OPTIM_PREFIX)
    }
}

/// A checkpoint read whole: its tensors sorted by name, and its header.
#[derive(Debug, Clone)]
pub struct Checkpoint {
    /// The tensors, sorted by name.
    pub tensors: Vec<Tensor>,
    /// The header's metadata, checksum included.
    pub metadata: HashMap<String, String>,
}

/// Header entries of drl's checkpoints this module edits, as
/// `rl/src/agent.rs`, `rl/src/run_state.rs` and
/// `rl/src/trainer/checkpoint.rs` write them (the keys are private there).
/// The step and episode counters:
const COUNTER_KEYS: [&str; 2] = ["drl.global_step", "drl.episodes"];
/// The run a checkpoint is of (its algorithm, env and seed; and the run
/// directory's id): an agent of another run refuses a checkpoint that
/// names one. A checkpoint without them loads, as one of no run.
const RUN_KEYS: [&str; 2] = ["drl.run", "drl.run_id"];
/// The run-state file beside the checkpoint (the envs' snapshots, the
/// episode in progress): without it a run resumes with fresh episodes.
const RUN_STATE_KEY: &str = "drl.run_state";

impl Checkpoint {
    /// Reads the checkpoint at `path`, verifying its checksum.
    pub fn read(path: &Path) -> Result<Checkpoint, String> {
        let metadata = drl::nn::checkpoint::read_metadata(path).map_err(|e| e.to_string())?;
        let bytes =
            std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let st = SafeTensors::deserialize(&bytes)
            .map_err(|e| format!("{} is not a safetensors file: {e}", path.display()))?;
        let mut tensors: Vec<Tensor> = st
            .tensors()
            .into_iter()
            .map(|(name, view)| Tensor {
                name,
                dtype: view.dtype(),
                shape: view.shape().to_vec(),
                data: view.data().to_vec(),
            })
            .collect();
        tensors.sort_by(|a, b| a.name.cmp(&b.name));
        Ok(Checkpoint { tensors, metadata })
    }

    /// Writes it to `path` atomically, with a fresh checksum.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let mut metadata = self.metadata.clone();
        metadata.remove(CHECKSUM_KEY);
        metadata.insert(
            CHECKSUM_ALGORITHM_KEY.to_string(),
            CHECKSUM_ALGORITHM.to_string(),
        );
        let sum = checksum_of(
            self.tensors.iter().map(|t| {
                (
                    t.name.as_str(),
                    t.dtype,
                    t.shape.as_slice(),
                    t.data.as_slice(),
                )
            }),
            &metadata,
        );
        metadata.insert(CHECKSUM_KEY.to_string(), format!("{sum:016x}"));
        let views = self
            .tensors
            .iter()
            .map(|t| {
                TensorView::new(t.dtype, t.shape.clone(), &t.data)
                    .map(|view| (t.name.as_str(), view))
                    .map_err(|e| format!("tensor {}: {e}", t.name))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let bytes = safetensors::serialize(views, Some(metadata)).map_err(|e| e.to_string())?;
        drl::nn::checkpoint::write_atomic(path, &bytes).map_err(|e| e.to_string())
    }

    /// Makes it the start of a fresh run: the step and episode counters
    /// at zero, and no run named (the new run's agent takes it over).
    pub fn as_fresh_start(&mut self) {
        for key in COUNTER_KEYS {
            if let Some(value) = self.metadata.get_mut(key) {
                *value = "0".to_string();
            }
        }
        for key in RUN_KEYS {
            self.metadata.remove(key);
        }
    }

    /// Makes it a checkpoint for the same run on another env id: its run
    /// not named (it names the env) and without its envs' run state (a
    /// snapshot of the other env), so that the run continues from it with
    /// fresh episodes.
    pub fn for_another_env(&mut self) {
        self.metadata.remove(RUN_KEYS[0]);
        self.metadata.remove(RUN_STATE_KEY);
    }

    /// Replaces the data of the parameters named in `values`; every one
    /// must exist with the same number of bytes, and with `exact` every
    /// parameter must be given (optimizer state is never replaced). Nothing changes unless all of them fit.
    pub fn replace(&mut self, values: Vec<(String, Vec<u8>)>, exact: bool) -> Result<(), String> {
        let index: HashMap<&str, usize> = self
            .tensors
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.as_str(), i))
            .collect();
        let mut updates = Vec::with_capacity(values.len());
        for (name, data) in values {
            let found = index
                .get(name.as_str())
                .filter(|&&i| self.tensors[i].is_parameter());
            let Some(&i) = found else {
                let known = self
                    .tensors
                    .iter()
                    .filter(|t| t.is_parameter())
                    .map(|t| t.name.as_str());
                let nearest = drl::rl::registry::nearest(&name, known);
                let hint = nearest
                    .first()
                    .map(|n| format!(" (did you mean {n}?)"))
                    .unwrap_or_default();
                return Err(format!("the model has no parameter named {name}{hint}"));
            };
            let t = &self.tensors[i];
            if data.len() != t.data.len() {
                return Err(format!(
                    "{name}: {} bytes given for a {:?} tensor of shape {:?} ({} bytes)",
                    data.len(),
                    t.dtype,
                    t.shape,
                    t.data.len()
                ));
            }
            updates.push((i, data));
        }
        if exact {
            let given: std::collections::HashSet<usize> = updates.iter().map(|u| u.0).collect();
            let missing: Vec<&str> = self
                .tensors
                .iter()
                .enumerate()
                .filter(|(i, t)| t.is_parameter() && !given.contains(i))
                .map(|(_, t)| t.name.as_str())
                .collect();
            if !missing.is_empty() {
                return Err(format!(
                    "exact_match: the parameters {} are missing (pass exact_match=False to set only some)",
                    missing.join(", ")
                ));
            }
        }
        for (i, data) in updates {
            self.tensors[i].data = data;
        }
        Ok(())
    }
}

/// The file names beside the checkpoint at `path` that its header names
/// (its run-state and replay files), without the checkpoint itself.
pub fn companion_files(path: &Path) -> Result<Vec<String>, String> {
    let metadata = drl::nn::checkpoint::read_metadata(path).map_err(|e| e.to_string())?;
    let stem = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut names: Vec<String> = metadata
        .values()
        .filter(|v| v.starts_with(&format!("{stem}.")) && path.with_file_name(v).is_file())
        .cloned()
        .collect();
    names.sort();
    Ok(names)
}
