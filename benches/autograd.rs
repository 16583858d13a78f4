//! Autograd speed on the shapes reinforcement learning uses: matrix products,
//! MLP forward + backward, conv2d forward + backward, and the fixed cost of
//! one op. Figures and the comparison with PyTorch are in docs/benchmarks.md.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use drl::autograd::{MatMut, MatRef, Scalar, Tape, Tensor, Var};
use std::hint::black_box;

/// Deterministic values in [−1, 1) from PCG-64 seeded by `seed` (as the
/// network benches' `filled`).
fn filled(dims: &[usize], seed: u64) -> Tensor<f32> {
    let mut rng = drl::nn::init::rng(seed);
    let n: usize = dims.iter().product();
    let values = (0..n)
        .map(|_| 2.0 * drl::nn::init::uniform01(&mut rng) as f32 - 1.0)
        .collect();
    Tensor::from_vec(dims, values).unwrap()
}

fn matmul(c: &mut Criterion) {
    let mut group = c.benchmark_group("matmul");
    for n in [64usize, 256, 1024] {
        let (a, b) = (filled(&[n, n], 1), filled(&[n, n], 2));
        let mut out = vec![0f32; n * n];
        group.bench_function(
            BenchmarkId::from_parameter(format!("{n}x{n}x{n}")),
            |bench| {
                bench.iter(|| {
                    f32::gemm(
                        MatMut {
                            data: &mut out,
                            rows: n,
                            cols: n,
                        },
                        MatRef::new(a.data(), n, n, false),
                        MatRef::new(b.data(), n, n, false),
                        false,
                    );
                    black_box(&out);
                })
            },
        );
    }
    group.finish();
}

/// The three products of the MinAtar network's hidden layer (batch 32,
/// 1024 → 128): forward X·Wᵀ, input gradient dY·W, weight gradient dYᵀ·X.
/// Each is 4.2 M multiply-adds; together they are a third of the MinAtar
/// update (case v of benches/nn.rs). `forward_t_w_xt` is the forward
/// product computed transposed (Yᵀ = W·Xᵀ), which faer runs faster: a lead
/// for later work on the layer's forward.
fn minatar_hidden_layer_products(c: &mut Criterion) {
    let mut group = c.benchmark_group("minatar_hidden_products");
    let (rows, fan_in, fan_out) = (32usize, 1024usize, 128usize);
    let (x, w, gy) = (
        filled(&[rows, fan_in], 1),
        filled(&[fan_out, fan_in], 2),
        filled(&[rows, fan_out], 3),
    );
    let mut y = vec![0f32; rows * fan_out];
    let mut gx = vec![0f32; rows * fan_in];
    let mut gw = vec![0f32; fan_out * fan_in];
    let mut run = |name: &str,
                   out: &mut [f32],
                   out_dims: (usize, usize),
                   l: MatRef<'_, f32>,
                   r: MatRef<'_, f32>| {
        group.bench_function(name, |bench| {
            bench.iter(|| {
                f32::gemm(
                    MatMut {
                        data: &mut *out,
                        rows: out_dims.0,
                        cols: out_dims.1,
                    },
                    l,
                    r,
                    false,
                );
                black_box(&*out);
            })
        });
    };
    run(
        "forward_x_wt",
        &mut y,
        (rows, fan_out),
        MatRef::new(x.data(), rows, fan_in, false),
        MatRef::new(w.data(), fan_out, fan_in, true),
    );
    let mut yt = vec![0f32; rows * fan_out];
    run(
        "forward_t_w_xt",
        &mut yt,
        (fan_out, rows),
        MatRef::new(w.data(), fan_out, fan_in, false),
        MatRef::new(x.data(), rows, fan_in, true),
    );
    run(
        "input_grad_gy_w",
        &mut gx,
        (rows, fan_in),
        MatRef::new(gy.data(), rows, fan_out, false),
        MatRef::new(w.data(), fan_out, fan_in, false),
    );
    run(
        "weight_grad_gyt_x",
        &mut gw,
        (fan_out, fan_in),
        MatRef::new(gy.data(), rows, fan_out, true),
        MatRef::new(x.data(), rows, fan_in, false),
    );
    group.finish();
}

/// Sequential against two-thread faer products, to place `PARALLEL_MIN_FLOPS`.
fn matmul_parallel_threshold(c: &mut Criterion) {
    let mut group = c.benchmark_group("matmul_parallel_threshold");
    for n in [64usize, 128, 192, 256, 384] {
        let (a, b) = (filled(&[n, n], 1), filled(&[n, n], 2));
        let mut out = faer::Mat::<f32>::zeros(n, n);
        let (fa, fb) = (
            faer::MatRef::from_row_major_slice(a.data(), n, n),
            faer::MatRef::from_row_major_slice(b.data(), n, n),
        );
        for (name, par) in [("seq", faer::Par::Seq), ("rayon2", faer::Par::rayon(2))] {
            group.bench_function(BenchmarkId::new(name, n), |bench| {
                bench.iter(|| {
                    faer::linalg::matmul::matmul(&mut out, faer::Accum::Replace, fa, fb, 1.0, par);
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

/// The two backward products of a wide layer (batch B, 256 → 256: the
/// hidden layer of SAC's, TD3's and case (iii)'s networks), three ways:
/// one after the other on one thread, one after the other with faer
/// splitting each over two threads, and side by side with `rayon::join`
/// (each on one thread). Places `JOIN_MIN_MACS` in `ops/matmul.rs`.
fn wide_layer_backward(c: &mut Criterion) {
    let mut group = c.benchmark_group("wide_layer_backward");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    // (batch, fan_in, fan_out): DQN's 128-wide layer at batch 64 and 256,
    // the MinAtar hidden layer at batch 32, the 256-wide layer at 64 and 256.
    for (rows, fan_in, fan_out) in [
        (64usize, 128usize, 128usize),
        (256, 128, 128),
        (32, 1024, 128),
        (64, 256, 256),
        (256, 256, 256),
    ] {
        let (x, w, gy) = (
            filled(&[rows, fan_in], 1),
            filled(&[fan_out, fan_in], 2),
            filled(&[rows, fan_out], 3),
        );
        let mut gx = faer::Mat::<f32>::zeros(rows, fan_in);
        let mut gw = faer::Mat::<f32>::zeros(fan_out, fan_in);
        let (fx, fw, fgy) = (
            faer::MatRef::from_row_major_slice(x.data(), rows, fan_in),
            faer::MatRef::from_row_major_slice(w.data(), fan_out, fan_in),
            faer::MatRef::from_row_major_slice(gy.data(), rows, fan_out),
        );
        let shape = format!("{rows}x{fan_in}x{fan_out}");
        // dX = dY·W and dW = dYᵀ·X, on the threads `par` allows.
        let input_grad = |gx: &mut faer::Mat<f32>, par| {
            faer::linalg::matmul::matmul(gx, faer::Accum::Replace, fgy, fw, 1.0, par)
        };
        let weight_grad = |gw: &mut faer::Mat<f32>, par| {
            faer::linalg::matmul::matmul(gw, faer::Accum::Replace, fgy.transpose(), fx, 1.0, par)
        };
        for (name, par) in [("seq", faer::Par::Seq), ("faer2", faer::Par::rayon(2))] {
            group.bench_function(BenchmarkId::new(name, &shape), |bench| {
                pool.install(|| {
                    bench.iter(|| {
                        input_grad(&mut gx, par);
                        weight_grad(&mut gw, par);
                        black_box((&gx, &gw));
                    })
                })
            });
        }
        group.bench_function(BenchmarkId::new("join", &shape), |bench| {
            pool.install(|| {
                bench.iter(|| {
                    rayon::join(
                        || input_grad(&mut gx, faer::Par::Seq),
                        || weight_grad(&mut gw, faer::Par::Seq),
                    );
                    black_box((&gx, &gw));
                })
            })
        });
    }
    group.finish();
}

/// An MLP as bare tape ops: Linear layers with an activation between them.
struct Mlp {
    layers: Vec<(Tensor<f32>, Tensor<f32>)>,
}

impl Mlp {
    fn new(sizes: &[usize]) -> Mlp {
        let layers = sizes
            .windows(2)
            .enumerate()
            .map(|(k, w)| {
                (
                    filled(&[w[1], w[0]], 10 + k as u64),
                    filled(&[w[1]], 20 + k as u64),
                )
            })
            .collect();
        Mlp { layers }
    }

    fn forward(&self, tape: &mut Tape<f32>, x: Var, relu: bool, params: &mut Vec<Var>) -> Var {
        params.clear();
        let mut h = x;
        for (k, (w, b)) in self.layers.iter().enumerate() {
            let (w, b) = (tape.param(w), tape.param(b));
            params.extend([w, b]);
            h = tape.linear(h, w, Some(b)).unwrap();
            if k + 1 < self.layers.len() {
                h = if relu {
                    tape.relu(h).unwrap()
                } else {
                    tape.tanh(h).unwrap()
                };
            }
        }
        h
    }
}

fn mlp(c: &mut Criterion) {
    let mut group = c.benchmark_group("mlp_forward_backward");
    for (name, sizes, batch, relu) in [
        ("4-64-64-2_tanh_b64", vec![4, 64, 64, 2], 64, false),
        ("8-256-256-4_relu_b256", vec![8, 256, 256, 4], 256, true),
    ] {
        let net = Mlp::new(&sizes);
        let x = filled(&[batch, sizes[0]], 3);
        let target = filled(&[batch, *sizes.last().unwrap()], 4);
        let mut tape = Tape::new();
        let mut params = Vec::new();
        group.bench_function(name, |bench| {
            bench.iter(|| {
                tape.reset();
                let xv = tape.input(&x);
                let tv = tape.input(&target);
                let y = net.forward(&mut tape, xv, relu, &mut params);
                let loss = tape.mse_loss(y, tv).unwrap();
                tape.backward(loss).unwrap();
                black_box(tape.grad(params[0]).unwrap()[0]);
            })
        });
    }
    let net = Mlp::new(&[4, 64, 64, 2]);
    let x = filled(&[1, 4], 5);
    let mut tape = Tape::inference();
    let mut params = Vec::new();
    group.bench_function("4-64-64-2_tanh_b1_inference", |bench| {
        bench.iter(|| {
            tape.reset();
            let xv = tape.input(&x);
            let y = net.forward(&mut tape, xv, false, &mut params);
            black_box(tape.value(y).unwrap().data()[0]);
        })
    });
    group.finish();
}

fn conv(c: &mut Criterion) {
    let x = filled(&[32, 4, 10, 10], 6);
    let w = filled(&[16, 4, 3, 3], 7);
    let b = filled(&[16], 8);
    let mut tape = Tape::new();
    c.bench_function("conv2d_forward_backward/32x4x10x10_16x3x3", |bench| {
        bench.iter(|| {
            tape.reset();
            let (xv, wv, bv) = (tape.input(&x), tape.param(&w), tape.param(&b));
            let y = tape.conv2d(xv, wv, Some(bv), [1, 1], [0, 0]).unwrap();
            let loss = tape.sum_all(y).unwrap();
            tape.backward(loss).unwrap();
            black_box(tape.grad(wv).unwrap()[0]);
        })
    });
    // The Nature CNN's strided convolutions (batch 32): the first reads the
    // observations (no input gradient), the second's input gradient goes
    // back through col2im.
    for (name, x_dims, w_dims, stride, input_grad) in [
        (
            "32x4x84x84_32x8x8_s4",
            [32, 4, 84, 84],
            [32, 4, 8, 8],
            4,
            false,
        ),
        (
            "32x32x20x20_64x4x4_s2",
            [32, 32, 20, 20],
            [64, 32, 4, 4],
            2,
            true,
        ),
    ] {
        let x = filled(&x_dims, 10);
        let w = filled(&w_dims, 11);
        c.bench_function(&format!("conv2d_forward_backward/{name}"), |bench| {
            bench.iter(|| {
                tape.reset();
                let xv = if input_grad {
                    tape.param(&x)
                } else {
                    tape.input(&x)
                };
                let wv = tape.param(&w);
                let y = tape.conv2d(xv, wv, None, [stride; 2], [0, 0]).unwrap();
                let loss = tape.sum_all(y).unwrap();
                tape.backward(loss).unwrap();
                black_box(tape.grad(wv).unwrap()[0]);
            })
        });
    }
}

/// 100 elementwise ops on a 1×8 tensor: the fixed cost per recorded op
/// (divide the time by 100), forward only and forward + backward.
fn per_op_overhead(c: &mut Criterion) {
    let x = filled(&[1, 8], 9);
    let mut group = c.benchmark_group("chain_of_100_ops_1x8");
    for backward in [false, true] {
        let mut tape = Tape::new();
        group.bench_function(
            if backward {
                "forward_backward"
            } else {
                "forward"
            },
            |bench| {
                bench.iter(|| {
                    tape.reset();
                    let p = tape.param(&x);
                    let mut h = p;
                    for k in 0..100 {
                        h = match k % 4 {
                            0 => tape.tanh(h),
                            1 => tape.mul_scalar(h, 1.01),
                            2 => tape.add(h, p),
                            _ => tape.relu(h),
                        }
                        .unwrap();
                    }
                    if backward {
                        let s = tape.sum_all(h).unwrap();
                        tape.backward(s).unwrap();
                    }
                    black_box(tape.value(h).unwrap().data()[0]);
                })
            },
        );
    }
    group.finish();
}

criterion_group!(
    benches,
    matmul,
    matmul_parallel_threshold,
    wide_layer_backward,
    minatar_hidden_layer_products,
    mlp,
    conv,
    per_op_overhead
);
criterion_main!(benches);
