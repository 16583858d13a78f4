//! `drl sweep`: a grid × seeds run as separate processes, each run the same
//! as a `drl train` of its settings; a sweep run again skips what is done
//! and continues what is not; a bad grid fails before anything runs.

mod common;

use common::{drl, scratch, succeeded};
use std::path::Path;

/// metrics.csv without its wall-time column.
fn metrics_without_time(run: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    text.lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(1);
            cells.join(",")
        })
        .collect()
}

fn success(out: std::process::Output) -> String {
    succeeded(out).0
}

#[test]
fn a_sweep_runs_every_grid_point_and_seed_as_drl_train_would() {
    let dir = scratch("sweep-cli", "grid");
    let sweep = [
        "sweep",
        "q-learning",
        "--env",
        "GridWorld-5x5",
        "--steps",
        "1500",
        "--seeds",
        "1,2",
        "--grid",
        "gamma=0.9,0.99",
        "--jobs",
        "2",
        "--out",
        "sw",
    ];
    let out = success(drl(&dir, &sweep));
    assert!(
        out.contains("2 grid points × 2 seeds = 4 runs, 2 at a time"),
        "{out}"
    );
    let sw = dir.join("sw");
    for name in [
        "gamma=0.9-s1",
        "gamma=0.9-s2",
        "gamma=0.99-s1",
        "gamma=0.99-s2",
    ] {
        let run = sw.join(name);
        assert!(run.join("final_eval.json").exists(), "{name}");
        assert!(
            sw.join("logs").join(format!("{name}.log")).exists(),
            "{name}"
        );
    }
    let table = std::fs::read_to_string(sw.join("sweep.md")).unwrap();
    let rows: Vec<&str> = table
        .lines()
        .filter(|l| l.starts_with("| gamma="))
        .collect();
    assert_eq!(rows.len(), 2, "{table}");
    assert!(
        rows.iter()
            .all(|r| r.contains("(s1)") && r.contains("(s2)")),
        "{table}"
    );
    for picture in ["sweep.png", "finals.png"] {
        assert!(std::fs::metadata(sw.join(picture)).unwrap().len() > 2000);
    }

    // One of its runs is the run `drl train` makes of the same settings.
    success(drl(
        &dir,
        &[
            "train",
            "q-learning",
            "--env",
            "GridWorld-5x5",
            "--steps",
            "1500",
            "--seed",
            "2",
            "--set",
            "gamma=0.99",
            "--out",
            "alone",
        ],
    ));
    assert_eq!(
        metrics_without_time(&sw.join("gamma=0.99-s2")),
        metrics_without_time(&dir.join("alone"))
    );

    // Again: nothing is retrained (the logs do not grow) and the table is the same.
    let log = sw.join("logs/gamma=0.9-s1.log");
    let before = std::fs::metadata(&log).unwrap().len();
    let again = success(drl(&dir, &sweep));
    assert_eq!(std::fs::metadata(&log).unwrap().len(), before);
    assert_eq!(std::fs::read_to_string(sw.join("sweep.md")).unwrap(), table);
    assert!(again.contains("[4/4]"), "{again}");

    // Longer: every run continues from where it ended to the new length.
    let mut longer = sweep.to_vec();
    longer[5] = "3000";
    success(drl(&dir, &longer));
    let metrics = metrics_without_time(&sw.join("gamma=0.99-s2"));
    assert!(metrics.len() > metrics_without_time(&dir.join("alone")).len());
    let marker = std::fs::read_to_string(sw.join("gamma=0.99-s2/final_eval.json")).unwrap();
    assert!(marker.contains("\"steps\":3000"), "{marker}");
}

#[test]
fn a_bad_grid_fails_before_any_run() {
    let dir = scratch("sweep-cli", "bad");
    let out = drl(
        &dir,
        &[
            "sweep",
            "q-learning",
            "--env",
            "GridWorld-5x5",
            "--steps",
            "500",
            "--grid",
            "no_such_key=1,2",
            "--out",
            "sw",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no_such_key"), "{err}");
    assert!(!dir.join("sw").exists());
    for seeds in ["3-1", "1,1", "a"] {
        let out = drl(
            &dir,
            &["sweep", "q-learning", "--seeds", seeds, "--out", "sw"],
        );
        assert_eq!(out.status.code(), Some(2), "--seeds {seeds}");
    }
}

/// A sweep holds its directory: a second sweep on it at once is refused,
/// SIGINT to the sweep stops its running `drl train` (after a final
/// checkpoint, the same command continuing it), and a rerun with fewer
/// steps than its finished runs is refused before sweep.md changes.
#[test]
fn a_sweep_locks_its_directory_stops_its_runs_and_keeps_its_table() {
    let dir = scratch("sweep-cli", "lock");
    let long = [
        "sweep",
        "ppo",
        "--env",
        "CartPole-v1",
        "--steps",
        "400000",
        "--seeds",
        "1",
        "--out",
        "sw",
    ];
    let mut first = std::process::Command::new(env!("CARGO_BIN_EXE_drl"))
        .args(long)
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The run is under way once its config is written.
    let run = dir.join("sw/s1");
    let start = std::time::Instant::now();
    while !run.join("config.toml").exists() {
        assert!(
            start.elapsed().as_secs() < 60,
            "the sweep's run never started"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let second = drl(&dir, &long);
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("in use"), "{err}");

    // The child's pid, from its run's lock file.
    let lock = std::fs::read_to_string(run.join(".lock")).unwrap();
    let child: u32 = lock.split_whitespace().nth(1).unwrap().parse().unwrap();
    let killed = std::process::Command::new("kill")
        .args(["-INT", &first.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = first.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "the sweep says it was interrupted"
    );
    assert!(
        !Path::new(&format!("/proc/{child}")).exists(),
        "drl train {child} outlived its sweep"
    );
    assert!(
        run.join("checkpoint.safetensors").exists(),
        "the stopped run kept a checkpoint"
    );

    // A finished sweep, then a rerun asking for fewer steps.
    let short = |steps: &str| {
        drl(
            &dir,
            &[
                "sweep",
                "q-learning",
                "--env",
                "GridWorld-5x5",
                "--steps",
                steps,
                "--seeds",
                "1",
                "--out",
                "done",
            ],
        )
    };
    success(short("1000"));
    let table = std::fs::read_to_string(dir.join("done/sweep.md")).unwrap();
    let again = short("500");
    assert_eq!(again.status.code(), Some(2));
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(err.contains("past --steps 500"), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("done/sweep.md")).unwrap(),
        table
    );
}
