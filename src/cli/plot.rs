//! `drl plot`: several runs as mean ± std bands, one band per algorithm and env.

use super::eval::read_run;
use super::{CliError, PlotArgs};
use drl::plots::{self, Band};
use drl::run_dir::{self, EpisodeRow};

/// The runs of one algorithm on one env, keyed by `(algo, env)`.
type Group = ((String, String), Vec<Vec<EpisodeRow>>);

/// Points of each band's step grid.
const POINTS: usize = 200;

/// `drl plot`.
pub fn run(args: PlotArgs) -> Result<(), CliError> {
    // (algo, env) in order of first appearance, with their runs.
    let mut groups: Vec<Group> = Vec::new();
    for dir in &args.dirs {
        let config = read_run(dir)?;
        let path = dir.join(run_dir::METRICS);
        let rows = run_dir::read_metrics(&path)
            .map_err(|e| CliError::usage(format!("cannot read the run's metrics: {e}")))?;
        let key = (config.algo, config.env);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, runs)) => runs.push(rows),
            None => groups.push((key, vec![rows])),
        }
    }
    let bands: Vec<Band> = groups
        .iter()
        .filter_map(|((algo, env), runs)| {
            let label = format!(
                "{algo} on {env} ({} run{})",
                runs.len(),
                if runs.len() == 1 { "" } else { "s" }
            );
            Band::from_runs(label, runs, POINTS)
        })
        .collect();
    if bands.is_empty() {
        return Err(CliError::usage(
            "no episode finished in any of these runs: nothing to plot",
        ));
    }
    let title = if groups.len() == 1 {
        format!(
            "{} on {}: mean ± std over runs",
            groups[0].0 .0, groups[0].0 .1
        )
    } else {
        "mean ± std over runs".to_string()
    };
    plots::bands(&args.out, &bands, &title).map_err(|e| CliError::usage(e.to_string()))?;
    outln!("plot: {}", args.out.display());
    Ok(())
}
