//! `VecEnv`: N copies of an env stepped together.
//!
//! * **One buffer.** The observations of all copies live in one contiguous
//!   row-major `[N, obs_dim]` `f32` buffer ([`VecEnv::observations`]), ready
//!   to be a policy's input batch without a copy.
//! * **Same-step auto-reset.** When copy `i` ends an episode
//!   (`terminated || truncated`), it is reset in the same `step` call: its
//!   row of `observations` then holds the first observation of the next
//!   episode, while [`VecEnv::final_observation`] keeps the last observation
//!   of the finished one (needed to bootstrap on truncation) and
//!   [`VecEnv::finished_episode`] its return and length. The flags and
//!   reward of that step are those of the finished episode. (Gymnasium's
//!   `AutoresetMode.SAME_STEP`, with `final_obs` in the info.)
//! * **Seeding.** `reset(Some(seed))` resets copy `i` with seed `seed + i`,
//!   as Gymnasium's vector envs do, so copy `i` draws what
//!   `gymnasium.make(id).reset(seed=seed + i)` draws; auto-resets continue
//!   each copy's own generator. Every copy owns its generator, so results do
//!   not depend on how many threads step them.
//! * **Threads.** Copies are stepped in chunks on rayon's pool only when a
//!   batch step is costly enough to pay for the fork-join. With two
//!   threads a parallel batch takes at best `T/2 + overhead`, and the
//!   `vec_parallel` bench of `benches/envs.rs` measures the overhead at
//!   about 6 µs here, so parallel stepping can only pay for batches above
//!   [`PARALLEL_THRESHOLD`] (20 µs). [`Parallelism::Auto`] (the default)
//!   times its first sequential batch steps; below the threshold it stays
//!   sequential (every classic-control batch of 16 does), above it it also
//!   times parallel steps and keeps whichever was faster, since on a busy
//!   machine parallel steps may not pay at all (see `docs/benchmarks.md`).
//!
//! * **Exact resume.** [`VecEnv::snapshot`] holds every copy's
//!   [`Env::snapshot`] and the batch's own buffers and episode trackers;
//!   [`VecEnv::restore`] into a batch made the same way continues bit for
//!   bit.
//!
//! ```
//! use drl_envs::{VecAction, VecEnv};
//!
//! let mut envs = VecEnv::make("CartPole-v1", 4).unwrap();
//! envs.reset(Some(0)).unwrap();
//! let obs_batch: &[f32] = envs.observations(); // [4, 4] row-major
//! assert_eq!(obs_batch.len(), 4 * envs.obs_dim());
//! for _ in 0..100 {
//!     envs.step(VecAction::Discrete(&[0, 1, 0, 1])).unwrap();
//!     for i in 0..envs.num_envs() {
//!         if let Some(episode) = envs.finished_episode(i) {
//!             // Bootstrap from the final observation when only truncated.
//!             let _last = envs.final_observation(i).unwrap();
//!             assert!(envs.terminated()[i] || envs.truncated()[i]);
//!             assert!(episode.length > 0);
//!         }
//!     }
//! }
//! ```

use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::env::{Action, Env, Step};
use crate::error::EnvError;
use crate::registry::make;
use crate::snapshot::{check_same, Decoder, Encoder};
use crate::space::Space;

/// Below this cost of a sequential batch step, spreading the batch over
/// rayon's threads cannot pay: twice the fork-join overhead of about 6 µs
/// measured by the `vec_parallel` bench (2 threads; CartPole ×16: 0.6 µs
/// sequential, 6.2 µs parallel).
pub const PARALLEL_THRESHOLD: Duration = Duration::from_micros(20);

/// How many sequential batch steps [`Parallelism::Auto`] times before it decides.
const AUTO_PROBE_STEPS: usize = 8;

/// Whether a [`VecEnv`] steps its copies on rayon's thread pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parallelism {
    /// Always on the calling thread.
    Sequential,
    /// Always in chunks on rayon's current pool.
    Parallel,
    /// Decide from the measured cost of a batch step (the default).
    Auto,
}

/// The actions of all copies for one [`VecEnv::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VecAction<'a> {
    /// One index per copy.
    Discrete(&'a [usize]),
    /// `[N, action_dim]` row-major.
    Continuous(&'a [f32]),
    /// `[N, components]` row-major.
    MultiDiscrete(&'a [usize]),
}

impl<'a> VecAction<'a> {
    fn len(&self) -> usize {
        match self {
            VecAction::Discrete(a) | VecAction::MultiDiscrete(a) => a.len(),
            VecAction::Continuous(a) => a.len(),
        }
    }

    /// The action of copy `index`, each copy's action being `width` values.
    fn row(&self, index: usize, width: usize) -> Action<'a> {
        match *self {
            VecAction::Discrete(a) => Action::Discrete(a[index]),
            VecAction::Continuous(a) => Action::Continuous(&a[index * width..(index + 1) * width]),
            VecAction::MultiDiscrete(a) => {
                Action::MultiDiscrete(&a[index * width..(index + 1) * width])
            }
        }
    }
}

/// Return and length of a finished episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStats {
    /// The sum of its rewards.
    pub episode_return: f64,
    /// Its number of steps.
    pub length: usize,
}

/// Per-copy bookkeeping of the running episode.
#[derive(Debug, Clone, Copy, Default)]
struct Tracker {
    running_return: f64,
    running_length: usize,
    finished: Option<EpisodeStats>,
}

/// N copies of an env with one observation buffer and same-step auto-reset.
pub struct VecEnv<E: Env = Box<dyn Env>> {
    envs: Vec<E>,
    obs_dim: usize,
    action_width: usize,
    observations: Vec<f32>,
    final_observations: Vec<f32>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    trackers: Vec<Tracker>,
    parallelism: Parallelism,
    sequential_probe: Vec<Duration>,
    parallel_probe: Vec<Duration>,
    auto_parallel: Option<bool>,
    has_reset: bool,
}

impl VecEnv<Box<dyn Env>> {
    /// `num_envs` copies of the registered env `id` (with its time limit).
    pub fn make(id: &str, num_envs: usize) -> Result<VecEnv<Box<dyn Env>>, EnvError> {
        let envs = (0..num_envs)
            .map(|_| make(id))
            .collect::<Result<Vec<_>, _>>()?;
        VecEnv::new(envs)
    }
}

impl<E: Env> VecEnv<E> {
    /// A batch of the given copies, which must have equal spaces (at least one copy).
    pub fn new(envs: Vec<E>) -> Result<VecEnv<E>, EnvError> {
        let first = envs.first().ok_or_else(|| {
            EnvError::InvalidConfig("a VecEnv needs at least one env".to_string())
        })?;
        if let Some(index) = envs.iter().position(|env| {
            env.observation_space() != first.observation_space()
                || env.action_space() != first.action_space()
        }) {
            return Err(EnvError::MismatchedSpaces { index });
        }
        let obs_dim = first.obs_dim();
        let action_width = match first.action_space() {
            Space::Discrete { .. } => 1,
            space => space.flat_dim(),
        };
        let n = envs.len();
        Ok(VecEnv {
            envs,
            obs_dim,
            action_width,
            observations: vec![0.0; n * obs_dim],
            final_observations: vec![0.0; n * obs_dim],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            trackers: vec![Tracker::default(); n],
            parallelism: Parallelism::Auto,
            sequential_probe: Vec::with_capacity(AUTO_PROBE_STEPS),
            parallel_probe: Vec::with_capacity(AUTO_PROBE_STEPS),
            auto_parallel: None,
            has_reset: false,
        })
    }

    /// Sets how copies are stepped (default [`Parallelism::Auto`]).
    pub fn with_parallelism(mut self, parallelism: Parallelism) -> VecEnv<E> {
        self.parallelism = parallelism;
        self
    }

    /// The number of copies, N.
    pub fn num_envs(&self) -> usize {
        self.envs.len()
    }

    /// The length of one copy's observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// The observation space of one copy.
    pub fn single_observation_space(&self) -> &Space {
        self.envs[0].observation_space()
    }

    /// The action space of one copy.
    pub fn single_action_space(&self) -> &Space {
        self.envs[0].action_space()
    }

    /// The copies.
    pub fn envs(&self) -> &[E] {
        &self.envs
    }

    /// The current observations, `[N, obs_dim]` row-major.
    pub fn observations(&self) -> &[f32] {
        &self.observations
    }

    /// The observation of copy `index`.
    pub fn observation(&self, index: usize) -> &[f32] {
        &self.observations[index * self.obs_dim..(index + 1) * self.obs_dim]
    }

    /// The rewards of the last step.
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }

    /// For a multi-agent copy ([`JointEnv`](crate::JointEnv)): each agent's
    /// reward of the last step (of the finished episode where the copy
    /// auto-reset, since a reset leaves them); empty for a single-agent env.
    pub fn agent_rewards(&self, index: usize) -> &[f64] {
        self.envs[index].agent_rewards()
    }

    /// The `terminated` flags of the last step.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// The `truncated` flags of the last step.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// The last observation of the episode that copy `index` finished in the
    /// last step, if it finished one.
    pub fn final_observation(&self, index: usize) -> Option<&[f32]> {
        self.trackers[index].finished?;
        Some(&self.final_observations[index * self.obs_dim..(index + 1) * self.obs_dim])
    }

    /// Return and length of the episode that copy `index` finished in the
    /// last step, if it finished one.
    pub fn finished_episode(&self, index: usize) -> Option<EpisodeStats> {
        self.trackers[index].finished
    }

    /// Every copy's legal actions in its current state (the one its
    /// observation in [`VecEnv::observations`] shows), `[N, n]` into `out`;
    /// false (and `out` empty) when the env does not mask its actions.
    pub fn action_masks(&self, out: &mut Vec<bool>) -> bool {
        out.clear();
        for env in &self.envs {
            match env.action_mask() {
                Some(mask) => out.extend_from_slice(mask),
                None => {
                    out.clear();
                    return false;
                }
            }
        }
        true
    }

    /// Whether the env masks its actions: the first copy is reset with
    /// `seed` and asked ([`Env::action_mask`]). The batch counts as not
    /// reset afterwards (reset it before stepping).
    pub fn masks_actions(&mut self, seed: Option<u64>) -> Result<bool, EnvError> {
        let mut obs = vec![0.0; self.obs_dim];
        self.envs[0].reset(seed, &mut obs)?;
        self.has_reset = false;
        Ok(self.envs[0].action_mask().is_some())
    }

    /// Resets every copy: with `Some(seed)`, copy `i` gets seed `seed + i`.
    /// Returns the observations.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<&[f32], EnvError> {
        let d = self.obs_dim;
        for (i, (env, obs)) in self
            .envs
            .iter_mut()
            .zip(self.observations.chunks_exact_mut(d))
            .enumerate()
        {
            env.reset(seed.map(|s| s.wrapping_add(i as u64)), obs)?;
        }
        self.trackers.fill(Tracker::default());
        self.rewards.fill(0.0);
        self.terminated.fill(false);
        self.truncated.fill(false);
        self.has_reset = true;
        Ok(&self.observations)
    }

    /// Steps every copy with its action, auto-resetting copies whose episode
    /// ended. All actions are checked before any copy moves, so an invalid
    /// action leaves the batch untouched.
    pub fn step(&mut self, actions: VecAction<'_>) -> Result<(), EnvError> {
        if !self.has_reset {
            return Err(EnvError::StepBeforeReset);
        }
        let n = self.envs.len();
        let expected = n * self.action_width;
        if actions.len() != expected {
            return Err(EnvError::WrongActionLength {
                expected,
                got: actions.len(),
            });
        }
        let space = self.envs[0].action_space();
        for i in 0..n {
            space.check(&actions.row(i, self.action_width))?;
        }
        match self.parallelism {
            Parallelism::Sequential => self.step_sequential(actions),
            Parallelism::Parallel => self.step_parallel(actions),
            Parallelism::Auto => match self.auto_parallel {
                Some(true) => self.step_parallel(actions),
                Some(false) => self.step_sequential(actions),
                None => self.step_and_probe(actions),
            },
        }
    }

    /// One step of [`Parallelism::Auto`]'s measuring phase: first
    /// [`AUTO_PROBE_STEPS`] sequential steps; if the fastest of them is
    /// above [`PARALLEL_THRESHOLD`] (and rayon has more than one thread),
    /// as many parallel steps; then the faster way is kept.
    fn step_and_probe(&mut self, actions: VecAction<'_>) -> Result<(), EnvError> {
        let probing_parallel = self.sequential_probe.len() == AUTO_PROBE_STEPS;
        let start = Instant::now();
        if probing_parallel {
            self.step_parallel(actions)?;
            self.parallel_probe.push(start.elapsed());
        } else {
            self.step_sequential(actions)?;
            self.sequential_probe.push(start.elapsed());
        }
        let fastest = |probe: &[Duration]| probe.iter().min().copied().unwrap_or_default();
        let sequential = fastest(&self.sequential_probe);
        if !probing_parallel && self.sequential_probe.len() == AUTO_PROBE_STEPS {
            if sequential <= PARALLEL_THRESHOLD || rayon::current_num_threads() < 2 {
                self.auto_parallel = Some(false);
            }
        } else if self.parallel_probe.len() == AUTO_PROBE_STEPS {
            self.auto_parallel = Some(fastest(&self.parallel_probe) < sequential);
        }
        Ok(())
    }

    /// Everything the batch's next [`step`](VecEnv::step) and its accessors
    /// depend on: every copy's [`Env::snapshot`], the observation and
    /// final-observation buffers, the last step's rewards and flags, each
    /// copy's running episode return and length (and the episode it just
    /// finished), and whether the batch was reset (format `VecEnv`
    /// version 1). None if any copy cannot be snapshot. How copies are
    /// stepped ([`Parallelism`]) is left out: results do not depend on it.
    pub fn snapshot(&self) -> Option<Vec<u8>> {
        let copies = self
            .envs
            .iter()
            .map(Env::snapshot)
            .collect::<Option<Vec<_>>>()?;
        let mut encoder = Encoder::new("VecEnv", 1);
        encoder
            .usize(self.envs.len())
            .usize(self.obs_dim)
            .bool(self.has_reset);
        for copy in &copies {
            encoder.bytes(copy);
        }
        encoder
            .f32s(&self.observations)
            .f32s(&self.final_observations)
            .f64s(&self.rewards)
            .bools(&self.terminated)
            .bools(&self.truncated);
        for tracker in &self.trackers {
            encoder
                .f64(tracker.running_return)
                .usize(tracker.running_length);
            match tracker.finished {
                Some(stats) => encoder
                    .bool(true)
                    .f64(stats.episode_return)
                    .usize(stats.length),
                None => encoder.bool(false),
            };
        }
        Some(encoder.finish())
    }

    /// Puts the batch into the state of `snapshot` (from
    /// [`snapshot`](VecEnv::snapshot) of a batch made the same way). The
    /// number of copies and the observation length must match. All or
    /// nothing: on any error ([`EnvError::BadSnapshot`], or a copy's
    /// restore failing) the batch and every copy are as they were.
    pub fn restore(&mut self, snapshot: &[u8]) -> Result<(), EnvError> {
        let n = self.envs.len();
        let d = self.obs_dim;
        let mut decoder = Decoder::new(snapshot, "VecEnv", 1)?;
        let stored_n = decoder.usize("number of copies")?;
        check_same(&decoder, "number of copies", stored_n, n)?;
        let stored_d = decoder.usize("observation length")?;
        check_same(&decoder, "obs_dim", stored_d, d)?;
        let has_reset = decoder.bool("reset flag")?;
        let copies = (0..n)
            .map(|_| decoder.bytes("copy snapshot"))
            .collect::<Result<Vec<_>, _>>()?;
        let observations = decoder.f32s(Some(n * d), "observations")?;
        let final_observations = decoder.f32s(Some(n * d), "final observations")?;
        let rewards = decoder.f64s(Some(n), "rewards")?;
        let terminated = decoder.bools(Some(n), "terminated flags")?;
        let truncated = decoder.bools(Some(n), "truncated flags")?;
        let trackers = (0..n)
            .map(|_| {
                Ok(Tracker {
                    running_return: decoder.f64("running return")?,
                    running_length: decoder.usize("running length")?,
                    finished: if decoder.bool("finished flag")? {
                        Some(EpisodeStats {
                            episode_return: decoder.f64("episode return")?,
                            length: decoder.usize("episode length")?,
                        })
                    } else {
                        None
                    },
                })
            })
            .collect::<Result<Vec<_>, EnvError>>()?;
        decoder.finish()?;
        // A copy's restore can still fail (its own bytes are checked only
        // by it), so the copies restored before it are put back from these.
        let backups = self
            .envs
            .iter()
            .map(Env::snapshot)
            .collect::<Option<Vec<_>>>()
            .ok_or(EnvError::StateUnsupported)?;
        for (i, copy) in copies.iter().enumerate() {
            if let Err(error) = self.envs[i].restore(copy) {
                // Only an env that cannot restore its own snapshot fails
                // here; say so rather than hide that the batch is mixed.
                let unrestorable = self
                    .envs
                    .iter_mut()
                    .zip(&backups)
                    .take(i)
                    .enumerate()
                    .filter_map(|(j, (env, backup))| env.restore(backup).err().map(|_| j))
                    .collect::<Vec<_>>();
                return Err(match error {
                    _ if !unrestorable.is_empty() => EnvError::BadSnapshot(format!(
                        "copy {i}: {error}; copies {unrestorable:?} could not be put back"
                    )),
                    EnvError::BadSnapshot(message) => {
                        EnvError::BadSnapshot(format!("copy {i}: {message}"))
                    }
                    other => other,
                });
            }
        }
        self.observations = observations;
        self.final_observations = final_observations;
        self.rewards = rewards;
        self.terminated = terminated;
        self.truncated = truncated;
        self.trackers = trackers;
        self.has_reset = has_reset;
        Ok(())
    }

    /// Whether [`Parallelism::Auto`] has decided to step in parallel
    /// (`None` while it is still measuring).
    pub fn auto_decision(&self) -> Option<bool> {
        self.auto_parallel
    }

    /// Steps all copies on the calling thread.
    fn step_sequential(&mut self, actions: VecAction<'_>) -> Result<(), EnvError> {
        let width = self.action_width;
        let chunk = ChunkMut {
            envs: &mut self.envs,
            obs: &mut self.observations,
            finals: &mut self.final_observations,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            trackers: &mut self.trackers,
        };
        step_chunk(chunk, |i| actions.row(i, width), self.obs_dim)
    }

    /// Steps the copies in chunks, one chunk per thread of rayon's pool.
    fn step_parallel(&mut self, actions: VecAction<'_>) -> Result<(), EnvError> {
        let n = self.envs.len();
        let chunk = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
        let d = self.obs_dim;
        let width = self.action_width;
        self.envs
            .par_chunks_mut(chunk)
            .zip(self.observations.par_chunks_mut(chunk * d))
            .zip(self.final_observations.par_chunks_mut(chunk * d))
            .zip(self.rewards.par_chunks_mut(chunk))
            .zip(self.terminated.par_chunks_mut(chunk))
            .zip(self.truncated.par_chunks_mut(chunk))
            .zip(self.trackers.par_chunks_mut(chunk))
            .enumerate()
            .try_for_each(
                |(c, ((((((envs, obs), finals), rewards), terminated), truncated), trackers))| {
                    step_chunk(
                        ChunkMut {
                            envs,
                            obs,
                            finals,
                            rewards,
                            terminated,
                            truncated,
                            trackers,
                        },
                        |i| actions.row(c * chunk + i, width),
                        d,
                    )
                },
            )
    }
}

/// The slices of one chunk of copies.
struct ChunkMut<'a, E> {
    envs: &'a mut [E],
    obs: &'a mut [f32],
    finals: &'a mut [f32],
    rewards: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    trackers: &'a mut [Tracker],
}

/// Steps the copies of one chunk; `action_of(i)` is the action of its i-th copy.
fn step_chunk<'a, E: Env>(
    chunk: ChunkMut<'_, E>,
    action_of: impl Fn(usize) -> Action<'a>,
    obs_dim: usize,
) -> Result<(), EnvError> {
    for (i, env) in chunk.envs.iter_mut().enumerate() {
        let obs = &mut chunk.obs[i * obs_dim..(i + 1) * obs_dim];
        let Step {
            reward,
            terminated,
            truncated,
        } = env.step(action_of(i), obs)?;
        let tracker = &mut chunk.trackers[i];
        tracker.running_return += reward;
        tracker.running_length += 1;
        chunk.rewards[i] = reward;
        chunk.terminated[i] = terminated;
        chunk.truncated[i] = truncated;
        if terminated || truncated {
            chunk.finals[i * obs_dim..(i + 1) * obs_dim].copy_from_slice(obs);
            tracker.finished = Some(EpisodeStats {
                episode_return: tracker.running_return,
                length: tracker.running_length,
            });
            tracker.running_return = 0.0;
            tracker.running_length = 0;
            env.reset(None, obs)?;
        } else {
            tracker.finished = None;
        }
    }
    Ok(())
}
