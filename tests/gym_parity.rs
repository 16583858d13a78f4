//! Parity of drl's classic-control envs with Gymnasium.
//!
//! Reads every `*.jsonl` file under `$DRL_PARITY_DIR` (default
//! `tests/data/parity`, the public reference set recorded from Gymnasium
//! 1.4.0), whatever the files are called.
//! Each line with an `env_id` is one Gymnasium episode of a registered env
//! with its reset seed, initial state, actions, and after every step the
//! observation, state, reward and flags. Nothing here assumes the public
//! set's seeds, counts or file names: seeds, draws and env ids come from the
//! records.
//!
//! * Teacher-forced: for every step, the env is set to the recorded previous
//!   state, given the recorded action, and must reproduce the recorded state
//!   and observation (within 1e-6), reward (within 1e-6) and `terminated` /
//!   `truncated` (exactly).
//! * Free replay: from the recorded initial state, the whole action sequence,
//!   with the same checks at every step.
//! * Resets: `reset(Some(seed))` reproduces numpy's PCG64 state, raw draws
//!   and Gymnasium's initial state bit for bit, and the statistics of the
//!   seeded resets of every reset-statistics document (`reset_stats.json`)
//!   match.
//!
//! MinAtar and LunarLander records in the same directory belong to other
//! envs and are skipped with a note. An env id that the registry lacks
//! fails. A check whose kind of record the data set lacks is skipped with a
//! note; a data set with nothing at all for this suite fails.

mod common;

use std::collections::BTreeMap;
use std::path::PathBuf;

use common::parity_dir;
use drl::envs::rng::{Pcg64, SeedSequence};
use drl::envs::{make, Action, Env, StateDtype};
use serde::Deserialize;
use serde_json::Value;

const TOLERANCE: f64 = 1e-6;

#[derive(Debug, Deserialize)]
struct Episode {
    env_id: String,
    episode: usize,
    kind: String,
    reset_seed: u64,
    max_episode_steps: usize,
    reset_rng: Option<ResetRng>,
    reset_state_before_override: Option<Vec<f64>>,
    initial_state: Vec<f64>,
    initial_state_dtype: String,
    initial_obs: Vec<f64>,
    steps: Vec<RecordedStep>,
    length: usize,
    terminated: bool,
    truncated: bool,
    state_dtypes_after_steps: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct ResetRng {
    pcg64_state: String,
    pcg64_inc: String,
    raw_uint64: Vec<u64>,
    unit_doubles: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum RecordedAction {
    Discrete(usize),
    /// float32 values, written exactly as float64.
    Continuous(Vec<f64>),
}

#[derive(Debug, Deserialize)]
struct RecordedStep {
    action: RecordedAction,
    obs: Vec<f64>,
    state: Vec<f64>,
    reward: f64,
    terminated: bool,
    truncated: bool,
}

/// Records of other issues' env families, recognised by their content:
/// MinAtar episodes carry `game` instead of `env_id`, and LunarLander is
/// checked by `tests/lunar_lander.rs`.
fn belongs_to_another_env_family(env_id: &str) -> bool {
    env_id.starts_with("MinAtar/") || env_id.starts_with("LunarLander")
}

/// Every classic-control episode of every `*.jsonl` file in the parity
/// directory, whatever the files are called, by file.
fn load_episodes() -> BTreeMap<String, Vec<Episode>> {
    let dir = parity_dir();
    let mut files: BTreeMap<String, Vec<Episode>> = BTreeMap::new();
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    for (path, line, record) in common::jsonl_records(&dir) {
        let name = path
            .strip_prefix(&dir)
            .unwrap_or(&path)
            .display()
            .to_string();
        match record.get("env_id").and_then(Value::as_str) {
            Some(id) if !belongs_to_another_env_family(id) => {
                let episode = serde_json::from_value(record)
                    .unwrap_or_else(|e| panic!("{name} line {line}: {e}"));
                files.entry(name).or_default().push(episode);
            }
            _ => *skipped.entry(name).or_default() += 1,
        }
    }
    for (name, n) in skipped {
        eprintln!("note: skipping {n} records of {name}: not classic-control episodes (another issue's env)");
    }
    files
}

/// Every `reset_stats` document (a map from env id to the statistics of
/// `n_resets` seeded resets) in the parity directory, whatever it is called.
fn load_reset_stats() -> Vec<(PathBuf, BTreeMap<String, ResetStats>)> {
    let is_reset_stats = |doc: &Value| {
        doc.as_object().is_some_and(|m| {
            !m.is_empty()
                && m.values()
                    .all(|v| v.get("n_resets").is_some() && v.get("seeds").is_some())
        })
    };
    common::json_docs_where(&parity_dir(), is_reset_stats)
        .into_iter()
        .map(|(path, doc)| {
            let stats =
                serde_json::from_value(doc).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            (path, stats)
        })
        .collect()
}

/// Whether the data set holds anything this suite checks.
fn suite_has_any() -> bool {
    load_episodes().values().any(|e| !e.is_empty()) || !load_reset_stats().is_empty()
}

/// The classic-control episodes, or `None` (a note, or a failure when the
/// data set has nothing at all for this suite) when there are none.
fn episodes_or_skip() -> Option<BTreeMap<String, Vec<Episode>>> {
    let episodes = load_episodes();
    if episodes.values().all(Vec::is_empty) {
        common::skip_or_fail(
            &parity_dir(),
            "classic-control episode records",
            suite_has_any(),
        );
        return None;
    }
    Some(episodes)
}

fn make_env(id: &str) -> Box<dyn Env> {
    make(id).unwrap_or_else(|e| panic!("the registry lacks an env of the parity data: {e}"))
}

fn dtype(name: &str) -> StateDtype {
    if name == "float32" {
        StateDtype::F32
    } else {
        StateDtype::F64
    }
}

/// How Gymnasium held the state after a step of this episode.
fn dtype_after_steps(episode: &Episode) -> StateDtype {
    match episode.state_dtypes_after_steps.as_slice() {
        [only] => dtype(only),
        _ => StateDtype::F64,
    }
}

/// Applies a recorded action.
fn apply(env: &mut dyn Env, action: &RecordedAction, obs: &mut [f32]) -> drl::envs::Step {
    let continuous: Vec<f32>;
    let action = match action {
        RecordedAction::Discrete(a) => Action::Discrete(*a),
        RecordedAction::Continuous(values) => {
            continuous = values.iter().map(|v| *v as f32).collect();
            Action::Continuous(&continuous)
        }
    };
    env.step(action, obs).expect("recorded actions are valid")
}

/// Counts of compared values, and of those equal bit for bit.
#[derive(Default)]
struct Tally {
    steps: usize,
    values: usize,
    exact: usize,
    failures: Vec<String>,
}

impl Tally {
    fn close(&mut self, what: impl Fn() -> String, ours: f64, theirs: f64) {
        self.values += 1;
        if ours.to_bits() == theirs.to_bits() {
            self.exact += 1;
        } else if (ours - theirs).abs().is_nan() || (ours - theirs).abs() > TOLERANCE {
            self.failures
                .push(format!("{}: ours {ours:?}, Gymnasium {theirs:?}", what()));
        }
    }

    fn same(&mut self, what: impl Fn() -> String, ours: bool, theirs: bool) {
        if ours != theirs {
            self.failures
                .push(format!("{}: ours {ours}, Gymnasium {theirs}", what()));
        }
    }

    fn check_step(
        &mut self,
        label: &str,
        env: &dyn Env,
        obs: &[f32],
        step: drl::envs::Step,
        recorded: &RecordedStep,
    ) {
        self.steps += 1;
        self.values_match(&|| format!("{label} state"), env.state(), &recorded.state);
        let obs: Vec<f64> = obs.iter().map(|o| f64::from(*o)).collect();
        self.values_match(&|| format!("{label} obs"), &obs, &recorded.obs);
        self.close(|| format!("{label} reward"), step.reward, recorded.reward);
        self.same(
            || format!("{label} terminated"),
            step.terminated,
            recorded.terminated,
        );
        self.same(
            || format!("{label} truncated"),
            step.truncated,
            recorded.truncated,
        );
    }

    fn values_match(&mut self, what: &dyn Fn() -> String, ours: &[f64], theirs: &[f64]) {
        if ours.len() != theirs.len() {
            self.failures.push(format!(
                "{}: ours has {} values, Gymnasium {}",
                what(),
                ours.len(),
                theirs.len()
            ));
            return;
        }
        for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
            self.close(|| format!("{}[{i}]", what()), *a, *b);
        }
    }

    fn assert_clean(&self, check: &str) {
        eprintln!(
            "{check}: {} steps, {} values compared, {} bit-exact",
            self.steps, self.values, self.exact
        );
        assert!(
            self.failures.is_empty(),
            "{check}: {} mismatches, first ones:\n{}",
            self.failures.len(),
            self.failures
                .iter()
                .take(20)
                .cloned()
                .collect::<Vec<_>>()
                .join("\n")
        );
    }
}

/// Brings `env` to the episode's initial state the way the recorder did.
fn start_episode(env: &mut dyn Env, episode: &Episode, obs: &mut [f32]) {
    env.reset(Some(episode.reset_seed), obs).unwrap();
    if episode.kind == "custom_start" {
        env.set_state(&episode.initial_state, StateDtype::F64)
            .unwrap();
        env.observe(obs).unwrap();
    }
}

#[test]
fn every_episode_file_names_a_registered_env_with_its_time_limit() {
    let Some(all) = episodes_or_skip() else {
        return;
    };
    for (name, episodes) in all {
        for episode in &episodes {
            let spec = drl::envs::registry()
                .iter()
                .find(|spec| spec.id == episode.env_id)
                .unwrap_or_else(|| panic!("{name}: the registry lacks {}", episode.env_id));
            assert_eq!(
                spec.max_episode_steps,
                Some(episode.max_episode_steps),
                "{name}"
            );
            assert_eq!(episode.steps.len(), episode.length, "{name}");
            let last = episode.steps.last().expect("episodes have steps");
            assert_eq!(
                (last.terminated, last.truncated),
                (episode.terminated, episode.truncated)
            );
        }
    }
}

#[test]
fn teacher_forced_steps_match_gymnasium() {
    let mut tally = Tally::default();
    let Some(all) = episodes_or_skip() else {
        return;
    };
    for (name, episodes) in all {
        for episode in &episodes {
            let mut env = make_env(&episode.env_id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            env.reset(Some(episode.reset_seed), &mut obs).unwrap();
            let mut previous_state = &episode.initial_state;
            let mut previous_dtype = dtype(&episode.initial_state_dtype);
            for (t, recorded) in episode.steps.iter().enumerate() {
                env.set_state(previous_state, previous_dtype).unwrap();
                let step = apply(env.as_mut(), &recorded.action, &mut obs);
                let label = format!(
                    "{name} episode {} step {t} (teacher-forced)",
                    episode.episode
                );
                tally.check_step(&label, env.as_ref(), &obs, step, recorded);
                previous_state = &recorded.state;
                previous_dtype = dtype_after_steps(episode);
            }
        }
    }
    tally.assert_clean("teacher-forced");
}

#[test]
fn free_replay_from_the_initial_state_matches_gymnasium() {
    let mut tally = Tally::default();
    let Some(all) = episodes_or_skip() else {
        return;
    };
    for (name, episodes) in all {
        for episode in &episodes {
            let mut env = make_env(&episode.env_id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            start_episode(env.as_mut(), episode, &mut obs);
            for (t, recorded) in episode.steps.iter().enumerate() {
                let step = apply(env.as_mut(), &recorded.action, &mut obs);
                let label = format!("{name} episode {} step {t} (free replay)", episode.episode);
                tally.check_step(&label, env.as_ref(), &obs, step, recorded);
            }
        }
    }
    tally.assert_clean("free replay");
}

#[test]
fn trajectories_are_bit_exact() {
    // Stricter than the 1e-6 contract: every state and reward of a free
    // replay equals Gymnasium's bit for bit.
    let Some(all) = episodes_or_skip() else {
        return;
    };
    for (name, episodes) in all {
        for episode in &episodes {
            let mut env = make_env(&episode.env_id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            start_episode(env.as_mut(), episode, &mut obs);
            for (t, recorded) in episode.steps.iter().enumerate() {
                let step = apply(env.as_mut(), &recorded.action, &mut obs);
                let where_ = format!("{name} episode {} step {t}", episode.episode);
                assert_eq!(env.state(), recorded.state.as_slice(), "{where_} state");
                assert_eq!(
                    step.reward.to_bits(),
                    recorded.reward.to_bits(),
                    "{where_} reward"
                );
            }
        }
    }
}

#[test]
fn seeded_resets_match_gymnasium_bit_for_bit() {
    let mut tally = Tally::default();
    let Some(all) = episodes_or_skip() else {
        return;
    };
    if !all.values().flatten().any(|e| e.kind == "seeded") {
        common::skip_or_fail(&parity_dir(), "`seeded` episode records", true);
        return;
    }
    for (name, episodes) in all {
        for episode in episodes.iter().filter(|e| e.kind == "seeded") {
            let label = format!("{name} episode {} reset", episode.episode);
            let rng_record = episode
                .reset_rng
                .as_ref()
                .expect("seeded records carry reset_rng");
            let mut rng = Pcg64::from_seed_sequence(&SeedSequence::new(episode.reset_seed));
            let (state, inc) = rng.raw_state();
            assert_eq!(
                state.to_string(),
                rng_record.pcg64_state,
                "{label} PCG64 state"
            );
            assert_eq!(inc.to_string(), rng_record.pcg64_inc, "{label} PCG64 inc");
            for (raw, unit) in rng_record.raw_uint64.iter().zip(&rng_record.unit_doubles) {
                let mut copy = rng.clone();
                assert_eq!(copy.next_double(), *unit, "{label} unit double");
                assert_eq!(rng.next_u64(), *raw, "{label} raw draw");
            }

            let mut env = make_env(&episode.env_id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            env.reset(Some(episode.reset_seed), &mut obs).unwrap();
            assert_eq!(
                env.state(),
                episode.initial_state.as_slice(),
                "{label} state"
            );
            let obs: Vec<f64> = obs.iter().map(|o| f64::from(*o)).collect();
            tally.values_match(&|| format!("{label} obs"), &obs, &episode.initial_obs);
        }
    }
    tally.assert_clean("seeded resets");
}

#[test]
fn custom_starts_draw_the_recorded_reset_and_observe_the_override() {
    let mut tally = Tally::default();
    let Some(all) = episodes_or_skip() else {
        return;
    };
    if !all.values().flatten().any(|e| e.kind == "custom_start") {
        common::skip_or_fail(&parity_dir(), "`custom_start` episode records", true);
        return;
    }
    for (name, episodes) in all {
        for episode in episodes.iter().filter(|e| e.kind == "custom_start") {
            let label = format!("{name} episode {} custom start", episode.episode);
            let mut env = make_env(&episode.env_id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            env.reset(Some(episode.reset_seed), &mut obs).unwrap();
            let drawn = episode
                .reset_state_before_override
                .as_ref()
                .expect("custom starts record the drawn state");
            assert_eq!(env.state(), drawn.as_slice(), "{label} drawn state");
            env.set_state(&episode.initial_state, StateDtype::F64)
                .unwrap();
            env.observe(&mut obs).unwrap();
            let obs: Vec<f64> = obs.iter().map(|o| f64::from(*o)).collect();
            tally.values_match(&|| format!("{label} obs"), &obs, &episode.initial_obs);
        }
    }
    tally.assert_clean("custom starts");
}

#[test]
fn unseeded_reset_continues_the_seeded_generator() {
    // Every env of the registry draws its resets from
    // PCG64(SeedSequence(seed)), so any seeded record of any env with four
    // or more draws (CartPole and Acrobot draw four) gives the first four
    // draws of its seed. Pendulum draws two per reset, so after
    // `reset(Some(seed))` its unseeded second reset must use draws 3 and 4.
    let Some(all) = episodes_or_skip() else {
        return;
    };
    let mut draws_of_seed: BTreeMap<u64, (&str, &Vec<f64>)> = BTreeMap::new();
    for (name, episodes) in &all {
        for episode in episodes.iter().filter(|e| e.kind == "seeded") {
            let Some(rng) = &episode.reset_rng else {
                continue;
            };
            let longest = draws_of_seed
                .entry(episode.reset_seed)
                .or_insert((name.as_str(), &rng.unit_doubles));
            if rng.unit_doubles.len() > longest.1.len() {
                *longest = (name.as_str(), &rng.unit_doubles);
            }
        }
    }
    draws_of_seed.retain(|_, (_, draws)| draws.len() >= 4);
    if draws_of_seed.is_empty() {
        common::skip_or_fail(
            &parity_dir(),
            "seeded record with four or more reset draws",
            true,
        );
        return;
    }
    let pi = std::f64::consts::PI;
    for (seed, (name, draws)) in draws_of_seed {
        let mut pendulum = make_env("Pendulum-v1");
        let mut obs = [0.0f32; 3];
        pendulum.reset(Some(seed), &mut obs).unwrap();
        let first = [-pi + (pi - -pi) * draws[0], -1.0 + (1.0 - -1.0) * draws[1]];
        assert_eq!(
            pendulum.state(),
            first,
            "seed {seed} ({name}): seeded reset"
        );
        pendulum.reset(None, &mut obs).unwrap();
        let expected = [-pi + (pi - -pi) * draws[2], -1.0 + (1.0 - -1.0) * draws[3]];
        assert_eq!(
            pendulum.state(),
            expected,
            "seed {seed} ({name}): unseeded reset after the seeded one"
        );
    }
}

#[derive(Debug, Deserialize)]
struct ResetStats {
    n_resets: usize,
    seeds: [u64; 2],
    state: ComponentStats,
    obs: ComponentStats,
}

#[derive(Debug, Deserialize)]
struct ComponentStats {
    min: Vec<f64>,
    max: Vec<f64>,
    mean: Vec<f64>,
    std: Vec<f64>,
}

fn summarize(samples: &[Vec<f64>]) -> ComponentStats {
    let dim = samples[0].len();
    let n = samples.len() as f64;
    let column = |j: usize| samples.iter().map(move |s| s[j]);
    let mean: Vec<f64> = (0..dim).map(|j| column(j).sum::<f64>() / n).collect();
    ComponentStats {
        min: (0..dim)
            .map(|j| column(j).fold(f64::INFINITY, f64::min))
            .collect(),
        max: (0..dim)
            .map(|j| column(j).fold(f64::NEG_INFINITY, f64::max))
            .collect(),
        std: (0..dim)
            .map(|j| (column(j).map(|x| (x - mean[j]).powi(2)).sum::<f64>() / n).sqrt())
            .collect(),
        mean,
    }
}

fn assert_stats_close(label: &str, ours: &ComponentStats, theirs: &ComponentStats, tolerance: f64) {
    let fields = [
        ("min", &ours.min, &theirs.min),
        ("max", &ours.max, &theirs.max),
        ("mean", &ours.mean, &theirs.mean),
        ("std", &ours.std, &theirs.std),
    ];
    for (field, a, b) in fields {
        assert_eq!(a.len(), b.len(), "{label} {field}");
        for (j, (x, y)) in a.iter().zip(b.iter()).enumerate() {
            assert!(
                (x - y).abs() <= tolerance,
                "{label} {field}[{j}]: ours {x}, Gymnasium {y}"
            );
        }
    }
}

#[test]
fn reset_statistics_match_reset_stats_json() {
    let docs = load_reset_stats();
    if docs.is_empty() {
        common::skip_or_fail(
            &parity_dir(),
            "reset statistics (reset_stats.json)",
            suite_has_any(),
        );
        return;
    }
    for (path, all) in &docs {
        for (id, reference) in all {
            let id_label = format!("{} {id}", path.display());
            let id_label = id_label.as_str();
            let mut env = make_env(id);
            let mut obs = vec![0.0f32; env.obs_dim()];
            let mut states = Vec::new();
            let mut observations = Vec::new();
            for seed in reference.seeds[0]..=reference.seeds[1] {
                env.reset(Some(seed), &mut obs).unwrap();
                states.push(env.state().to_vec());
                observations.push(obs.iter().map(|o| f64::from(*o)).collect::<Vec<_>>());
            }
            assert_eq!(states.len(), reference.n_resets, "{id_label}");
            // The states are bit-exact, so only summation order separates the
            // moments; float32 observations may differ from numpy's float32
            // cos/sin by an ulp (Acrobot's reset), hence the looser bound there.
            assert_stats_close(
                &format!("{id_label} state"),
                &summarize(&states),
                &reference.state,
                1e-12,
            );
            assert_stats_close(
                &format!("{id_label} obs"),
                &summarize(&observations),
                &reference.obs,
                1e-7,
            );
        }
    }
}
