//! The tape: an arena that records operations and runs them backwards.
//!
//! Every op appends one node holding its output value. [`Tape::backward`]
//! walks the nodes from the loss back to the leaves and, for each node, adds
//! its contribution to the gradients of its inputs (vector-Jacobian products;
//! gradients accumulate, so a var used twice receives both contributions;
//! the first contribution to a buffer is written rather than added to zeros
//! where the rule can, see `GradContext`). [`Tape::reset`] forgets the recording but keeps every
//! buffer, so a training step that records the same graph again allocates
//! nothing.
//!
//! With gradients disabled ([`Tape::inference`]) the same op definitions run
//! and nothing requires a gradient: that is the acting path of the agents.

use crate::error::{Error, Result};
use crate::ops;
use crate::scalar::Scalar;
use crate::shape::Shape;
use crate::tensor::Tensor;

/// A handle to a value recorded on a [`Tape`]. Cheap to copy; only valid on
/// the tape that made it and until that tape's next [`Tape::reset`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Var {
    index: u32,
    generation: u32,
}

/// A point in a recording to [`Tape::rewind`] to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TapeMark {
    len: usize,
    lists: usize,
}

/// One recorded operation: what it was, its output, and what its backward
/// rule needs beyond the input values.
#[derive(Default)]
pub(crate) struct Node<S> {
    pub op: ops::Op<S>,
    /// The recording this node belongs to; a var is valid while it matches.
    pub generation: u32,
    pub value: Tensor<S>,
    pub requires_grad: bool,
    /// Integer data saved by the forward pass (argmax positions, gather indices).
    pub saved_indices: Vec<usize>,
    /// Float data saved by the forward pass (im2col columns).
    pub saved_values: Vec<S>,
}

/// What an op's forward kernel reads.
pub(crate) struct Inputs<'a, S> {
    pub nodes: &'a [Node<S>],
    /// Input lists of variadic ops (concat), indexed by ranges stored in the op.
    pub lists: &'a [usize],
}

impl<S: Scalar> Inputs<'_, S> {
    pub fn value(&self, index: usize) -> &[S] {
        self.nodes[index].value.data()
    }
}

/// What an op's forward kernel writes: the output value (in the output shape,
/// holding stale data that the kernel must overwrite entirely) and the
/// node's saved data (indices emptied; values left as the slot's last use
/// left them, for the kernel to size and overwrite; capacity kept).
pub(crate) struct Output<'a, S> {
    pub value: &'a mut [S],
    pub saved_indices: &'a mut Vec<usize>,
    pub saved_values: &'a mut Vec<S>,
}

/// A gradient buffer to write, and whether to add to what it holds.
pub(crate) type GradWrite<'g, S> = (&'g mut [S], bool);

/// What an op's backward rule reads and writes: the values of every earlier
/// node and their gradient buffers (empty for nodes that need no gradient).
///
/// A gradient buffer is not zeroed before the pass: until the first rule
/// contributes to it, it holds stale data and is marked *fresh*. A rule gets
/// a buffer either to add into ([`GradContext::grad`], which zeroes a fresh
/// buffer first) or, where it can cheaply write every element, through
/// [`GradContext::grad_write`], which tells it whether to add or to write.
/// Writing the first contribution saves a pass of zeroing on each of the
/// large buffers (parameters' gradients, activations' gradients).
pub(crate) struct GradContext<'a, S> {
    pub nodes: &'a [Node<S>],
    grads: &'a mut [Vec<S>],
    fresh: &'a mut [bool],
    pub lists: &'a [usize],
    /// Reusable scratch memory for rules that need a temporary (conv2d).
    pub scratch: &'a mut Vec<S>,
}

impl<S: Scalar> GradContext<'_, S> {
    /// Whether input `index` wants a gradient.
    pub fn wants(&self, index: usize) -> bool {
        self.nodes[index].requires_grad
    }

    /// The gradient buffer of input `index`, to add a contribution into.
    pub fn grad(&mut self, index: usize) -> &mut [S] {
        if std::mem::take(&mut self.fresh[index]) {
            self.grads[index].fill(S::ZERO);
        }
        &mut self.grads[index]
    }

    /// The gradient buffer of input `index` and whether the contribution is
    /// to be added (`true`) or written (`false`: nothing has been
    /// contributed yet, and the rule must overwrite every element).
    pub fn grad_write(&mut self, index: usize) -> (&mut [S], bool) {
        let add = !std::mem::take(&mut self.fresh[index]);
        (&mut self.grads[index], add)
    }

    /// [`GradContext::grad_write`] for two different inputs at once, so that
    /// their contributions can be computed side by side; `None` when
    /// `first == second`.
    pub fn grad_write_pair(
        &mut self,
        first: usize,
        second: usize,
    ) -> Option<(GradWrite<'_, S>, GradWrite<'_, S>)> {
        if first == second {
            return None;
        }
        let add_first = !std::mem::take(&mut self.fresh[first]);
        let add_second = !std::mem::take(&mut self.fresh[second]);
        let (low, high) = (first.min(second), first.max(second));
        let (below, above) = self.grads.split_at_mut(high);
        let (low_grad, high_grad) = (&mut below[low][..], &mut above[0][..]);
        Some(if first < second {
            ((low_grad, add_first), (high_grad, add_second))
        } else {
            ((high_grad, add_first), (low_grad, add_second))
        })
    }
}

/// A recording of tensor operations for reverse-mode differentiation.
pub struct Tape<S> {
    nodes: Vec<Node<S>>,
    grads: Vec<Vec<S>>,
    /// Whether node i's gradient buffer holds stale data rather than a
    /// gradient of the last `backward`: during the pass, those that no
    /// rule has contributed to yet (see [`GradContext`]); afterwards, those
    /// handed out by [`Tape::swap_grad`].
    fresh: Vec<bool>,
    lists: Vec<usize>,
    scratch: Vec<S>,
    len: usize,
    generation: u32,
    grad_enabled: bool,
}

impl<S: Scalar> Default for Tape<S> {
    fn default() -> Self {
        Self::new()
    }
}

impl<S: Scalar> Tape<S> {
    /// An empty tape that records gradients.
    pub fn new() -> Self {
        Tape {
            nodes: Vec::new(),
            grads: Vec::new(),
            fresh: Vec::new(),
            lists: Vec::new(),
            scratch: Vec::new(),
            len: 0,
            generation: 0,
            grad_enabled: true,
        }
    }

    /// An empty tape for inference: the same ops run, nothing requires a
    /// gradient, and `backward` is an error.
    pub fn inference() -> Self {
        let mut tape = Self::new();
        tape.grad_enabled = false;
        tape
    }

    /// Whether parameters registered from now on require gradients.
    pub fn grad_enabled(&self) -> bool {
        self.grad_enabled
    }

    /// Turns gradient recording on or off for vars created from now on.
    pub fn set_grad_enabled(&mut self, enabled: bool) {
        self.grad_enabled = enabled;
    }

    /// Forgets every recorded op, keeping all buffers for the next recording.
    /// Vars from before the reset become invalid (using one is an error).
    pub fn reset(&mut self) {
        self.len = 0;
        self.lists.clear();
        self.generation = self.generation.wrapping_add(1);
    }

    /// A mark of everything recorded so far, for [`Tape::rewind`].
    pub fn mark(&self) -> TapeMark {
        TapeMark {
            len: self.len,
            lists: self.lists.len(),
        }
    }

    /// Forgets the ops recorded after `mark`, keeping those before it (and
    /// their vars) valid. An agent that acts many times between parameter
    /// updates binds its parameters once, marks, and rewinds before each
    /// action instead of copying the parameters onto the tape again.
    pub fn rewind(&mut self, mark: TapeMark) {
        if mark.len <= self.len {
            self.len = mark.len;
            self.lists.truncate(mark.lists);
            self.generation = self.generation.wrapping_add(1);
        }
    }

    /// The number of nodes recorded since the last reset.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing has been recorded since the last reset.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Records a leaf that never needs a gradient (an observation, a target).
    pub fn input(&mut self, tensor: &Tensor<S>) -> Var {
        self.leaf_from(tensor.shape(), tensor.data(), false)
    }

    /// Records a leaf whose gradient `backward` computes (a parameter),
    /// unless gradients are disabled on this tape.
    pub fn param(&mut self, tensor: &Tensor<S>) -> Var {
        let wants = self.grad_enabled;
        self.leaf_from(tensor.shape(), tensor.data(), wants)
    }

    /// Records a leaf from a shape and a slice of row-major data.
    pub fn leaf(&mut self, shape: &[usize], data: &[S], requires_grad: bool) -> Result<Var> {
        let shape = Shape::new(shape)?;
        if shape.numel() != data.len() {
            return Err(crate::error::invalid(
                "leaf",
                format!(
                    "shape {shape} holds {} elements but {} were given",
                    shape.numel(),
                    data.len()
                ),
            ));
        }
        Ok(self.leaf_from(shape, data, requires_grad && self.grad_enabled))
    }

    /// Records a 0-d constant.
    pub fn scalar(&mut self, value: S) -> Var {
        self.leaf_from(Shape::scalar(), &[value], false)
    }

    fn leaf_from(&mut self, shape: Shape, data: &[S], requires_grad: bool) -> Var {
        let index = self.slot();
        let node = &mut self.nodes[index];
        node.op = ops::Op::Leaf;
        node.value.assign(shape, data);
        node.requires_grad = requires_grad;
        self.finish(index)
    }

    /// The value of a recorded var.
    pub fn value(&self, var: Var) -> Result<&Tensor<S>> {
        Ok(&self.nodes[self.index(var)?].value)
    }

    /// The shape of a recorded var.
    pub fn shape(&self, var: Var) -> Result<Shape> {
        Ok(self.value(var)?.shape())
    }

    /// Whether `backward` computes a gradient for this var.
    pub fn requires_grad(&self, var: Var) -> Result<bool> {
        Ok(self.nodes[self.index(var)?].requires_grad)
    }

    /// The gradient of the last `backward` with respect to `var`, in var's
    /// row-major layout. An error for vars that need no gradient.
    pub fn grad(&self, var: Var) -> Result<&[S]> {
        let i = self.index(var)?;
        if !self.nodes[i].requires_grad || self.grads.len() <= i {
            return Err(Error::Backward {
                message: format!(
                    "var #{i} has no gradient (it is an input, or backward has not run)"
                ),
            });
        }
        if self.fresh.get(i) == Some(&true) {
            return Err(Error::Backward {
                message: format!("the gradient of var #{i} was handed out by swap_grad"),
            });
        }
        Ok(&self.grads[i])
    }

    /// Backpropagates from a one-element `loss`: afterwards [`Tape::grad`]
    /// gives d loss / d v for every var v that requires a gradient.
    pub fn backward(&mut self, loss: Var) -> Result<()> {
        let i = self.index(loss)?;
        if self.nodes[i].value.numel() != 1 {
            return Err(Error::Backward {
                message: format!(
                    "the loss must hold one element, but its shape is {}",
                    self.nodes[i].value.shape()
                ),
            });
        }
        self.run_backward(i, None)
    }

    /// Backpropagates an upstream gradient of `output`'s shape: afterwards
    /// [`Tape::grad`] gives d ⟨output, grad_output⟩ / d v, the
    /// vector-Jacobian product.
    pub fn backward_with_grad(&mut self, output: Var, grad_output: &[S]) -> Result<()> {
        let i = self.index(output)?;
        let shape = self.nodes[i].value.shape();
        if shape.numel() != grad_output.len() {
            return Err(Error::Backward {
                message: format!(
                    "grad_output has {} elements but the output of shape {shape} has {}",
                    grad_output.len(),
                    shape.numel()
                ),
            });
        }
        self.run_backward(i, Some(grad_output))
    }

    fn run_backward(&mut self, out: usize, seed: Option<&[S]>) -> Result<()> {
        if !self.nodes[out].requires_grad {
            return Err(Error::Backward {
                message: format!("var #{out} does not depend on any var that requires a gradient"),
            });
        }
        if self.grads.len() < self.len {
            self.grads.resize_with(self.len, Vec::new);
        }
        self.fresh.clear();
        for (node, grad) in self.nodes[..self.len].iter().zip(&mut self.grads) {
            // Sized but not zeroed: the buffer stays fresh until a rule
            // zeroes or overwrites it, and the pass below zeroes the rest.
            if node.requires_grad {
                let n = node.value.numel();
                grad.truncate(n);
                grad.resize(n, S::ZERO);
            } else {
                grad.clear();
            }
            self.fresh.push(node.requires_grad);
        }
        match seed {
            Some(g) => crate::copy::copy_values(&mut self.grads[out], g),
            None => self.grads[out][0] = S::ONE,
        }
        self.fresh[out] = false;
        for i in (0..=out).rev() {
            let node = &self.nodes[i];
            // A fresh node received no gradient (the loss does not depend
            // on it): its rule would only add zeros.
            if !node.requires_grad || matches!(node.op, ops::Op::Leaf) || self.fresh[i] {
                continue;
            }
            let (lower, upper) = self.grads.split_at_mut(i);
            let mut ctx = GradContext {
                nodes: &self.nodes[..i],
                grads: lower,
                fresh: &mut self.fresh[..i],
                lists: &self.lists,
                scratch: &mut self.scratch,
            };
            ops::backward(node, &upper[0], &mut ctx);
        }
        for (grad, fresh) in self.grads.iter_mut().zip(&mut self.fresh) {
            if std::mem::take(fresh) {
                grad.fill(S::ZERO);
            }
        }
        Ok(())
    }

    /// Exchanges the gradient of `var` computed by the last backward pass
    /// with `buffer`, which must hold as many elements, without copying:
    /// this is how a parameter store takes its gradients. The tape keeps
    /// `buffer`'s old contents as scratch space for the next pass, and
    /// [`Tape::grad`] of `var` is an error until then.
    pub fn swap_grad(&mut self, var: Var, buffer: &mut Vec<S>) -> Result<()> {
        let i = self.index(var)?;
        let n = self.grad(var)?.len();
        if buffer.len() != n {
            return Err(crate::error::invalid(
                "swap_grad",
                format!(
                    "the buffer holds {} elements but the gradient of var #{i} has {n}",
                    buffer.len()
                ),
            ));
        }
        std::mem::swap(&mut self.grads[i], buffer);
        self.fresh[i] = true;
        Ok(())
    }

    /// The arena index of a var, or an error if it is stale.
    pub(crate) fn index(&self, var: Var) -> Result<usize> {
        let i = var.index as usize;
        if i >= self.len || var.generation != self.nodes[i].generation {
            return Err(Error::StaleVar { index: i });
        }
        Ok(i)
    }

    /// Stores a list of input indices for a variadic op; returns its range.
    pub(crate) fn push_list(&mut self, items: &[usize]) -> std::ops::Range<usize> {
        let start = self.lists.len();
        self.lists.extend_from_slice(items);
        start..self.lists.len()
    }

    /// Records one op: `forward` writes every element of the output of
    /// `shape` from the input values. The output requires a gradient when gradients are
    /// enabled and any of `inputs` requires one.
    pub(crate) fn record(
        &mut self,
        op: ops::Op<S>,
        shape: Shape,
        inputs: &[usize],
        forward: impl FnOnce(&Inputs<'_, S>, &mut Output<'_, S>),
    ) -> Var {
        let requires_grad =
            self.grad_enabled && inputs.iter().any(|&i| self.nodes[i].requires_grad);
        let index = self.slot();
        let (before, rest) = self.nodes.split_at_mut(index);
        let node = &mut rest[0];
        // Not zeroed: every forward kernel writes its whole output (the
        // PyTorch parity test records each op over a tape full of NaNs).
        node.value.resize_for_overwrite(shape);
        node.saved_indices.clear();
        let inputs = Inputs {
            nodes: before,
            lists: &self.lists,
        };
        let mut output = Output {
            value: node.value.data_mut(),
            saved_indices: &mut node.saved_indices,
            saved_values: &mut node.saved_values,
        };
        forward(&inputs, &mut output);
        node.op = op;
        node.requires_grad = requires_grad;
        self.finish(index)
    }

    fn slot(&mut self) -> usize {
        if self.len == self.nodes.len() {
            self.nodes.push(Node::default());
        }
        self.len
    }

    fn finish(&mut self, index: usize) -> Var {
        self.nodes[index].generation = self.generation;
        self.len += 1;
        Var {
            index: index as u32,
            generation: self.generation,
        }
    }
}
