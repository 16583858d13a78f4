//! Typed configs: every algorithm keeps its hyperparameters in one plain
//! struct with serde derives, a default and a doc line (with its unit) per
//! field. The layers a run is configured by — the defaults, a per-env
//! preset, a `--config` file, `--set` overrides — are TOML tables merged
//! once onto that struct ([`merge`]); what a run records is the struct
//! serialized ([`to_table`]). No value crosses as text more than once: a
//! `--set key=value` is read as a TOML value ([`value_from_text`]) and is
//! from then on typed.
//!
//! Fields whose value follows the run length are [`Horizon`]s: `"auto"`
//! (the default) spans the run's `--steps`, a number pins it. This is the
//! one run-length rule; [`Horizon::resolve`] applies it.

use crate::error::{Result, RlError};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The env steps a schedule spans (a learning-rate anneal, an ε decay).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Horizon {
    /// The run's own length (`drl train --steps`), written `"auto"`.
    #[default]
    Auto,
    /// This many env steps, whatever the run's length.
    Steps(u64),
}

impl Horizon {
    /// The span in env steps for a run of `run_length` steps.
    pub fn resolve(self, run_length: u64) -> u64 {
        match self {
            Horizon::Auto => run_length,
            Horizon::Steps(n) => n,
        }
    }
}

impl Serialize for Horizon {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Horizon::Auto => serializer.serialize_str("auto"),
            Horizon::Steps(n) => serializer.serialize_u64(*n),
        }
    }
}

impl<'de> Deserialize<'de> for Horizon {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Horizon;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\" or a number of env steps")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<Horizon, E> {
                match v {
                    "auto" => Ok(Horizon::Auto),
                    other => Err(E::custom(format!(
                        "`{other}` is neither \"auto\" nor a number of env steps"
                    ))),
                }
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Horizon, E> {
                // A schedule over 0 steps would hold its final value (a
                // learning rate of 0) for the whole run.
                if v == 0 {
                    return Err(E::custom("a schedule must span at least 1 env step, got 0"));
                }
                Ok(Horizon::Steps(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Horizon, E> {
                match u64::try_from(v) {
                    Ok(steps) => self.visit_u64(steps),
                    Err(_) => Err(E::custom(format!("{v} env steps is negative"))),
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// One field's documentation, as `drl algos --defaults` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldDoc {
    /// The field's name, as CleanRL / SB3 name it.
    pub name: &'static str,
    /// What it means, with its unit.
    pub doc: &'static str,
}

/// An algorithm's config struct.
pub trait AlgoConfig:
    Serialize + DeserializeOwned + Default + Clone + std::fmt::Debug + Send + 'static
{
    /// Every field's doc line, in declaration order.
    fn docs() -> &'static [FieldDoc];
    /// Checks the ranges its fields must respect, each and together.
    fn validate(&self) -> Result<()>;
}

/// A config serialized as a TOML table, in field order.
pub fn to_table<C: Serialize>(config: &C) -> Result<toml::Table> {
    match toml::Value::try_from(config) {
        Ok(toml::Value::Table(table)) => Ok(table),
        Ok(_) => Err(config_error("config", "does not serialize as a table")),
        Err(e) => Err(config_error("config", e.to_string())),
    }
}

/// One layer of a run's configuration: where it comes from (for errors)
/// and its keys.
#[derive(Debug, Clone, Copy)]
pub struct Layer<'a> {
    /// `"the preset"`, `"the config file"`, `"--set"`, …
    pub source: &'a str,
    /// The keys it sets.
    pub table: &'a toml::Table,
}

/// `base` with every layer's keys laid over it in order, then validated.
/// A key the config does not have is an error that suggests the nearest
/// names; a value of the wrong type names its key.
pub fn merge<C: AlgoConfig>(base: &C, layers: &[Layer<'_>]) -> Result<C> {
    let defaults = to_table(base)?;
    let mut merged = defaults.clone();
    for layer in layers {
        for (key, value) in layer.table {
            if !defaults.contains_key(key) {
                return Err(unknown_key(key, layer.source, defaults.keys()));
            }
            merged.insert(key.clone(), value.clone());
        }
    }
    let config: C = from_table(&merged).map_err(|message| {
        // Find the key at fault: the first whose value alone breaks the defaults.
        let culprit = merged.iter().find(|(key, value)| {
            let mut one = defaults.clone();
            one.insert((*key).clone(), (*value).clone());
            from_table::<C>(&one).is_err()
        });
        match culprit {
            Some((key, value)) => config_error(key, format!("{value} is not valid: {message}")),
            None => config_error("config", message),
        }
    })?;
    config.validate()?;
    Ok(config)
}

fn from_table<C: DeserializeOwned>(table: &toml::Table) -> std::result::Result<C, String> {
    toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())
}

/// A `--set` value read as TOML (`1e-3`, `true`, `[64, 64]`, `"adam"`,
/// `{ pi = [64], vf = [256] }`); text
/// that is not a TOML value is a string (`adam`), and a bare list of
/// numbers (`64,64`) an array.
pub fn value_from_text(text: &str) -> toml::Value {
    let text = text.trim();
    let parse = |t: &str| -> Option<toml::Value> {
        let table: toml::Table = format!("v = {t}").parse().ok()?;
        match table.get("v")? {
            toml::Value::Datetime(_) => None,
            value => Some(value.clone()),
        }
    };
    parse(text)
        .or_else(|| {
            text.contains(',')
                .then(|| parse(&format!("[{text}]")))
                .flatten()
        })
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// `key=value` pairs as one TOML table (later pairs win).
pub fn overrides_table(pairs: &[(String, String)]) -> toml::Table {
    pairs
        .iter()
        .map(|(k, v)| (k.clone(), value_from_text(v)))
        .collect()
}

fn config_error(key: &str, message: impl Into<String>) -> RlError {
    RlError::Config {
        key: key.to_string(),
        message: message.into(),
    }
}

fn unknown_key<'a>(key: &str, source: &str, known: impl Iterator<Item = &'a String>) -> RlError {
    let known: Vec<&str> = known.map(String::as_str).collect();
    let near = crate::registry::nearest(key, known.iter().copied());
    let hint = if near.is_empty() {
        format!("known: {}", known.join(", "))
    } else {
        format!("did you mean {}?", near.join(", "))
    };
    config_error(
        key,
        format!("no such hyperparameter (from {source}); {hint}"),
    )
}

/// An error for a value outside its range.
pub fn out_of_range(key: &str, message: impl Into<String>) -> RlError {
    config_error(key, message)
}

pub mod ranges;

/// Checks that every `(key, value)` is a finite number above 0.
pub fn positive(fields: &[(&str, f64)]) -> Result<()> {
    // NaN fails every check: `v > 0.0` is false for it.
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((key, v)) => Err(out_of_range(
            key,
            format!("must be a finite number > 0, got {v}"),
        )),
        None => Ok(()),
    }
}

/// Checks that every `(key, value)` is a finite number at least 0.
pub fn non_negative(fields: &[(&str, f64)]) -> Result<()> {
    match fields.iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
        Some((key, v)) => Err(out_of_range(
            key,
            format!("must be a finite number ≥ 0, got {v}"),
        )),
        None => Ok(()),
    }
}

/// The most envs a run steps side by side.
pub const MAX_ENVS: u64 = 65_536;

/// The most times one update may repeat its work: epochs, CEM rounds,
/// planning steps, gradient steps per round. (Each repeat is one pass of
/// the algorithm's own work; far beyond this, one env step would take
/// hours.)
pub const MAX_REPEATS: u64 = 100_000;

/// The most items one size-like field may ask for (a batch, a population,
/// a horizon, options, ensemble members), before the memory check adds up
/// what they hold together.
pub const MAX_ITEMS: u64 = 1 << 24;

/// Checks that every `(key, value)` lies in [0, 1].
pub fn unit_interval(fields: &[(&str, f64)]) -> Result<()> {
    match fields.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
        Some((key, v)) => Err(out_of_range(key, format!("must be in [0, 1], got {v}"))),
        None => Ok(()),
    }
}

/// Checks that a minibatch fits the replay buffer it is drawn from.
pub fn batch_fits(batch_size: usize, buffer_size: usize) -> Result<()> {
    if batch_size > buffer_size {
        return Err(out_of_range(
            "batch_size",
            format!("{batch_size} is more than the buffer holds (buffer_size {buffer_size})"),
        ));
    }
    Ok(())
}

/// Declares a config struct: each field with its type, default, doc (say
/// the unit there) and, after `=>`, the range it must lie in (`positive`,
/// `non_negative`, `unit_interval`, `fraction`, `finite`, `count(max)` or
/// `up_to(max)`); derives serde, `Default`, `Clone`
/// and [`AlgoConfig`], whose `validate` checks each range and then, when
/// the struct names one after `also`, a method of the checks that involve
/// several fields. After the fields, each `flatten name: Type = default;`
/// embeds a group of settings several algorithms share (its keys stay at
/// the top level, as SB3 names them).
macro_rules! config_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( #[doc = $doc:literal] $field:ident : $t:ty = $default:expr $(=> $range:ident $(($($arg:expr),+))?)? ),* $(,)?
        }
        $(flatten $group:ident : $gt:ty = $gdefault:expr;)*
        $(also $check:ident;)?
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(default)]
        pub struct $name {
            $( #[doc = $doc] pub $field: $t, )*
            $(
                #[doc = concat!("The settings of [`", stringify!($gt), "`], at the top level.")]
                #[serde(flatten)]
                pub $group: $gt,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* $( $group: $gdefault, )* }
            }
        }

        impl $crate::config::AlgoConfig for $name {
            fn docs() -> &'static [$crate::config::FieldDoc] {
                static DOCS: std::sync::OnceLock<Vec<$crate::config::FieldDoc>> =
                    std::sync::OnceLock::new();
                DOCS.get_or_init(|| {
                    #[allow(unused_mut)]
                    let mut docs = vec![$( $crate::config::FieldDoc { name: stringify!($field), doc: $doc }, )*];
                    $( docs.extend_from_slice(<$gt as $crate::config::AlgoConfig>::docs()); )*
                    docs
                })
            }
            fn validate(&self) -> $crate::Result<()> {
                $($( $crate::config::ranges::$range(stringify!($field), &self.$field $($(, $arg)+)?)?; )?)*
                $( $crate::config::AlgoConfig::validate(&self.$group)?; )*
                $( self.$check()?; )?
                Ok(())
            }
        }
    };
}
pub(crate) use config_struct;

/// Writes the two methods every learner trait asks of an algorithm: its
/// name (`algo`) and its config serialized (`config`, from the field that
/// holds its typed config).
macro_rules! named_config {
    ($name:expr, $($config:ident).+) => {
        fn algo(&self) -> &'static str {
            $name
        }
        fn config(&self) -> $crate::Result<toml::Table> {
            $crate::config::to_table(&self.$($config).+)
        }
    };
}
pub(crate) use named_config;

/// Declares a closed set of values for a config field, serialized as the
/// given lowercase names, with a `Display` that writes them.
macro_rules! config_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident { $( #[doc = $doc:literal] $variant:ident = $text:literal ),* $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
        pub enum $name {
            $( #[doc = $doc] #[serde(rename = $text)] $variant, )*
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(match self { $( $name::$variant => $text, )* })
            }
        }
    };
}
pub(crate) use config_enum;

config_enum! {
    /// The optimizer of an algorithm that offers a choice.
    pub enum OptimizerKind {
        /// Adam (Kingma & Ba 2015).
        Adam = "adam",
        /// RMSprop (Tieleman & Hinton 2012), PyTorch's form.
        RmsProp = "rmsprop",
    }
}

impl OptimizerKind {
    /// The optimizer at step size `lr` with ε `eps` (Adam: in the
    /// denominator; RMSprop: added to √v), RMSprop's smoothing `alpha` and
    /// centring.
    pub fn build(
        self,
        lr: f64,
        eps: f64,
        alpha: f64,
        centered: bool,
    ) -> Box<dyn drl_nn::Optimizer<f32>> {
        match self {
            OptimizerKind::Adam => Box::new(drl_nn::Adam::new(lr).eps(eps)),
            OptimizerKind::RmsProp => Box::new(
                drl_nn::RmsProp::new(lr)
                    .alpha(alpha)
                    .eps(eps)
                    .centered(centered),
            ),
        }
    }
}

#[cfg(test)]
mod tests;
