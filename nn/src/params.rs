//! Named parameters and their gradients, in the layout of a PyTorch
//! `state_dict`.
//!
//! A [`ParamStore`] owns every parameter of a network (or of several: names
//! such as `q.0.weight` and `pi.0.weight` keep them apart) in registration
//! order, each with a gradient buffer of its size. A training step binds the
//! store onto a [`Tape`] ([`ParamStore::bind_into`]), records the forward pass
//! and the loss, runs `backward`, and adds the tape's gradients into the
//! store ([`ParamStore::accumulate_grads`], or takes them over without a
//! copy, [`ParamStore::take_grads`]); an optimizer then updates the
//! values from the gradients. None of this allocates once the buffers exist.

use crate::error::{invalid, Error, Result};
use drl_autograd::{copy_values, Scalar, Tape, Tensor, Var};

/// A handle to one parameter of a [`ParamStore`]: its position in
/// registration order. Layers hold these, not the tensors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ParamId(usize);

impl ParamId {
    /// The parameter's position in its store's registration order.
    pub fn index(self) -> usize {
        self.0
    }
}

/// One named parameter: its value and the gradient accumulated for it.
#[derive(Clone, PartialEq)]
pub struct Param<S> {
    name: String,
    value: Tensor<S>,
    grad: Vec<S>,
}

impl<S: Scalar> Param<S> {
    /// The PyTorch-style name (`0.weight`, `q.2.bias`).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The current value.
    pub fn value(&self) -> &Tensor<S> {
        &self.value
    }
    /// The value's elements, writable (the shape is fixed at registration).
    pub fn value_mut(&mut self) -> &mut [S] {
        self.value.data_mut()
    }
    /// The accumulated gradient, in the value's row-major layout.
    pub fn grad(&self) -> &[S] {
        &self.grad
    }
    /// The accumulated gradient, writable.
    pub fn grad_mut(&mut self) -> &mut [S] {
        &mut self.grad
    }
    /// The value's dimensions.
    pub fn dims(&self) -> &[usize] {
        self.value.dims()
    }
    /// The value and the gradient at once, the value writable (what an
    /// optimizer step needs).
    pub fn value_and_grad_mut(&mut self) -> (&mut [S], &[S]) {
        (self.value.data_mut(), &self.grad)
    }
}

/// Named parameters in registration order, each with a gradient buffer.
#[derive(Clone, PartialEq)]
pub struct ParamStore<S> {
    params: Vec<Param<S>>,
}

impl<S: Scalar> std::fmt::Debug for Param<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Param")
            .field("name", &self.name)
            .field("value", &self.value)
            .field("grad", &self.grad)
            .finish()
    }
}

impl<S: Scalar> std::fmt::Debug for ParamStore<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(&self.params).finish()
    }
}

impl<S: Scalar> Default for ParamStore<S> {
    fn default() -> Self {
        Self::new()
    }
}

/// The vars of a store's parameters on one tape recording, as made by
/// [`ParamStore::bind_into`]. Reuse one `Bound` across steps: rebinding
/// into it allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Bound {
    vars: Vec<Var>,
}

impl Bound {
    /// An empty binding.
    pub fn new() -> Self {
        Bound::default()
    }
    /// A binding of these vars, the `i`-th standing for the parameter with
    /// index `i` (for calling layers on vars made some other way, such as
    /// the inputs of a gradient check).
    pub fn from_vars(vars: Vec<Var>) -> Self {
        Bound { vars }
    }
    /// The var of parameter `id`; an error if `id` is not of the bound store.
    pub fn var(&self, id: ParamId) -> Result<Var> {
        self.vars
            .get(id.0)
            .copied()
            .ok_or_else(|| Error::UnknownParameter {
                name: format!(
                    "#{} (the binding holds {} parameters)",
                    id.0,
                    self.vars.len()
                ),
            })
    }
    /// Every parameter's var, in registration order.
    pub fn vars(&self) -> &[Var] {
        &self.vars
    }
}

impl<S: Scalar> ParamStore<S> {
    /// An empty store.
    pub fn new() -> Self {
        ParamStore { params: Vec::new() }
    }

    /// Registers a parameter under `name` with its initial value and a zero
    /// gradient. Names are unique: a repeated one is [`Error::DuplicateName`].
    pub fn add(&mut self, name: impl Into<String>, value: Tensor<S>) -> Result<ParamId> {
        let name = name.into();
        if self.id(&name).is_some() {
            return Err(Error::DuplicateName { name });
        }
        let grad = vec![S::ZERO; value.numel()];
        self.params.push(Param { name, value, grad });
        Ok(ParamId(self.params.len() - 1))
    }

    /// The number of parameters (tensors).
    pub fn len(&self) -> usize {
        self.params.len()
    }

    /// Whether the store has no parameters.
    pub fn is_empty(&self) -> bool {
        self.params.is_empty()
    }

    /// The total number of scalar elements over all parameters.
    pub fn num_elements(&self) -> usize {
        self.params.iter().map(|p| p.value.numel()).sum()
    }

    /// The id of the parameter called `name`.
    pub fn id(&self, name: &str) -> Option<ParamId> {
        self.params.iter().position(|p| p.name == name).map(ParamId)
    }

    /// Every parameter's id, in registration order.
    pub fn ids(&self) -> impl Iterator<Item = ParamId> {
        (0..self.params.len()).map(ParamId)
    }

    /// Every parameter's name, in registration order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.params.iter().map(|p| p.name.as_str())
    }

    /// The parameter `id`.
    pub fn param(&self, id: ParamId) -> Result<&Param<S>> {
        self.params.get(id.0).ok_or_else(|| self.unknown(id))
    }

    /// The parameter `id`, writable.
    pub fn param_mut(&mut self, id: ParamId) -> Result<&mut Param<S>> {
        let n = self.params.len();
        self.params
            .get_mut(id.0)
            .ok_or_else(|| Error::UnknownParameter {
                name: format!("#{} (the store holds {n})", id.0),
            })
    }

    /// The parameter called `name`.
    pub fn get(&self, name: &str) -> Option<&Param<S>> {
        self.params.iter().find(|p| p.name == name)
    }

    /// The parameter called `name`, writable.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut Param<S>> {
        self.params.iter_mut().find(|p| p.name == name)
    }

    /// The value of parameter `id`.
    pub fn value(&self, id: ParamId) -> Result<&Tensor<S>> {
        Ok(&self.param(id)?.value)
    }

    /// The accumulated gradient of parameter `id`.
    pub fn grad(&self, id: ParamId) -> Result<&[S]> {
        Ok(&self.param(id)?.grad)
    }

    /// Every parameter, in registration order.
    pub fn iter(&self) -> std::slice::Iter<'_, Param<S>> {
        self.params.iter()
    }

    /// Every parameter, writable, in registration order.
    pub fn iter_mut(&mut self) -> std::slice::IterMut<'_, Param<S>> {
        self.params.iter_mut()
    }

    /// Replaces the value of the parameter called `name`, which must keep its shape.
    pub fn set(&mut self, name: &str, value: &Tensor<S>) -> Result<()> {
        let p = self.get_mut(name).ok_or_else(|| Error::UnknownParameter {
            name: name.to_string(),
        })?;
        if p.value.dims() != value.dims() {
            return Err(Error::ShapeMismatch {
                name: name.to_string(),
                expected: p.value.dims().to_vec(),
                found: value.dims().to_vec(),
            });
        }
        copy_values(p.value.data_mut(), value.data());
        Ok(())
    }

    /// Sets every gradient to zero (PyTorch's `zero_grad(set_to_none=False)`).
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.grad.fill(S::ZERO);
        }
    }

    /// Checks that `other` has the same names and shapes in the same order.
    pub fn check_same_layout<T: Scalar>(&self, other: &ParamStore<T>) -> Result<()> {
        if self.len() != other.len() || self.names().zip(other.names()).any(|(a, b)| a != b) {
            let mine: Vec<String> = self.names().map(String::from).collect();
            let theirs: Vec<String> = other.names().map(String::from).collect();
            return Err(Error::NameMismatch {
                missing: mine
                    .iter()
                    .filter(|n| !theirs.contains(n))
                    .cloned()
                    .collect(),
                unexpected: theirs
                    .iter()
                    .filter(|n| !mine.contains(n))
                    .cloned()
                    .collect(),
            });
        }
        for (a, b) in self.params.iter().zip(other.iter()) {
            if a.value.dims() != b.dims() {
                return Err(Error::ShapeMismatch {
                    name: a.name.clone(),
                    expected: a.value.dims().to_vec(),
                    found: b.dims().to_vec(),
                });
            }
        }
        Ok(())
    }

    /// Hard target-network update: every value becomes a copy of `source`'s.
    /// The stores must have the same names and shapes in the same order.
    pub fn copy_from(&mut self, source: &ParamStore<S>) -> Result<()> {
        self.check_same_layout(source)?;
        for (t, s) in self.params.iter_mut().zip(&source.params) {
            copy_values(t.value.data_mut(), s.value.data());
        }
        Ok(())
    }

    /// Soft (Polyak) target-network update, as CleanRL's DQN/SAC/TD3:
    /// `target = tau·source + (1 − tau)·target` elementwise, with
    /// 0 ≤ tau ≤ 1. The stores must have the same layout.
    pub fn polyak(&mut self, source: &ParamStore<S>, tau: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&tau) {
            return Err(invalid(
                "ParamStore::polyak",
                format!("tau must be in [0, 1], got {tau}"),
            ));
        }
        self.check_same_layout(source)?;
        let (a, b) = (S::from_f64(tau), S::from_f64(1.0 - tau));
        for (t, s) in self.params.iter_mut().zip(&source.params) {
            for (tv, &sv) in t.value.data_mut().iter_mut().zip(s.value.data()) {
                *tv = a * sv + b * *tv;
            }
        }
        Ok(())
    }

    /// A copy of the store in another element type (f32 → f64 is exact), with
    /// the same names and zero gradients.
    pub fn cast<T: Scalar>(&self) -> ParamStore<T> {
        ParamStore {
            params: self
                .params
                .iter()
                .map(|p| Param {
                    name: p.name.clone(),
                    value: p.value.cast::<T>(),
                    grad: vec![T::ZERO; p.value.numel()],
                })
                .collect(),
        }
    }

    /// Records every parameter on `tape` as a leaf (requiring a gradient when
    /// the tape records them) and returns their vars. Allocates the
    /// [`Bound`]; in a loop prefer [`ParamStore::bind_into`].
    pub fn bind(&self, tape: &mut Tape<S>) -> Bound {
        let mut bound = Bound::new();
        self.bind_into(tape, &mut bound);
        bound
    }

    /// Records every parameter on `tape` into `bound`, reusing its memory:
    /// after the first step this allocates nothing.
    pub fn bind_into(&self, tape: &mut Tape<S>, bound: &mut Bound) {
        bound.vars.clear();
        for p in &self.params {
            bound.vars.push(tape.param(&p.value));
        }
    }

    /// After `tape.backward`, adds each bound parameter's gradient into the
    /// store's gradient (gradients accumulate, as in PyTorch, until
    /// [`ParamStore::zero_grad`]). `bound` must come from binding this store
    /// on this recording of `tape`.
    pub fn accumulate_grads(&mut self, tape: &Tape<S>, bound: &Bound) -> Result<()> {
        self.check_binding("ParamStore::accumulate_grads", bound)?;
        for (p, &v) in self.params.iter_mut().zip(&bound.vars) {
            let g = tape.grad(v)?;
            if g.len() != p.grad.len() {
                return Err(Error::ShapeMismatch {
                    name: p.name.clone(),
                    expected: p.value.dims().to_vec(),
                    found: tape.shape(v)?.dims().to_vec(),
                });
            }
            for (a, &b) in p.grad.iter_mut().zip(g) {
                *a += b;
            }
        }
        Ok(())
    }

    /// After `tape.backward`, makes each bound parameter's gradient the
    /// tape's: the same as [`ParamStore::zero_grad`] followed by
    /// [`ParamStore::accumulate_grads`] (PyTorch's backward after
    /// `zero_grad()`, which sets gradients to `None`), without copying:
    /// the store and the tape exchange gradient buffers
    /// ([`Tape::swap_grad`]), so the tape no longer holds these gradients.
    /// `bound` must come from binding this store on this recording of `tape`.
    pub fn take_grads(&mut self, tape: &mut Tape<S>, bound: &Bound) -> Result<()> {
        self.check_binding("ParamStore::take_grads", bound)?;
        for (p, &v) in self.params.iter_mut().zip(&bound.vars) {
            if tape.grad(v)?.len() != p.grad.len() {
                return Err(Error::ShapeMismatch {
                    name: p.name.clone(),
                    expected: p.value.dims().to_vec(),
                    found: tape.shape(v)?.dims().to_vec(),
                });
            }
            tape.swap_grad(v, &mut p.grad)?;
        }
        Ok(())
    }

    fn check_binding(&self, what: &'static str, bound: &Bound) -> Result<()> {
        if bound.vars.len() != self.params.len() {
            return Err(invalid(
                what,
                format!(
                    "the binding holds {} vars but the store has {} parameters",
                    bound.vars.len(),
                    self.params.len()
                ),
            ));
        }
        Ok(())
    }

    fn unknown(&self, id: ParamId) -> Error {
        Error::UnknownParameter {
            name: format!("#{} (the store holds {})", id.0, self.params.len()),
        }
    }
}
