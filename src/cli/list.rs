//! `drl envs` and `drl algos`: what can be trained on what.

use super::{names, AlgosArgs, CliError};
use drl::run_dir::{hyperparameters_toml, Setting};

/// Pads the columns of `rows` (the first row is the header) into lines.
pub fn table(rows: &[Vec<String>]) -> String {
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for row in rows {
        let mut line = String::new();
        for (c, cell) in row.iter().enumerate() {
            if c + 1 == row.len() {
                line.push_str(cell);
            } else {
                line.push_str(&format!("{cell:<width$}  ", width = widths[c]));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// `drl envs`.
pub fn envs() -> Result<(), CliError> {
    let mut rows = vec![vec![
        "id".to_string(),
        "observation".to_string(),
        "action".to_string(),
        "time limit".to_string(),
        "solved at".to_string(),
        "description".to_string(),
    ]];
    for spec in drl_envs::registry() {
        let env = drl_envs::make(spec.id).map_err(CliError::from_env)?;
        rows.push(vec![
            spec.id.to_string(),
            env.observation_space().describe(),
            env.action_space().describe(),
            spec.max_episode_steps
                .map_or("-".to_string(), |s| s.to_string()),
            spec.reward_threshold
                .map_or("-".to_string(), |r| format!("{r}")),
            spec.description.to_string(),
        ]);
    }
    print!("{}", table(&rows));
    Ok(())
}

/// `drl algos` and `drl algos --defaults ALGO`.
pub fn algos(args: AlgosArgs) -> Result<(), CliError> {
    if let Some(name) = args.defaults {
        let spec = names::algo(&name)?;
        let settings: Vec<Setting> = spec
            .defaults()
            .iter()
            .map(Setting::from_hyperparameter)
            .collect();
        println!("# Defaults of {}: {}", spec.name, spec.description);
        println!("# Use with: drl train --config FILE.toml (every key is optional).");
        println!("algo = {}", toml::Value::from(spec.name));
        println!("env = {}", toml::Value::from(spec.default_env));
        println!("seed = {}", super::train::DEFAULT_SEED);
        println!("steps = {}", spec.default_steps);
        println!();
        println!("[hyperparameters]");
        print!("{}", hyperparameters_toml(&settings));
        return Ok(());
    }
    let mut rows = vec![vec![
        "name".to_string(),
        "action spaces".to_string(),
        "default env".to_string(),
        "default steps".to_string(),
        "description".to_string(),
    ]];
    for spec in drl_rl::algos() {
        rows.push(vec![
            spec.name.to_string(),
            spec.action_spaces.to_string(),
            spec.default_env.to_string(),
            spec.default_steps.to_string(),
            spec.description.to_string(),
        ]);
    }
    print!("{}", table(&rows));
    println!("\n`drl algos --defaults NAME` prints an algorithm's hyperparameters as TOML.");
    Ok(())
}
