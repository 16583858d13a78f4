//! End-to-end tests of the `drl` binary: every error case with its exit
//! code, and tiny runs trained, evaluated, resumed, plotted and drawn.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const DRL: &str = env!("CARGO_BIN_EXE_drl");

/// A fresh, empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `drl args…` in `cwd`.
fn drl_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(DRL)
        .args(args)
        .current_dir(cwd)
        .env_remove("RUST_BACKTRACE")
        .output()
        .expect("the drl binary runs")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Asserts success and returns stdout.
fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        out.status.code(),
        stdout(&out),
        stderr(&out)
    );
    stdout(&out)
}

/// Asserts exit code `code` with one clear line on stderr containing
/// every one of `needles`, and no panic.
fn fails_with(out: Output, code: i32, needles: &[&str]) {
    let err = stderr(&out);
    assert_eq!(
        out.status.code(),
        Some(code),
        "stderr:\n{err}\nstdout:\n{}",
        stdout(&out)
    );
    assert!(
        !err.contains("panicked") && !err.contains("internal error"),
        "{err}"
    );
    assert!(!err.contains("stack backtrace"), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` not in:\n{err}");
    }
    if !err.contains("For more information, try '--help'") {
        assert_eq!(err.trim().lines().count(), 1, "not one line:\n{err}");
    }
}

fn usage_error(cwd: &Path, args: &[&str], needles: &[&str]) {
    fails_with(drl_in(cwd, args), 2, needles);
}

/// The last line of stdout as a JSON object.
fn last_json(text: &str) -> serde_json::Value {
    let line = text.trim().lines().last().expect("some output");
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
}

fn metrics_rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("global_step,wall_time_s,episode,episode_return,episode_length")
    );
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn assert_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[1..4], b"PNG", "{}", path.display());
    assert!(bytes.len() > 2000, "{} is tiny", path.display());
}

fn assert_gif(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..6], b"GIF89a", "{}", path.display());
    assert!(bytes.len() > 500, "{} is tiny", path.display());
}

/// The frames of a GIF as RGB rows, and its size.
fn read_gif(path: &Path) -> ((usize, usize), Vec<Vec<u8>>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut decoder = options.read_info(file).unwrap();
    let size = (usize::from(decoder.width()), usize::from(decoder.height()));
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame().unwrap() {
        assert_eq!((usize::from(frame.width), usize::from(frame.height)), size);
        frames.push(frame.buffer.to_vec());
    }
    (size, frames)
}

fn assert_eval_json(text: &str, algo: &str, env: &str, episodes: u64) -> serde_json::Value {
    let json = last_json(text);
    assert_eq!(json["algo"], algo);
    assert_eq!(json["env"], env);
    assert_eq!(json["episodes"], episodes);
    for key in [
        "mean_return",
        "std_return",
        "min_return",
        "max_return",
        "mean_length",
    ] {
        assert!(json[key].is_number(), "{key} in {json}");
    }
    assert!(json["min_return"].as_f64() <= json["max_return"].as_f64());
    // Each episode's return and length, whose means are the summary's.
    let column = |key: &str| -> Vec<f64> {
        json[key]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (returns, lengths) = (column("returns"), column("lengths"));
    assert_eq!(
        (returns.len() as u64, lengths.len() as u64),
        (episodes, episodes)
    );
    let mean = returns.iter().sum::<f64>() / episodes as f64;
    assert!((mean - json["mean_return"].as_f64().unwrap()).abs() < 1e-9 * mean.abs().max(1.0));
    json
}

#[test]
fn unknown_names_suggest_the_nearest() {
    let cwd = scratch("names");
    usage_error(&cwd, &["train", "dqm"], &["unknown algorithm `dqm`", "dqn"]);
    usage_error(&cwd, &["train", "qlearning"], &["q-learning"]);
    usage_error(
        &cwd,
        &["train", "dqn", "--env", "CartPole-v0"],
        &["unknown env", "CartPole-v1"],
    );
    usage_error(
        &cwd,
        &["train", "dqn", "--env", "pendulum"],
        &["Pendulum-v1"],
    );
    usage_error(
        &cwd,
        &["algos", "--defaults", "ppo2"],
        &["unknown algorithm"],
    );
    usage_error(
        &cwd,
        &["bench", "learning", "nope", "--steps", "10"],
        &["unknown algorithm"],
    );
    usage_error(&cwd, &["frobnicate"], &["frobnicate"]);
    assert!(!cwd.join("runs").exists(), "a failed start left a run dir");
}

#[test]
fn unsupported_action_spaces_are_refused() {
    let cwd = scratch("spaces");
    usage_error(
        &cwd,
        &["train", "dqn", "--env", "Pendulum-v1"],
        &["dqn", "Pendulum-v1"],
    );
    usage_error(
        &cwd,
        &["train", "q-learning", "--env", "CartPole-v1"],
        &["q-learning"],
    );
    usage_error(
        &cwd,
        &["train", "sac", "--env", "CartPole-v1"],
        &["sac", "CartPole-v1"],
    );
}

#[test]
fn bad_hyperparameters_are_refused() {
    let cwd = scratch("set");
    usage_error(
        &cwd,
        &["train", "dqn", "--set", "no_such_key=1"],
        &["no_such_key"],
    );
    usage_error(
        &cwd,
        &["train", "dqn", "--set", "learning_rate=fast"],
        &["learning_rate", "fast"],
    );
    usage_error(
        &cwd,
        &["train", "q-learning", "--set", "alpha=2"],
        &["alpha"],
    );
    usage_error(
        &cwd,
        &["train", "dqn", "--set", "learning_rate"],
        &["KEY=VALUE"],
    );
    usage_error(&cwd, &["train", "dqn", "--steps", "ten"], &["ten"]);
    usage_error(&cwd, &["train", "dqn", "--steps", "0"], &["--steps"]);
    usage_error(
        &cwd,
        &["train", "q-learning", "--num-envs", "4"],
        &["num_envs"],
    );
    usage_error(&cwd, &["train"], &["algorithm"]);
}

#[test]
fn unreadable_configs_are_refused() {
    let cwd = scratch("config");
    usage_error(
        &cwd,
        &["train", "dqn", "--config", "missing.toml"],
        &["missing.toml"],
    );
    std::fs::write(cwd.join("broken.toml"), "algo = [\n").unwrap();
    usage_error(
        &cwd,
        &["train", "--config", "broken.toml"],
        &["broken.toml", "TOML"],
    );
    std::fs::write(cwd.join("typed.toml"), "algo = \"dqn\"\nseed = \"one\"\n").unwrap();
    usage_error(&cwd, &["train", "--config", "typed.toml"], &["seed"]);
    std::fs::write(
        cwd.join("unknown.toml"),
        "algo = \"dqn\"\n[hyperparameters]\nwarp = 9\n",
    )
    .unwrap();
    usage_error(&cwd, &["train", "--config", "unknown.toml"], &["warp"]);
}

#[test]
fn missing_or_corrupt_runs_and_checkpoints_are_refused() {
    let cwd = scratch("checkpoints");
    usage_error(&cwd, &["eval", "no-such-run"], &["no-such-run"]);
    usage_error(
        &cwd,
        &["train", "--resume", "no-such-run"],
        &["no-such-run"],
    );
    usage_error(&cwd, &["plot", "no-such-run"], &["no-such-run"]);
    std::fs::create_dir_all(cwd.join("empty")).unwrap();
    usage_error(&cwd, &["eval", "empty"], &["config.toml"]);

    ok(drl_in(
        &cwd,
        &["train", "q-learning", "--steps", "300", "--out", "run"],
    ));
    std::fs::write(
        cwd.join("run/checkpoint.safetensors"),
        b"\x10\x00\x00\x00garbage",
    )
    .unwrap();
    usage_error(&cwd, &["eval", "run"], &["checkpoint"]);
    usage_error(&cwd, &["train", "--resume", "run"], &["checkpoint"]);
    std::fs::remove_file(cwd.join("run/checkpoint.safetensors")).unwrap();
    usage_error(&cwd, &["eval", "run"], &["no checkpoint"]);
    std::fs::write(cwd.join("run/config.toml"), "algo = \"dqn\"\n").unwrap();
    usage_error(&cwd, &["eval", "run"], &["config"]);
    // An existing run is never overwritten by a new one.
    ok(drl_in(
        &cwd,
        &["train", "q-learning", "--steps", "100", "--out", "again"],
    ));
    usage_error(
        &cwd,
        &["train", "q-learning", "--out", "again"],
        &["--resume"],
    );
}

#[test]
fn listings() {
    let cwd = scratch("listings");
    let envs = ok(drl_in(&cwd, &["envs"]));
    for id in [
        "CartPole-v1",
        "Pendulum-v1",
        "MountainCar-v0",
        "MountainCarContinuous-v0",
        "Acrobot-v1",
        "GridWorld-5x5",
    ] {
        assert!(envs.contains(id), "{id} missing from:\n{envs}");
    }
    assert!(
        envs.contains("Discrete(2)") && envs.contains("500"),
        "{envs}"
    );
    let algos = ok(drl_in(&cwd, &["algos"]));
    for name in [
        "q-learning",
        "sarsa",
        "expected-sarsa",
        "dqn",
        "ddpg",
        "td3",
        "sac",
    ] {
        assert!(algos.contains(name), "{name} missing from:\n{algos}");
    }
    let defaults = ok(drl_in(&cwd, &["algos", "--defaults", "dqn"]));
    let table: toml::Table = defaults.parse().expect("--defaults prints TOML");
    assert_eq!(table["algo"].as_str(), Some("dqn"));
    let hyper = table["hyperparameters"].as_table().unwrap();
    assert!(hyper.contains_key("learning_rate"), "{defaults}");
    assert!(ok(drl_in(&cwd, &["--help"])).contains("train"));
}

#[test]
fn benches_print_one_json_line_per_case() {
    let cwd = scratch("bench");
    let out = ok(drl_in(
        &cwd,
        &["bench", "envs", "--json", "--filter", "cartpole"],
    ));
    let cases: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let names: Vec<&str> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(names, ["cartpole_step", "cartpole_vec16_step"]);
    for c in &cases {
        assert!(c["median_ns"].as_f64().unwrap() > 0.0, "{c}");
        assert!(c["iters"].as_u64().unwrap() > 0, "{c}");
    }
    let out = ok(drl_in(
        &cwd,
        &["bench", "ops", "--json", "--filter", "mlp_small"],
    ));
    assert_eq!(out.lines().count(), 2, "{out}");
    assert_eq!(last_json(&out)["case"], "mlp_small_train");
    usage_error(
        &cwd,
        &["bench", "ops", "--filter", "nothing-like-this"],
        &["mlp_small_act"],
    );
    let row = ok(drl_in(
        &cwd,
        &[
            "bench",
            "learning",
            "q-learning",
            "--steps",
            "500",
            "--seeds",
            "2",
            "--eval-episodes",
            "2",
        ],
    ));
    let last = row.trim().lines().last().unwrap();
    assert!(
        last.starts_with("| q-learning | GridWorld-5x5 | 500 | 2 |"),
        "{row}"
    );
    assert!(last.contains('±'), "{row}");
}

#[test]
fn tabular_run_trains_evaluates_resumes_plots_and_draws() {
    let cwd = scratch("tabular");
    let out = ok(drl_in(
        &cwd,
        &["train", "q-learning", "--steps", "2000", "--out", "run"],
    ));
    let run = cwd.join("run");
    assert!(
        out.trim()
            .lines()
            .last()
            .unwrap()
            .contains("reward_curve.png"),
        "the last line names the reward curve:\n{out}"
    );
    assert!(out.contains("mean return of the last"), "{out}");
    for file in [
        "config.toml",
        "metrics.csv",
        "losses.csv",
        "checkpoint.safetensors",
    ] {
        assert!(run.join(file).is_file(), "{file} missing");
    }
    assert_png(&run.join("reward_curve.png"));
    assert_png(&run.join("policy.png"));
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(config["algo"].as_str(), Some("q-learning"));
    assert_eq!(config["env"].as_str(), Some("GridWorld-5x5"));
    assert_eq!(config["steps"].as_integer(), Some(2000));
    assert_eq!(config["seed"].as_integer(), Some(1));
    assert!(config["hyperparameters"]
        .as_table()
        .unwrap()
        .contains_key("alpha"));
    let rows = metrics_rows(&run);
    assert!(rows.len() > 10, "{} episodes", rows.len());
    let losses = std::fs::read_to_string(run.join("losses.csv")).unwrap();
    assert!(losses.starts_with("global_step,"), "{losses}");

    let eval = ok(drl_in(
        &cwd,
        &[
            "eval",
            "run",
            "--episodes",
            "3",
            "--json",
            "--gif",
            "grid.gif",
        ],
    ));
    let json = assert_eval_json(&eval, "q-learning", "GridWorld-5x5", 3);
    assert!(json["mean_length"].as_f64().unwrap() >= 1.0);
    assert_gif(&cwd.join("grid.gif"));

    // Resume to 3000 steps: the CSV continues where it stopped.
    let out = ok(drl_in(
        &cwd,
        &["train", "--resume", "run", "--steps", "3000"],
    ));
    assert!(out.contains("resuming"), "{out}");
    let resumed = metrics_rows(&run);
    assert!(resumed.len() > rows.len(), "no new episodes");
    assert_eq!(resumed[..rows.len()], rows[..], "the old rows changed");
    let episodes: Vec<u64> = resumed.iter().map(|r| r[2].parse().unwrap()).collect();
    assert!(
        episodes.windows(2).all(|w| w[1] == w[0] + 1),
        "{episodes:?}"
    );
    let last_step: u64 = resumed.last().unwrap()[0].parse().unwrap();
    assert!(last_step > 2000 && last_step <= 3000, "{last_step}");
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(config["steps"].as_integer(), Some(3000));
    usage_error(&cwd, &["train", "dqn", "--resume", "run"], &["q-learning"]);

    // Two seeds as one band; the run's own config reproduces it.
    ok(drl_in(
        &cwd,
        &[
            "train",
            "--config",
            "run/config.toml",
            "--seed",
            "2",
            "--out",
            "seed2",
        ],
    ));
    let seed2: toml::Table = std::fs::read_to_string(cwd.join("seed2/config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(seed2["seed"].as_integer(), Some(2));
    assert_eq!(seed2["steps"].as_integer(), Some(3000));
    let plot = ok(drl_in(&cwd, &["plot", "run", "seed2", "--out", "band.png"]));
    assert!(plot.contains("band.png"), "{plot}");
    assert_png(&cwd.join("band.png"));
}

#[test]
fn default_run_dir_and_config_file() {
    let cwd = scratch("defaults");
    std::fs::write(
        cwd.join("sarsa.toml"),
        "algo = \"sarsa\"\nsteps = 400\n[hyperparameters]\nalpha = 0.5\nexploration = \"linear\"\n",
    )
    .unwrap();
    ok(drl_in(
        &cwd,
        &["train", "--config", "sarsa.toml", "--set", "gamma=0.8"],
    ));
    let runs: Vec<PathBuf> = std::fs::read_dir(cwd.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 1);
    let name = runs[0].file_name().unwrap().to_str().unwrap().to_string();
    assert!(name.starts_with("sarsa-GridWorld-5x5-1-"), "{name}");
    let config: toml::Table = std::fs::read_to_string(runs[0].join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let hyper = config["hyperparameters"].as_table().unwrap();
    assert_eq!(hyper["alpha"].as_float(), Some(0.5));
    assert_eq!(hyper["gamma"].as_float(), Some(0.8));
    assert_eq!(hyper["exploration"].as_str(), Some("linear"));
    assert_eq!(config["steps"].as_integer(), Some(400));
}

#[test]
fn dqn_run_trains_evaluates_plots_and_draws() {
    let cwd = scratch("dqn");
    let out = ok(drl_in(
        &cwd,
        &[
            "train",
            "dqn",
            "--steps",
            "1500",
            "--set",
            "learning_starts=200",
            "--out",
            "run",
            "--threads",
            "1",
        ],
    ));
    assert!(
        out.trim()
            .lines()
            .last()
            .unwrap()
            .contains("reward_curve.png"),
        "{out}"
    );
    let run = cwd.join("run");
    assert_png(&run.join("reward_curve.png"));
    assert!(!run.join("policy.png").exists());
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let hyper = config["hyperparameters"].as_table().unwrap();
    assert_eq!(hyper["learning_starts"].as_integer(), Some(200));
    let losses = std::fs::read_to_string(run.join("losses.csv")).unwrap();
    assert!(losses.lines().count() > 1, "no update logged:\n{losses}");

    let eval = ok(drl_in(
        &cwd,
        &[
            "eval",
            "run",
            "--episodes",
            "5",
            "--json",
            "--gif",
            "cartpole.gif",
        ],
    ));
    assert_eval_json(&eval, "dqn", "CartPole-v1", 5);
    assert_gif(&cwd.join("cartpole.gif"));
    // One frame per state of the episode (the reset and every step), at
    // the scene's size, each captioned: dark glyphs on a pale box in the
    // top-left corner, and anti-aliased edges (grey blends of the black
    // cart and track) below it.
    let said: usize = eval
        .lines()
        .find_map(|l| l.strip_prefix("gif: cartpole.gif ("))
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no frame count in\n{eval}"));
    let ((w, h), frames) = read_gif(&cwd.join("cartpole.gif"));
    assert_eq!((w, h), (480, 320));
    assert_eq!(frames.len(), said);
    assert!(said >= 2, "{said} frames");
    let pixel = |frame: &[u8], x: usize, y: usize| {
        let i = 4 * (y * w + x);
        [frame[i], frame[i + 1], frame[i + 2]]
    };
    for frame in [&frames[0], &frames[said - 1]] {
        let caption = (10..28).flat_map(|y| (8..60).map(move |x| (x, y)));
        let (dark, pale) = caption.fold((0, 0), |(dark, pale), (x, y)| {
            let [r, g, b] = pixel(frame, x, y);
            (
                dark + usize::from(r < 80 && g < 80 && b < 80),
                pale + usize::from(r > 220 && b > 235 && b > r),
            )
        });
        assert!(dark > 30 && pale > 300, "caption: {dark} dark, {pale} pale");
        let greys = (40..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let [r, g, b] = pixel(frame, x, y);
                r == g && g == b && (30..220).contains(&r)
            })
            .count();
        assert!(greys > 20, "{greys} blended edge pixels");
    }
    ok(drl_in(&cwd, &["plot", "run"]));
    assert_png(&cwd.join("plot.png"));

    // A diverging loss stops with exit code 1 and keeps the last good checkpoint.
    fails_with(
        drl_in(
            &cwd,
            &[
                "train",
                "--resume",
                "run",
                "--steps",
                "6000",
                "--set",
                "learning_rate=1e30",
            ],
        ),
        1,
        &["NaN or infinite", "checkpoint"],
    );
    let eval = ok(drl_in(&cwd, &["eval", "run", "--episodes", "2", "--json"]));
    assert_eval_json(&eval, "dqn", "CartPole-v1", 2);
}

/// `drl train sac` on its default env (Pendulum-v1): a tiny run trains,
/// evaluates within the bounds, draws the pendulum and resumes.
#[test]
fn sac_run_trains_evaluates_draws_and_resumes() {
    let cwd = scratch("sac");
    let small = [
        "--set",
        "net_arch=[16]",
        "--set",
        "learning_starts=200",
        "--set",
        "batch_size=32",
    ];
    let mut args = vec!["train", "sac", "--steps", "400", "--out", "run"];
    args.extend(small);
    ok(drl_in(&cwd, &args));
    let run = cwd.join("run");
    let config: toml::Table = std::fs::read_to_string(run.join("config.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(config["env"].as_str(), Some("Pendulum-v1"));
    let losses = std::fs::read_to_string(run.join("losses.csv")).unwrap();
    assert!(losses.lines().next().unwrap().contains("alpha"), "{losses}");
    let eval = ok(drl_in(
        &cwd,
        &[
            "eval",
            "run",
            "--episodes",
            "2",
            "--json",
            "--gif",
            "pendulum.gif",
        ],
    ));
    assert_eval_json(&eval, "sac", "Pendulum-v1", 2);
    assert_gif(&cwd.join("pendulum.gif"));
    ok(drl_in(
        &cwd,
        &["train", "--resume", "run", "--steps", "600"],
    ));
    let rows = metrics_rows(&run);
    assert_eq!(rows.last().unwrap()[0], "600", "{rows:?}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_stops_after_a_final_checkpoint() {
    let cwd = scratch("ctrl-c");
    let child = Command::new(DRL)
        .args([
            "train",
            "dqn",
            "--steps",
            "10000000",
            "--checkpoint-every",
            "5000000",
            "--out",
            "run",
        ])
        .current_dir(&cwd)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until training is under way, then interrupt.
    let metrics = cwd.join("run/metrics.csv");
    let started = std::time::Instant::now();
    while !metrics.exists() && started.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(700));
    match Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
    {
        Ok(status) => assert!(status.success()),
        Err(e) => {
            // No `kill` program here: nothing to test with.
            let mut child = child;
            child.kill().unwrap();
            eprintln!("skipped: cannot run kill: {e}");
            return;
        }
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    assert!(stdout(&out).contains("--resume"), "{}", stdout(&out));
    assert!(cwd.join("run/checkpoint.safetensors").is_file());
    let eval = ok(drl_in(&cwd, &["eval", "run", "--episodes", "1", "--json"]));
    assert_eval_json(&eval, "dqn", "CartPole-v1", 1);
}

#[test]
fn plot_groups_runs_by_config_and_keeps_runs_of_different_lengths() {
    let cwd = scratch("plot-groups");
    let train = |out: &str, steps: &str, seed: &str, set: Option<&str>| {
        let mut args = vec![
            "train",
            "q-learning",
            "--steps",
            steps,
            "--seed",
            seed,
            "--out",
            out,
        ];
        if let Some(s) = set {
            args.extend(["--set", s]);
        }
        ok(drl_in(&cwd, &args));
    };
    train("a1", "2000", "1", None);
    train("a2", "4000", "2", None);
    train("b1", "2000", "1", Some("gamma=0.5"));
    let out = ok(drl_in(&cwd, &["plot", "a1", "a2", "b1", "--smooth", "5"]));
    let lines: Vec<&str> = out.lines().collect();
    assert!(
        lines[0].starts_with("gamma=0.9: 2 runs (2000 to 4000 steps"),
        "{out}"
    );
    assert!(
        lines[1].starts_with("gamma=0.5: 1 run (2000 steps)"),
        "{out}"
    );
    assert_png(&cwd.join("plot.png"));
    // A run named twice (or by another path) counts once.
    let twice = ok(drl_in(
        &cwd,
        &["plot", "b1", "b1", "./b1", "--out", "once.png"],
    ));
    assert!(twice.contains("1 run (2000 steps)"), "{twice}");
    ok(drl_in(
        &cwd,
        &[
            "plot", "a1", "b1", "--x", "episodes", "--y", "length", "--out", "len.png",
        ],
    ));
    assert_png(&cwd.join("len.png"));
    let out = ok(drl_in(
        &cwd,
        &[
            "plot",
            "a1",
            "a2",
            "b1",
            "--kind",
            "final",
            "--x",
            "episodes",
            "--label",
            "default",
            "--label",
            "short-sighted",
            "--out",
            "final.png",
        ],
    ));
    assert!(
        out.contains("default: 2 runs") && out.contains("short-sighted: 1 run"),
        "{out}"
    );
    assert_png(&cwd.join("final.png"));
    let err = drl_in(&cwd, &["plot", "a1", "--label", "x", "--label", "y"]);
    assert!(!err.status.success());
    assert!(
        stderr(&err).contains("2 labels for 1 groups"),
        "{}",
        stderr(&err)
    );
}

#[test]
fn record_every_saves_a_gif_of_a_greedy_episode_at_each_multiple() {
    let cwd = scratch("record-every");
    let out = ok(drl_in(
        &cwd,
        &[
            "train",
            "q-learning",
            "--steps",
            "2000",
            "--record-every",
            "1000",
            "--out",
            "run",
        ],
    ));
    assert!(out.contains("video at step 1000"), "{out}");
    for step in [1000, 2000] {
        assert_gif(&cwd.join(format!("run/videos/step-{step}.gif")));
    }
    assert_eq!(
        std::fs::read_dir(cwd.join("run/videos")).unwrap().count(),
        2
    );
}
