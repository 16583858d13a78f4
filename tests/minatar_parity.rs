//! Parity of drl's MinAtar games with the `minatar` Python package (1.0.15).
//!
//! Every data file is found by its content under `$DRL_PARITY_DIR`, and the
//! games, seeds, sticky-action probabilities and counts come from the
//! records; a kind of record the data set lacks is skipped with a note, and
//! a data set with no MinAtar record at all fails.
//!
//! * Recorded episodes (JSON lines with a `game`, in the public set
//!   `minatar_breakout.jsonl`: Breakout, seeds 0–2, no sticky actions,
//!   actions as full-set indices). The env draws from `RandomState(seed)` as
//!   the package does, so `reset(Some(seed))` and the recorded actions must
//!   reproduce every observation, reward and terminal flag exactly.
//! * `minatar_stats.json`: for each game and sticky-action probability, the
//!   returns and lengths of the random-policy episodes of a seed range (seed
//!   `s` for `env.seed(s)` and for the policy's `random.Random(s)`, choosing
//!   uniformly from the minimal action set). The env draws from the same
//!   `RandomState` as the package, and the policy is CPython's `random`
//!   (MT19937 seeded by `init_by_array`, `choice` by `getrandbits`
//!   rejection), so every episode must come out exactly as recorded; the
//!   mean returns then agree as well (checked separately, within 1e-12).

mod common;

use drl::envs::minatar::{Game, MinAtar, MinAtarConfig};
use drl::envs::rng::Mt19937;
use drl::envs::{make, Action, Env};
use serde_json::Value;

/// The `[row, col, channel]` triples of the cells that are on, in
/// `numpy.argwhere` order over the package's `[10, 10, C]` state.
fn on_cells(obs: &[f32], channels: usize) -> Vec<[u64; 3]> {
    let mut cells = Vec::new();
    for row in 0..10 {
        for col in 0..10 {
            for channel in 0..channels {
                if obs[channel * 100 + row * 10 + col] == 1.0 {
                    cells.push([row as u64, col as u64, channel as u64]);
                }
            }
        }
    }
    assert!(obs.iter().all(|v| *v == 0.0 || *v == 1.0));
    cells
}

fn recorded_cells(value: &Value) -> Vec<[u64; 3]> {
    value
        .as_array()
        .expect("a list of cells")
        .iter()
        .map(|cell| {
            let c: Vec<u64> = cell
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
                .collect();
            [c[0], c[1], c[2]]
        })
        .collect()
}

/// Every recorded MinAtar episode (a JSON line with a `game`) of every
/// `*.jsonl` file in the parity directory, whatever the files are called.
fn recorded_episodes() -> Vec<(String, Value)> {
    let dir = common::parity_dir();
    common::jsonl_records(&dir)
        .into_iter()
        .filter(|(_, _, record)| record.get("game").is_some_and(Value::is_string))
        .map(|(path, line, record)| {
            let name = path.strip_prefix(&dir).unwrap_or(&path).display();
            (format!("{name} line {line}"), record)
        })
        .collect()
}

/// Every MinAtar statistics document (`minatar_stats.json`: random-policy
/// episodes per game), found by its content.
fn stats_docs() -> Vec<(std::path::PathBuf, Value)> {
    common::json_docs_where(&common::parity_dir(), |doc| {
        doc["games"]
            .as_object()
            .is_some_and(|games| games.values().any(|g| g.get("random_policy").is_some()))
    })
}

/// Whether the data set holds anything this suite checks.
fn suite_has_any() -> bool {
    !recorded_episodes().is_empty() || !stats_docs().is_empty()
}

#[test]
fn recorded_replays_reproduce_every_observation() {
    let episodes = recorded_episodes();
    if episodes.is_empty() {
        common::skip_or_fail(
            &common::parity_dir(),
            "recorded MinAtar episodes",
            suite_has_any(),
        );
        return;
    }
    let (mut replayed_steps, mut recorded_steps) = (0, 0);
    for (name, episode) in &episodes {
        let game = game_of(episode["game"].as_str().unwrap());
        let channels = game.num_channels();
        if let Some(recorded) = episode["channels"].as_object() {
            for (channel, index) in recorded {
                assert_eq!(
                    game.channel_names().get(index.as_u64().unwrap() as usize),
                    Some(&channel.as_str()),
                    "{name}: channel {channel}"
                );
            }
        }
        let seed = episode["seed"].as_u64().unwrap();
        let name = format!("{name} ({} seed {seed})", game.module_name());
        let config = MinAtarConfig {
            sticky_action_prob: episode["sticky_action_prob"].as_f64().unwrap(),
            difficulty_ramping: episode["difficulty_ramping"].as_bool().unwrap(),
            minimal_action_set: false,
        };
        if let Some(words) = episode["rng"]["mt19937_first_uint32"].as_array() {
            let words: Vec<u64> = words.iter().map(|v| v.as_u64().unwrap()).collect();
            let mut rng = Mt19937::seed(seed as u32);
            let ours: Vec<u64> = (0..words.len())
                .map(|_| u64::from(rng.next_u32()))
                .collect();
            assert_eq!(ours, words, "{name}: RandomState's first words");
        }

        let mut env = MinAtar::new(game, config).unwrap();
        let mut obs = vec![0.0; env.obs_dim()];
        env.reset(Some(seed), &mut obs).unwrap();
        assert_eq!(
            on_cells(&obs, channels),
            recorded_cells(&episode["initial_obs"]),
            "{name}: initial observation"
        );
        let steps = episode["steps"].as_array().unwrap();
        assert_eq!(steps.len() as u64, episode["length"].as_u64().unwrap());
        recorded_steps += steps.len();
        let mut total = 0.0;
        for (t, step) in steps.iter().enumerate() {
            let action = step["action"].as_u64().unwrap() as usize;
            let result = env.step(Action::Discrete(action), &mut obs).unwrap();
            total += result.reward;
            assert_eq!(
                result.reward,
                step["reward"].as_f64().unwrap(),
                "{name}, step {t}: reward"
            );
            assert_eq!(
                result.terminated,
                step["terminal"].as_bool().unwrap(),
                "{name}, step {t}: terminal"
            );
            assert!(!result.truncated);
            assert_eq!(
                on_cells(&obs, channels),
                recorded_cells(&step["obs"]),
                "{name}, step {t}: observation"
            );
            replayed_steps += 1;
        }
        assert_eq!(total, episode["total_reward"].as_f64().unwrap(), "{name}");
        if let (Some(terminal), Some(last)) = (episode["terminal"].as_bool(), steps.last()) {
            assert_eq!(
                last["terminal"].as_bool(),
                Some(terminal),
                "{name}: final terminal flag"
            );
        }
    }
    eprintln!(
        "{} recorded episodes, {replayed_steps} steps replayed",
        episodes.len()
    );
    assert_eq!(replayed_steps, recorded_steps);
    assert!(replayed_steps > 0, "the recorded episodes have no steps");
}

/// CPython's `random.Random(seed)` as far as `choice` needs it.
struct PyRandom(Mt19937);

impl PyRandom {
    fn new(seed: u32) -> PyRandom {
        PyRandom(Mt19937::from_key(&[seed]))
    }

    /// `random.Random.choice` over `n` items: `_randbelow(n)`, i.e.
    /// `getrandbits(n.bit_length())` until below `n`.
    fn choice(&mut self, n: usize) -> usize {
        let bits = usize::BITS - n.leading_zeros();
        loop {
            let r = (self.0.next_u32() >> (32 - bits)) as usize;
            if r < n {
                return r;
            }
        }
    }
}

fn game_of(name: &str) -> Game {
    Game::ALL
        .into_iter()
        .find(|g| g.module_name() == name)
        .unwrap_or_else(|| panic!("unknown game {name}"))
}

fn numbers(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// The random-policy episodes of the stats file's protocol.
fn random_policy_episodes(
    game: Game,
    sticky: f64,
    seeds: std::ops::RangeInclusive<u64>,
) -> (Vec<f64>, Vec<f64>) {
    let config = MinAtarConfig {
        sticky_action_prob: sticky,
        difficulty_ramping: true,
        minimal_action_set: true,
    };
    let mut env = MinAtar::new(game, config).unwrap();
    let n = game.minimal_action_set().len();
    let mut obs = vec![0.0; env.obs_dim()];
    let (mut returns, mut lengths) = (Vec::new(), Vec::new());
    for seed in seeds {
        // A fresh env per episode: the package's protocol makes a new
        // Environment (previous action 0) for every seed.
        env = MinAtar::new(game, config).unwrap();
        env.reset(Some(seed), &mut obs).unwrap();
        let mut policy = PyRandom::new(seed as u32);
        let (mut total, mut length) = (0.0, 0.0);
        loop {
            let step = env
                .step(Action::Discrete(policy.choice(n)), &mut obs)
                .unwrap();
            total += step.reward;
            length += 1.0;
            if step.terminated {
                break;
            }
        }
        returns.push(total);
        lengths.push(length);
    }
    (returns, lengths)
}

#[test]
fn random_policy_episodes_match_the_package_exactly() {
    let docs = stats_docs();
    if docs.is_empty() {
        common::skip_or_fail(
            &common::parity_dir(),
            "MinAtar random-policy statistics (minatar_stats.json)",
            suite_has_any(),
        );
        return;
    }
    let mut episodes = 0;
    for (path, stats) in &docs {
        eprintln!(
            "{}: minatar {}",
            path.display(),
            stats["minatar_version"]
                .as_str()
                .unwrap_or("(version not recorded)")
        );
        let games = stats["games"].as_object().unwrap();
        for (name, entry) in games {
            let game = game_of(name);
            if let Some(channels) = entry["channel_names_by_index"].as_array() {
                let channels: Vec<&str> = channels.iter().map(|v| v.as_str().unwrap()).collect();
                assert_eq!(game.channel_names(), channels, "{name}: channels");
            }
            if let Some(minimal) = entry["minimal_action_set"].as_array() {
                let minimal: Vec<usize> = minimal
                    .iter()
                    .map(|v| v.as_u64().unwrap() as usize)
                    .collect();
                assert_eq!(
                    game.minimal_action_set(),
                    minimal,
                    "{name}: minimal action set"
                );
            }
            let Some(records) = entry["random_policy"].as_object() else {
                continue;
            };
            for (key, record) in records {
                let sticky: f64 = key
                    .trim_start_matches("sticky_action_prob=")
                    .parse()
                    .unwrap_or_else(|e| panic!("{name} {key}: {e}"));
                let seeds = numbers(&record["seeds"]);
                let (returns, lengths) =
                    random_policy_episodes(game, sticky, seeds[0] as u64..=seeds[1] as u64);
                assert_eq!(
                    returns,
                    numbers(&record["returns"]),
                    "{name} {key}: returns"
                );
                assert_eq!(
                    lengths,
                    numbers(&record["lengths"]),
                    "{name} {key}: lengths"
                );
                let mean = returns.iter().sum::<f64>() / returns.len() as f64;
                let want = record["mean_return"].as_f64().unwrap();
                assert!(
                    (mean - want).abs() < 1e-12,
                    "{name} {key}: mean {mean} vs {want}"
                );
                episodes += returns.len();
            }
        }
    }
    eprintln!("{episodes} random-policy episodes reproduced");
    if episodes == 0 {
        common::skip_or_fail(
            &common::parity_dir(),
            "random-policy episodes in the MinAtar statistics",
            !recorded_episodes().is_empty(),
        );
    }
}

#[test]
fn registered_ids_make_the_games_with_their_action_sets() {
    for game in Game::ALL {
        let minimal = make(&format!("MinAtar/{}-v1", game.title())).unwrap();
        assert_eq!(
            minimal.action_space().describe(),
            format!("Discrete({})", game.minimal_action_set().len())
        );
        let full = make(&format!("MinAtar/{}-v0", game.title())).unwrap();
        assert_eq!(full.action_space().describe(), "Discrete(6)");
        assert_eq!(
            full.observation_space().describe(),
            format!("Box(shape [{}, 10, 10])", game.num_channels())
        );
    }
}
