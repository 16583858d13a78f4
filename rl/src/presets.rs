//! Per-env presets: the published tuned settings an algorithm starts from
//! on a given env, before a config file and `--set` overrides.
//!
//! They live in one data file, `rl/presets.toml` (compiled in), one table
//! per `[algo."env id"]`, each opening with the raw published entry in
//! comments: rl-baselines3-zoo's `hyperparams/*.yml` mapped onto drl's
//! field names for every pair it tunes among the registered envs, and
//! under `[algo.images]` the MinAtar settings, which apply to any env that
//! observes images `[C, H, W]` and has no table of its own. A table's
//! `steps` key is the run length its source trains for (rl-zoo's
//! `n_timesteps`), used when `--steps` is not given.

use crate::error::{Result, RlError};
use drl_envs::Space;
use std::sync::OnceLock;

/// The preset file, as compiled in.
pub const PRESETS_TOML: &str = include_str!("../presets.toml");

/// The table name under which the image-observation presets live.
pub const IMAGES: &str = "images";

/// One preset: where it comes from and the keys it sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Preset {
    /// What a run's config.toml records, e.g. `rl-zoo ppo LunarLander-v3`.
    pub name: String,
    /// The hyperparameters it sets (without `steps`).
    pub table: toml::Table,
    /// The run length its source trains for, if it names one.
    pub steps: Option<u64>,
}

fn presets() -> Result<&'static toml::Table> {
    static PARSED: OnceLock<std::result::Result<toml::Table, String>> = OnceLock::new();
    PARSED
        .get_or_init(|| {
            PRESETS_TOML
                .parse()
                .map_err(|e: toml::de::Error| e.to_string())
        })
        .as_ref()
        .map_err(|message| RlError::Config {
            key: "presets.toml".into(),
            message: message.clone(),
        })
}

/// The preset of `algo` on the env `env_id` whose observations are
/// `obs_space`: the env's own table, else the image table for image
/// observations, else none.
pub fn preset(algo: &str, env_id: &str, obs_space: &Space) -> Result<Option<Preset>> {
    let Some(tables) = presets()?.get(algo).and_then(|t| t.as_table()) else {
        return Ok(None);
    };
    let images = matches!(obs_space, Space::Box { shape, .. } if shape.len() == 3);
    let (key, name) = if tables.contains_key(env_id) {
        (env_id, format!("rl-zoo {algo} {env_id}"))
    } else if images && tables.contains_key(IMAGES) {
        (IMAGES, format!("MinAtar {algo} (image observations)"))
    } else {
        return Ok(None);
    };
    let mut table = tables[key]
        .as_table()
        .cloned()
        .ok_or_else(|| RlError::Config {
            key: format!("{algo}.{key}"),
            message: "a preset must be a table".into(),
        })?;
    let steps = match table.remove("steps") {
        Some(v) => Some(
            v.as_integer()
                .and_then(|n| u64::try_from(n).ok())
                .ok_or_else(|| RlError::Config {
                    key: format!("{algo}.{key}.steps"),
                    message: format!("{v} is not a number of env steps"),
                })?,
        ),
        None => None,
    };
    Ok(Some(Preset { name, table, steps }))
}

/// Every `(algo, env id)` pair with a preset of its own, in file order.
pub fn pairs() -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    for (algo, tables) in presets()? {
        if let Some(tables) = tables.as_table() {
            out.extend(
                tables
                    .keys()
                    .filter(|k| k.as_str() != IMAGES)
                    .map(|env| (algo.clone(), env.clone())),
            );
        }
    }
    Ok(out)
}

/// `algo`'s typed config as a run on `env` starts from it: the struct's
/// defaults with the env's preset laid over them, or the defaults alone
/// when the env has none (what `drl train ALGO --env ID` trains with
/// before a config file and `--set`). `C` must be `algo`'s config type.
pub fn config_for<C: crate::AlgoConfig>(algo: &str, env: &crate::EnvSource) -> Result<C> {
    let (obs_space, _) = env.spaces()?;
    match preset(algo, env.id(), &obs_space)? {
        Some(p) => crate::config::merge(
            &C::default(),
            &[crate::config::Layer {
                source: "the preset",
                table: &p.table,
            }],
        ),
        None => Ok(C::default()),
    }
}
