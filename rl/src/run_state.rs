//! What a checkpoint needs besides networks and optimizers to continue a
//! run as if it had not stopped: every generator's state, the envs'
//! snapshots, the episode in progress, partial rollouts, n-step windows —
//! the *run state* — and the replay buffer.
//!
//! Both are written in the byte format of [`drl_envs::snapshot`] (tagged,
//! versioned, checksummed) to files of their own beside the checkpoint,
//! each named after its checksum (`checkpoint.safetensors.state-<hex>`,
//! `….replay-<hex>`). The checkpoint's header names the files it goes
//! with, and it is written last (atomically, as they are), so a crash
//! between the writes leaves the previous checkpoint with the files it
//! names; files no checkpoint names are removed after a save. On load a
//! named file that is missing, damaged or of another run is refused.
//!
//! A replay buffer larger than [`REPLAY_SAVE_LIMIT`] bytes is not written:
//! such a run resumes with an empty buffer (and says so).

use crate::error::{Result, RlError};
use drl_envs::wrappers::VecNormalizeState;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The largest replay buffer written beside a checkpoint, in bytes.
pub const REPLAY_SAVE_LIMIT: usize = 512 << 20;

/// The header entry naming the run-state file.
const STATE_KEY: &str = "drl.run_state";
/// The header entry naming the replay file.
const REPLAY_KEY: &str = "drl.replay";

/// The file beside `checkpoint` for one part, named by its checksum.
fn sidecar(checkpoint: &Path, part: &str, bytes: &[u8]) -> PathBuf {
    let checksum = bytes[bytes.len().saturating_sub(8)..]
        .iter()
        .rev()
        .fold(String::new(), |s, b| s + &format!("{b:02x}"));
    let mut name = checkpoint.file_name().unwrap_or_default().to_os_string();
    name.push(format!(".{part}-{checksum}"));
    checkpoint.with_file_name(name)
}

/// Writes the run state (and the replay buffer, when given) beside
/// `checkpoint`; returns the header entries that name them.
pub fn write(
    checkpoint: &Path,
    state: &[u8],
    replay: Option<&[u8]>,
) -> Result<Vec<(&'static str, String)>> {
    let mut entries = Vec::new();
    for (key, part, bytes) in [
        ("state", STATE_KEY, Some(state)),
        ("replay", REPLAY_KEY, replay),
    ] {
        if let Some(bytes) = bytes {
            let path = sidecar(checkpoint, key, bytes);
            drl_nn::checkpoint::write_atomic(&path, bytes)?;
            let name = path.file_name().unwrap_or_default().to_string_lossy();
            entries.push((part, name.into_owned()));
        }
    }
    Ok(entries)
}

/// Removes the files beside `checkpoint` that its header does not name
/// (those of earlier saves). Failing to is harmless, so it is not an error.
pub fn remove_stale(checkpoint: &Path, entries: &[(&'static str, String)]) {
    let (Some(dir), Some(stem)) = (checkpoint.parent(), checkpoint.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let stem = stem.to_string_lossy();
    let Ok(listing) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in listing.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let ours = [".state-", ".replay-"]
            .iter()
            .any(|part| name.starts_with(&format!("{stem}{part}")));
        if ours && !entries.iter().any(|(_, kept)| *kept == name) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// The bytes of the files beside a checkpoint (`None` where its header
/// names none, as for checkpoints written without them).
#[derive(Debug, Default)]
pub struct Sidecars {
    /// The run state.
    pub state: Option<Vec<u8>>,
    /// The replay buffer.
    pub replay: Option<Vec<u8>>,
}

/// The run state and replay files `metadata` names beside `checkpoint`.
/// A name is a file beside the checkpoint, of its own stem and part, and
/// the file's checksum must be the one its name carries: a file of
/// another run or another save, copied under this name, is refused.
pub fn read(checkpoint: &Path, metadata: &HashMap<String, String>) -> Result<Sidecars> {
    let read_one = |key: &str, part: &str| -> Result<Option<Vec<u8>>> {
        let Some(name) = metadata.get(key) else {
            return Ok(None);
        };
        let refuse = |message: String| RlError::Config {
            key: key.to_string(),
            message: format!("the checkpoint {} {message}", checkpoint.display()),
        };
        let stem = checkpoint.file_name().unwrap_or_default().to_string_lossy();
        let beside = Path::new(name).file_name().map(|n| n.to_string_lossy()) == Some(name.into());
        if !beside || !name.starts_with(&format!("{stem}.{part}-")) {
            return Err(refuse(format!(
                "names {name:?} as its {part} file, which is not a file of its own beside it"
            )));
        }
        let path = checkpoint.with_file_name(name);
        let bytes = std::fs::read(&path).map_err(|e| {
            refuse(format!(
                "goes with {}, which cannot be read: {e}",
                path.display()
            ))
        })?;
        if sidecar(checkpoint, part, &bytes) != path {
            return Err(refuse(format!(
                "goes with {}, whose contents are another file's (of another run or save)",
                path.display()
            )));
        }
        Ok(Some(bytes))
    };
    Ok(Sidecars {
        state: read_one(STATE_KEY, "state")?,
        replay: read_one(REPLAY_KEY, "replay")?,
    })
}

/// A normaliser's state as one flat list: observation means, variances and
/// count, return mean, variance and count, the running returns.
pub(crate) fn encode_normalizer(state: &VecNormalizeState) -> Vec<f64> {
    let mut out = Vec::new();
    out.extend_from_slice(&state.obs_mean);
    out.extend_from_slice(&state.obs_var);
    out.extend([
        state.obs_count,
        state.ret_mean,
        state.ret_var,
        state.ret_count,
    ]);
    out.extend_from_slice(&state.returns);
    out
}

/// What [`encode_normalizer`] wrote, for `obs_dim` and `num_envs`.
pub(crate) fn decode_normalizer(
    floats: &[f64],
    obs_dim: usize,
    num_envs: usize,
) -> Option<VecNormalizeState> {
    if floats.len() != 2 * obs_dim + 4 + num_envs {
        return None;
    }
    let (mean, rest) = floats.split_at(obs_dim);
    let (var, rest) = rest.split_at(obs_dim);
    let (counts, returns) = rest.split_at(4);
    Some(VecNormalizeState {
        obs_mean: mean.to_vec(),
        obs_var: var.to_vec(),
        obs_count: counts[0],
        ret_mean: counts[1],
        ret_var: counts[2],
        ret_count: counts[3],
        returns: returns.to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_header_cannot_name_files_outside_its_checkpoint_or_of_other_contents() {
        let dir = std::env::temp_dir().join(format!("drl-run-state-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let checkpoint = dir.join("checkpoint.safetensors");
        let entries = write(&checkpoint, b"state bytes, checksum last", None).unwrap();
        let named: HashMap<String, String> = entries
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        assert!(read(&checkpoint, &named).unwrap().state.is_some());
        for name in [
            "../b/checkpoint.safetensors.state-0000000000000000".to_string(),
            "/etc/passwd".to_string(),
            "other.safetensors.state-0000000000000000".to_string(),
            "checkpoint.safetensors.replay-0000000000000000".to_string(),
        ] {
            let header = HashMap::from([(STATE_KEY.to_string(), name.clone())]);
            let err = read(&checkpoint, &header).unwrap_err().to_string();
            assert!(
                err.contains("not a file of its own beside it"),
                "{name}: {err}"
            );
        }
        // The named file's contents replaced: refused by its name's checksum.
        let path = checkpoint.with_file_name(&named[STATE_KEY]);
        std::fs::write(&path, b"other state bytes, other sum").unwrap();
        let err = read(&checkpoint, &named).unwrap_err().to_string();
        assert!(err.contains("another file's"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
