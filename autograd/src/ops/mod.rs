//! The differentiable operations. Each module holds a family of ops: for
//! each op, the `Tape` method that checks shapes and runs the forward kernel,
//! and beside it the backward rule that adds the op's vector-Jacobian product
//! into its inputs' gradients.

pub(crate) mod binary;
pub(crate) mod conv;
pub(crate) mod index;
pub(crate) mod loss;
pub(crate) mod matmul;
pub(crate) mod reduce;
pub(crate) mod shape_ops;
pub(crate) mod unary;

pub use unary::Unary;

use crate::scalar::Scalar;
use crate::shape::Axes;
use crate::tape::{GradContext, Node};

/// How a node was computed: the op and the arena indices of its inputs.
#[derive(Clone, Debug, Default)]
pub(crate) enum Op<S> {
    /// An input, a constant or a parameter.
    #[default]
    Leaf,
    Unary {
        x: usize,
        f: Unary<S>,
    },
    Affine {
        x: usize,
        scale: S,
    },
    Binary {
        a: usize,
        b: usize,
        f: binary::BinaryFn,
        bc: binary::Broadcast,
    },
    Matmul {
        a: usize,
        b: usize,
    },
    Linear {
        x: usize,
        w: usize,
        b: Option<usize>,
    },
    Reshape {
        x: usize,
    },
    Transpose {
        x: usize,
        tr: shape_ops::TransposeMap,
    },
    Narrow {
        x: usize,
        axes: Axes,
        start: usize,
    },
    Concat {
        inputs: std::ops::Range<usize>,
        outer: usize,
        inner: usize,
    },
    Sum {
        x: usize,
        axes: Axes,
    },
    Mean {
        x: usize,
        axes: Axes,
    },
    Max {
        x: usize,
        axes: Axes,
    },
    LogSumExp {
        x: usize,
        axes: Axes,
    },
    Softmax {
        x: usize,
        axes: Axes,
    },
    LogSoftmax {
        x: usize,
        axes: Axes,
    },
    Gather {
        x: usize,
        axes: Axes,
        k: usize,
    },
    IndexSelect {
        x: usize,
        axes: Axes,
    },
    MseLoss {
        input: usize,
        target: usize,
    },
    SmoothL1Loss {
        input: usize,
        target: usize,
        beta: S,
    },
    Conv2d {
        x: usize,
        w: usize,
        b: Option<usize>,
        g: conv::ConvGeometry,
    },
    MaxPool2d {
        x: usize,
        g: conv::PoolGeometry,
    },
}

/// Runs the backward rule of `node`, whose output gradient is `grad`.
pub(crate) fn backward<S: Scalar>(node: &Node<S>, grad: &[S], ctx: &mut GradContext<'_, S>) {
    let y = node.value.data();
    match node.op {
        Op::Leaf => {}
        Op::Unary { x, f } => unary::backward(f, x, y, grad, ctx),
        Op::Affine { x, scale } => unary::affine_backward(x, scale, grad, ctx),
        Op::Binary { a, b, f, bc } => binary::backward(f, a, b, &bc, grad, ctx),
        Op::Matmul { a, b } => matmul::matmul_backward(a, b, grad, ctx),
        Op::Linear { x, w, b } => matmul::linear_backward(x, w, b, grad, ctx),
        Op::Reshape { x } => shape_ops::reshape_backward(x, grad, ctx),
        Op::Transpose { x, tr } => shape_ops::transpose_backward(x, &tr, grad, ctx),
        Op::Narrow { x, axes, start } => shape_ops::narrow_backward(x, axes, start, grad, ctx),
        Op::Concat {
            ref inputs,
            outer,
            inner,
        } => shape_ops::concat_backward(inputs.clone(), outer, inner, grad, ctx),
        Op::Sum { x, axes } => reduce::sum_backward(x, axes, S::ONE, grad, ctx),
        Op::Mean { x, axes } => {
            reduce::sum_backward(x, axes, S::ONE / S::from_f64(axes.dim as f64), grad, ctx)
        }
        Op::Max { x, axes } => reduce::max_backward(x, axes, &node.saved_indices, grad, ctx),
        Op::LogSumExp { x, axes } => reduce::logsumexp_backward(x, axes, y, grad, ctx),
        Op::Softmax { x, axes } => reduce::softmax_backward(x, axes, y, grad, ctx),
        Op::LogSoftmax { x, axes } => reduce::log_softmax_backward(x, axes, y, grad, ctx),
        Op::Gather { x, axes, k } => {
            index::gather_backward(x, axes, k, &node.saved_indices, grad, ctx)
        }
        Op::IndexSelect { x, axes } => {
            index::index_select_backward(x, axes, &node.saved_indices, grad, ctx)
        }
        Op::MseLoss { input, target } => loss::mse_backward(input, target, grad, ctx),
        Op::SmoothL1Loss {
            input,
            target,
            beta,
        } => loss::smooth_l1_backward(input, target, beta, grad, ctx),
        Op::Conv2d { x, w, b, g } => {
            conv::conv2d_backward(x, w, b, &g, &node.saved_values, grad, ctx)
        }
        Op::MaxPool2d { x, g } => conv::max_pool2d_backward(x, &g, &node.saved_indices, grad, ctx),
    }
}

/// `dst[i] += src[i]` for every i.
#[inline]
pub(crate) fn add_into<S: Scalar>(dst: &mut [S], src: &[S]) {
    for (d, &s) in dst.iter_mut().zip(src) {
        *d += s;
    }
}
