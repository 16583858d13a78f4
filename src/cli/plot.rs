//! `drl plot`: several runs as mean ± std bands (or final-return bars), one
//! per config.
//!
//! Runs form one group when they share the algorithm, the env and every
//! hyperparameter: only the seed and the run's length settings (`steps`,
//! `checkpoint_every`, evaluation cadence) may differ, so a default run
//! and a `gamma=0.98` run are never averaged into one band. Each group is
//! labelled by what differs between the groups (`gamma=0.98`), or by its
//! algorithm and env when there is one group.

use super::{CliError, PlotArgs, PlotKind, PlotX, PlotY};
use crate::plots::{self, Band, FinalBar};
use crate::run::read_run;
use crate::run_dir::{self, EpisodeRow, RunConfig};
use crate::stats;

/// Points of each band's grid.
const POINTS: usize = 200;

/// The runs of one config.
struct Group {
    algo: String,
    env: String,
    hyperparameters: toml::Table,
    runs: Vec<Vec<EpisodeRow>>,
    /// Each run's length in env steps (its config's `steps`).
    lengths: Vec<u64>,
}

/// Groups `(config, episodes)` runs by config, in order of first appearance.
fn group(runs: Vec<(RunConfig, Vec<EpisodeRow>)>) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for (config, rows) in runs {
        let same = |g: &Group| {
            g.algo == config.algo
                && g.env == config.env
                && g.hyperparameters == config.hyperparameters
        };
        match groups.iter_mut().find(|g| same(g)) {
            Some(g) => {
                g.runs.push(rows);
                g.lengths.push(config.steps);
            }
            None => groups.push(Group {
                algo: config.algo,
                env: config.env,
                hyperparameters: config.hyperparameters,
                runs: vec![rows],
                lengths: vec![config.steps],
            }),
        }
    }
    groups
}

/// The longest label, in characters (one line under the picture).
const MAX_LABEL: usize = 80;

/// Each group's label, one line of at most [`MAX_LABEL`] characters: the
/// algorithm and env where they differ between the groups, then
/// `key=value` of each hyperparameter that differs among the groups of
/// the same algorithm (another algorithm's keys are not compared with
/// it); `algo on env` where nothing differs.
fn labels(groups: &[Group]) -> Vec<String> {
    let differs = |f: &dyn Fn(&Group) -> &str| groups.iter().any(|g| f(g) != f(&groups[0]));
    let algo_differs = differs(&|g| &g.algo);
    let env_differs = differs(&|g| &g.env);
    groups
        .iter()
        .map(|g| {
            let mut parts = Vec::new();
            if algo_differs {
                parts.push(g.algo.clone());
            }
            if env_differs {
                parts.push(g.env.clone());
            }
            let peers: Vec<&Group> = groups.iter().filter(|p| p.algo == g.algo).collect();
            for (key, value) in &g.hyperparameters {
                if peers
                    .iter()
                    .any(|p| p.hyperparameters.get(key) != Some(value))
                {
                    parts.push(format!("{key}={}", value.to_string().trim_matches('"')));
                }
            }
            let label = if parts.is_empty() {
                format!("{} on {}", g.algo, g.env)
            } else {
                parts.join(", ")
            };
            match label.char_indices().nth(MAX_LABEL - 1) {
                Some((cut, _)) => format!("{}…", &label[..cut]),
                None => label,
            }
        })
        .collect()
}

/// An episode's value on the y axis.
fn y_value(r: &EpisodeRow, y: PlotY) -> f64 {
    match y {
        PlotY::Return => r.episode_return,
        PlotY::Length => r.episode_length as f64,
    }
}

/// A run's (x, y) points on the chosen axes.
fn curve(rows: &[EpisodeRow], x: PlotX, y: PlotY) -> (Vec<f64>, Vec<f64>) {
    rows.iter()
        .map(|r| {
            let at = match x {
                PlotX::Steps => r.global_step as f64,
                PlotX::Episodes => r.episode as f64,
                PlotX::Time => r.wall_time_s,
            };
            (at, y_value(r, y))
        })
        .unzip()
}

/// `drl plot`.
pub fn run(args: PlotArgs) -> Result<(), CliError> {
    let mut runs = Vec::new();
    // A run named twice (`drl plot r r`, or `r` and `./r`) counts once.
    let mut seen = Vec::new();
    for dir in &args.dirs {
        let canonical = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.clone());
        if seen.contains(&canonical) {
            continue;
        }
        seen.push(canonical);
        let config = read_run(dir)?;
        let path = dir.join(run_dir::METRICS);
        let rows = run_dir::read_metrics(&path)
            .map_err(|e| CliError::usage(format!("cannot read the run's metrics: {e}")))?;
        runs.push((config, rows));
    }
    let groups = group(runs);
    let mut names = labels(&groups);
    if args.label.len() > groups.len() {
        return Err(CliError::usage(format!(
            "{} labels for {} groups of runs",
            args.label.len(),
            groups.len()
        )));
    }
    for (name, given) in names.iter_mut().zip(&args.label) {
        name.clone_from(given);
    }
    let smooth = args.smooth.max(1);
    for (g, name) in groups.iter().zip(&names) {
        let (shortest, longest) = (
            g.lengths.iter().min().copied().unwrap_or(0),
            g.lengths.iter().max().copied().unwrap_or(0),
        );
        let span = if shortest == longest {
            format!("{longest} steps")
        } else {
            format!("{shortest} to {longest} steps; the band past {shortest} has fewer runs")
        };
        outln!(
            "{name}: {} run{} ({span})",
            g.runs.len(),
            if g.runs.len() == 1 { "" } else { "s" }
        );
    }
    let title = if groups.len() == 1 {
        format!(
            "{} on {}: mean ± std over runs",
            groups[0].algo, groups[0].env
        )
    } else {
        "mean ± std over runs".to_string()
    };
    let drawn = match args.kind {
        PlotKind::Curve => {
            let bands: Vec<Band> = groups
                .iter()
                .zip(&names)
                .filter_map(|(g, name)| {
                    let curves: Vec<_> = g.runs.iter().map(|r| curve(r, args.x, args.y)).collect();
                    let label = format!("{name} ({} runs)", g.runs.len());
                    Band::from_curves(label, &curves, POINTS, smooth)
                })
                .collect();
            if bands.is_empty() {
                None
            } else {
                let x_desc = match args.x {
                    PlotX::Steps => "env steps",
                    PlotX::Episodes => "episodes",
                    PlotX::Time => "wall time (s)",
                };
                let y_desc = match args.y {
                    PlotY::Return => format!("episode return (moving average of {smooth})"),
                    PlotY::Length => format!("steps per episode (moving average of {smooth})"),
                };
                Some(plots::bands(&args.out, &bands, &title, x_desc, &y_desc))
            }
        }
        PlotKind::Final => {
            let bars: Vec<FinalBar> = groups
                .iter()
                .zip(&names)
                .map(|(g, name)| FinalBar {
                    label: name.clone(),
                    values: g
                        .runs
                        .iter()
                        .filter(|r| !r.is_empty())
                        .map(|r| {
                            let tail = &r[r.len().saturating_sub(smooth)..];
                            stats::mean(
                                &tail.iter().map(|e| y_value(e, args.y)).collect::<Vec<_>>(),
                            )
                        })
                        .collect(),
                })
                .filter(|b| !b.values.is_empty())
                .collect();
            (!bars.is_empty()).then(|| {
                let what = match args.y {
                    PlotY::Return => "return",
                    PlotY::Length => "length",
                };
                let y = format!("mean {what} of the last {smooth} episodes");
                let title = title.replace("mean ± std over runs", "final return per config");
                plots::finals(&args.out, &bars, &title, &y)
            })
        }
    };
    match drawn {
        None => Err(CliError::usage(
            "no episode finished in any of these runs: nothing to plot",
        )),
        Some(result) => {
            result.map_err(|e| CliError::usage(e.to_string()))?;
            outln!("plot: {}", args.out.display());
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(gamma: f64, seed: u64, steps: u64) -> RunConfig {
        let mut hyperparameters = toml::Table::new();
        hyperparameters.insert("gamma".into(), toml::Value::Float(gamma));
        hyperparameters.insert("learning_rate".into(), toml::Value::Float(1e-3));
        RunConfig {
            algo: "dqn".into(),
            env: "CartPole-v1".into(),
            seed,
            steps,
            checkpoint_every: steps / 10,
            eval_every: 0,
            eval_episodes: 10,
            preset: None,
            run_id: None,
            hyperparameters,
        }
    }

    #[test]
    fn runs_group_by_config_not_by_seed_or_length_and_are_labelled_by_what_differs() {
        let groups = group(vec![
            (config(0.99, 1, 1000), vec![]),
            (config(0.98, 1, 1000), vec![]),
            (config(0.99, 2, 5000), vec![]),
        ]);
        assert_eq!(groups.len(), 2);
        assert_eq!(groups[0].runs.len(), 2);
        assert_eq!(labels(&groups), vec!["gamma=0.99", "gamma=0.98"]);
        let one = group(vec![(config(0.99, 1, 1000), vec![])]);
        assert_eq!(labels(&one), vec!["dqn on CartPole-v1"]);
    }

    #[test]
    fn mixed_algorithms_are_labelled_by_what_differs_within_each_in_one_short_line() {
        let mut ppo = config(0.99, 1, 1000);
        ppo.algo = "ppo".into();
        ppo.hyperparameters = (0..60)
            .map(|i| (format!("key_{i}"), toml::Value::Integer(i)))
            .collect();
        let mut ppo_other = ppo.clone();
        ppo_other
            .hyperparameters
            .insert("key_3".into(), toml::Value::Integer(-3));
        let groups = group(vec![
            (config(0.99, 1, 1000), vec![]),
            (config(0.98, 1, 1000), vec![]),
            (ppo, vec![]),
            (ppo_other, vec![]),
        ]);
        assert_eq!(
            labels(&groups),
            vec![
                "dqn, gamma=0.99",
                "dqn, gamma=0.98",
                "ppo, key_3=3",
                "ppo, key_3=-3"
            ]
        );
        // Nothing unset is named, and a long label is cut to one line.
        let mut wide = config(0.99, 1, 1000);
        wide.hyperparameters
            .insert("note".into(), toml::Value::from("x".repeat(300)));
        let labels = labels(&group(vec![
            (config(0.99, 1, 1000), vec![]),
            (wide, vec![]),
        ]));
        assert_eq!(labels[0], "dqn on CartPole-v1");
        assert_eq!(labels[1].chars().count(), MAX_LABEL);
        assert!(labels[1].starts_with("note=xxx") && labels[1].ends_with('…'));
    }
}
