//! Every numeric hyperparameter of every algorithm, set to each of −1, 0,
//! NaN, ∞, 1e308 and i64::MAX: the run is either refused with a one-line
//! usage error before its directory exists, or it trains a short run to
//! its end (or stops on a divergence with a one-line error). Never a panic,
//! an abort or a hang.

use drl::run::{Plan, Request, Run, RunOptions};
use drl::toml;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// The values a hostile user types.
fn hostile_values() -> Vec<(&'static str, toml::Value)> {
    vec![
        ("-1", toml::Value::Integer(-1)),
        ("0", toml::Value::Integer(0)),
        ("NaN", toml::Value::Float(f64::NAN)),
        ("inf", toml::Value::Float(f64::INFINITY)),
        ("1e308", toml::Value::Float(1e308)),
        ("i64::MAX", toml::Value::Integer(i64::MAX)),
    ]
}

/// A run short enough to test many: a few hundred env steps (a run rounds
/// up to its algorithm's cycle, one rollout).
const STEPS: u64 = 200;

/// What happened to one case, or a description of what went wrong.
fn try_case(
    algo: &str,
    key: &str,
    value: &toml::Value,
    dir: &Path,
) -> Result<&'static str, String> {
    let mut overrides = toml::Table::new();
    overrides.insert(key.to_string(), value.clone());
    let plan = match Plan::new(&Request {
        algo: Some(algo),
        steps: Some(STEPS),
        overrides,
        ..Request::default()
    }) {
        Ok(plan) => plan,
        Err(e) => return refusal(&e, dir),
    };
    let options = RunOptions {
        tensorboard: false,
        plots: false,
        ..RunOptions::new(dir)
    };
    let mut run = match Run::create(plan, options) {
        Ok(run) => run,
        Err(e) => return refusal(&e, dir),
    };
    match run.train() {
        Ok(_) => Ok("trained"),
        Err(e) if e.to_string().contains("NaN or infinite") && one_line(&e) => Ok("diverged"),
        Err(e) => Err(format!("training failed: {e}")),
    }
}

fn one_line(e: &impl std::fmt::Display) -> bool {
    !e.to_string().trim_end().contains('\n')
}

/// A refusal must be a usage error (exit 2), in one line, before the run
/// directory exists.
fn refusal(e: &drl::run::RunError, dir: &Path) -> Result<&'static str, String> {
    if !e.is_usage() {
        return Err(format!("refused as a failure, not bad input: {e}"));
    }
    if !one_line(e) {
        return Err(format!("a refusal of several lines: {e}"));
    }
    if dir.exists() {
        return Err(format!("refused after writing {}: {e}", dir.display()));
    }
    Ok("refused")
}

#[test]
fn every_numeric_hyperparameter_at_every_hostile_value_is_refused_or_trains() {
    let scratch = std::env::temp_dir().join(format!("drl-hostile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&scratch);
    let mut failures = Vec::new();
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for spec in drl::rl::algos() {
        let defaults = Plan::new(&Request {
            algo: Some(spec.name),
            ..Request::default()
        })
        .unwrap()
        .config;
        let numeric = defaults
            .iter()
            .filter(|(_, v)| matches!(v, toml::Value::Integer(_) | toml::Value::Float(_)));
        for (key, _) in numeric {
            for (label, value) in hostile_values() {
                let dir = scratch.join(format!("{}-{key}-{label}", spec.name));
                let outcome =
                    catch_unwind(AssertUnwindSafe(|| try_case(spec.name, key, &value, &dir)));
                match outcome {
                    Ok(Ok(what)) => *counts.entry(what).or_default() += 1,
                    Ok(Err(why)) => failures.push(format!("{} {key}={label}: {why}", spec.name)),
                    Err(_) => failures.push(format!("{} {key}={label}: panicked", spec.name)),
                }
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
    }
    eprintln!("hostile cases: {counts:?}");
    assert!(counts.get("refused").copied().unwrap_or(0) > 0);
    assert!(
        failures.is_empty(),
        "{} cases went wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
