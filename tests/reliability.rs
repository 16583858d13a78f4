//! The run directory against faults and hostile input: one run per
//! directory (a lock held for the whole run), torn CSV rows repaired,
//! runs killed at any moment resumable with whole rows only, a closed
//! stdout survived, sizes refused before anything is allocated, and every
//! refusal a one-line exit 2 that leaves the run directory as it was.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

use common::drl;

const DRL: &str = env!("CARGO_BIN_EXE_drl");

fn scratch(name: &str) -> PathBuf {
    common::scratch("reliability", name)
}

fn ok(out: Output) -> String {
    common::succeeded(out).1
}

/// Exit code 2, one line on stderr holding every needle, no panic.
fn refused(out: Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "not one line:\n{err}");
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` not in: {err}");
    }
}

/// Every file of a directory with a hash of its bytes, to show that
/// nothing changed. The lock file is left out: it names whoever held the
/// lock last, which a refused run did for a moment.
fn contents(dir: &Path) -> Vec<(String, u64)> {
    let hash = |bytes: Vec<u8>| {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let mut files: Vec<(String, u64)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file() && e.file_name() != ".lock")
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            (name, hash(std::fs::read(e.path()).unwrap()))
        })
        .collect();
    files.sort();
    files
}

/// The `global_step` and `episode` columns of a metrics.csv, asserting that
/// every row is whole.
fn metric_rows(path: &Path) -> Vec<(u64, u64)> {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "a torn row in {}",
        path.display()
    );
    text.lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), 5, "a torn row: {l}");
            (cells[0].parse().unwrap(), cells[2].parse().unwrap())
        })
        .collect()
}

/// Steps never go back and episodes count up one by one.
fn assert_in_order(rows: &[(u64, u64)]) {
    for (k, w) in rows.windows(2).enumerate() {
        assert!(w[1].0 >= w[0].0, "steps go back at row {k}: {w:?}");
        assert_eq!(
            w[1].1,
            w[0].1 + 1,
            "episodes skip or repeat at row {k}: {w:?}"
        );
    }
}

fn wait_for(path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Starts `drl args…` in `cwd` in the background, its output discarded.
fn spawn_quiet(cwd: &Path, args: &[&str]) -> std::process::Child {
    Command::new(DRL)
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

#[test]
fn a_run_directory_holds_one_run_at_a_time() {
    let dir = scratch("lock");
    let mut first = spawn_quiet(
        &dir,
        &["train", "dqn", "--steps", "2000000", "--out", "run"],
    );
    wait_for(&dir.join("run/config.toml"));
    let before = contents(&dir.join("run"));
    refused(
        drl(&dir, &["train", "--resume", "run", "--steps", "3000000"]),
        &["in use by another drl run", &format!("pid {}", first.id())],
    );
    refused(
        drl(&dir, &["train", "dqn", "--out", "run"]),
        &["in use by another drl run"],
    );
    first.kill().unwrap();
    first.wait().unwrap();
    // The other runs changed nothing (the first had not checkpointed yet).
    let after = contents(&dir.join("run"));
    let names = |c: &[(String, u64)]| c.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&after), names(&before));
    // Killed before its first checkpoint, the run resumes from step 0.
    let note = ok(drl(&dir, &["train", "--resume", "run", "--steps", "2000"]));
    assert!(note.contains("starting it from step 0"), "{note}");
}

#[test]
fn a_torn_last_row_is_repaired_on_resume_and_skipped_by_readers() {
    let dir = scratch("torn");
    ok(drl(
        &dir,
        &["train", "q-learning", "--steps", "3000", "--out", "run"],
    ));
    for file in ["metrics.csv", "losses.csv"] {
        let path = dir.join("run").join(file);
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("2990,0.1"); // a disk filling mid-row
        std::fs::write(&path, text).unwrap();
    }
    ok(drl(&dir, &["plot", "run", "--out", "plot.png"]));
    let note = ok(drl(&dir, &["train", "--resume", "run", "--steps", "6000"]));
    assert!(note.contains("dropped the torn last row of"), "{note}");
    assert_in_order(&metric_rows(&dir.join("run/metrics.csv")));
}

#[test]
fn a_run_killed_at_any_moment_resumes_with_whole_rows() {
    let dir = scratch("kill");
    let args = |resume: bool| -> Vec<&'static str> {
        let mut a = vec!["train"];
        if resume {
            a.extend(["--resume", "run"]);
        } else {
            a.extend(["dqn", "--out", "run"]);
        }
        a.extend(["--steps", "8000", "--checkpoint-every", "200"]);
        a
    };
    for (k, ms) in [150u64, 400, 250, 700, 330, 550].into_iter().enumerate() {
        let mut child = spawn_quiet(&dir, &args(k > 0));
        std::thread::sleep(Duration::from_millis(ms));
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if k == 0 {
            wait_for(&dir.join("run/config.toml"));
        }
    }
    ok(drl(&dir, &args(true)));
    let rows = metric_rows(&dir.join("run/metrics.csv"));
    assert!(!rows.is_empty());
    assert_in_order(&rows);
    ok(drl(&dir, &["eval", "run", "--episodes", "2"]));
}

#[test]
fn a_closed_stdout_does_not_kill_a_run() {
    let dir = scratch("pipe");
    let mut child = Command::new(DRL)
        .args(["train", "dqn", "--steps", "3000", "--out", "run"])
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // as `| head -0` would
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    assert!(dir.join("run/checkpoint.safetensors").exists());
    assert!(dir.join("run/reward_curve.png").exists());
}

#[test]
fn sizes_are_refused_before_anything_is_allocated() {
    let dir = scratch("sizes");
    for (args, needles) in [
        (
            vec!["dqn", "--set", "net_arch=[100000000000]"],
            vec!["net_arch"],
        ),
        (
            vec!["dqn", "--set", "net_arch=[9223372036854775807]"],
            vec!["net_arch"],
        ),
        (
            vec![
                "sac",
                "--set",
                "batch_size=1000000000000",
                "--set",
                "buffer_size=1000000000000",
            ],
            vec!["batch_size"],
        ),
        (
            vec![
                "dqn",
                "--set",
                "batch_size=1000000000000",
                "--set",
                "buffer_size=1000000000000",
            ],
            vec!["batch_size"],
        ),
        (
            vec![
                "ppo",
                "--set",
                "num_steps=100000000000",
                "--steps",
                "1000000000000000",
            ],
            vec!["num_steps"],
        ),
        (
            vec!["ppo", "--num-envs", "50000", "--steps", "1000"],
            vec!["longer than the whole run"],
        ),
        (
            vec!["dqn", "--set", "net_arch=[0]"],
            vec!["net_arch", "> 0"],
        ),
        (
            vec!["dqn", "--set", "buffer_size=10", "--set", "batch_size=64"],
            vec!["batch_size"],
        ),
        (
            vec!["q-learning", "--env", "MinAtar/Breakout-v1"],
            vec!["one-hot"],
        ),
    ] {
        let mut full = vec!["train"];
        full.extend(args.iter().copied());
        full.extend(["--out", "run"]);
        refused(drl(&dir, &full), &needles);
        assert!(!dir.join("run/config.toml").exists(), "{args:?}");
    }
}

#[test]
fn unwritable_places_and_wrong_paths_are_input_errors() {
    let dir = scratch("paths");
    std::fs::write(dir.join("a-file"), "not a directory").unwrap();
    refused(
        drl(&dir, &["train", "q-learning", "--out", "a-file/run"]),
        &["a-file/run"],
    );
    refused(drl(&dir, &["eval", "a-file"]), &["is a file"]);
    ok(drl(
        &dir,
        &["train", "q-learning", "--steps", "500", "--out", "run"],
    ));
    refused(
        drl(&dir, &["plot", "run", "--out", "no-such-folder/plot.png"]),
        &["no-such-folder/plot.png", "cannot write it"],
    );
    // A refused resume leaves the run as it was.
    let before = contents(&dir.join("run"));
    refused(
        drl(&dir, &["train", "--resume", "run", "--steps", "10"]),
        &["past --steps 10"],
    );
    assert_eq!(contents(&dir.join("run")), before);
}

#[test]
fn a_damaged_checkpoint_is_refused_by_eval_and_resume() {
    let dir = scratch("damaged");
    ok(drl(
        &dir,
        &["train", "dqn", "--steps", "1500", "--out", "run"],
    ));
    let path = dir.join("run/checkpoint.safetensors");
    let mut bytes = std::fs::read(&path).unwrap();
    // A bit in the tensor data, past the header: a weight silently changed.
    let last = bytes.len() - 5;
    bytes[last] ^= 0x40;
    std::fs::write(&path, bytes).unwrap();
    refused(drl(&dir, &["eval", "run"]), &["checksum mismatch"]);
    refused(
        drl(&dir, &["train", "--resume", "run", "--steps", "3000"]),
        &["checksum mismatch"],
    );
}

/// A checkpoint is bound to its run: files beside it of another run or
/// save, another run's whole checkpoint set, and a config.toml whose run
/// was relabelled are refused by eval and resume, in one line, the run
/// directory left as it was.
#[test]
fn checkpoints_and_their_files_are_bound_to_their_run() {
    let dir = scratch("bound");
    let train = |out: &str, seed: &str| {
        ok(drl(
            &dir,
            &[
                "train",
                "dqn",
                "--steps",
                "1200",
                "--seed",
                seed,
                "--set",
                "learning_starts=200",
                "--out",
                out,
            ],
        ))
    };
    train("a", "1");
    train("b", "1");
    train("c", "2");
    let beside = |run: &str, part: &str| -> PathBuf {
        std::fs::read_dir(dir.join(run))
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.to_string_lossy().contains(&format!(".{part}-")))
            .unwrap()
    };
    let resume = |run: &str| drl(&dir, &["train", "--resume", run, "--steps", "2400"]);

    // Another run's run state (and replay) copied under this run's names
    // (run c's: runs a and b, one config and seed, write the same bytes).
    for part in ["state", "replay"] {
        let mine = beside("a", part);
        let saved = std::fs::read(&mine).unwrap();
        std::fs::copy(beside("c", part), &mine).unwrap();
        let before = contents(&dir.join("a"));
        refused(resume("a"), &["another file's"]);
        refused(drl(&dir, &["eval", "a"]), &["another file's"]);
        assert_eq!(contents(&dir.join("a")), before);
        std::fs::write(&mine, saved).unwrap();
    }

    // Run b's whole checkpoint set copied into run a (same algorithm, env
    // and seed: only the run ids differ).
    let a = dir.join("a");
    for entry in std::fs::read_dir(&a).unwrap() {
        let path = entry.unwrap().path();
        if path.to_string_lossy().contains("checkpoint.safetensors") {
            std::fs::remove_file(path).unwrap();
        }
    }
    for entry in std::fs::read_dir(dir.join("b")).unwrap() {
        let path = entry.unwrap().path();
        if path.to_string_lossy().contains("checkpoint.safetensors") {
            std::fs::copy(&path, a.join(path.file_name().unwrap())).unwrap();
        }
    }
    refused(resume("a"), &["another run", "written by run"]);
    refused(drl(&dir, &["eval", "a"]), &["another run"]);

    // Run c relabelled as seed 1 by hand.
    let config = dir.join("c/config.toml");
    let text = std::fs::read_to_string(&config).unwrap();
    std::fs::write(&config, text.replace("seed = 2", "seed = 1")).unwrap();
    refused(
        resume("c"),
        &["another run", "seed 2, not dqn on CartPole-v1, seed 1"],
    );
    refused(drl(&dir, &["eval", "c"]), &["another run"]);

    // Run b itself still resumes and evaluates.
    ok(resume("b"));
    ok(drl(&dir, &["eval", "b"]));
}

/// Issue 36's second round, at the command line: argument errors in one
/// line, counts bounded by the machine or by a stated limit, sweeps that
/// name a key or a value twice, seeds a config file cannot hold, and an
/// unknown preset, each refused (exit 2, one line) before a directory is
/// made.
#[test]
fn hostile_arguments_are_refused_in_one_line_before_anything_is_written() {
    let dir = scratch("round-two");
    // Each command line split at spaces, with the word its refusal names.
    let cases = [
        ("train --steps -5", "'-5'"),
        ("train --resume x --out y", "--resume"),
        (
            "train ppo --threads 18446744073709551615 --out r",
            "--threads",
        ),
        ("train ppo --seed 18446744073709551615 --out r", "--seed"),
        (
            "train ppo --eval-episodes 18446744073709551615 --out r",
            "episodes",
        ),
        (
            "train option-critic --set num_options=100000000000 --out r",
            "num_options",
        ),
        (
            "train pets --set cem_iterations=1000000000000 --out r",
            "cem_iterations",
        ),
        ("train smdp-q --set episodes=0 --out r", "episodes"),
        ("train ppo --set learning_rate=inf --out r", "learning_rate"),
        (
            "train ppo --set total_timesteps=0 --out r",
            "total_timesteps",
        ),
        (
            "train h-dqn --set batch_size=100 --set buffer_size=10 --out r",
            "batch_size",
        ),
        ("eval r --episodes 1000000000000", "episodes"),
        (
            "sweep ppo --grid gamma=0.9 --grid gamma=0.99 --out s",
            "twice",
        ),
        ("sweep ppo --grid gamma=0.9,0.9 --out s", "twice"),
        ("sweep ppo --seeds 1-100000000000 --out s", "--seeds"),
    ];
    for (line, needle) in cases {
        let args: Vec<&str> = line.split(' ').collect();
        refused(drl(&dir, &args), &[needle]);
        assert!(
            !dir.join("r").exists() && !dir.join("s").exists(),
            "{line} wrote a directory"
        );
    }
    refused(
        drl(&dir, &["train", "ppo", "--set", "", "--out", "r"]),
        &["KEY=VALUE"],
    );
    std::fs::write(
        dir.join("bogus.toml"),
        "algo = \"ppo\"\npreset = \"bogus\"\n",
    )
    .unwrap();
    refused(
        drl(&dir, &["train", "--config", "bogus.toml", "--out", "r"]),
        &["bogus"],
    );
}

/// Refusals say what is wrong in the user's words: the observations of a
/// tabular agent, a checkpoint that is a directory, and how to raise a
/// spent episode budget.
#[test]
fn refusals_name_the_space_the_file_and_the_way_out() {
    let dir = scratch("messages");
    refused(
        drl(
            &dir,
            &["train", "q-learning", "--env", "CartPole-v1", "--out", "r"],
        ),
        &["its observations are Box"],
    );
    refused(
        drl(
            &dir,
            &["train", "dqn", "--env", "Pendulum-v1", "--out", "r"],
        ),
        &["its action space is Box"],
    );
    ok(drl(
        &dir,
        &[
            "train",
            "q-learning",
            "--steps",
            "100000",
            "--out",
            "budget",
        ],
    ));
    refused(
        drl(&dir, &["train", "--resume", "budget", "--steps", "200000"]),
        &["--set episodes=N"],
    );
    let checkpoint = dir.join("budget/checkpoint.safetensors");
    std::fs::remove_file(&checkpoint).unwrap();
    std::fs::create_dir(&checkpoint).unwrap();
    refused(drl(&dir, &["eval", "budget"]), &["is a directory"]);
}

/// Input has bounds: an endless config file is refused without reading it
/// all, and a huge name is refused at once, echoed cut short.
#[test]
fn endless_files_and_huge_names_are_refused_quickly_and_briefly() {
    let dir = scratch("bounded-input");
    refused(
        drl(
            &dir,
            &["train", "ppo", "--config", "/dev/zero", "--out", "r"],
        ),
        &["too large for a config file"],
    );
    let huge = "A".repeat(100_000);
    for args in [
        ["train", "ppo", "--env", huge.as_str(), "--out", "r"],
        ["train", huge.as_str(), "--out", "r", "--seed", "1"],
    ] {
        let started = Instant::now();
        let out = drl(&dir, &args);
        assert!(started.elapsed() < Duration::from_secs(5));
        assert!(
            out.stderr.len() < 2_000,
            "{} bytes of error",
            out.stderr.len()
        );
        refused(out, &["(100000 bytes)"]);
    }
}

/// The memory check adds up what a run holds: an actor and a critic that
/// each fit, but not together, are refused before either is allocated.
#[test]
fn networks_that_fit_alone_but_not_together_are_refused_at_once() {
    let Some(available) = drl::rl::memory::available() else {
        return;
    };
    // On CartPole each network of one hidden layer of width w holds about
    // 40 bytes × 7w (actor) or 6w (critic): one alone takes ~0.7 of the
    // memory available, the two ~1.3.
    let width = available / 400;
    let dir = scratch("memory-sum");
    let arch = format!("net_arch=[{width}]");
    let started = Instant::now();
    refused(
        drl(&dir, &["train", "ppo", "--set", &arch, "--out", "r"]),
        &["actor and critic"],
    );
    assert!(started.elapsed() < Duration::from_secs(10));
    assert!(!dir.join("r").exists());
}
