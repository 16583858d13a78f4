//! Whole network steps in f32, the cases of `shared/peers/bench_torch.py`:
//! (i) MLP 4→64→64→2 tanh batch-1 inference, (ii) the same net at batch 64:
//! forward, MSE, backward, Adam, (iii) MLP 8→256→256→4 relu at batch 256,
//! (iv) a Double-DQN update on 4→128→64→2 relu nets at batch 64 with the
//! Huber loss, (v) the MinAtar CNN update at batch 32 (and its batch-1
//! inference), (vi) the Nature-DQN CNN update at batch 32. Figures and the
//! comparison with PyTorch are in docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, Criterion};
use drl::autograd::{Tape, Tensor};
use drl::nn::{
    init, Activation, Adam, Bound, Cnn, Mlp, Optimizer, ParamStore, RmsProp, Sequential,
};
use std::hint::black_box;
use std::time::Duration;

/// Deterministic values in [−1, 1) without pulling a RNG into the bench.
fn filled(dims: &[usize], seed: u64) -> Tensor<f32> {
    let n: usize = dims.iter().product();
    let mut rng = init::rng(seed);
    Tensor::from_vec(
        dims,
        (0..n)
            .map(|_| 2.0 * init::uniform01(&mut rng) as f32 - 1.0)
            .collect(),
    )
    .unwrap()
}

/// One supervised step: reset, bind, forward, MSE, backward, accumulate, Adam.
struct TrainStep {
    store: ParamStore<f32>,
    net: Sequential,
    opt: Adam<f32>,
    tape: Tape<f32>,
    bound: Bound,
    x: Tensor<f32>,
    y: Tensor<f32>,
}

impl TrainStep {
    fn new(
        build: impl FnOnce(&mut ParamStore<f32>) -> Sequential,
        x: Tensor<f32>,
        y: Tensor<f32>,
    ) -> Self {
        let mut store = ParamStore::new();
        let net = build(&mut store);
        TrainStep {
            store,
            net,
            opt: Adam::new(1e-3),
            tape: Tape::new(),
            bound: Bound::new(),
            x,
            y,
        }
    }

    fn run(&mut self) {
        self.tape.reset();
        self.store.bind_into(&mut self.tape, &mut self.bound);
        let x = self.tape.input(&self.x);
        let y = self.tape.input(&self.y);
        let out = self.net.forward(&mut self.tape, &self.bound, x).unwrap();
        let loss = self.tape.mse_loss(out, y).unwrap();
        self.tape.backward(loss).unwrap();
        self.store.zero_grad();
        self.store
            .accumulate_grads(&self.tape, &self.bound)
            .unwrap();
        self.opt.step(&mut self.store).unwrap();
    }
}

fn mlp(sizes: &[usize], act: Activation) -> impl FnOnce(&mut ParamStore<f32>) -> Sequential + '_ {
    move |s| {
        Mlp::new(sizes, act)
            .build(s, "", &mut init::rng(0))
            .unwrap()
    }
}

/// Inference on a `Tape::inference()`: reset, bind, forward; returns a greedy action.
fn infer(
    net: &Sequential,
    store: &ParamStore<f32>,
    tape: &mut Tape<f32>,
    bound: &mut Bound,
    x: &Tensor<f32>,
    argmax: &mut Vec<usize>,
) -> usize {
    tape.reset();
    store.bind_into(tape, bound);
    let xv = tape.input(x);
    let q = net.forward(tape, bound, xv).unwrap();
    tape.argmax_into(q, 1, argmax).unwrap();
    argmax[0]
}

fn mlp_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    {
        let mut store = ParamStore::new();
        let net = mlp(&[4, 64, 64, 2], Activation::Tanh)(&mut store);
        let (mut tape, mut bound, mut am) = (Tape::inference(), Bound::new(), Vec::new());
        let x = filled(&[1, 4], 1);
        g.bench_function("i_mlp4-64-64-2_tanh_b1_infer", |b| {
            b.iter(|| {
                black_box(infer(
                    &net,
                    &store,
                    &mut tape,
                    &mut bound,
                    black_box(&x),
                    &mut am,
                ))
            })
        });
    }
    {
        let mut step = TrainStep::new(
            mlp(&[4, 64, 64, 2], Activation::Tanh),
            filled(&[64, 4], 2),
            filled(&[64, 2], 3),
        );
        g.bench_function("ii_mlp4-64-64-2_tanh_b64_train_mse_adam", |b| {
            b.iter(|| step.run())
        });
    }
    {
        let mut step = TrainStep::new(
            mlp(&[8, 256, 256, 4], Activation::Relu),
            filled(&[256, 8], 4),
            filled(&[256, 4], 5),
        );
        g.bench_function("iii_mlp8-256-256-4_relu_b256_train_mse_adam", |b| {
            b.iter(|| step.run())
        });
    }
    g.finish();
}

/// CleanRL's Double-DQN update: a* = argmax online(s'), y = r + γ(1−d)·target(s')[a*],
/// Huber(online(s)[a], y), backward, Adam.
struct DdqnUpdate {
    net: Sequential,
    online: ParamStore<f32>,
    target: ParamStore<f32>,
    opt: Adam<f32>,
    tape: Tape<f32>,
    act: Tape<f32>,
    bound: Bound,
    obs: Tensor<f32>,
    next_obs: Tensor<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    dones: Vec<f32>,
    a_star: Vec<usize>,
    y: Tensor<f32>,
}

impl DdqnUpdate {
    fn new(batch: usize) -> Self {
        let spec = Mlp::new(&[4, 128, 64, 2], Activation::Relu);
        let (mut online, mut target) = (ParamStore::new(), ParamStore::new());
        let net = spec.build(&mut online, "", &mut init::rng(0)).unwrap();
        spec.build(&mut target, "", &mut init::rng(1)).unwrap();
        target.copy_from(&online).unwrap();
        let u = filled(&[batch, 3], 9);
        DdqnUpdate {
            net,
            online,
            target,
            opt: Adam::new(1e-3),
            tape: Tape::new(),
            act: Tape::inference(),
            bound: Bound::new(),
            obs: filled(&[batch, 4], 6),
            next_obs: filled(&[batch, 4], 7),
            actions: u.data().chunks(3).map(|r| (r[0] > 0.0) as usize).collect(),
            rewards: u.data().chunks(3).map(|r| r[1]).collect(),
            dones: u
                .data()
                .chunks(3)
                .map(|r| (r[2] > 0.9) as u8 as f32)
                .collect(),
            a_star: Vec::new(),
            y: Tensor::zeros(&[batch, 1]).unwrap(),
        }
    }

    fn run(&mut self) {
        let gamma = 0.99f32;
        let (act, bound, net) = (&mut self.act, &mut self.bound, &self.net);
        act.reset();
        self.online.bind_into(act, bound);
        let nx = act.input(&self.next_obs);
        let q = net.forward(act, bound, nx).unwrap();
        act.argmax_into(q, 1, &mut self.a_star).unwrap();
        act.reset();
        self.target.bind_into(act, bound);
        let nx = act.input(&self.next_obs);
        let q = net.forward(act, bound, nx).unwrap();
        let q_next = act.value(q).unwrap().data();
        for (i, y) in self.y.data_mut().iter_mut().enumerate() {
            *y = self.rewards[i] + gamma * (1.0 - self.dones[i]) * q_next[i * 2 + self.a_star[i]];
        }
        let tape = &mut self.tape;
        tape.reset();
        self.online.bind_into(tape, bound);
        let x = tape.input(&self.obs);
        let q = net.forward(tape, bound, x).unwrap();
        let qa = tape.gather(q, 1, &self.actions).unwrap();
        let y = tape.input(&self.y);
        let loss = tape.smooth_l1_loss(qa, y, 1.0).unwrap();
        tape.backward(loss).unwrap();
        self.online.zero_grad();
        self.online.accumulate_grads(tape, bound).unwrap();
        self.opt.step(&mut self.online).unwrap();
    }
}

fn dqn_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    let mut update = DdqnUpdate::new(64);
    g.bench_function("iv_ddqn_4-128-64-2_relu_b64_huber_adam", |b| {
        b.iter(|| update.run())
    });
    g.finish();
}

fn cnn_benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("nn");
    let minatar = |s: &mut ParamStore<f32>| {
        Cnn::minatar([4, 10, 10])
            .head(6)
            .build(s, "", &mut init::rng(0))
            .unwrap()
    };
    {
        let mut step = TrainStep::new(minatar, filled(&[32, 4, 10, 10], 10), filled(&[32, 6], 11));
        g.bench_function("v_minatar_cnn_b32x4x10x10_train_mse_adam", |b| {
            b.iter(|| step.run())
        });
    }
    {
        let mut store = ParamStore::new();
        let net = minatar(&mut store);
        let (mut tape, mut bound, mut am) = (Tape::inference(), Bound::new(), Vec::new());
        let x = filled(&[1, 4, 10, 10], 12);
        g.bench_function("v_b_minatar_cnn_b1_infer", |b| {
            b.iter(|| {
                black_box(infer(
                    &net,
                    &store,
                    &mut tape,
                    &mut bound,
                    black_box(&x),
                    &mut am,
                ))
            })
        });
    }
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    {
        let nature = |s: &mut ParamStore<f32>| {
            Cnn::nature([4, 84, 84])
                .head(6)
                .build(s, "", &mut init::rng(0))
                .unwrap()
        };
        let mut step = TrainStep::new(nature, filled(&[32, 4, 84, 84], 13), filled(&[32, 6], 14));
        g.bench_function("vi_nature_cnn_b32x4x84x84_train_mse_adam", |b| {
            b.iter(|| step.run())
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
        p.grad_mut().copy_from_slice(filled(&[n], 15).data());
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
criterion_main!(benches);
