//! Checkpoints in safetensors, with the names and shapes of a PyTorch
//! `state_dict`, so that weights move both ways
//! (`safetensors.torch.save_file(model.state_dict(), path)` and
//! `load_file` read and write the same files).
//!
//! * Parameters are stored under their store names (`0.weight`, `q.2.bias`)
//!   as `F32` for an f32 store and `F64` for an f64 store.
//! * Optimizer state, when saved, is stored as `optim/<param>/<buffer>` (the
//!   parameter's shape; buffers named as PyTorch's: `exp_avg`, `exp_avg_sq`,
//!   `momentum_buffer`, `square_avg`, `grad_avg`) and the step count as
//!   `optim/step` (`I64`, 0-d); the header's metadata holds
//!   `"format": "pt"` and `"optimizer": <name>`.
//! * Every file written here carries a checksum in its header metadata
//!   ([`CHECKSUM_KEY`], [`CHECKSUM_ALGORITHM_KEY`]; see [`checksum_of`]) over
//!   every tensor (name, dtype, shape, data) and every other metadata
//!   pair, and every reader verifies it before anything changes: an atomic
//!   rename guards against torn writes, not against a disk, a copy or a
//!   transfer that flips bits, and a flipped exponent bit in a weight (1e37)
//!   parses as well as the right value. Files without it (written before
//!   the checksum, or by PyTorch) still load; [`has_checksum`] tells them
//!   apart so that a caller can say so.
//! * Files are written atomically: to a temporary file in the same
//!   directory, flushed to disk (fsync), then renamed over the target.
//! * Loading is strict, as `load_state_dict(strict=True)`: missing names,
//!   unexpected names, wrong shapes, wrong dtypes, truncated or corrupt
//!   files, checksum mismatches and NaN or infinite parameters or optimizer
//!   buffers are errors, and the store is changed only when every check
//!   passed.

use crate::error::{invalid, Error, Result};
use crate::optim::{Optimizer, OptimizerState};
use crate::params::ParamStore;
use drl_autograd::{Scalar, Tensor};
use safetensors::{Dtype, SafeTensors, View};
use std::borrow::Cow;
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The key prefix of optimizer state.
pub const OPTIM_PREFIX: &str = "optim/";
/// The key of the optimizer's step count.
pub const OPTIM_STEP_KEY: &str = "optim/step";
/// The header metadata key of a file's checksum: 16 lowercase hex digits of
/// [`checksum_of`]. Reserved: an `extra` pair with this key is replaced.
pub const CHECKSUM_KEY: &str = "drl.checksum";
/// The header metadata key naming the checksum's algorithm
/// ([`CHECKSUM_ALGORITHM`]). Reserved as [`CHECKSUM_KEY`] is.
///
/// It is there so that no single flipped bit can turn a checked file into
/// one that looks unchecked: a flip in the name of [`CHECKSUM_KEY`] leaves
/// this key without its partner, and a flip in this key's name leaves a
/// stray key that the checksum covers.
pub const CHECKSUM_ALGORITHM_KEY: &str = "drl.checksum_algorithm";
/// The value of [`CHECKSUM_ALGORITHM_KEY`]: 64-bit FNV-1a over the canonical
/// bytes that [`checksum_of`] describes.
pub const CHECKSUM_ALGORITHM: &str = "fnv1a-64";

struct Entry {
    dtype: Dtype,
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

impl View for &Entry {
    fn dtype(&self) -> Dtype {
        self.dtype
    }
    fn shape(&self) -> &[usize] {
        &self.shape
    }
    fn data(&self) -> Cow<'_, [u8]> {
        Cow::Borrowed(&self.bytes)
    }
    fn data_len(&self) -> usize {
        self.bytes.len()
    }
}

fn dtype_of<S: Scalar>() -> Dtype {
    if S::NAME == "f32" {
        Dtype::F32
    } else {
        Dtype::F64
    }
}

fn encode<S: Scalar>(values: &[S]) -> Vec<u8> {
    let mut out = Vec::with_capacity(values.len() * 8);
    if S::NAME == "f32" {
        for v in values {
            out.extend_from_slice(&(v.to_f64() as f32).to_le_bytes());
        }
    } else {
        for v in values {
            out.extend_from_slice(&v.to_f64().to_le_bytes());
        }
    }
    out
}

fn decode<S: Scalar>(name: &str, dtype: Dtype, bytes: &[u8]) -> Result<Vec<S>> {
    let expected = dtype_of::<S>();
    if dtype != expected {
        return Err(Error::DtypeMismatch {
            name: name.to_string(),
            expected: format!("{expected}"),
            found: format!("{dtype}"),
        });
    }
    Ok(match dtype {
        Dtype::F32 => bytes
            .chunks_exact(4)
            .map(|c| S::from_f64(f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64))
            .collect(),
        _ => bytes
            .chunks_exact(8)
            .map(|c| {
                let mut b = [0u8; 8];
                b.copy_from_slice(c);
                S::from_f64(f64::from_le_bytes(b))
            })
            .collect(),
    })
}

fn entry<S: Scalar>(dims: &[usize], values: &[S]) -> Entry {
    Entry {
        dtype: dtype_of::<S>(),
        shape: dims.to_vec(),
        bytes: encode(values),
    }
}

/// 64-bit FNV-1a. Any change of one byte changes the hash (each step is a
/// bijection of the state), which is the failure a checkpoint meets most;
/// it is no defence against deliberate tampering, and is not meant to be.
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn len(&mut self, n: usize) {
        self.bytes(&(n as u64).to_le_bytes());
    }
    /// Length-prefixed, so that no two sequences of fields hash the same
    /// bytes (`"ab","c"` against `"a","bc"`).
    fn field(&mut self, bytes: &[u8]) {
        self.len(bytes.len());
        self.bytes(bytes);
    }
}

/// The checksum of a checkpoint's contents, independent of the order of its
/// header's JSON and of the layout of its data section: 64-bit FNV-1a
/// (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`) over
///
/// * the number of tensors, then for each tensor in byte order of the
///   names: its name, its dtype's safetensors name (`"F32"`), the number of
///   dimensions, each dimension, and its data bytes;
/// * the number of metadata pairs other than [`CHECKSUM_KEY`], then each
///   pair in byte order of the keys: the key, then the value;
///
/// where a number is 8 bytes little-endian and a name, key, value or data
/// is its length as a number followed by its bytes. Stored as 16 lowercase
/// hex digits under [`CHECKSUM_KEY`]; written here so that another writer
/// (a Python script) can reproduce it.
pub fn checksum_of<'t>(
    tensors: impl IntoIterator<Item = (&'t str, Dtype, &'t [usize], &'t [u8])>,
    metadata: &HashMap<String, String>,
) -> u64 {
    let mut tensors: Vec<_> = tensors.into_iter().collect();
    tensors.sort_by(|a, b| a.0.cmp(b.0));
    let mut h = Fnv1a::new();
    h.len(tensors.len());
    for (name, dtype, shape, data) in tensors {
        h.field(name.as_bytes());
        h.field(format!("{dtype}").as_bytes());
        h.len(shape.len());
        for &d in shape {
            h.len(d);
        }
        h.field(data);
    }
    let mut pairs: Vec<(&String, &String)> = metadata
        .iter()
        .filter(|(k, _)| *k != CHECKSUM_KEY)
        .collect();
    pairs.sort();
    h.len(pairs.len());
    for (key, value) in pairs {
        h.field(key.as_bytes());
        h.field(value.as_bytes());
    }
    h.0
}

fn checksum_hex(sum: u64) -> String {
    format!("{sum:016x}")
}

/// The safetensors bytes of `store` and, if given, `optimizer`'s state.
pub fn to_bytes<S: Scalar>(
    store: &ParamStore<S>,
    optimizer: Option<&dyn Optimizer<S>>,
) -> Result<Vec<u8>> {
    to_bytes_with_metadata(store, optimizer, &[])
}

/// [`to_bytes`] with extra `(key, value)` pairs in the safetensors header's
/// `__metadata__` (e.g. a training run's step counters), so that they are
/// written in the same atomic file as the weights.
pub fn to_bytes_with_metadata<S: Scalar>(
    store: &ParamStore<S>,
    optimizer: Option<&dyn Optimizer<S>>,
    extra: &[(&str, String)],
) -> Result<Vec<u8>> {
    to_bytes_parts(
        &[Part {
            prefix: "",
            store,
            optimizer,
        }],
        extra,
    )
}

/// One store of a checkpoint that holds several (an agent's actor, critics
/// and target networks, each with its own optimizer), under a name prefix.
///
/// A part's parameters are stored as `<prefix><name>`, its optimizer's state
/// as `<prefix>optim/<param>/<buffer>` and `<prefix>optim/step`, and the
/// optimizer's name in the header as `<prefix>optimizer`: a single part with
/// the empty prefix is exactly the one-store format above. The prefixes of
/// one file must be distinct and none may start another (`actor.`,
/// `qf.`, `qf_target.`).
pub struct Part<'a, S: Scalar> {
    /// Prepended to every key of this part.
    pub prefix: &'a str,
    /// The parameters.
    pub store: &'a ParamStore<S>,
    /// The optimizer that steps `store`, if its state is to be kept.
    pub optimizer: Option<&'a dyn Optimizer<S>>,
}

/// A [`Part`] to load into.
pub struct PartMut<'a, S: Scalar> {
    /// The prefix the part was saved under.
    pub prefix: &'a str,
    /// Receives the parameters.
    pub store: &'a mut ParamStore<S>,
    /// Receives the optimizer state, if given.
    pub optimizer: Option<&'a mut dyn Optimizer<S>>,
}

/// The safetensors bytes of several [`Part`]s and `extra` header metadata,
/// with the checksum ([`CHECKSUM_KEY`]; `extra` pairs under either checksum
/// key are replaced, so that metadata read from one checkpoint can be
/// passed on to the next).
pub fn to_bytes_parts<S: Scalar>(
    parts: &[Part<'_, S>],
    extra: &[(&str, String)],
) -> Result<Vec<u8>> {
    let mut entries: Vec<(String, Entry)> = Vec::new();
    let mut metadata = HashMap::from([("format".to_string(), "pt".to_string())]);
    for (key, value) in extra {
        metadata.insert(key.to_string(), value.clone());
    }
    for part in parts {
        part_entries(part, &mut entries, &mut metadata)?;
    }
    metadata.remove(CHECKSUM_KEY);
    metadata.insert(
        CHECKSUM_ALGORITHM_KEY.to_string(),
        CHECKSUM_ALGORITHM.to_string(),
    );
    let sum = checksum_of(
        entries
            .iter()
            .map(|(n, e)| (n.as_str(), e.dtype, e.shape.as_slice(), e.bytes.as_slice())),
        &metadata,
    );
    metadata.insert(CHECKSUM_KEY.to_string(), checksum_hex(sum));
    safetensors::serialize(entries.iter().map(|(n, e)| (n.as_str(), e)), Some(metadata)).map_err(
        |e| Error::Corrupt {
            origin: "serialize".to_string(),
            message: e.to_string(),
        },
    )
}

/// Saves several [`Part`]s and `extra` header metadata to `path` in one
/// atomic write.
pub fn save_parts<S: Scalar>(
    path: impl AsRef<Path>,
    parts: &[Part<'_, S>],
    extra: &[(&str, String)],
) -> Result<()> {
    write_atomic(path.as_ref(), &to_bytes_parts(parts, extra)?)
}

/// The entries and header metadata of one part.
fn part_entries<S: Scalar>(
    part: &Part<'_, S>,
    entries: &mut Vec<(String, Entry)>,
    metadata: &mut HashMap<String, String>,
) -> Result<()> {
    let Part {
        prefix,
        store,
        optimizer,
    } = part;
    for p in store.iter() {
        entries.push((
            format!("{prefix}{}", p.name()),
            entry(p.dims(), p.value().data()),
        ));
    }
    if let Some(opt) = optimizer {
        metadata.insert(format!("{prefix}optimizer"), opt.name().to_string());
        let state = opt.state();
        let step = i64::try_from(state.step)
            .map_err(|_| invalid("checkpoint::to_bytes", "the step count does not fit in i64"))?;
        entries.push((
            format!("{prefix}{OPTIM_STEP_KEY}"),
            Entry {
                dtype: Dtype::I64,
                shape: Vec::new(),
                bytes: step.to_le_bytes().to_vec(),
            },
        ));
        for (buffer, per_param) in &state.buffers {
            if per_param.len() != store.len() {
                return Err(invalid(
                    "checkpoint::to_bytes",
                    format!(
                        "the optimizer holds {} {buffer} buffers for {} parameters",
                        per_param.len(),
                        store.len()
                    ),
                ));
            }
            for (p, values) in store.iter().zip(per_param) {
                let key = format!("{prefix}{OPTIM_PREFIX}{}/{buffer}", p.name());
                if values.len() != p.value().numel() {
                    return Err(Error::ShapeMismatch {
                        name: key,
                        expected: p.dims().to_vec(),
                        found: vec![values.len()],
                    });
                }
                entries.push((key, entry(p.dims(), values)));
            }
        }
    }
    Ok(())
}

/// Saves `store`, optionally `optimizer`'s state, and `extra` header
/// metadata to `path` in one atomic write.
pub fn save_with_metadata<S: Scalar>(
    path: impl AsRef<Path>,
    store: &ParamStore<S>,
    optimizer: Option<&dyn Optimizer<S>>,
    extra: &[(&str, String)],
) -> Result<()> {
    write_atomic(
        path.as_ref(),
        &to_bytes_with_metadata(store, optimizer, extra)?,
    )
}

/// The `__metadata__` of the safetensors file at `path` (empty if it has
/// none), checksum keys included; an error if the file is missing, corrupt
/// or fails its checksum (the whole file is read and checked, so that
/// values read from a damaged file are never acted on).
pub fn read_metadata(path: impl AsRef<Path>) -> Result<HashMap<String, String>> {
    let path = path.as_ref();
    read_metadata_from_bytes(&path.display().to_string(), &read(path)?)
}

/// [`read_metadata`] over bytes in memory; `origin` names them in errors.
pub fn read_metadata_from_bytes(origin: &str, bytes: &[u8]) -> Result<HashMap<String, String>> {
    Ok(open(origin, bytes)?.metadata)
}

/// Whether the checkpoint at `path` carries a checksum, after verifying
/// it: `Ok(true)` for a file whose checksum matched, `Ok(false)` for a
/// file without one (written before checksums, or by another program),
/// which loads unverified, so that a caller can tell its user; an error for
/// a missing, corrupt or damaged file.
pub fn has_checksum(path: impl AsRef<Path>) -> Result<bool> {
    let path = path.as_ref();
    has_checksum_from_bytes(&path.display().to_string(), &read(path)?)
}

/// [`has_checksum`] over bytes in memory; `origin` names them in errors.
pub fn has_checksum_from_bytes(origin: &str, bytes: &[u8]) -> Result<bool> {
    Ok(open(origin, bytes)?.checksum)
}

/// Saves `store` to `path` atomically.
pub fn save<S: Scalar>(path: impl AsRef<Path>, store: &ParamStore<S>) -> Result<()> {
    write_atomic(path.as_ref(), &to_bytes(store, None)?)
}

/// Saves `store` and `optimizer`'s state to `path` atomically.
pub fn save_with_optimizer<S: Scalar>(
    path: impl AsRef<Path>,
    store: &ParamStore<S>,
    optimizer: &dyn Optimizer<S>,
) -> Result<()> {
    write_atomic(path.as_ref(), &to_bytes(store, Some(optimizer))?)
}

/// Writes `bytes` to a temporary file beside `path`, fsyncs it, and renames
/// it over `path`; the temporary file is removed on failure.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source: std::io::Error, p: &Path| Error::Io {
        path: p.to_path_buf(),
        source,
    };
    let file_name = path.file_name().ok_or_else(|| {
        invalid(
            "checkpoint::write_atomic",
            format!("{} has no file name", path.display()),
        )
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        file_name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| io(e, &tmp))?;
        f.write_all(bytes).map_err(|e| io(e, &tmp))?;
        f.sync_all().map_err(|e| io(e, &tmp))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| io(e, path))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    } else if let Ok(d) = std::fs::File::open(&dir) {
        let _ = d.sync_all(); // make the rename durable where the platform allows
    }
    result
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A parsed checkpoint whose checksum, if it has one, matched.
struct Opened<'a> {
    st: SafeTensors<'a>,
    metadata: HashMap<String, String>,
    checksum: bool,
}

/// Parses `bytes` and verifies their checksum: the one gate that every
/// reader passes before it looks at a name or a value.
fn open<'a>(origin: &str, bytes: &'a [u8]) -> Result<Opened<'a>> {
    let corrupt = |message: String| Error::Corrupt {
        origin: origin.to_string(),
        message,
    };
    let st = SafeTensors::deserialize(bytes).map_err(|e| corrupt(e.to_string()))?;
    let metadata = SafeTensors::read_metadata(bytes)
        .map_err(|e| corrupt(e.to_string()))?
        .1
        .metadata()
        .clone()
        .unwrap_or_default();
    let damaged = |why: String| corrupt(format!("checksum mismatch: the file is damaged ({why})"));
    let checksum = match (
        metadata.get(CHECKSUM_KEY),
        metadata.get(CHECKSUM_ALGORITHM_KEY),
    ) {
        (None, None) => false,
        (Some(_), None) | (None, Some(_)) => {
            let keys = format!("`{CHECKSUM_KEY}` and `{CHECKSUM_ALGORITHM_KEY}`");
            return Err(damaged(format!(
                "{keys} must both be present or both absent"
            )));
        }
        (Some(_), Some(algorithm)) if algorithm != CHECKSUM_ALGORITHM => {
            return Err(damaged(format!(
                "unknown checksum algorithm {algorithm:?}, expected {CHECKSUM_ALGORITHM:?}"
            )))
        }
        (Some(stored), Some(_)) => {
            let views: Vec<(&str, safetensors::tensor::TensorView<'a>)> = st.iter().collect();
            let computed = checksum_hex(checksum_of(
                views
                    .iter()
                    .map(|(n, v)| (*n, v.dtype(), v.shape(), v.data())),
                &metadata,
            ));
            if *stored != computed {
                return Err(damaged(format!(
                    "the header says {stored:?}, the contents hash to {computed:?}"
                )));
            }
            true
        }
    };
    Ok(Opened {
        st,
        metadata,
        checksum,
    })
}

/// Loads the parameters of the checkpoint in `bytes` into `store` (and, if
/// given, the optimizer state into `optimizer`). The checksum must match
/// (when the file has one), the names must be exactly the store's (keys
/// under `optim/` belong to the optimizer and are ignored when none is
/// given), with the store's shapes and dtype, and every value loaded must
/// be finite ([`Error::NonFinite`] names the first that is not). Nothing
/// changes unless everything checks out.
pub fn from_bytes<'a, S: Scalar>(
    bytes: &[u8],
    store: &'a mut ParamStore<S>,
    optimizer: Option<&'a mut dyn Optimizer<S>>,
) -> Result<()> {
    load_impl("bytes", bytes, store, optimizer)
}

/// Loads a checkpoint's parameters into `store` (see [`from_bytes`]).
pub fn load<S: Scalar>(path: impl AsRef<Path>, store: &mut ParamStore<S>) -> Result<()> {
    let path = path.as_ref();
    load_impl(&path.display().to_string(), &read(path)?, store, None)
}

/// Loads a checkpoint's parameters into `store` and its optimizer state into
/// `optimizer` (see [`from_bytes`]).
pub fn load_with_optimizer<'a, S: Scalar>(
    path: impl AsRef<Path>,
    store: &'a mut ParamStore<S>,
    optimizer: &'a mut dyn Optimizer<S>,
) -> Result<()> {
    let path = path.as_ref();
    load_impl(
        &path.display().to_string(),
        &read(path)?,
        store,
        Some(optimizer),
    )
}

fn load_impl<'a, S: Scalar>(
    origin: &str,
    bytes: &[u8],
    store: &'a mut ParamStore<S>,
    optimizer: Option<&'a mut dyn Optimizer<S>>,
) -> Result<()> {
    load_parts_impl(
        origin,
        bytes,
        &mut [PartMut {
            prefix: "",
            store,
            optimizer,
        }],
    )
}

/// Loads a checkpoint written by [`save_parts`] into `parts` (the same
/// prefixes). As [`load`], strictly: every key of the file must belong to a
/// part, every parameter of every part must be in the file with its shape
/// and dtype, and nothing changes (no store, no optimizer) unless all of it
/// checks out (the checksum, and the finiteness of every value loaded,
/// included). A part without an optimizer ignores its `optim/` keys.
pub fn load_parts<S: Scalar>(path: impl AsRef<Path>, parts: &mut [PartMut<'_, S>]) -> Result<()> {
    let path = path.as_ref();
    load_parts_impl(&path.display().to_string(), &read(path)?, parts)
}

/// [`load_parts`] over bytes in memory.
pub fn from_bytes_parts<S: Scalar>(bytes: &[u8], parts: &mut [PartMut<'_, S>]) -> Result<()> {
    load_parts_impl("bytes", bytes, parts)
}

fn load_parts_impl<S: Scalar>(
    origin: &str,
    bytes: &[u8],
    parts: &mut [PartMut<'_, S>],
) -> Result<()> {
    let Opened {
        st,
        metadata: header,
        ..
    } = open(origin, bytes)?;
    let file_names: Vec<String> = st.names().into_iter().map(String::from).collect();
    let mut missing: Vec<String> = Vec::new();
    for part in parts.iter() {
        missing.extend(
            part.store
                .names()
                .map(|n| format!("{}{n}", part.prefix))
                .filter(|n| !file_names.contains(n)),
        );
    }
    let unexpected: Vec<String> = file_names
        .iter()
        .filter(|f| {
            !parts.iter().any(|part| {
                f.strip_prefix(part.prefix).is_some_and(|rest| {
                    rest.starts_with(OPTIM_PREFIX) || part.store.get(rest).is_some()
                })
            })
        })
        .cloned()
        .collect();
    if !missing.is_empty() || !unexpected.is_empty() {
        let (mut missing, mut unexpected) = (missing, unexpected);
        missing.sort();
        unexpected.sort();
        return Err(Error::NameMismatch {
            missing,
            unexpected,
        });
    }
    let mut values = Vec::with_capacity(parts.len());
    let mut states = Vec::with_capacity(parts.len());
    for part in parts.iter() {
        let mut part_values = Vec::with_capacity(part.store.len());
        for p in part.store.iter() {
            let key = format!("{}{}", part.prefix, p.name());
            part_values.push(checked_values::<S>(origin, &st, &key, p.dims())?);
        }
        values.push(part_values);
        states.push(match &part.optimizer {
            Some(opt) => {
                let saved = header.get(&format!("{}optimizer", part.prefix));
                Some(optimizer_state(
                    origin,
                    &st,
                    part.prefix,
                    part.store,
                    opt.name(),
                    saved.map(String::as_str),
                )?)
            }
            None => None,
        });
    }
    // Optimizers check their state as they take it: on a refusal, the ones
    // already loaded get their previous state back.
    let mut previous: Vec<OptimizerState<S>> = Vec::new();
    for (k, state) in states.into_iter().enumerate() {
        let (Some(opt), Some(state)) = (parts[k].optimizer.as_mut(), state) else {
            continue;
        };
        let before = opt.state();
        if let Err(e) = opt.load_state(state) {
            let mut restore = previous.into_iter();
            for part in parts[..k].iter_mut() {
                if let Some(opt) = part.optimizer.as_mut() {
                    if let Some(s) = restore.next() {
                        let _ = opt.load_state(s);
                    }
                }
            }
            return Err(e);
        }
        previous.push(before);
    }
    for (part, part_values) in parts.iter_mut().zip(values) {
        for (p, v) in part.store.iter_mut().zip(part_values) {
            p.value_mut().copy_from_slice(&v);
        }
    }
    Ok(())
}

/// The values under `name`, which must have shape `dims`, the dtype of `S`
/// and no NaN or infinity: a checkpoint that passed its checksum may still
/// have been saved from a run that diverged, and resuming from it would
/// only spread the NaN.
fn checked_values<S: Scalar>(
    origin: &str,
    st: &SafeTensors<'_>,
    name: &str,
    dims: &[usize],
) -> Result<Vec<S>> {
    let view = st.tensor(name).map_err(|_| Error::NameMismatch {
        missing: vec![name.to_string()],
        unexpected: Vec::new(),
    })?;
    if view.shape() != dims {
        return Err(Error::ShapeMismatch {
            name: name.to_string(),
            expected: dims.to_vec(),
            found: view.shape().to_vec(),
        });
    }
    let values = decode::<S>(name, view.dtype(), view.data())?;
    if values.iter().any(|v| !v.to_f64().is_finite()) {
        return Err(Error::NonFinite {
            origin: origin.to_string(),
            name: name.to_string(),
        });
    }
    Ok(values)
}

fn optimizer_state<S: Scalar>(
    origin: &str,
    st: &SafeTensors<'_>,
    prefix: &str,
    store: &ParamStore<S>,
    opt_name: &str,
    saved_name: Option<&str>,
) -> Result<OptimizerState<S>> {
    if let Some(saved) = saved_name {
        if saved != opt_name {
            return Err(invalid(
                "checkpoint::load",
                format!("the checkpoint holds {saved} state but the optimizer is {opt_name}"),
            ));
        }
    }
    let step_key = format!("{prefix}{OPTIM_STEP_KEY}");
    let optim_prefix = format!("{prefix}{OPTIM_PREFIX}");
    let step_view = st.tensor(&step_key).map_err(|_| Error::NameMismatch {
        missing: vec![step_key.clone()],
        unexpected: Vec::new(),
    })?;
    if step_view.dtype() != Dtype::I64 || !step_view.shape().is_empty() {
        return Err(Error::DtypeMismatch {
            name: step_key.clone(),
            expected: "I64 of shape []".to_string(),
            found: format!("{} of shape {:?}", step_view.dtype(), step_view.shape()),
        });
    }
    let mut b = [0u8; 8];
    b.copy_from_slice(step_view.data());
    let step = u64::try_from(i64::from_le_bytes(b))
        .map_err(|_| invalid("checkpoint::load", "the optimizer step count is negative"))?;
    // Buffer kinds, in first-seen order of the keys `<prefix>optim/<param>/<buffer>`.
    let mut kinds: Vec<String> = Vec::new();
    let mut names: Vec<String> = st.names().into_iter().map(String::from).collect();
    names.sort();
    for key in &names {
        let Some(rest) = key.strip_prefix(optim_prefix.as_str()) else {
            continue;
        };
        if *key == step_key {
            continue;
        }
        let Some((param, kind)) = rest.rsplit_once('/') else {
            return Err(Error::NameMismatch {
                missing: Vec::new(),
                unexpected: vec![key.clone()],
            });
        };
        if store.get(param).is_none() {
            return Err(Error::NameMismatch {
                missing: Vec::new(),
                unexpected: vec![key.clone()],
            });
        }
        if !kinds.iter().any(|k| k == kind) {
            kinds.push(kind.to_string());
        }
    }
    let mut buffers = Vec::with_capacity(kinds.len());
    for kind in kinds {
        let mut per_param = Vec::with_capacity(store.len());
        for p in store.iter() {
            let key = format!("{optim_prefix}{}/{kind}", p.name());
            per_param.push(checked_values::<S>(origin, st, &key, p.dims())?);
        }
        buffers.push((kind, per_param));
    }
    Ok(OptimizerState { step, buffers })
}

/// Every tensor of a safetensors file as `S`, sorted by name: a reader for
/// files that are not a store's checkpoint (reference data such as
/// `param/<name>` and `grad/<name>`). Every tensor must have `S`'s dtype,
/// and the checksum must match when the file has one. Values are not
/// checked for finiteness: reference data may hold an infinity on purpose.
pub fn read_tensors<S: Scalar>(path: impl AsRef<Path>) -> Result<Vec<(String, Tensor<S>)>> {
    let path = path.as_ref();
    read_tensors_from_bytes(&path.display().to_string(), &read(path)?)
}

/// [`read_tensors`] over bytes in memory; `origin` names them in errors.
pub fn read_tensors_from_bytes<S: Scalar>(
    origin: &str,
    bytes: &[u8],
) -> Result<Vec<(String, Tensor<S>)>> {
    let st = open(origin, bytes)?.st;
    let mut names: Vec<&str> = st.names();
    names.sort();
    let mut out = Vec::with_capacity(names.len());
    for name in names {
        let view = st.tensor(name).map_err(|e| Error::Corrupt {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let data = decode::<S>(name, view.dtype(), view.data())?;
        out.push((name.to_string(), Tensor::from_vec(view.shape(), data)?));
    }
    Ok(out)
}
