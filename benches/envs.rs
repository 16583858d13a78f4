//! Environment throughput: steps per second of each registered env (the
//! Box2D LunarLanders included: the `drl` package turns on drl-envs'
//! `box2d` feature) alone and in a `VecEnv` of 16, and the cost of a batch
//! step sequential versus on rayon's pool (which sets
//! `vec_env::PARALLEL_THRESHOLD`). The MinAtar games are timed on their
//! `-v1` ids, and MinAtar Breakout in the batch comparison too.
//!
//! As in `python/benches/peer_envs.py`, actions are drawn uniformly from the
//! action space beforehand and an episode that ends is reset, so the
//! figures include resets and the registered time limits.
//!
//! Run: `cargo bench --bench envs`. Results: `docs/benchmarks.md`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use drl::envs::classic::CartPole;
use drl::envs::rng::Pcg64;
use drl::envs::vec_env::Parallelism;
use drl::envs::wrappers::TimeLimit;
use drl::envs::{make, registry, Action, Env, Space, VecAction, VecEnv};

/// Pre-drawn actions, `width` values per action.
enum Actions {
    Discrete(Vec<usize>),
    Continuous { values: Vec<f32>, width: usize },
    MultiDiscrete { values: Vec<usize>, width: usize },
}

impl Actions {
    fn random(space: &Space, count: usize, seed: u64) -> Actions {
        let mut rng = Pcg64::seed(seed);
        match space {
            Space::Discrete { n } => {
                Actions::Discrete((0..count).map(|_| rng.below(*n as u64) as usize).collect())
            }
            Space::Box { low, high, .. } => Actions::Continuous {
                values: (0..count)
                    .flat_map(|_| {
                        low.iter()
                            .zip(high)
                            .map(|(lo, hi)| rng.uniform(f64::from(*lo), f64::from(*hi)) as f32)
                            .collect::<Vec<_>>()
                    })
                    .collect(),
                width: low.len(),
            },
            Space::MultiDiscrete { nvec } => Actions::MultiDiscrete {
                values: (0..count)
                    .flat_map(|_| {
                        nvec.iter()
                            .map(|&n| rng.below(n as u64) as usize)
                            .collect::<Vec<_>>()
                    })
                    .collect(),
                width: nvec.len(),
            },
        }
    }

    fn single(&self, i: usize) -> Action<'_> {
        match self {
            Actions::Discrete(a) => Action::Discrete(a[i]),
            Actions::Continuous { values, width } => {
                Action::Continuous(&values[i * width..(i + 1) * width])
            }
            Actions::MultiDiscrete { values, width } => {
                Action::MultiDiscrete(&values[i * width..(i + 1) * width])
            }
        }
    }

    /// The `batch`-th group of `n` consecutive actions.
    fn batch(&self, batch: usize, n: usize) -> VecAction<'_> {
        match self {
            Actions::Discrete(a) => VecAction::Discrete(&a[batch * n..(batch + 1) * n]),
            Actions::Continuous { values, width } => {
                VecAction::Continuous(&values[batch * n * width..(batch + 1) * n * width])
            }
            Actions::MultiDiscrete { values, width } => {
                VecAction::MultiDiscrete(&values[batch * n * width..(batch + 1) * n * width])
            }
        }
    }
}

const SINGLE_STEPS: usize = 20_000;

/// The envs to time: every registered one, except MinAtar's full-action-set
/// `-v0` ids (the same games as `-v1`).
fn timed_specs() -> impl Iterator<Item = &'static drl::envs::EnvSpec> {
    registry()
        .iter()
        .filter(|spec| !(spec.id.starts_with("MinAtar/") && spec.id.ends_with("-v0")))
}
const VEC_ENVS: usize = 16;
const VEC_BATCHES: usize = 2_000;

fn single_env(c: &mut Criterion) {
    let mut group = c.benchmark_group("single");
    group.throughput(Throughput::Elements(SINGLE_STEPS as u64));
    for spec in timed_specs() {
        let mut env = make(spec.id).unwrap();
        let mut obs = vec![0.0f32; env.obs_dim()];
        let actions = Actions::random(env.action_space(), SINGLE_STEPS, 0);
        env.reset(Some(0), &mut obs).unwrap();
        group.bench_function(spec.id, |b| {
            b.iter(|| {
                for i in 0..SINGLE_STEPS {
                    let step = env.step(actions.single(i), &mut obs).unwrap();
                    if step.done() {
                        env.reset(None, &mut obs).unwrap();
                    }
                }
                black_box(&obs);
            })
        });
    }
    group.finish();
}

fn vec_env_16(c: &mut Criterion) {
    let mut group = c.benchmark_group("vec16");
    group.throughput(Throughput::Elements((VEC_ENVS * VEC_BATCHES) as u64));
    for spec in timed_specs() {
        let mut envs = VecEnv::make(spec.id, VEC_ENVS).unwrap();
        let actions = Actions::random(envs.single_action_space(), VEC_ENVS * VEC_BATCHES, 1);
        envs.reset(Some(0)).unwrap();
        group.bench_function(spec.id, |b| {
            b.iter(|| {
                for batch in 0..VEC_BATCHES {
                    envs.step(actions.batch(batch, VEC_ENVS)).unwrap();
                }
                black_box(envs.observations());
            })
        });
    }
    // The same batch of CartPoles without dynamic dispatch.
    let copies = (0..VEC_ENVS)
        .map(|_| TimeLimit::new(CartPole::new(), 500))
        .collect();
    let mut envs = VecEnv::new(copies).unwrap();
    let actions = Actions::random(envs.single_action_space(), VEC_ENVS * VEC_BATCHES, 1);
    envs.reset(Some(0)).unwrap();
    group.bench_function("CartPole-v1 (static dispatch)", |b| {
        b.iter(|| {
            for batch in 0..VEC_BATCHES {
                envs.step(actions.batch(batch, VEC_ENVS)).unwrap();
            }
            black_box(envs.observations());
        })
    });
    group.finish();
}

/// One batch step, sequential versus in chunks on rayon's pool, for growing
/// batches of a cheap (CartPole) and a costlier (Acrobot, RK4) env.
fn parallel_threshold(c: &mut Criterion) {
    let mut group = c.benchmark_group("vec_parallel");
    for id in ["CartPole-v1", "Acrobot-v1", "MinAtar/Breakout-v1"] {
        for n in [16usize, 64, 256, 1024] {
            let actions = Actions::random(&make(id).unwrap().action_space().clone(), n * 64, 2);
            for (name, parallelism) in [
                ("sequential", Parallelism::Sequential),
                ("parallel", Parallelism::Parallel),
            ] {
                let mut envs = VecEnv::make(id, n).unwrap().with_parallelism(parallelism);
                envs.reset(Some(0)).unwrap();
                let mut batch = 0;
                group.throughput(Throughput::Elements(n as u64));
                group.bench_with_input(BenchmarkId::new(format!("{id}/{name}"), n), &n, |b, _| {
                    b.iter(|| {
                        envs.step(actions.batch(batch % 64, n)).unwrap();
                        batch += 1;
                    })
                });
            }
        }
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! {
    name = benches;
    config = config();
    targets = single_env, vec_env_16, parallel_threshold
}
criterion_main!(benches);
