//! Every differentiable op against central finite differences in f64, over
//! random shapes and values (proptest, 64 cases per op). Inputs are kept
//! away from kinks, ties and bounds so that the derivative is unambiguous.

use drl_autograd::{gradcheck, gradcheck_directional, GradcheckOptions, Result, Tape, Tensor, Var};
use proptest::prelude::*;
use proptest::test_runner::Config;

const CASES: u32 = 64;

fn config() -> Config {
    Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    }
}

/// A tensor of `dims` with values in `lo..hi`.
fn tensor_in(dims: Vec<usize>, lo: f64, hi: f64) -> impl Strategy<Value = Tensor<f64>> {
    let n: usize = dims.iter().product();
    prop::collection::vec(lo..hi, n).prop_map(move |v| Tensor::from_vec(&dims, v).unwrap())
}

/// Values in ±2, pushed at least 0.05 away from 0 (the kink of relu, abs, ...).
fn away_from_zero(t: Tensor<f64>) -> Tensor<f64> {
    let dims = t.dims().to_vec();
    let v = t
        .into_vec()
        .into_iter()
        .map(|x| {
            if x.abs() < 0.05 {
                x.signum() * 0.05 + x
            } else {
                x
            }
        })
        .collect();
    Tensor::from_vec(&dims, v).unwrap()
}

/// Whether no two values are closer than `gap` (so max/min have no near-ties).
fn distinct(values: &[f64], gap: f64) -> bool {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.windows(2).all(|w| w[1] - w[0] > gap)
}

fn matrix() -> impl Strategy<Value = Vec<usize>> {
    (1usize..6, 1usize..6).prop_map(|(a, b)| vec![a, b])
}

fn any_rank() -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(1usize..4, 1..=4)
}

fn check(
    inputs: &[Tensor<f64>],
    f: impl Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
) -> std::result::Result<(), TestCaseError> {
    gradcheck(f, inputs, GradcheckOptions::default())
        .map(|_| ())
        .map_err(|e| TestCaseError::fail(e.to_string()))
}

macro_rules! unary_test {
    ($name:ident, $lo:expr, $hi:expr, $kinked:expr, |$t:ident, $x:ident| $body:expr) => {
        proptest! {
            #![proptest_config(config())]
            #[test]
            fn $name(x in any_rank().prop_flat_map(|d| tensor_in(d, $lo, $hi))) {
                let x = if $kinked { away_from_zero(x) } else { x };
                check(&[x], |$t, v| { let $x = v[0]; $body })?;
            }
        }
    };
}

unary_test!(neg, -2.0, 2.0, false, |t, x| t.neg(x));
unary_test!(exp, -2.0, 2.0, false, |t, x| t.exp(x));
unary_test!(log, 0.05, 3.0, false, |t, x| t.log(x));
unary_test!(sqrt, 0.1, 3.0, false, |t, x| t.sqrt(x));
unary_test!(pow_integer, -2.0, 2.0, false, |t, x| t.pow(x, 3.0));
unary_test!(pow_fractional, 0.2, 3.0, false, |t, x| t.pow(x, -1.5));
unary_test!(square, -2.0, 2.0, false, |t, x| t.square(x));
unary_test!(abs, -2.0, 2.0, true, |t, x| t.abs(x));
unary_test!(tanh, -3.0, 3.0, false, |t, x| t.tanh(x));
unary_test!(sigmoid, -6.0, 6.0, false, |t, x| t.sigmoid(x));
unary_test!(relu, -2.0, 2.0, true, |t, x| t.relu(x));
unary_test!(leaky_relu, -2.0, 2.0, true, |t, x| t.leaky_relu(x, 0.2));
unary_test!(elu, -2.0, 2.0, true, |t, x| t.elu(x, 0.5));
unary_test!(softplus, -25.0, 25.0, false, |t, x| t
    .softplus(x, 1.0, 20.0));
unary_test!(add_scalar, -2.0, 2.0, false, |t, x| t.add_scalar(x, 1.5));
unary_test!(sub_scalar, -2.0, 2.0, false, |t, x| t.sub_scalar(x, 0.5));
unary_test!(rsub_scalar, -2.0, 2.0, false, |t, x| t.rsub_scalar(x, 1.0));
unary_test!(mul_scalar, -2.0, 2.0, false, |t, x| t.mul_scalar(x, -2.5));
unary_test!(div_scalar, -2.0, 2.0, false, |t, x| t.div_scalar(x, 4.0));

proptest! {
    #![proptest_config(config())]

    #[test]
    fn clamp(x in any_rank().prop_flat_map(|d| tensor_in(d, -1.0, 1.0))) {
        prop_assume!(x.data().iter().all(|v| (v - 0.5).abs() > 0.01 && (v + 0.5).abs() > 0.01));
        check(std::slice::from_ref(&x), |t, v| t.clamp(v[0], Some(-0.5), Some(0.5)))?;
        check(std::slice::from_ref(&x), |t, v| t.clamp(v[0], Some(-0.5), None))?;
        check(&[x], |t, v| t.clamp(v[0], None, Some(0.5)))?;
    }

    /// add/sub/mul/div with every broadcast pattern: same shape, a row, a
    /// column, a scalar, and stretching on either side.
    #[test]
    fn broadcasting_binary_ops(
        (a, b) in (1usize..5, 1usize..5, 0usize..6).prop_flat_map(|(r, c, pattern)| {
            let (da, db) = match pattern {
                0 => (vec![r, c], vec![r, c]),
                1 => (vec![r, c], vec![c]),
                2 => (vec![r, c], vec![r, 1]),
                3 => (vec![r, c], vec![]),
                4 => (vec![1, c], vec![r, 1]),
                _ => (vec![2, r, c], vec![r, 1]),
            };
            (tensor_in(da, -2.0, 2.0), tensor_in(db, 0.5, 2.0))
        })
    ) {
        check(&[a.clone(), b.clone()], |t, v| t.add(v[0], v[1]))?;
        check(&[a.clone(), b.clone()], |t, v| t.sub(v[0], v[1]))?;
        check(&[a.clone(), b.clone()], |t, v| t.mul(v[0], v[1]))?;
        check(&[a.clone(), b.clone()], |t, v| t.div(v[0], v[1]))?;
        check(&[b.clone(), a.clone()], |t, v| t.sub(v[0], v[1]))?;
    }

    #[test]
    fn same_var_used_twice_accumulates(x in matrix().prop_flat_map(|d| tensor_in(d, -2.0, 2.0))) {
        check(&[x], |t, v| { let y = t.mul(v[0], v[0])?; t.add(y, v[0]) })?;
    }

    #[test]
    fn minimum_and_maximum((a, b) in matrix().prop_flat_map(|d| (tensor_in(d.clone(), -2.0, 2.0), tensor_in(d, -2.0, 2.0)))) {
        prop_assume!(a.data().iter().zip(b.data()).all(|(x, y)| (x - y).abs() > 0.01));
        check(&[a.clone(), b.clone()], |t, v| t.minimum(v[0], v[1]))?;
        check(&[a, b], |t, v| t.maximum(v[0], v[1]))?;
    }

    #[test]
    fn matmul((a, b) in (1usize..6, 1usize..6, 1usize..6).prop_flat_map(|(m, k, n)| (tensor_in(vec![m, k], -2.0, 2.0), tensor_in(vec![k, n], -2.0, 2.0)))) {
        check(&[a, b], |t, v| t.matmul(v[0], v[1]))?;
    }

    #[test]
    fn linear((x, w, b) in (1usize..6, 1usize..6, 1usize..6).prop_flat_map(|(r, i, o)| (tensor_in(vec![r, i], -2.0, 2.0), tensor_in(vec![o, i], -1.0, 1.0), tensor_in(vec![o], -1.0, 1.0)))) {
        check(&[x.clone(), w.clone(), b], |t, v| t.linear(v[0], v[1], Some(v[2])))?;
        check(&[x, w], |t, v| t.linear(v[0], v[1], None))?;
    }

    #[test]
    fn transpose((x, d0, d1) in any_rank().prop_flat_map(|d| { let n = d.len(); (tensor_in(d, -2.0, 2.0), 0..n, 0..n) })) {
        check(&[x], |t, v| t.transpose(v[0], d0 as isize, d1 as isize))?;
    }

    #[test]
    fn reshape_and_flatten(x in any_rank().prop_flat_map(|d| tensor_in(d, -2.0, 2.0))) {
        check(std::slice::from_ref(&x), |t, v| t.reshape(v[0], &[-1]))?;
        check(&[x], |t, v| t.flatten(v[0], 0, -1))?;
    }

    #[test]
    fn narrow((x, dim, start, len) in any_rank().prop_flat_map(|d| {
        let n = d.len();
        (Just(d), 0..n)
    }).prop_flat_map(|(d, dim)| {
        let size = d[dim];
        (tensor_in(d, -2.0, 2.0), Just(dim), 0..size)
    }).prop_flat_map(|(x, dim, start)| {
        let size = x.dims()[dim];
        (Just(x), Just(dim), Just(start), 1..=size - start)
    })) {
        check(&[x], |t, v| t.narrow(v[0], dim as isize, start, len))?;
    }

    #[test]
    fn concat((a, b, c) in (1usize..4, 1usize..4, 1usize..4, 1usize..4).prop_flat_map(|(r, w0, w1, w2)| (tensor_in(vec![r, w0], -2.0, 2.0), tensor_in(vec![r, w1], -2.0, 2.0), tensor_in(vec![r, w2], -2.0, 2.0)))) {
        check(&[a.clone(), b.clone(), c], |t, v| t.concat(v, 1))?;
        let at = Tensor::from_vec(&[a.dims()[1], a.dims()[0]], a.data().to_vec()).unwrap();
        check(&[at.clone(), at], |t, v| t.concat(v, 0))?;
    }

    #[test]
    fn sum_and_mean((x, dim, keep) in any_rank().prop_flat_map(|d| { let n = d.len(); (tensor_in(d, -2.0, 2.0), 0..n, any::<bool>()) })) {
        check(std::slice::from_ref(&x), |t, v| t.sum(v[0], Some(dim as isize), keep))?;
        check(std::slice::from_ref(&x), |t, v| t.mean(v[0], Some(dim as isize), keep))?;
        check(std::slice::from_ref(&x), |t, v| t.sum(v[0], None, false))?;
        check(&[x], |t, v| t.mean(v[0], None, false))?;
    }

    #[test]
    fn max_over_dim((x, dim, keep) in any_rank().prop_flat_map(|d| { let n = d.len(); (tensor_in(d, -2.0, 2.0), 0..n, any::<bool>()) })) {
        prop_assume!(distinct(x.data(), 1e-3));
        check(&[x], |t, v| t.max(v[0], dim as isize, keep))?;
    }

    #[test]
    fn softmax_family((x, dim) in any_rank().prop_flat_map(|d| { let n = d.len(); (tensor_in(d, -4.0, 4.0), 0..n) })) {
        let d = dim as isize;
        check(std::slice::from_ref(&x), |t, v| t.softmax(v[0], d))?;
        check(std::slice::from_ref(&x), |t, v| t.log_softmax(v[0], d))?;
        check(std::slice::from_ref(&x), |t, v| t.logsumexp(v[0], d, false))?;
        check(&[x], |t, v| t.logsumexp(v[0], d, true))?;
    }

    #[test]
    fn gather((x, index) in (1usize..5, 1usize..5, 1usize..4).prop_flat_map(|(b, a, k)| (tensor_in(vec![b, a], -2.0, 2.0), prop::collection::vec(0..a, b * k)))) {
        check(&[x], |t, v| t.gather(v[0], 1, &index))?;
    }

    #[test]
    fn index_select((x, index, dim) in (1usize..5, 1usize..5, 0usize..2).prop_flat_map(|(r, c, dim)| {
        let size = if dim == 0 { r } else { c };
        (tensor_in(vec![r, c], -2.0, 2.0), prop::collection::vec(0..size, 1..7), Just(dim))
    })) {
        check(&[x], |t, v| t.index_select(v[0], dim as isize, &index))?;
    }

    #[test]
    fn mse_loss((a, b) in any_rank().prop_flat_map(|d| (tensor_in(d.clone(), -2.0, 2.0), tensor_in(d, -2.0, 2.0)))) {
        check(&[a, b], |t, v| t.mse_loss(v[0], v[1]))?;
    }

    #[test]
    fn smooth_l1_loss((a, b) in any_rank().prop_flat_map(|d| (tensor_in(d.clone(), -2.0, 2.0), tensor_in(d, -2.0, 2.0)))) {
        prop_assume!(a.data().iter().zip(b.data()).all(|(x, y)| ((x - y).abs() - 1.0).abs() > 0.01));
        check(&[a, b], |t, v| t.smooth_l1_loss(v[0], v[1], 1.0))?;
    }

    #[test]
    fn detach_blocks_the_gradient(x in matrix().prop_flat_map(|d| tensor_in(d, -2.0, 2.0))) {
        // d/dx [x · stop(x)] = stop(x): the detached factor contributes nothing,
        // though a finite difference would see 2x.
        let mut t = Tape::new();
        let v = t.param(&x);
        let s = t.detach(v).unwrap();
        let y = t.mul(v, s).unwrap();
        let l = t.sum_all(y).unwrap();
        t.backward(l).unwrap();
        prop_assert_eq!(t.grad(v).unwrap(), x.data());
        prop_assert!(!t.requires_grad(s).unwrap());
    }

    #[test]
    fn conv2d((x, w, b, stride, pad) in (1usize..3, 1usize..4, 3usize..8, 1usize..5, 1usize..4, 1usize..5, 0usize..2).prop_flat_map(|(n, c, h, o, k, s, p)| {
        let k = k.min(h);
        (tensor_in(vec![n, c, h, h + 1], -1.0, 1.0), tensor_in(vec![o, c, k, k], -1.0, 1.0), tensor_in(vec![o], -1.0, 1.0), Just(s), Just(p))
    })) {
        check(&[x.clone(), w.clone(), b], |t, v| t.conv2d(v[0], v[1], Some(v[2]), [stride, stride], [pad, pad]))?;
        check(&[x.clone(), w.clone()], |t, v| t.conv2d(v[0], v[1], None, [stride, 1], [pad, 0]))?;
        // A horizontal stride reads the input through rows laid out by phase.
        check(&[x, w], |t, v| t.conv2d(v[0], v[1], None, [1, stride], [0, pad]))?;
    }

    #[test]
    fn max_pool2d(x in (1usize..3, 1usize..3, 2usize..7, 2usize..7).prop_flat_map(|(n, c, h, w)| tensor_in(vec![n, c, h, w], -2.0, 2.0))) {
        prop_assume!(distinct(x.data(), 1e-3));
        check(&[x], |t, v| t.max_pool2d(v[0], [2, 2], [2, 2]))?;
    }
}

/// A deterministic tensor of `dims` with values spread over [−1, 1), for
/// inputs too large to draw under proptest.
fn spread(dims: &[usize], seed: u64) -> Tensor<f64> {
    let len: usize = dims.iter().product();
    let v = (0..len)
        .map(|i| ((i as u64 * 2654435761 + seed) % 1000) as f64 / 500.0 - 1.0)
        .collect();
    Tensor::from_vec(dims, v).unwrap()
}

/// The directional form scales to inputs too large to perturb one by one.
#[test]
fn directional_check_on_a_large_conv() {
    let inputs = [
        spread(&[4, 4, 10, 10], 1),
        spread(&[16, 4, 3, 3], 2),
        spread(&[16], 3),
    ];
    let report = gradcheck_directional(
        |t, v| {
            let y = t.conv2d(v[0], v[1], Some(v[2]), [1, 1], [0, 0])?;
            t.tanh(y)
        },
        &inputs,
        16,
        GradcheckOptions::default(),
    )
    .unwrap();
    assert_eq!(report.checked, 16);
}

/// A convolution big enough that its weight gradient is one product over
/// the whole batch (the path that runs on several threads; smaller ones
/// take one product per image), with padding and a stride: 64 filters of
/// 16×3×3 on 8 images of 31×31 give 64·144·(8·16·16) ≈ 19M multiply-adds.
#[test]
fn directional_check_on_a_conv_with_one_batched_weight_product() {
    let inputs = [
        spread(&[8, 16, 31, 31], 4),
        spread(&[64, 16, 3, 3], 5),
        spread(&[64], 6),
    ];
    let report = gradcheck_directional(
        |t, v| {
            let y = t.conv2d(v[0], v[1], Some(v[2]), [2, 2], [1, 1])?;
            t.tanh(y)
        },
        &inputs,
        4,
        GradcheckOptions::default(),
    )
    .unwrap();
    assert_eq!(report.checked, 4);
}

/// A wrong derivative is caught: the check is not vacuous.
#[test]
fn gradcheck_rejects_a_wrong_gradient() {
    let x = Tensor::from_vec(&[3], vec![0.3, -0.7, 1.1]).unwrap();
    // sqrt(x²) has the gradient sign(x); comparing it to the gradient of x
    // itself must fail at the negative element.
    let honest = gradcheck(
        |t, v| {
            let s = t.square(v[0])?;
            t.sqrt(s)
        },
        std::slice::from_ref(&x),
        GradcheckOptions::default(),
    );
    assert!(honest.is_ok());
    let wrong = gradcheck(
        |t, v| {
            // Forward |x| but record x's own graph for the negative entries'
            // gradient: abs(x) detached plus (x − detach(x)) has value |x| but
            // derivative 1 everywhere.
            let a = t.abs(v[0])?;
            let a = t.detach(a)?;
            let d = t.detach(v[0])?;
            let delta = t.sub(v[0], d)?;
            t.add(a, delta)
        },
        &[x],
        GradcheckOptions::default(),
    );
    assert!(
        matches!(
            wrong,
            Err(drl_autograd::Error::GradcheckFailed { element: 1, .. })
        ),
        "{wrong:?}"
    );
}
