//! Bad input is an error that names the op and the shapes, never a panic;
//! the tape's bookkeeping (reset, stale vars, inference mode) behaves as documented.

use drl_autograd::{Error, Tape, Tensor, Unary};

fn t(dims: &[usize]) -> Tensor<f32> {
    Tensor::zeros(dims).unwrap()
}

#[test]
fn mismatched_broadcast_names_both_shapes() {
    let mut tape = Tape::new();
    let a = tape.input(&t(&[2, 3]));
    let b = tape.input(&t(&[4]));
    let err = tape.add(a, b).unwrap_err();
    assert!(matches!(err, Error::ShapeMismatch { op: "add", .. }));
    assert_eq!(
        err.to_string(),
        "add: shapes [2, 3] and [4] do not fit: each dimension must be equal or 1 to broadcast"
    );
}

#[test]
fn matmul_with_wrong_inner_dims_is_an_error() {
    let mut tape = Tape::new();
    let a = tape.input(&t(&[2, 3]));
    let b = tape.input(&t(&[2, 3]));
    assert!(tape
        .matmul(a, b)
        .unwrap_err()
        .to_string()
        .contains("[2, 3] and [2, 3]"));
}

#[test]
fn out_of_range_index_is_an_error() {
    let mut tape = Tape::new();
    let x = tape.input(&t(&[2, 3]));
    let err = tape.gather(x, 1, &[0, 3]).unwrap_err();
    assert_eq!(
        err,
        Error::IndexOutOfRange {
            op: "gather",
            index: 3,
            size: 3
        }
    );
    assert!(tape.index_select(x, 0, &[2]).is_err());
    assert!(tape.narrow(x, 1, 2, 2).is_err());
    assert!(tape.sum(x, Some(2), false).is_err());
}

#[test]
fn conv2d_rejects_mismatched_channels_and_oversized_kernels() {
    let mut tape = Tape::new();
    let x = tape.input(&t(&[1, 3, 5, 5]));
    let w = tape.input(&t(&[4, 2, 3, 3]));
    assert!(tape.conv2d(x, w, None, [1, 1], [0, 0]).is_err());
    let w = tape.input(&t(&[4, 3, 7, 7]));
    assert!(tape.conv2d(x, w, None, [1, 1], [0, 0]).is_err());
    assert!(tape.conv2d(x, w, None, [0, 1], [1, 1]).is_err());
}

#[test]
fn too_many_dims_is_an_error() {
    assert!(Tensor::<f32>::zeros(&[1, 1, 1, 1, 1]).is_err());
    assert!(Tensor::<f32>::from_vec(&[2, 2], vec![1.0; 3]).is_err());
}

#[test]
fn a_var_from_before_reset_is_stale() {
    let mut tape = Tape::new();
    let x = tape.input(&t(&[2]));
    tape.reset();
    assert!(matches!(tape.relu(x), Err(Error::StaleVar { .. })));
}

#[test]
fn backward_needs_a_scalar_that_depends_on_a_parameter() {
    let mut tape = Tape::new();
    let x = tape.input(&t(&[2]));
    let s = tape.sum_all(x).unwrap();
    assert!(matches!(tape.backward(s), Err(Error::Backward { .. })));
    let p = tape.param(&t(&[2]));
    assert!(matches!(tape.backward(p), Err(Error::Backward { .. })));
}

#[test]
fn inference_mode_records_no_gradients() {
    let mut tape = Tape::inference();
    let p = tape.param(&Tensor::from_vec(&[1], vec![2.0f32]).unwrap());
    let y = tape.mul(p, p).unwrap();
    assert_eq!(tape.value(y).unwrap().data(), &[4.0]);
    assert!(!tape.requires_grad(y).unwrap());
    assert!(tape.backward(y).is_err());
}

#[test]
fn gradients_accumulate_over_every_use() {
    // y = x·x + 3x: dy/dx = 2x + 3.
    let mut tape = Tape::<f64>::new();
    let x = tape.param(&Tensor::from_vec(&[1], vec![2.0]).unwrap());
    let sq = tape.mul(x, x).unwrap();
    let lin = tape.mul_scalar(x, 3.0).unwrap();
    let y = tape.add(sq, lin).unwrap();
    let y = tape.sum_all(y).unwrap();
    tape.backward(y).unwrap();
    assert_eq!(tape.grad(x).unwrap(), &[7.0]);
    // A second backward starts from zero rather than adding to the first.
    tape.backward(y).unwrap();
    assert_eq!(tape.grad(x).unwrap(), &[7.0]);
}

#[test]
fn a_parameter_the_loss_does_not_reach_gets_a_zero_gradient() {
    // The first recording leaves non-zero gradients in every buffer; in the
    // second, `unused` feeds a node that the loss does not depend on.
    let mut tape = Tape::<f64>::new();
    for round in 0..2 {
        tape.reset();
        let x = tape.param(&Tensor::from_vec(&[2], vec![1.0, 2.0]).unwrap());
        let unused = tape.param(&Tensor::from_vec(&[2], vec![5.0, 6.0]).unwrap());
        let side = tape.mul(unused, x).unwrap();
        let y = if round == 0 {
            tape.add(x, side).unwrap()
        } else {
            tape.mul_scalar(x, 3.0).unwrap()
        };
        let loss = tape.sum_all(y).unwrap();
        tape.backward(loss).unwrap();
        if round == 1 {
            assert_eq!(tape.grad(x).unwrap(), &[3.0, 3.0]);
            assert_eq!(tape.grad(unused).unwrap(), &[0.0, 0.0]);
            assert_eq!(tape.grad(side).unwrap(), &[0.0, 0.0]);
        }
    }
}

#[test]
fn swap_grad_hands_the_gradient_out() {
    let mut tape = Tape::<f32>::new();
    let p = tape.param(&Tensor::from_vec(&[2], vec![1.0, -2.0]).unwrap());
    let sq = tape.mul(p, p).unwrap();
    let loss = tape.sum_all(sq).unwrap();
    tape.backward(loss).unwrap();
    let mut short = vec![0.0; 1];
    assert!(tape.swap_grad(p, &mut short).is_err());
    let mut buffer = vec![9.0; 2];
    tape.swap_grad(p, &mut buffer).unwrap();
    assert_eq!(buffer, [2.0, -4.0]);
    assert!(matches!(tape.grad(p), Err(Error::Backward { .. })));
    // The next backward pass computes it afresh over the buffer given in.
    tape.backward(loss).unwrap();
    assert_eq!(tape.grad(p).unwrap(), &[2.0, -4.0]);
}

#[test]
fn argmax_picks_the_first_of_ties() {
    let x = Tensor::from_vec(&[2, 3], vec![1.0f32, 3.0, 3.0, -1.0, -5.0, -0.5]).unwrap();
    assert_eq!(x.argmax(1).unwrap(), vec![1, 2]);
    assert_eq!(x.argmax(0).unwrap(), vec![0, 0, 0]);
}

#[test]
fn rewind_keeps_what_came_before_the_mark() {
    let mut tape = Tape::new();
    let p = tape.param(&Tensor::from_vec(&[1], vec![3.0f32]).unwrap());
    let mark = tape.mark();
    let first = tape.mul(p, p).unwrap();
    tape.rewind(mark);
    assert!(matches!(tape.value(first), Err(Error::StaleVar { .. })));
    let again = tape.add(p, p).unwrap();
    assert_eq!(tape.value(again).unwrap().data(), &[6.0]);
    // The slot `first` used is taken again, yet `first` stays stale.
    assert!(tape.value(first).is_err());
    tape.backward(again).unwrap();
    assert_eq!(tape.grad(p).unwrap(), &[2.0]);
}

/// A function's parameters are checked however it is recorded: through its
/// named method, `Tape::unary`, or fused with a reshape.
#[test]
fn meaningless_unary_parameters_are_errors_on_every_path() {
    let mut tape = Tape::new();
    let x = tape.input(&t(&[2, 3]));
    let softplus = Unary::Softplus {
        beta: 0.0,
        threshold: 20.0,
    };
    let clamp = Unary::Clamp {
        min: Some(1.0),
        max: Some(0.0),
    };
    for (f, expected) in [
        (softplus, "softplus: beta must be positive, got 0"),
        (clamp, "clamp: min 1 is above max 0"),
    ] {
        assert_eq!(tape.unary(x, f).unwrap_err().to_string(), expected);
        assert_eq!(
            tape.unary_reshaped(x, f, &[6]).unwrap_err().to_string(),
            expected
        );
    }
    assert!(tape.softplus(x, -1.0, 20.0).is_err());
    assert!(tape.clamp(x, Some(1.0), Some(0.0)).is_err());
}
