//! The README's Quickstart block, run in order in a fresh directory as a
//! newcomer would type it, with the step counts cut a hundredfold (and
//! `drl` the binary under test): every line must succeed, so a command the
//! README shows cannot drift from what the program does.

use std::path::Path;
use std::process::Command;

/// The lines of the first `sh` block after `## Quickstart`.
fn quickstart_lines(readme: &str) -> Vec<String> {
    let section = readme
        .split("## Quickstart")
        .nth(1)
        .expect("the README has a Quickstart section");
    let block = section
        .split("```sh")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the Quickstart has a sh block");
    block
        .lines()
        .map(|l| l.split(" # ").next().unwrap_or("").trim().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

/// The algorithm a `train`, `sweep` or `bench learning` line names.
fn algo_of(words: &[String]) -> Option<&str> {
    words
        .iter()
        .skip_while(|w| *w != "train" && *w != "sweep" && *w != "learning")
        .nth(1)
        .map(String::as_str)
        .filter(|w| !w.starts_with('-'))
}

/// The fewest env steps a shortened line may ask for: one rollout of every
/// on-policy preset the block uses (LunarLander's is 16 × 1,024).
fn floor(words: &[String]) -> u64 {
    let on_policy = ["ppo", "a2c", "mappo", "ippo"];
    if algo_of(words).is_some_and(|a| on_policy.contains(&a)) {
        20_000
    } else {
        1
    }
}

/// The line as the test runs it: `--steps N` becomes N / 100, and a
/// training, sweep or learning-benchmark line without one gets a hundredth
/// of its algorithm's default (each at least [`floor`]).
fn shortened(line: &str) -> String {
    let mut words: Vec<String> = line.split_whitespace().map(str::to_string).collect();
    let trains = words.get(1).is_some_and(|w| w == "train" || w == "sweep")
        || words.get(1..3).is_some_and(|w| w == ["bench", "learning"]);
    match words.iter().position(|w| w == "--steps") {
        Some(i) => {
            let n: u64 = words[i + 1].parse().expect("--steps takes a number");
            words[i + 1] = (n / 100).max(floor(&words).min(n)).to_string();
        }
        None if trains && !line.contains("--resume") => {
            let default = algo_of(&words)
                .and_then(|a| drl::rl::algo(a).ok())
                .map_or(50_000, |spec| spec.default_steps);
            let steps = (default / 100).max(floor(&words));
            words.push("--steps".into());
            words.push(steps.to_string());
        }
        None => {}
    }
    words.join(" ")
}

#[test]
fn every_quickstart_command_runs_in_order() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let dir = std::env::temp_dir().join(format!("drl-quickstart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_drl"), bin.join("drl")).unwrap();
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let lines = quickstart_lines(&readme);
    assert!(lines.len() > 10, "{lines:?}");
    for line in &lines {
        // Installing and TensorBoard are not drl's commands.
        if !line.starts_with("drl ") {
            continue;
        }
        let command = shortened(line);
        let out = Command::new("sh")
            .arg("-c")
            .arg(&command)
            .current_dir(&dir)
            .env("PATH", &path)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "`{line}` (run as `{command}`) failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
