//! The initialisers draw from the distributions they name: sample means and
//! variances within a few standard errors of theory, bounds respected,
//! orthogonal weights orthogonal, and the same seed giving the same weights.

use drl_autograd::Tensor;
use drl_nn::{init, Fans, Init, LayerInit, Linear, ParamStore};

fn draw(init: Init, dims: &[usize], seed: u64) -> Tensor<f64> {
    init.tensor(dims, Fans::of(dims), &mut init::rng(seed))
        .unwrap()
}

fn mean_var(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (mean, x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n)
}

/// Asserts a U(−b, b) sample: inside the bounds, mean 0 and variance b²/3
/// within 5 standard errors.
fn assert_uniform(what: &str, x: &[f64], b: f64) {
    let n = x.len() as f64;
    assert!(
        x.iter().all(|v| v.abs() <= b),
        "{what}: a draw is outside ±{b}"
    );
    let (mean, var) = mean_var(x);
    let var_theory = b * b / 3.0;
    assert!(
        mean.abs() < 5.0 * (var_theory / n).sqrt(),
        "{what}: mean {mean}"
    );
    // Var of the sample variance of U(−b, b): (μ4 − σ⁴)/n with μ4 = b⁴/5.
    let se_var = ((b.powi(4) / 5.0 - var_theory * var_theory) / n).sqrt();
    assert!(
        (var - var_theory).abs() < 5.0 * se_var,
        "{what}: variance {var}, theory {var_theory}"
    );
}

#[test]
fn fans_follow_pytorch() {
    assert_eq!(
        Fans::of(&[64, 4]),
        Fans {
            fan_in: 4,
            fan_out: 64
        }
    );
    assert_eq!(
        Fans::of(&[16, 4, 3, 3]),
        Fans {
            fan_in: 36,
            fan_out: 144
        }
    );
}

#[test]
fn pytorch_default_weight_is_uniform_one_over_sqrt_fan_in() {
    let w = draw(Init::KaimingUniform { a: 5f64.sqrt() }, &[256, 400], 1);
    assert_uniform("kaiming a=√5", w.data(), 1.0 / 400f64.sqrt());
}

#[test]
fn kaiming_uniform_has_he_variance() {
    // a = 0 (ReLU): U(±√(6/fan_in)), variance 2/fan_in.
    let w = draw(Init::KaimingUniform { a: 0.0 }, &[300, 200], 2);
    assert_uniform("kaiming a=0", w.data(), (6.0f64 / 200.0).sqrt());
}

#[test]
fn linear_and_conv_defaults_bound_weight_and_bias_by_fan_in() {
    let mut store = ParamStore::<f64>::new();
    Linear::new(
        &mut store,
        "l",
        1000,
        200,
        true,
        LayerInit::pytorch(),
        &mut init::rng(3),
    )
    .unwrap();
    let b = 1.0 / 1000f64.sqrt();
    assert_uniform(
        "Linear weight",
        store.get("l.weight").unwrap().value().data(),
        b,
    );
    assert!(store
        .get("l.bias")
        .unwrap()
        .value()
        .data()
        .iter()
        .all(|v| v.abs() <= b));
    let bias = draw(Init::UniformFanIn, &[100_000], 4);
    assert_uniform("bias", bias.data(), 1.0); // fan-in 1 for a 1-D shape
    let conv_bias = Init::UniformFanIn
        .tensor::<f64>(&[50_000], Fans::of(&[32, 4, 8, 8]), &mut init::rng(5))
        .unwrap();
    assert_uniform("conv bias", conv_bias.data(), 1.0 / 256f64.sqrt());
}

#[test]
fn xavier_uniform_has_glorot_bound() {
    let w = draw(Init::XavierUniform { gain: 2.0 }, &[300, 500], 6);
    assert_uniform("xavier", w.data(), 2.0 * (6.0f64 / 800.0).sqrt());
}

#[test]
fn uniform_and_normal_and_constant() {
    let u = draw(
        Init::Uniform {
            low: 1.0,
            high: 3.0,
        },
        &[100_000],
        7,
    );
    let shifted: Vec<f64> = u.data().iter().map(|v| v - 2.0).collect();
    assert_uniform("uniform", &shifted, 1.0);
    let n = draw(
        Init::Normal {
            mean: 0.5,
            std: 2.0,
        },
        &[200_000],
        8,
    );
    let (mean, var) = mean_var(n.data());
    let len = n.numel() as f64;
    assert!(
        (mean - 0.5).abs() < 5.0 * 2.0 / len.sqrt(),
        "normal mean {mean}"
    );
    assert!(
        (var - 4.0).abs() < 5.0 * 4.0 * (2.0 / len).sqrt(),
        "normal variance {var}"
    );
    assert!(draw(Init::Constant(0.25), &[3, 3], 0)
        .data()
        .iter()
        .all(|&v| v == 0.25));
}

/// max |A − gain²·I| for A = WᵀW (rows ≥ cols) or WWᵀ, W viewed as [rows, rest].
fn orthogonality_error(w: &Tensor<f64>, gain: f64) -> f64 {
    let rows = w.dims()[0];
    let cols = w.numel() / rows;
    let d = w.data();
    let (n, dot): (usize, Box<dyn Fn(usize, usize) -> f64>) = if rows >= cols {
        (
            cols,
            Box::new(|i, j| (0..rows).map(|r| d[r * cols + i] * d[r * cols + j]).sum()),
        )
    } else {
        (
            rows,
            Box::new(|i, j| (0..cols).map(|c| d[i * cols + c] * d[j * cols + c]).sum()),
        )
    };
    let mut worst = 0.0f64;
    for i in 0..n {
        for j in 0..n {
            let want = if i == j { gain * gain } else { 0.0 };
            worst = worst.max((dot(i, j) - want).abs());
        }
    }
    worst
}

#[test]
fn orthogonal_gives_gain_squared_identity() {
    for (dims, gain) in [
        (vec![64, 32], std::f64::consts::SQRT_2),
        (vec![32, 64], 0.01),
        (vec![64, 64], 1.0),
        (vec![16, 4, 3, 3], std::f64::consts::SQRT_2),
        (vec![2, 64], 0.01),
    ] {
        let w = draw(Init::Orthogonal { gain }, &dims, 9);
        let err = orthogonality_error(&w, gain);
        assert!(
            err < 1e-12 * (1.0 + gain * gain) * 10.0,
            "{dims:?} gain {gain}: error {err}"
        );
    }
    assert!(Init::Orthogonal { gain: 1.0 }
        .tensor::<f64>(&[5], Fans::of(&[5]), &mut init::rng(0))
        .is_err());
}

#[test]
fn orthogonal_entries_have_variance_gain_squared_over_rows() {
    // Each column of an orthogonal [m, k] matrix is a unit vector: entries
    // have mean 0 and variance 1/m (times gain²).
    let w = draw(Init::Orthogonal { gain: 2.0 }, &[400, 100], 10);
    let (mean, var) = mean_var(w.data());
    assert!(mean.abs() < 5.0 * (4.0 / 400.0 / 40_000.0f64).sqrt());
    assert!(
        (var - 4.0 / 400.0).abs() < 0.05 * 4.0 / 400.0,
        "variance {var}"
    );
}

#[test]
fn the_same_seed_gives_the_same_weights() {
    for init in [
        Init::KaimingUniform { a: 5f64.sqrt() },
        Init::Normal {
            mean: 0.0,
            std: 1.0,
        },
        Init::Orthogonal { gain: 1.0 },
        Init::XavierUniform { gain: 1.0 },
    ] {
        let (a, b, c) = (
            draw(init, &[8, 5], 42),
            draw(init, &[8, 5], 42),
            draw(init, &[8, 5], 43),
        );
        assert_eq!(a, b, "{init:?}");
        assert_ne!(a, c, "{init:?}");
    }
}

#[test]
fn draws_are_pinned_across_releases() {
    // The first draws of seed 0: a change here changes every seeded run.
    let mut rng = init::rng(0);
    let u: Vec<f64> = (0..3).map(|_| init::uniform01(&mut rng)).collect();
    let w = draw(Init::KaimingUniform { a: 5f64.sqrt() }, &[1, 4], 0);
    for (w, u) in w.data().iter().zip(&u) {
        assert!((w - (u - 0.5)).abs() < 1e-15, "U(±1/√4) is −0.5 + u"); // bound 1/√4 = 0.5
    }
    assert_eq!(
        u, PINNED_UNIFORM01_SEED0,
        "uniform01 draws of seed 0 changed"
    );
}

const PINNED_UNIFORM01_SEED0: [f64; 3] =
    [0.12765728561943035, 0.34755282876335303, 0.709750523336854];
