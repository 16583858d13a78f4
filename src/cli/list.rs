//! `drl envs` and `drl algos`: what can be trained on what.

use super::{AlgosArgs, CliError};
use crate::run_dir::hyperparameters_toml;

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
    for spec in drl_envs::registered() {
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
    out!("{}", table(&rows));
    let mut rows = vec![vec![
        "multi-agent id".to_string(),
        "agents".to_string(),
        "observation (each)".to_string(),
        "action (each)".to_string(),
    ]];
    for id in drl_envs::parallel_registry() {
        let env = drl_envs::make_parallel(id).map_err(CliError::from_env)?;
        // Agents by role: the name without its index (`adversary_2`).
        let mut roles: Vec<(String, usize, usize)> = Vec::new();
        for (i, name) in env.possible_agents().iter().enumerate() {
            let role = name.rsplit_once('_').map_or(name.as_str(), |(r, _)| r);
            match roles.last_mut() {
                Some((r, count, _)) if r == role => *count += 1,
                _ => roles.push((role.to_string(), 1, i)),
            }
        }
        let each = |describe: &dyn Fn(usize) -> String| {
            let parts: Vec<String> = roles
                .iter()
                .map(|(role, _, first)| format!("{role}: {}", describe(*first)))
                .collect();
            if roles.len() == 1 {
                describe(0)
            } else {
                parts.join(", ")
            }
        };
        rows.push(vec![
            id.to_string(),
            roles
                .iter()
                .map(|(role, count, _)| format!("{count} {role}"))
                .collect::<Vec<_>>()
                .join(", "),
            each(&|i| env.observation_space(i).describe()),
            each(&|i| env.action_space(i).describe()),
        ]);
    }
    out!(
        "\nMulti-agent envs (PettingZoo's Parallel API; the ids above are their joint views, which ippo, mappo, idqn and maddpg train on):\n{}",
        table(&rows)
    );
    Ok(())
}

/// `drl algos` and `drl algos --defaults ALGO [--env ID]`.
pub fn algos(args: AlgosArgs) -> Result<(), CliError> {
    if let Some(name) = args.defaults {
        let spec = crate::run::names::algo(&name)?;
        let env = args.env.as_deref().unwrap_or(spec.default_env);
        crate::run::names::env(env)?;
        let preset = spec.preset(&drl_rl::EnvSource::registered(env)?)?;
        let config = spec.resolve(preset.as_ref(), &[])?;
        outln!(
            "# The config of {} on {env}: {}",
            spec.name,
            spec.description
        );
        match &preset {
            Some(p) => outln!(
                "# From the {} preset on top of the algorithm's defaults.",
                p.name
            ),
            None => outln!("# The algorithm's defaults (no preset for this env)."),
        }
        outln!("# Use with: drl train --config FILE.toml (every key is optional; `auto` follows --steps).");
        outln!("algo = {}", toml::Value::from(spec.name));
        outln!("env = {}", toml::Value::from(env));
        outln!("seed = {}", super::train::DEFAULT_SEED);
        let steps = preset
            .as_ref()
            .and_then(|p| p.steps)
            .unwrap_or(spec.default_steps);
        outln!("steps = {steps}");
        outln!();
        outln!("[hyperparameters]");
        out!("{}", hyperparameters_toml(&config, spec.docs()));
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
    out!("{}", table(&rows));
    outln!("\n`drl algos --defaults NAME [--env ID]` prints an algorithm's config on an env (its preset, if any) as TOML.");
    Ok(())
}
