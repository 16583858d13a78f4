//! Hyperparameters by name: every algorithm keeps its settings in one struct
//! with a default, a unit and a line of doc per field, and the command line
//! reads and overrides them by the same names (`--set learning_rate=1e-3`).

use crate::error::{Result, RlError};

/// One hyperparameter as the command line shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Hyperparameter {
    /// Its name, as CleanRL / SB3 name it.
    pub name: &'static str,
    /// Its current value, formatted.
    pub value: String,
    /// What it means, with its unit.
    pub doc: &'static str,
}

/// A config struct whose fields can be listed, read and set by name.
pub trait Hyperparameters {
    /// Every field with its current value.
    fn hyperparameters(&self) -> Vec<Hyperparameter>;
    /// Sets one field from text; an error names the key and the problem.
    fn set(&mut self, key: &str, value: &str) -> Result<()>;
    /// Checks ranges that a single field cannot (and each field's own).
    fn validate(&self) -> Result<()> {
        Ok(())
    }
    /// Applies `key=value` overrides in order, then validates.
    fn apply(&mut self, overrides: &[(String, String)]) -> Result<()> {
        for (k, v) in overrides {
            self.set(k, v)?;
        }
        self.validate()
    }
}

/// Parses a value of a hyperparameter field.
pub trait FieldValue: Sized {
    /// Parses `text`, or says why not.
    fn parse_field(text: &str) -> std::result::Result<Self, String>;
    /// Formats the value as TOML would write it.
    fn format_field(&self) -> String;
}

macro_rules! number_field {
    ($($t:ty),*) => {$(
        impl FieldValue for $t {
            fn parse_field(text: &str) -> std::result::Result<Self, String> {
                text.trim().replace('_', "").parse::<$t>().map_err(|e| format!("`{text}` is not a valid {}: {e}", stringify!($t)))
            }
            fn format_field(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
number_field!(usize, u64, u32);

impl FieldValue for f64 {
    fn parse_field(text: &str) -> std::result::Result<Self, String> {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|e| format!("`{text}` is not a number: {e}"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{text}` is not finite"))
        }
    }
    fn format_field(&self) -> String {
        if self.fract() == 0.0 && self.abs() < 1e15 {
            format!("{self:.1}")
        } else {
            format!("{self}")
        }
    }
}

impl FieldValue for bool {
    fn parse_field(text: &str) -> std::result::Result<Self, String> {
        match text.trim() {
            "true" | "1" | "yes" => Ok(true),
            "false" | "0" | "no" => Ok(false),
            _ => Err(format!("`{text}` is not true or false")),
        }
    }
    fn format_field(&self) -> String {
        self.to_string()
    }
}

impl FieldValue for Vec<usize> {
    fn parse_field(text: &str) -> std::result::Result<Self, String> {
        let inner = text.trim().trim_start_matches('[').trim_end_matches(']');
        if inner.trim().is_empty() {
            return Ok(Vec::new());
        }
        inner.split(',').map(usize::parse_field).collect()
    }
    fn format_field(&self) -> String {
        format!(
            "[{}]",
            self.iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

impl FieldValue for String {
    fn parse_field(text: &str) -> std::result::Result<Self, String> {
        Ok(text.trim().trim_matches('"').to_string())
    }
    fn format_field(&self) -> String {
        format!("\"{self}\"")
    }
}

/// Wraps a parse failure into the config error for `key`.
pub fn parse<T: FieldValue>(key: &str, text: &str) -> Result<T> {
    T::parse_field(text).map_err(|message| RlError::Config {
        key: key.to_string(),
        message,
    })
}

/// An error for a key the config does not have, listing the ones it has.
pub fn unknown_key(key: &str, known: &[&str]) -> RlError {
    RlError::Config {
        key: key.to_string(),
        message: format!("no such hyperparameter; known: {}", known.join(", ")),
    }
}

/// An error for a value outside its range.
pub fn out_of_range(key: &str, message: impl Into<String>) -> RlError {
    RlError::Config {
        key: key.to_string(),
        message: message.into(),
    }
}

/// Declares a config struct: each field with its type, default and doc (say
/// the unit there), and derives `Default`, `Hyperparameters` and `Clone`.
/// The struct must have a method `fn check(&self) -> drl_rl::Result<()>`
/// for the ranges its fields must respect (`Hyperparameters::validate`
/// calls it).
///
/// ```
/// drl_rl::config_struct! {
///     /// Settings of a toy.
///     pub struct ToyConfig {
///         /// Step size (1).
///         learning_rate: f64 = 0.1,
///         /// Episodes to train.
///         episodes: usize = 10,
///     }
/// }
/// impl ToyConfig {
///     fn check(&self) -> drl_rl::Result<()> {
///         Ok(())
///     }
/// }
/// use drl_rl::Hyperparameters;
/// let mut c = ToyConfig::default();
/// c.set("episodes", "20").unwrap();
/// assert_eq!(c.episodes, 20);
/// assert!(c.set("nope", "1").is_err());
/// ```
#[macro_export]
macro_rules! config_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( #[doc = $doc:literal] $field:ident : $t:ty = $default:expr ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        pub struct $name {
            $( #[doc = $doc] pub $field: $t, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $crate::config::Hyperparameters for $name {
            fn hyperparameters(&self) -> Vec<$crate::config::Hyperparameter> {
                use $crate::config::FieldValue;
                vec![$( $crate::config::Hyperparameter {
                    name: stringify!($field),
                    value: self.$field.format_field(),
                    doc: $doc.trim(),
                }, )*]
            }

            fn set(&mut self, key: &str, value: &str) -> $crate::Result<()> {
                match key {
                    $( stringify!($field) => self.$field = $crate::config::parse(key, value)?, )*
                    _ => return Err($crate::config::unknown_key(key, &[$(stringify!($field)),*])),
                }
                Ok(())
            }

            fn validate(&self) -> $crate::Result<()> {
                self.check()
            }
        }
    };
}
