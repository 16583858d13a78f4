//! The range checks a `config_struct!` field can name after `=>`, for
//! numbers and for lists of them (every element checked: `net_arch`).

use crate::error::Result;

/// The values a range check reads from a field.
pub trait RangeValues {
    /// The field's values as f64.
    fn values(&self) -> Vec<f64>;
}

macro_rules! scalar_values {
    ($($t:ty),*) => {$(
        impl RangeValues for $t {
            fn values(&self) -> Vec<f64> {
                vec![*self as f64]
            }
        }
    )*};
}
scalar_values!(f64, usize, u64);

impl RangeValues for Vec<usize> {
    fn values(&self) -> Vec<f64> {
        self.iter().map(|&v| v as f64).collect()
    }
}

/// Every value of `field` is a whole count in 1..=`max`.
pub fn count(key: &str, field: &impl RangeValues, max: u64) -> Result<()> {
    in_bounds(key, field, 1, max)
}

/// Every value of `field` is a whole count in 0..=`max`.
pub fn up_to(key: &str, field: &impl RangeValues, max: u64) -> Result<()> {
    in_bounds(key, field, 0, max)
}

fn in_bounds(key: &str, field: &impl RangeValues, min: u64, max: u64) -> Result<()> {
    match field
        .values()
        .into_iter()
        .find(|&v| !(min as f64..=max as f64).contains(&v))
    {
        Some(v) => Err(super::out_of_range(
            key,
            format!("must be between {min} and {max}, got {v}"),
        )),
        None => Ok(()),
    }
}

/// Every value of `field` is a finite number (of either sign).
pub fn finite(key: &str, field: &impl RangeValues) -> Result<()> {
    match field.values().into_iter().find(|v| !v.is_finite()) {
        Some(v) => Err(super::out_of_range(
            key,
            format!("must be a finite number, got {v}"),
        )),
        None => Ok(()),
    }
}

/// Every value of `field` is a fraction in (0, 1].
pub fn fraction(key: &str, field: &impl RangeValues) -> Result<()> {
    match field.values().into_iter().find(|&v| !(v > 0.0 && v <= 1.0)) {
        Some(v) => Err(super::out_of_range(
            key,
            format!("must be in (0, 1], got {v}"),
        )),
        None => Ok(()),
    }
}

/// Every value of `field` is positive.
pub fn positive(key: &str, field: &impl RangeValues) -> Result<()> {
    let values: Vec<(&str, f64)> = field.values().into_iter().map(|v| (key, v)).collect();
    super::positive(&values)
}

/// Every value of `field` is at least 0.
pub fn non_negative(key: &str, field: &impl RangeValues) -> Result<()> {
    let values: Vec<(&str, f64)> = field.values().into_iter().map(|v| (key, v)).collect();
    super::non_negative(&values)
}

/// Every value of `field` lies in [0, 1].
pub fn unit_interval(key: &str, field: &impl RangeValues) -> Result<()> {
    let values: Vec<(&str, f64)> = field.values().into_iter().map(|v| (key, v)).collect();
    super::unit_interval(&values)
}
