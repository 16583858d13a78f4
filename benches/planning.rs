//! The cost of one PETS action: a whole search (CEM's iterations or one
//! round of random shooting) through a fitted dynamics ensemble, from a
//! Pendulum-v1 observation, at the defaults and as population, horizon,
//! particles and ensemble size grow.
//!
//! Each case fits its model once on 200 random transitions (the first
//! refit of a run), then times `greedy`, which plans on the evaluation
//! planner.
//!
//! Run: `cargo bench --bench planning`. Results: docs/benchmarks.md
//! ("PETS planning cost").

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use drl::rl::model_based::planner::PlannerKind;
use drl::rl::model_based::{Pets, PetsConfig};
use drl::rl::{Agent, EnvSource, Silent};

/// A case's change to the defaults.
type Change = fn(&mut PetsConfig);

/// The cases: the defaults, then one setting changed at a time.
fn cases() -> Vec<(&'static str, PetsConfig)> {
    let base = PetsConfig::default();
    let changed: [(&str, Change); 10] = [
        ("defaults", |_| {}),
        ("horizon=15", |c| c.horizon = 15),
        ("population=200", |c| c.population = 200),
        ("population=400", |c| c.population = 400),
        ("horizon=30", |c| c.horizon = 30),
        ("particles=20", |c| c.particles = 20),
        ("ensemble_size=1,particles=1", |c| {
            c.ensemble_size = 1;
            c.particles = 1;
        }),
        ("probabilistic=false", |c| c.probabilistic = false),
        ("net_arch=[200,200,200]", |c| {
            c.net_arch = vec![200, 200, 200]
        }),
        ("planner=random", |c| c.planner = PlannerKind::Random),
    ];
    changed
        .into_iter()
        .map(|(name, change)| {
            let mut config = base.clone();
            change(&mut config);
            (name, config)
        })
        .collect()
}

fn planning(c: &mut Criterion) {
    let mut group = c.benchmark_group("pets_action_pendulum");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4));
    let obs = [1.0f32, 0.0, 0.0];
    for (name, config) in cases() {
        let steps = config.learning_starts;
        let env = EnvSource::registered("Pendulum-v1").unwrap();
        let mut agent = Pets::new(config, env, 1).unwrap();
        agent.train(steps, &mut Silent).unwrap();
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| black_box(agent.act(black_box(&obs)).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
