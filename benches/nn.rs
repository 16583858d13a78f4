//! Whole network steps in f32, the cases of `python/benches/peer_torch.py`:
//! (i) MLP 4→64→64→2 tanh batch-1 inference, (ii) the same net at batch 64:
//! forward, MSE, backward, Adam, (iii) MLP 8→256→256→4 relu at batch 256,
//! (iv) a Double-DQN update on 4→128→64→2 relu nets at batch 64 with the
//! Huber loss, (v) the MinAtar CNN update at batch 32 (and its batch-1
//! inference), (vi) the Nature-DQN CNN update at batch 32. Figures and the
//! comparison with PyTorch are in docs/benchmarks.md. The steps themselves are
//! `src/bench_cases.rs` (included here by path), which `drl bench ops` times too.

use criterion::{criterion_group, Criterion};
// `src/bench_cases.rs` names these as `crate::autograd` and `crate::nn`.
use drl::{autograd, nn};
#[path = "../src/bench_cases.rs"]
mod bench_cases;
use bench_cases::{filled, mlp, DdqnUpdate, GreedyAct, TrainStep};
use nn::{init, Activation, Adam, Cnn, Optimizer, ParamStore, RmsProp};
use std::hint::black_box;
use std::time::Duration;

fn mlp_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    {
        let mut act = GreedyAct::new(
            mlp(&[4, 64, 64, 2], Activation::Tanh),
            filled(&[1, 4], 1).unwrap(),
        )
        .unwrap();
        g.bench_function("i_mlp4-64-64-2_tanh_b1_infer", |b| {
            b.iter(|| black_box(act.run().unwrap()))
        });
    }
    {
        let (x, y) = (filled(&[64, 4], 2).unwrap(), filled(&[64, 2], 3).unwrap());
        let mut step = TrainStep::new(mlp(&[4, 64, 64, 2], Activation::Tanh), x, y).unwrap();
        g.bench_function("ii_mlp4-64-64-2_tanh_b64_train_mse_adam", |b| {
            b.iter(|| step.run().unwrap())
        });
    }
    {
        let (x, y) = (filled(&[256, 8], 4).unwrap(), filled(&[256, 4], 5).unwrap());
        let mut step = TrainStep::new(mlp(&[8, 256, 256, 4], Activation::Relu), x, y).unwrap();
        g.bench_function("iii_mlp8-256-256-4_relu_b256_train_mse_adam", |b| {
            b.iter(|| step.run().unwrap())
        });
    }
    g.finish();
}

fn dqn_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    let mut update = DdqnUpdate::new(64).unwrap();
    g.bench_function("iv_ddqn_4-128-64-2_relu_b64_huber_adam", |b| {
        b.iter(|| update.run().unwrap())
    });
    g.finish();
}

fn cnn_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    let minatar = |s: &mut ParamStore<f32>| {
        Cnn::minatar([4, 10, 10])
            .head(6)
            .build(s, "", &mut init::rng(0))
    };
    {
        let (x, y) = (
            filled(&[32, 4, 10, 10], 10).unwrap(),
            filled(&[32, 6], 11).unwrap(),
        );
        let mut step = TrainStep::new(minatar, x, y).unwrap();
        g.bench_function("v_minatar_cnn_b32x4x10x10_train_mse_adam", |b| {
            b.iter(|| step.run().unwrap())
        });
    }
    {
        let mut act = GreedyAct::new(minatar, filled(&[1, 4, 10, 10], 12).unwrap()).unwrap();
        g.bench_function("v_b_minatar_cnn_b1_infer", |b| {
            b.iter(|| black_box(act.run().unwrap()))
        });
    }
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    {
        let nature = |s: &mut ParamStore<f32>| {
            Cnn::nature([4, 84, 84])
                .head(6)
                .build(s, "", &mut init::rng(0))
        };
        let (x, y) = (
            filled(&[32, 4, 84, 84], 13).unwrap(),
            filled(&[32, 6], 14).unwrap(),
        );
        let mut step = TrainStep::new(nature, x, y).unwrap();
        g.bench_function("vi_nature_cnn_b32x4x84x84_train_mse_adam", |b| {
            b.iter(|| step.run().unwrap())
        });
    }
    g.finish();
}

/// The optimizer steps alone on the MinAtar CNN's 132,598 parameters.
fn optimizer_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    let mut store = ParamStore::<f32>::new();
    Cnn::minatar([4, 10, 10])
        .head(6)
        .build(&mut store, "", &mut init::rng(0))
        .unwrap();
    for p in store.iter_mut() {
        let n = p.grad().len();
        p.grad_mut()
            .copy_from_slice(filled(&[n], 15).unwrap().data());
    }
    let mut adam = Adam::new(1e-3);
    g.bench_function("optim_adam_132k_params", |b| {
        b.iter(|| adam.step(&mut store).unwrap())
    });
    let mut rms = RmsProp::new(2.5e-4).alpha(0.95).eps(0.01).centered(true);
    g.bench_function("optim_rmsprop_centered_132k_params", |b| {
        b.iter(|| rms.step(&mut store).unwrap())
    });
    g.finish();
}

criterion_group!(
    benches,
    mlp_benches,
    dqn_benches,
    cnn_benches,
    optimizer_benches
);

/// `criterion_main!`, with the cases run on a thread of the global rayon
/// pool, as `drl train` trains (see `drl::autograd::worth_a_thread`).
fn main() {
    rayon::scope(|_| benches());
    Criterion::default().configure_from_args().final_summary();
}
