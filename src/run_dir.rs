//! A run directory and its files, as `drl train` writes them and `drl eval`,
//! `drl plot` and `drl train --resume` read them:
//!
//! | file | what it holds |
//! | --- | --- |
//! | [`CONFIG`] | the fully resolved config: algo, env, seed, steps, checkpoint interval, the preset and every hyperparameter ([`RunConfig`]) |
//! | [`METRICS`] | one row per finished episode: `global_step,wall_time_s,episode,episode_return,episode_length` ([`EpisodeRow`]), and on a multi-agent env `return_<agent>` per agent (`episode_return` is their mean) |
//! | [`LOSSES`] | one row per update: `global_step` and the agent's named metrics ([`LossLog`]) |
//! | [`CHECKPOINT`] | the agent's networks, optimizer state and counters (written by the agent) |
//! | [`REWARD_CURVE`] | episode return and its moving average against env steps |
//! | [`POLICY`] | for tabular agents on the grid world: the greedy policy, coloured by value |
//! | [`EVAL`] | one row per evaluation during training: `global_step,mean_return,std_return,mean_length` |
//! | [`BEST`] | the policy of the best evaluation so far |

use serde::{Deserialize, Serialize};
use std::fmt;
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};

/// The resolved config of a run.
pub const CONFIG: &str = "config.toml";
/// One row per episode.
pub const METRICS: &str = "metrics.csv";
/// One row per update.
pub const LOSSES: &str = "losses.csv";
/// The agent's checkpoint.
pub const CHECKPOINT: &str = "checkpoint.safetensors";
/// The reward curve.
pub const REWARD_CURVE: &str = "reward_curve.png";
/// The policy map of a tabular agent.
pub const POLICY: &str = "policy.png";
/// One row per evaluation during training.
pub const EVAL: &str = "eval.csv";
/// The policy of the best evaluation so far.
pub const BEST: &str = "best.safetensors";

/// What went wrong reading or writing a run directory's files.
#[derive(Debug)]
pub enum RunDirError {
    /// A file could not be read or written.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file's content is not what it should be.
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for RunDirError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunDirError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            RunDirError::Invalid { path, message } => write!(f, "{}: {message}", path.display()),
        }
    }
}

impl std::error::Error for RunDirError {}

/// Shorthand for results of this module.
pub type Result<T> = std::result::Result<T, RunDirError>;

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunDirError + '_ {
    move |source| RunDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The most bytes a config file may hold (every algorithm's is a few KB).
const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The text of a config file, refused beyond [`MAX_CONFIG_BYTES`] (so that
/// `--config /dev/zero` is an error, not a read until memory runs out).
fn read_bounded(path: &Path) -> Result<String> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(io_error(path))?;
    let mut bytes = Vec::new();
    file.take(MAX_CONFIG_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io_error(path))?;
    if bytes.len() as u64 > MAX_CONFIG_BYTES {
        return Err(invalid(
            path,
            format!("is larger than {MAX_CONFIG_BYTES} bytes, too large for a config file"),
        ));
    }
    String::from_utf8(bytes).map_err(|_| invalid(path, "is not UTF-8 text"))
}

fn invalid(path: &Path, message: impl Into<String>) -> RunDirError {
    RunDirError::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn csv_error(path: &Path) -> impl FnOnce(csv::Error) -> RunDirError + '_ {
    move |e| invalid(path, e.to_string())
}

/// A config file as `drl train --config` reads it: every run key optional,
/// hyperparameters in a `[hyperparameters]` table or at the top level, as
/// TOML values (typed from here on: they are merged onto the algorithm's
/// config struct, never turned back into text).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PartialConfig {
    /// The algorithm's name.
    pub algo: Option<String>,
    /// The env id.
    pub env: Option<String>,
    /// The seed.
    pub seed: Option<u64>,
    /// The env-step budget.
    pub steps: Option<u64>,
    /// Env steps between checkpoints.
    pub checkpoint_every: Option<u64>,
    /// Env steps between evaluations during training (0: none).
    pub eval_every: Option<u64>,
    /// Episodes per evaluation during training.
    pub eval_episodes: Option<u64>,
    /// The preset the run started from (`"none"`: no preset).
    pub preset: Option<String>,
    /// The run's id (a run's own config.toml; a new run takes a new one).
    pub run_id: Option<String>,
    /// Hyperparameters, in file order.
    pub hyperparameters: toml::Table,
}

impl PartialConfig {
    /// Parses a config file's text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<PartialConfig> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            invalid(
                path,
                format!("not valid TOML: {}", one_line(&e.to_string())),
            )
        })?;
        let mut config = PartialConfig::default();
        let string = |key: &str, v: &toml::Value| -> Result<String> {
            v.as_str()
                .map(str::to_string)
                .ok_or_else(|| invalid(path, format!("`{key}` must be a string")))
        };
        let count = |key: &str, v: &toml::Value| -> Result<u64> {
            v.as_integer()
                .and_then(|i| u64::try_from(i).ok())
                .ok_or_else(|| invalid(path, format!("`{key}` must be a non-negative integer")))
        };
        for (key, value) in table {
            match key.as_str() {
                "algo" => config.algo = Some(string(&key, &value)?),
                "env" => config.env = Some(string(&key, &value)?),
                "seed" => config.seed = Some(count(&key, &value)?),
                "steps" => config.steps = Some(count(&key, &value)?),
                "checkpoint_every" => config.checkpoint_every = Some(count(&key, &value)?),
                "eval_every" => config.eval_every = Some(count(&key, &value)?),
                "eval_episodes" => config.eval_episodes = Some(count(&key, &value)?),
                "preset" => config.preset = Some(string(&key, &value)?),
                "run_id" => config.run_id = Some(string(&key, &value)?),
                "hyperparameters" => match value {
                    toml::Value::Table(inner) => config.hyperparameters.extend(inner),
                    _ => return Err(invalid(path, "`hyperparameters` must be a table")),
                },
                _ => {
                    config.hyperparameters.insert(key, value);
                }
            }
        }
        Ok(config)
    }

    /// Reads and parses a config file.
    pub fn read(path: &Path) -> Result<PartialConfig> {
        let text = read_bounded(path)?;
        PartialConfig::parse(&text, path)
    }
}

/// The first line of a (possibly multi-line) message.
fn one_line(message: &str) -> String {
    let mut parts = message.lines().map(str::trim).filter(|l| !l.is_empty());
    let first = parts.next().unwrap_or("").to_string();
    match parts.find(|l| !l.contains('|') && !l.starts_with('^')) {
        Some(more) if first.starts_with("TOML parse error") => format!("{first}: {more}"),
        _ => first,
    }
}

/// The fully resolved config of a run, as `config.toml` holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct RunConfig {
    /// The algorithm's name.
    pub algo: String,
    /// The env id.
    pub env: String,
    /// The seed.
    pub seed: u64,
    /// The env-step budget.
    pub steps: u64,
    /// Env steps between checkpoints.
    pub checkpoint_every: u64,
    /// Env steps between evaluations during training (0: none).
    pub eval_every: u64,
    /// Episodes per evaluation during training.
    pub eval_episodes: u64,
    /// The preset the run started from, if any.
    pub preset: Option<String>,
    /// The run's id, which its checkpoints carry (`None` for runs written
    /// before runs had ids).
    pub run_id: Option<String>,
    /// Every hyperparameter of the agent: its config struct serialized.
    pub hyperparameters: toml::Table,
}

/// The `preset` value of a run that started from none.
pub const NO_PRESET: &str = "none";

impl RunConfig {
    /// The config as TOML, each hyperparameter preceded by its doc line
    /// from `docs`.
    pub fn to_toml(&self, docs: &[drl_rl::config::FieldDoc]) -> String {
        let mut out = String::new();
        out.push_str("# The resolved config of a drl run; `drl train --config` takes this file.\n");
        out.push_str(&format!(
            "algo = {}\n",
            toml::Value::from(self.algo.as_str())
        ));
        out.push_str(&format!("env = {}\n", toml::Value::from(self.env.as_str())));
        out.push_str(&format!("seed = {}\n", self.seed));
        out.push_str(&format!("steps = {}\n", self.steps));
        out.push_str(&format!("checkpoint_every = {}\n", self.checkpoint_every));
        out.push_str(&format!("eval_every = {}\n", self.eval_every));
        out.push_str(&format!("eval_episodes = {}\n", self.eval_episodes));
        out.push_str(&format!(
            "preset = {}\n",
            toml::Value::from(self.preset.as_deref().unwrap_or(NO_PRESET))
        ));
        if let Some(id) = &self.run_id {
            out.push_str(&format!("run_id = {}\n", toml::Value::from(id.as_str())));
        }
        out.push_str("\n[hyperparameters]\n");
        out.push_str(&hyperparameters_toml(&self.hyperparameters, docs));
        out
    }

    /// Parses what [`RunConfig::to_toml`] wrote; every run key is required.
    pub fn parse(text: &str, path: &Path) -> Result<RunConfig> {
        let partial = PartialConfig::parse(text, path)?;
        let missing = |key: &str| invalid(path, format!("`{key}` is missing"));
        Ok(RunConfig {
            algo: partial.algo.ok_or_else(|| missing("algo"))?,
            env: partial.env.ok_or_else(|| missing("env"))?,
            seed: partial.seed.ok_or_else(|| missing("seed"))?,
            steps: partial.steps.ok_or_else(|| missing("steps"))?,
            checkpoint_every: partial
                .checkpoint_every
                .unwrap_or(partial.steps.unwrap_or(1)),
            eval_every: partial.eval_every.unwrap_or(0),
            eval_episodes: partial.eval_episodes.unwrap_or(10),
            preset: partial.preset.filter(|p| p != NO_PRESET),
            run_id: partial.run_id,
            hyperparameters: partial.hyperparameters,
        })
    }

    /// Reads `dir/config.toml`.
    pub fn read(dir: &Path) -> Result<RunConfig> {
        let path = dir.join(CONFIG);
        let text = read_bounded(&path)?;
        RunConfig::parse(&text, &path)
    }

    /// Writes `dir/config.toml` atomically, with each field's doc.
    pub fn write(&self, dir: &Path, docs: &[drl_rl::config::FieldDoc]) -> Result<()> {
        write_atomic(&dir.join(CONFIG), self.to_toml(docs).as_bytes())
    }
}

/// Hyperparameters as TOML lines, each preceded by its doc (from `docs`,
/// by name) as a comment.
pub fn hyperparameters_toml(table: &toml::Table, docs: &[drl_rl::config::FieldDoc]) -> String {
    let mut out = String::new();
    for (name, value) in table {
        if let Some(doc) = docs.iter().find(|d| d.name == name) {
            out.push_str(&format!("# {}\n", doc.doc.trim()));
        }
        out.push_str(&format!("{} = {}\n", toml_key(name), value));
    }
    out
}

fn toml_key(name: &str) -> String {
    if !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        name.to_string()
    } else {
        toml::Value::from(name).to_string()
    }
}

/// Writes `bytes` to `path` through a temporary file of its own, synced,
/// then a rename, so a reader never sees half a file and a failure leaves
/// no temporary behind (the one atomic write, shared with checkpoints).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    drl_nn::checkpoint::write_atomic(path, bytes).map_err(|e| match e {
        drl_nn::Error::Io { path, source } => RunDirError::Io { path, source },
        other => invalid(path, other.to_string()),
    })
}

/// The bytes of `text` up to and including its last newline: a CSV file's
/// whole rows, without a row torn by a crash or a full disk mid-write.
fn whole_rows(text: &str) -> &str {
    match text.rfind('\n') {
        Some(end) => &text[..=end],
        None => "",
    }
}

/// Drops a torn last row of a CSV file (its bytes after the last newline),
/// keeping every whole one; returns how many bytes were dropped.
pub fn repair_torn_tail(path: &Path) -> Result<usize> {
    if !path.exists() {
        return Ok(0);
    }
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    let whole = whole_rows(&text).len();
    if whole < text.len() {
        write_atomic(path, &text.as_bytes()[..whole])?;
    }
    Ok(text.len() - whole)
}

/// An exclusive lock on a run directory, held while a run writes to it.
/// The OS releases it when the process ends, however it ends.
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

/// The lock file of a run directory.
pub const LOCK: &str = ".lock";

impl RunLock {
    /// Takes the lock of `dir`, or says who holds it. The holder's process
    /// id and start time are written into the lock file for that message.
    pub fn acquire(dir: &Path) -> std::result::Result<RunLock, String> {
        let path = dir.join(LOCK);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        match file.try_lock() {
            Ok(()) => {
                use std::io::{Seek, Write};
                let now = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs());
                let _ = file.set_len(0);
                let _ = file.seek(std::io::SeekFrom::Start(0));
                let _ = writeln!(file, "pid {} since unix time {now}", std::process::id());
                let _ = file.sync_all();
                Ok(RunLock { _file: file })
            }
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                Err(format!(
                    "{} is in use by another drl run ({}); wait for it or choose another --out",
                    dir.display(),
                    holder.trim()
                ))
            }
            Err(std::fs::TryLockError::Error(e)) => {
                Err(format!("cannot lock {}: {e}", path.display()))
            }
        }
    }
}

/// One finished episode, a row of `metrics.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Env steps so far (over all parallel envs) when it ended.
    pub global_step: u64,
    /// Seconds since the run started (summed over resumed sessions).
    pub wall_time_s: f64,
    /// The episode's number, from 1.
    pub episode: u64,
    /// The sum of its rewards.
    pub episode_return: f64,
    /// Its number of steps.
    pub episode_length: u64,
}

/// Appends rows to `metrics.csv`.
pub struct MetricsLog {
    path: PathBuf,
    writer: csv::Writer<File>,
}

impl MetricsLog {
    /// Creates (or truncates) the file and writes its header: the five
    /// columns of [`EpisodeRow`], then for a multi-agent env one
    /// `return_<agent>` column per agent of `agents`.
    pub fn create(path: &Path, agents: &[String]) -> Result<MetricsLog> {
        let file = File::create(path).map_err(io_error(path))?;
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        let mut header: Vec<String> = [
            "global_step",
            "wall_time_s",
            "episode",
            "episode_return",
            "episode_length",
        ]
        .map(String::from)
        .to_vec();
        header.extend(agents.iter().map(|a| format!("return_{a}")));
        writer.write_record(&header).map_err(csv_error(path))?;
        Ok(MetricsLog {
            path: path.to_path_buf(),
            writer,
        })
    }

    /// Opens an existing file to append rows (creating it with a header for
    /// `agents` if it does not exist).
    pub fn append(path: &Path, agents: &[String]) -> Result<MetricsLog> {
        if !path.exists() {
            return MetricsLog::create(path, agents);
        }
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io_error(path))?;
        let writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file);
        Ok(MetricsLog {
            path: path.to_path_buf(),
            writer,
        })
    }

    /// Appends one row, with each agent's return of the episode for a
    /// multi-agent env (`agent_returns` empty otherwise).
    pub fn push(&mut self, row: &EpisodeRow, agent_returns: &[f64]) -> Result<()> {
        let mut record = vec![
            row.global_step.to_string(),
            row.wall_time_s.to_string(),
            row.episode.to_string(),
            row.episode_return.to_string(),
            row.episode_length.to_string(),
        ];
        record.extend(agent_returns.iter().map(f64::to_string));
        self.writer
            .write_record(&record)
            .map_err(csv_error(&self.path))
    }

    /// Flushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush().map_err(io_error(&self.path))
    }
}

/// Reads every row of a `metrics.csv`.
pub fn read_metrics(path: &Path) -> Result<Vec<EpisodeRow>> {
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    let mut reader = csv::Reader::from_reader(whole_rows(&text).as_bytes());
    reader
        .deserialize()
        .collect::<std::result::Result<Vec<EpisodeRow>, _>>()
        .map_err(csv_error(path))
}

/// Appends rows to `losses.csv`: `global_step` and one column per metric
/// name. A name that first appears after rows were written widens the file
/// (earlier rows get an empty cell).
pub struct LossLog {
    path: PathBuf,
    columns: Vec<String>,
    writer: Option<csv::Writer<File>>,
}

impl LossLog {
    /// A log that creates (or truncates) the file at its first row.
    pub fn create(path: &Path) -> Result<LossLog> {
        File::create(path).map_err(io_error(path))?;
        Ok(LossLog {
            path: path.to_path_buf(),
            columns: Vec::new(),
            writer: None,
        })
    }

    /// A log that appends to an existing file, keeping its columns.
    pub fn append(path: &Path) -> Result<LossLog> {
        let (columns, rows) = match read_table(path) {
            Ok(table) => table,
            Err(RunDirError::Io { source, .. })
                if source.kind() == std::io::ErrorKind::NotFound =>
            {
                return LossLog::create(path)
            }
            Err(e) => return Err(e),
        };
        let metrics: Vec<String> = columns.into_iter().skip(1).collect();
        let mut log = LossLog {
            path: path.to_path_buf(),
            columns: metrics,
            writer: None,
        };
        if !log.columns.is_empty() || !rows.is_empty() {
            let file = OpenOptions::new()
                .append(true)
                .open(path)
                .map_err(io_error(path))?;
            log.writer = Some(
                csv::WriterBuilder::new()
                    .has_headers(false)
                    .from_writer(file),
            );
        }
        Ok(log)
    }

    /// The metric names, in column order (without `global_step`).
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// Appends one update's metrics.
    pub fn push(&mut self, global_step: u64, metrics: &[(&str, f64)]) -> Result<()> {
        let new: Vec<&str> = metrics
            .iter()
            .map(|(name, _)| *name)
            .filter(|name| !self.columns.iter().any(|c| c == name))
            .collect();
        if self.writer.is_none() || !new.is_empty() {
            self.widen(&new)?;
        }
        let mut record = Vec::with_capacity(self.columns.len() + 1);
        record.push(global_step.to_string());
        for column in &self.columns {
            record.push(
                metrics
                    .iter()
                    .find(|(name, _)| name == column)
                    .map(|(_, v)| format!("{v}"))
                    .unwrap_or_default(),
            );
        }
        let path = &self.path;
        match self.writer.as_mut() {
            Some(w) => w.write_record(&record).map_err(csv_error(path)),
            None => Ok(()),
        }
    }

    /// Rewrites the file with the extra columns `new`, keeping its rows.
    fn widen(&mut self, new: &[&str]) -> Result<()> {
        if let Some(w) = self.writer.as_mut() {
            w.flush().map_err(io_error(&self.path))?;
        }
        self.writer = None;
        let rows = if self.path.exists() {
            read_table(&self.path)?.1
        } else {
            Vec::new()
        };
        self.columns.extend(new.iter().map(|s| s.to_string()));
        let mut header = vec!["global_step".to_string()];
        header.extend(self.columns.iter().cloned());
        let file = File::create(&self.path).map_err(io_error(&self.path))?;
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_writer(file);
        writer
            .write_record(&header)
            .map_err(csv_error(&self.path))?;
        for mut row in rows {
            row.resize(header.len(), String::new());
            writer.write_record(&row).map_err(csv_error(&self.path))?;
        }
        self.writer = Some(writer);
        Ok(())
    }

    /// Flushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<()> {
        match self.writer.as_mut() {
            Some(w) => w.flush().map_err(io_error(&self.path)),
            None => Ok(()),
        }
    }
}

/// Reads a CSV file as its header and its rows of text cells.
pub fn read_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>)> {
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(whole_rows(&text).as_bytes());
    let mut records = reader.records();
    let header = match records.next() {
        Some(r) => r
            .map_err(csv_error(path))?
            .iter()
            .map(str::to_string)
            .collect(),
        None => Vec::new(),
    };
    let rows = records
        .map(|r| r.map(|r| r.iter().map(str::to_string).collect()))
        .collect::<std::result::Result<Vec<Vec<String>>, _>>()
        .map_err(csv_error(path))?;
    Ok((header, rows))
}

/// Drops the rows of a CSV file whose first column (`global_step`) is
/// above `step`: what a resumed run does to what the interrupted session
/// logged after its last checkpoint. A missing file is left missing.
pub fn truncate_after(path: &Path, step: u64) -> Result<()> {
    if !path.exists() {
        return Ok(());
    }
    let (header, rows) = read_table(path)?;
    let kept: Vec<&Vec<String>> = rows
        .iter()
        .filter(|r| {
            r.first()
                .and_then(|s| s.parse::<u64>().ok())
                .is_some_and(|s| s <= step)
        })
        .collect();
    if kept.len() == rows.len() {
        return Ok(());
    }
    let mut writer = csv::WriterBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_writer(Vec::new());
    if !header.is_empty() {
        writer.write_record(&header).map_err(csv_error(path))?;
    }
    for row in kept {
        writer.write_record(row).map_err(csv_error(path))?;
    }
    let bytes = writer
        .into_inner()
        .map_err(|e| invalid(path, e.to_string()))?;
    write_atomic(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("drl-run-dir-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn run_config_round_trips_with_typed_values() {
        let mut hyperparameters = toml::Table::new();
        hyperparameters.insert("learning_rate".into(), toml::Value::Float(2.5e-4));
        hyperparameters.insert("exploration".into(), toml::Value::from("linear"));
        hyperparameters.insert("total_timesteps".into(), toml::Value::from("auto"));
        let config = RunConfig {
            algo: "dqn".into(),
            env: "CartPole-v1".into(),
            seed: 3,
            steps: 1000,
            checkpoint_every: 100,
            eval_every: 0,
            eval_episodes: 10,
            preset: Some("rl-zoo dqn CartPole-v1".into()),
            run_id: Some("0123456789abcdef".into()),
            hyperparameters,
        };
        let docs = [drl_rl::config::FieldDoc {
            name: "learning_rate",
            doc: " Adam's step size.",
        }];
        let text = config.to_toml(&docs);
        assert!(
            text.contains("# Adam's step size.\nlearning_rate = 0.00025\n"),
            "{text}"
        );
        let back = RunConfig::parse(&text, Path::new("config.toml")).unwrap();
        assert_eq!(back, config);
    }

    #[test]
    fn partial_config_takes_flat_and_table_hyperparameters() {
        let text = "algo = \"dqn\"\nbuffer_size = 100\n[hyperparameters]\ngamma = 0.9\n";
        let c = PartialConfig::parse(text, Path::new("c.toml")).unwrap();
        assert_eq!(c.algo.as_deref(), Some("dqn"));
        assert_eq!(c.hyperparameters.len(), 2);
        assert_eq!(c.hyperparameters["gamma"], toml::Value::Float(0.9));
        let err = PartialConfig::parse("algo = [", Path::new("c.toml")).unwrap_err();
        assert!(err.to_string().contains("not valid TOML"), "{err}");
        assert!(!err.to_string().contains('\n'), "{err}");
    }

    #[test]
    fn loss_log_widens_and_truncates() {
        let dir = tmp("losses");
        let path = dir.join(LOSSES);
        let mut log = LossLog::create(&path).unwrap();
        log.push(10, &[("epsilon", 0.5)]).unwrap();
        log.push(20, &[("epsilon", 0.4), ("td_loss", 1.5)]).unwrap();
        log.flush().unwrap();
        let (header, rows) = read_table(&path).unwrap();
        assert_eq!(header, ["global_step", "epsilon", "td_loss"]);
        assert_eq!(rows[0], ["10", "0.5", ""]);
        assert_eq!(rows[1], ["20", "0.4", "1.5"]);
        drop(log);
        truncate_after(&path, 15).unwrap();
        let mut log = LossLog::append(&path).unwrap();
        assert_eq!(log.columns(), ["epsilon", "td_loss"]);
        log.push(30, &[("td_loss", 2.0)]).unwrap();
        log.flush().unwrap();
        let (_, rows) = read_table(&path).unwrap();
        assert_eq!(rows, vec![vec!["10", "0.5", ""], vec!["30", "", "2"]]);
    }

    #[test]
    fn metrics_log_appends() {
        let dir = tmp("metrics");
        let path = dir.join(METRICS);
        let row = EpisodeRow {
            global_step: 5,
            wall_time_s: 0.25,
            episode: 1,
            episode_return: -3.0,
            episode_length: 5,
        };
        let mut log = MetricsLog::create(&path, &[]).unwrap();
        log.push(&row, &[]).unwrap();
        log.flush().unwrap();
        drop(log);
        let mut log = MetricsLog::append(&path, &[]).unwrap();
        log.push(&EpisodeRow { episode: 2, ..row }, &[]).unwrap();
        log.flush().unwrap();
        let rows = read_metrics(&path).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].episode, 2);
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.starts_with("global_step,wall_time_s,episode,episode_return,episode_length\n"));
    }

    #[test]
    fn metrics_of_a_multi_agent_run_have_a_return_column_per_agent() {
        let dir = tmp("metrics-agents");
        let path = dir.join(METRICS);
        let agents = ["agent_0".to_string(), "agent_1".to_string()];
        let mut log = MetricsLog::create(&path, &agents).unwrap();
        let row = EpisodeRow {
            global_step: 25,
            wall_time_s: 0.5,
            episode: 1,
            episode_return: -2.5,
            episode_length: 25,
        };
        log.push(&row, &[-2.0, -3.0]).unwrap();
        log.flush().unwrap();
        let (header, rows) = read_table(&path).unwrap();
        assert_eq!(header[5..], ["return_agent_0", "return_agent_1"]);
        assert_eq!(rows[0][3..], ["-2.5", "25", "-2", "-3"]);
        // The episode rows still read as before: extra columns are ignored.
        assert_eq!(read_metrics(&path).unwrap(), vec![row]);
    }

    mod fuzz {
        //! Loaders of outside data never panic, and what they accept from a
        //! damaged file is only what was whole in it.
        use super::super::*;
        use proptest::prelude::*;

        const CONFIG_TOML: &str = "algo = \"dqn\"\nenv = \"CartPole-v1\"\nseed = 3\nsteps = 1000\ncheckpoint_every = 100\npreset = \"none\"\n\n[hyperparameters]\nlearning_rate = 0.001\nnet_arch = [64, 64]\ntotal_timesteps = \"auto\"\n";

        const METRICS_CSV: &str = "global_step,wall_time_s,episode,episode_return,episode_length\n10,0.1,1,10.0,10\n25,0.2,2,15.0,15\n40,0.3,3,15.0,15\n";

        fn flip(text: &str, at: usize, bit: u8) -> Vec<u8> {
            let mut bytes = text.as_bytes().to_vec();
            let i = at % bytes.len();
            bytes[i] ^= 1 << (bit % 8);
            bytes
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(256))]

            #[test]
            fn config_files_never_panic(cut in 0usize..300, at in 0usize..300, bit in 0u8..8) {
                let path = Path::new("config.toml");
                let cut = cut.min(CONFIG_TOML.len());
                let _ = RunConfig::parse(&CONFIG_TOML[..cut], path);
                let flipped = String::from_utf8_lossy(&flip(CONFIG_TOML, at, bit)).into_owned();
                let _ = RunConfig::parse(&flipped, path);
                let _ = PartialConfig::parse(&flipped, path);
            }

            #[test]
            fn a_cut_metrics_file_reads_as_its_whole_rows(cut in 0usize..200) {
                let dir = std::env::temp_dir().join(format!("drl-fuzz-{}-{cut}", std::process::id()));
                std::fs::create_dir_all(&dir).unwrap();
                let path = dir.join(METRICS);
                let cut = cut.min(METRICS_CSV.len());
                std::fs::write(&path, &METRICS_CSV[..cut]).unwrap();
                let whole = METRICS_CSV[..cut].matches('\n').count().saturating_sub(1);
                match read_metrics(&path) {
                    Ok(rows) => prop_assert_eq!(rows.len(), whole),
                    Err(e) => prop_assert!(!e.to_string().is_empty()),
                }
                prop_assert!(repair_torn_tail(&path).is_ok());
                let text = std::fs::read_to_string(&path).unwrap();
                prop_assert!(text.is_empty() || text.ends_with('\n'));
                std::fs::remove_dir_all(&dir).ok();
            }

            #[test]
            fn a_damaged_metrics_file_never_panics(at in 0usize..200, bit in 0u8..8) {
                let dir = std::env::temp_dir().join(format!("drl-fuzz-flip-{}-{at}-{bit}", std::process::id()));
                std::fs::create_dir_all(&dir).unwrap();
                let path = dir.join(METRICS);
                std::fs::write(&path, flip(METRICS_CSV, at, bit)).unwrap();
                let _ = read_metrics(&path);
                let _ = read_table(&path);
                let _ = truncate_after(&path, 20);
                std::fs::remove_dir_all(&dir).ok();
            }
        }
    }
}
