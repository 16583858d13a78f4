//! `drl sweep`: a grid of hyperparameter values × seeds, each combination a
//! `drl train` process in its own run directory (up to `--jobs` at a time),
//! each evaluated greedily when it ends; then one table and two plots over
//! all of them.
//!
//! The sweep directory holds one run dir per combination and seed
//! (`gamma=0.9-s1`, or `s1` without a grid), `logs/` with each process's
//! output, `sweep.md` (the table), `sweep.png` (a mean ± std band per grid
//! point) and `finals.png` (the final returns, a point per seed). A run is
//! finished when its `final_eval.json` is written; running the same sweep
//! again skips finished runs and resumes interrupted ones from their
//! checkpoints (and finished ones to a larger `--steps`), so a long sweep
//! can span sessions. The wall time reported is that of this sweep's
//! training of the run.
//!
//! Runs are processes rather than threads of this one: a process adds
//! about 11 ms to a run (docs/benchmarks.md, "Sweeps: processes, not
//! threads"), and in return a crash or a memory refusal ends one run, not
//! the sweep, and each run's pool size, stop handling and memory are its
//! own. Ctrl-C (or SIGINT to the sweep alone) stops the sweep: no run
//! starts, each running one stops after a final checkpoint, and the same
//! command continues.

use super::{CliError, PlotArgs, PlotKind, PlotX, PlotY, SweepArgs};
use crate::run::StopRequest;
use crate::run::{Plan, Request};
use crate::stats::Summary;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// The file a finished run's evaluation is written to.
pub const FINAL_EVAL: &str = "final_eval.json";

/// The most seeds one sweep runs.
const MAX_SEEDS: u64 = 10_000;

/// Parses `--seeds`: numbers and ranges, `1-5` or `101,103,105-107`.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let number = |s: &str| {
            s.trim()
                .parse::<u64>()
                .map_err(|_| format!("`{s}` in --seeds {text} is not a seed"))
        };
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if b < a {
                    return Err(format!("the range {part} in --seeds is empty"));
                }
                if b - a >= MAX_SEEDS {
                    return Err(format!(
                        "the range {part} in --seeds has {} seeds, more than {MAX_SEEDS}",
                        (b - a).saturating_add(1)
                    ));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(number(part)?),
        }
    }
    if seeds.len() as u64 > MAX_SEEDS {
        return Err(format!("--seeds {text} names more than {MAX_SEEDS} seeds"));
    }
    let mut unique = seeds.clone();
    unique.sort_unstable();
    unique.dedup();
    if unique.len() != seeds.len() {
        return Err(format!("--seeds {text} names a seed twice"));
    }
    Ok(seeds)
}

/// Parses `--grid KEY=V1,V2,...`; commas inside brackets belong to a value
/// (`net_arch=[64,64],[256,256]` is two values).
pub fn parse_grid(text: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = text
        .split_once('=')
        .filter(|(k, v)| !k.trim().is_empty() && !v.trim().is_empty())
        .ok_or_else(|| format!("`{text}` is not KEY=V1,V2,..."))?;
    let (mut depth, mut current, mut out) = (0i32, String::new(), Vec::new());
    for c in values.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            ',' if depth == 0 => {
                out.push(std::mem::take(&mut current).trim().to_string());
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    out.push(current.trim().to_string());
    if depth != 0 || out.iter().any(String::is_empty) {
        return Err(format!("`{text}`: unbalanced brackets or an empty value"));
    }
    if let Some(twice) = out
        .iter()
        .enumerate()
        .find_map(|(i, v)| out[..i].contains(v).then_some(v))
    {
        return Err(format!("`{text}` names the value {twice} twice"));
    }
    Ok((key.trim().to_string(), out))
}

/// Every combination of the grid's values, in order (the last key varies
/// fastest); one empty combination without a grid.
fn combinations(grid: &[(String, Vec<String>)]) -> Vec<Vec<(String, String)>> {
    let mut points = vec![Vec::new()];
    for (key, values) in grid {
        points = points
            .into_iter()
            .flat_map(|point: Vec<(String, String)>| {
                values.iter().map(move |v| {
                    let mut p = point.clone();
                    p.push((key.clone(), v.clone()));
                    p
                })
            })
            .collect();
    }
    points
}

/// A grid point as a label, `gamma=0.9,lr=1e-3` ("defaults" without a grid).
fn label(point: &[(String, String)]) -> String {
    if point.is_empty() {
        return "defaults".to_string();
    }
    point
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(",")
}

/// The run directory's name: the label with characters a file name should
/// not hold replaced, then the seed.
fn run_name(point: &[(String, String)], seed: u64) -> String {
    if point.is_empty() {
        return format!("s{seed}");
    }
    let safe: String = label(point)
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._=,+-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{safe}-s{seed}")
}

/// One run of the sweep.
struct Job {
    point: usize,
    seed: u64,
    dir: PathBuf,
    log: PathBuf,
    overrides: Vec<(String, String)>,
}

/// What a finished run gave.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
struct Outcome {
    label: String,
    seed: u64,
    /// The `--steps` the run was trained to (none: its default).
    steps: Option<u64>,
    mean_return: f64,
    std_return: f64,
    train_wall_s: f64,
}

/// `drl sweep`.
pub fn run(args: SweepArgs) -> Result<(), CliError> {
    let seeds = parse_seeds(&args.seeds).map_err(CliError::usage)?;
    if args.jobs == 0 || args.threads == 0 || args.eval_episodes == 0 {
        return Err(CliError::usage(
            "--jobs, --threads and --eval-episodes must be at least 1",
        ));
    }
    let repeated =
        (1..args.grid.len()).find(|&i| args.grid[..i].iter().any(|(k, _)| *k == args.grid[i].0));
    if let Some(key) = repeated.map(|i| &args.grid[i].0) {
        return Err(CliError::usage(format!(
            "--grid names {key} twice; list its values in one --grid {key}=V1,V2"
        )));
    }
    crate::run::check_threads(args.threads)?;
    crate::run::check_eval_episodes(args.eval_episodes as u64)?;
    let points = combinations(&args.grid);
    // Every grid point builds before anything runs: a bad key or value
    // fails the sweep at once, not in its tenth process.
    let mut plans = Vec::new();
    for point in &points {
        let mut set = args.set.clone();
        set.extend(point.iter().cloned());
        let (plan, _) = Plan::fresh(&Request {
            algo: args.algo.as_deref(),
            env: args.env.as_deref(),
            seed: None,
            steps: args.steps,
            config: args.config.as_deref(),
            overrides: drl_rl::config::overrides_table(&set),
        })
        .map_err(|e| CliError::usage(format!("{}: {e}", label(point))))?;
        plan.build(seeds[0])
            .map_err(|e| CliError::usage(format!("{}: {e}", label(point))))?;
        plans.push((plan, set));
    }
    let (algo, env) = (plans[0].0.spec.name, plans[0].0.env.clone());
    let out = args.out.clone().unwrap_or_else(|| {
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        PathBuf::from(format!(
            "sweeps/{algo}-{}-{stamp}",
            env.replace(['/', ':'], "-")
        ))
    });
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs)
        .map_err(|e| CliError::usage(format!("cannot create {}: {e}", logs.display())))?;
    // One sweep per directory at a time, as one run per run directory.
    let _lock = crate::run_dir::RunLock::acquire(&out).map_err(CliError::usage)?;
    let jobs: Vec<Job> = plans
        .iter()
        .enumerate()
        .flat_map(|(point, (_, set))| {
            let out = &out;
            let logs = &logs;
            let points = &points;
            seeds.iter().map(move |&seed| {
                let name = run_name(&points[point], seed);
                Job {
                    point,
                    seed,
                    dir: out.join(&name),
                    log: logs.join(format!("{name}.log")),
                    overrides: set.clone(),
                }
            })
        })
        .collect();
    outln!(
        "sweep of {algo} on {env}: {} grid points × {} seeds = {} runs, {} at a time, in {}",
        points.len(),
        seeds.len(),
        jobs.len(),
        args.jobs.min(jobs.len()),
        out.display()
    );
    check_finished_lengths(&jobs, args.steps)?;
    let exe = std::env::current_exe()
        .map_err(|e| CliError::failed(format!("cannot find the drl executable: {e}")))?;
    // Ctrl-C (or SIGINT to this process alone) stops the sweep: no new
    // run starts, and each running one is asked to stop after a final
    // checkpoint, so that the same command continues the sweep.
    let stop = StopRequest::new()
        .on_ctrl_c()
        .map_err(|e| CliError::failed(format!("cannot watch Ctrl-C: {e}")))?;
    let _watching = stop.watch();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Outcome, String>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..args.jobs.min(jobs.len()) {
            scope.spawn(|| loop {
                if stop.is_stopped() {
                    break;
                }
                let i = next.fetch_add(1, Ordering::SeqCst);
                let Some(job) = jobs.get(i) else { break };
                let outcome = run_job(&exe, &args, &label(&points[job.point]), job, &stop);
                let finished = done.fetch_add(1, Ordering::SeqCst) + 1;
                match &outcome {
                    Ok(o) => outln!(
                        "[{finished}/{}] {} seed {}: final return {:.2} ± {:.2} (trained in {:.1} s)",
                        jobs.len(),
                        o.label,
                        o.seed,
                        o.mean_return,
                        o.std_return,
                        o.train_wall_s
                    ),
                    Err(e) => outln!("[{finished}/{}] {e}", jobs.len()),
                }
                if let Ok(mut all) = results.lock() {
                    all[i] = Some(outcome);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_default();
    let mut failures = Vec::new();
    let mut finished = Vec::new();
    for (job, result) in jobs.iter().zip(results) {
        match result {
            Some(Ok(o)) => finished.push((job, o)),
            Some(Err(e)) => failures.push(e),
            None => failures.push(format!("{}: not run", job.dir.display())),
        }
    }
    if stop.is_stopped() {
        outln!(
            "sweep stopped: {} of {} runs finished; the same command continues it",
            finished.len(),
            jobs.len()
        );
    }
    let table = summary_table(&points, &finished);
    // A table of no finished run would only erase the last one written.
    if !finished.is_empty() {
        crate::run_dir::write_atomic(&out.join("sweep.md"), table.as_bytes())
            .map_err(|e| CliError::failed(format!("cannot write sweep.md: {e}")))?;
    }
    out!("{table}");
    if !finished.is_empty() {
        let dirs: Vec<PathBuf> = finished.iter().map(|(job, _)| job.dir.clone()).collect();
        for (kind, file) in [
            (PlotKind::Curve, "sweep.png"),
            (PlotKind::Final, "finals.png"),
        ] {
            super::plot::run(PlotArgs {
                dirs: dirs.clone(),
                out: out.join(file),
                smooth: crate::plots::MOVING_AVERAGE,
                label: Vec::new(),
                x: PlotX::Steps,
                y: PlotY::Return,
                kind,
            })?;
        }
    }
    if stop.is_stopped() {
        Err(CliError::Interrupted)
    } else if failures.is_empty() {
        Ok(())
    } else {
        Err(CliError::failed(format!(
            "{} of {} runs failed:\n  {}",
            failures.len(),
            jobs.len(),
            failures.join("\n  ")
        )))
    }
}

/// Trains (or resumes, or skips) one run, then evaluates it.
/// Refuses a `--steps` shorter than what finished runs of this sweep were
/// trained to (they cannot be trained back; their table would be lost).
fn check_finished_lengths(jobs: &[Job], steps: Option<u64>) -> Result<(), CliError> {
    let Some(steps) = steps else { return Ok(()) };
    for job in jobs {
        let Ok(text) = std::fs::read_to_string(job.dir.join(FINAL_EVAL)) else {
            continue;
        };
        if let Ok(Outcome {
            steps: Some(done), ..
        }) = serde_json::from_str::<Outcome>(&text)
        {
            if done > steps {
                return Err(CliError::usage(format!(
                    "{} finished at {done} steps, past --steps {steps}: give --steps of at least {done}, or another --out",
                    job.dir.display()
                )));
            }
        }
    }
    Ok(())
}

/// Waits for `child`; a stop request is passed on to it as SIGINT (it
/// stops after a final checkpoint) and then waited for as well.
fn wait_or_stop(child: &mut Child, stop: &StopRequest) -> std::io::Result<ExitStatus> {
    let mut asked = false;
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(status);
        }
        if stop.is_stopped() && !asked {
            interrupt(child);
            asked = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
}

#[cfg(unix)]
fn interrupt(child: &mut Child) {
    if let Ok(pid) = libc::pid_t::try_from(child.id()) {
        // SAFETY: kill(2) with a child's pid (not yet reaped: try_wait saw
        // it running) and a valid signal number; it touches no memory.
        unsafe {
            libc::kill(pid, libc::SIGINT);
        }
    }
}

#[cfg(not(unix))]
fn interrupt(child: &mut Child) {
    let _ = child.kill();
}

fn run_job(
    exe: &Path,
    args: &SweepArgs,
    label: &str,
    job: &Job,
    stop: &StopRequest,
) -> Result<Outcome, String> {
    let name = format!("{label} seed {}", job.seed);
    let marker = job.dir.join(FINAL_EVAL);
    // Finished at this length: done. At another length (a sweep run
    // again with more --steps), it resumes to the new length below.
    if let Ok(text) = std::fs::read_to_string(&marker) {
        if let Ok(outcome) = serde_json::from_str::<Outcome>(&text) {
            if outcome.steps == args.steps {
                return Ok(outcome);
            }
        }
    }
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&job.log)
        .map_err(|e| format!("{name}: cannot open {}: {e}", job.log.display()))?;
    let output = |log: &std::fs::File| -> Result<Stdio, String> {
        log.try_clone()
            .map(Stdio::from)
            .map_err(|e| format!("{name}: {e}"))
    };
    let mut train = Command::new(exe);
    train.arg("train");
    if job.dir.join(crate::run_dir::CONFIG).exists() {
        // Interrupted: continue from its checkpoint.
        train.arg("--resume").arg(&job.dir);
        if let Some(steps) = args.steps {
            train.arg("--steps").arg(steps.to_string());
        }
    } else {
        if let Some(algo) = &args.algo {
            train.arg(algo);
        }
        if let Some(env) = &args.env {
            train.arg("--env").arg(env);
        }
        if let Some(steps) = args.steps {
            train.arg("--steps").arg(steps.to_string());
        }
        if let Some(config) = &args.config {
            train.arg("--config").arg(config);
        }
        for (k, v) in &job.overrides {
            train.arg("--set").arg(format!("{k}={v}"));
        }
        train
            .arg("--seed")
            .arg(job.seed.to_string())
            .arg("--out")
            .arg(&job.dir);
    }
    train.arg("--threads").arg(args.threads.to_string());
    // A process group of its own: a terminal's Ctrl-C reaches the sweep
    // alone, which passes it on once (a second SIGINT would make the run
    // quit without its final checkpoint).
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(&mut train, 0);
    let start = Instant::now();
    let mut child = train
        .stdout(output(&log)?)
        .stderr(output(&log)?)
        .spawn()
        .map_err(|e| format!("{name}: cannot start drl train: {e}"))?;
    let status = wait_or_stop(&mut child, stop).map_err(|e| format!("{name}: drl train: {e}"))?;
    let train_wall_s = start.elapsed().as_secs_f64();
    if stop.is_stopped() && !status.success() {
        return Err(format!("{name}: stopped; its checkpoint continues it"));
    }
    if !status.success() {
        return Err(format!(
            "{name}: drl train failed ({status}); see {}",
            job.log.display()
        ));
    }
    let eval = Command::new(exe)
        .arg("eval")
        .arg(&job.dir)
        .arg("--episodes")
        .arg(args.eval_episodes.to_string())
        .arg("--json")
        .stderr(output(&log)?)
        .output()
        .map_err(|e| format!("{name}: cannot start drl eval: {e}"))?;
    let stdout = String::from_utf8_lossy(&eval.stdout);
    let json: serde_json::Value = stdout
        .lines()
        .last()
        .and_then(|line| serde_json::from_str(line).ok())
        .filter(|_| eval.status.success())
        .ok_or_else(|| format!("{name}: drl eval failed; see {}", job.log.display()))?;
    let number = |key: &str| json[key].as_f64().unwrap_or(f64::NAN);
    let outcome = Outcome {
        label: label.to_string(),
        seed: job.seed,
        steps: args.steps,
        mean_return: number("mean_return"),
        std_return: number("std_return"),
        train_wall_s,
    };
    let text = serde_json::to_string(&outcome).map_err(|e| format!("{name}: {e}"))?;
    crate::run_dir::write_atomic(&marker, text.as_bytes())
        .map_err(|e| format!("{name}: cannot write {}: {e}", marker.display()))?;
    Ok(outcome)
}

/// The markdown table: a row per grid point, its seeds' final returns.
fn summary_table(points: &[Vec<(String, String)>], finished: &[(&Job, Outcome)]) -> String {
    let mut table = String::from(
        "| grid point | final greedy return per seed | mean ± std | train wall per run (s) |\n\
         |---|---|---:|---:|\n",
    );
    for (p, point) in points.iter().enumerate() {
        let runs: Vec<&Outcome> = finished
            .iter()
            .filter(|(job, _)| job.point == p)
            .map(|(_, o)| o)
            .collect();
        if runs.is_empty() {
            continue;
        }
        let returns: Vec<f64> = runs.iter().map(|o| o.mean_return).collect();
        let walls: Vec<f64> = runs.iter().map(|o| o.train_wall_s).collect();
        let per_seed = runs
            .iter()
            .map(|o| format!("{:.1} (s{})", o.mean_return, o.seed))
            .collect::<Vec<_>>()
            .join(", ");
        let (r, w) = (Summary::of(&returns), Summary::of(&walls));
        table.push_str(&format!(
            "| {} | {per_seed} | {:.1} ± {:.1} | {:.1} |\n",
            label(point),
            r.mean,
            r.std,
            w.mean
        ));
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_are_lists_and_ranges() {
        assert_eq!(parse_seeds("1-3").unwrap(), vec![1, 2, 3]);
        assert_eq!(
            parse_seeds("101, 103,105-106").unwrap(),
            vec![101, 103, 105, 106]
        );
        assert!(parse_seeds("3-1").is_err());
        assert!(parse_seeds("1,1").is_err());
        assert!(parse_seeds("x").is_err());
    }

    #[test]
    fn grid_values_keep_their_brackets() {
        assert_eq!(
            parse_grid("net_arch=[64,64], [256,256]").unwrap(),
            (
                "net_arch".into(),
                vec!["[64,64]".into(), "[256,256]".into()]
            )
        );
        assert_eq!(
            parse_grid("gamma=0.9,0.99").unwrap().1,
            vec!["0.9".to_string(), "0.99".to_string()]
        );
        assert!(parse_grid("gamma=").is_err());
        assert!(parse_grid("net_arch=[64,64").is_err());
        assert!(parse_grid("gamma=0.9,,0.99").is_err());
        assert!(parse_grid("gamma=0.9,0.9").is_err());
    }

    #[test]
    fn the_grid_is_every_combination_named_for_the_file_system() {
        let grid = vec![
            (
                "gamma".to_string(),
                vec!["0.9".to_string(), "0.99".to_string()],
            ),
            ("net_arch".to_string(), vec!["[8]".to_string()]),
        ];
        let points = combinations(&grid);
        assert_eq!(points.len(), 2);
        assert_eq!(label(&points[1]), "gamma=0.99,net_arch=[8]");
        assert_eq!(run_name(&points[1], 3), "gamma=0.99,net_arch=_8_-s3");
        assert_eq!(combinations(&[]), vec![Vec::new()]);
        assert_eq!(run_name(&[], 7), "s7");
    }
}
