//! `Tensor<S>`: a shape and its contiguous row-major data.

use crate::error::{invalid, Result};
use crate::scalar::Scalar;
use crate::shape::Shape;

/// A dense, contiguous, row-major tensor of up to four dimensions.
///
/// Tensors are plain values: they own their data and know nothing of
/// gradients. Differentiation happens on a [`Tape`](crate::Tape), which holds
/// tensors for the values and gradients of the operations it records.
#[derive(Clone, PartialEq, Default)]
pub struct Tensor<S> {
    shape: Shape,
    data: Vec<S>,
}

impl<S: Scalar> Tensor<S> {
    /// A tensor of the given shape over `data` (row-major); an error if the
    /// lengths disagree or there are more than four dims.
    pub fn from_vec(shape: &[usize], data: Vec<S>) -> Result<Self> {
        let shape = Shape::new(shape)?;
        if shape.numel() != data.len() {
            return Err(invalid(
                "Tensor::from_vec",
                format!(
                    "shape {shape} holds {} elements but {} were given",
                    shape.numel(),
                    data.len()
                ),
            ));
        }
        Ok(Tensor { shape, data })
    }

    /// A tensor of the given shape copied from `data`.
    pub fn from_slice(shape: &[usize], data: &[S]) -> Result<Self> {
        Self::from_vec(shape, data.to_vec())
    }

    /// A tensor of zeros.
    pub fn zeros(shape: &[usize]) -> Result<Self> {
        Self::full(shape, S::ZERO)
    }

    /// A tensor with every element equal to `value`.
    pub fn full(shape: &[usize], value: S) -> Result<Self> {
        let shape = Shape::new(shape)?;
        Ok(Tensor {
            shape,
            data: vec![value; shape.numel()],
        })
    }

    /// A 0-d tensor holding one value.
    pub fn scalar(value: S) -> Self {
        Tensor {
            shape: Shape::scalar(),
            data: vec![value],
        }
    }

    /// The tensor's shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The sizes of the tensor's dimensions.
    pub fn dims(&self) -> &[usize] {
        self.shape.dims()
    }

    /// The number of elements.
    pub fn numel(&self) -> usize {
        self.data.len()
    }

    /// The elements in row-major order.
    pub fn data(&self) -> &[S] {
        &self.data
    }

    /// The elements in row-major order, writable.
    pub fn data_mut(&mut self) -> &mut [S] {
        &mut self.data
    }

    /// Gives up the tensor, returning its data.
    pub fn into_vec(self) -> Vec<S> {
        self.data
    }

    /// The single element of a one-element tensor.
    pub fn item(&self) -> Result<S> {
        match self.data.as_slice() {
            [v] => Ok(*v),
            _ => Err(invalid(
                "Tensor::item",
                format!("a tensor of shape {} is not a single element", self.shape),
            )),
        }
    }

    /// The same data under another shape with the same number of elements.
    pub fn reshaped(mut self, shape: &[usize]) -> Result<Self> {
        let new = Shape::new(shape)?;
        if new.numel() != self.numel() {
            return Err(invalid(
                "Tensor::reshaped",
                format!(
                    "cannot view {} elements of shape {} as {new}",
                    self.numel(),
                    self.shape
                ),
            ));
        }
        self.shape = new;
        Ok(self)
    }

    /// Converts every element to another scalar type.
    pub fn cast<T: Scalar>(&self) -> Tensor<T> {
        Tensor {
            shape: self.shape,
            data: self.data.iter().map(|v| T::from_f64(v.to_f64())).collect(),
        }
    }

    /// The index of the largest element along `dim` for every position of the
    /// other dims, written into `out` (cleared first); ties go to the first.
    /// Not differentiable: the result is a discrete choice, such as a greedy action.
    pub fn argmax_into(&self, dim: isize, out: &mut Vec<usize>) -> Result<()> {
        let d = self.shape.resolve_dim("argmax", dim)?;
        crate::ops::reduce::argmax(&self.data, self.shape.around(d), out);
        Ok(())
    }

    /// The index of the largest element along `dim` (see [`Tensor::argmax_into`]).
    pub fn argmax(&self, dim: isize) -> Result<Vec<usize>> {
        let mut out = Vec::new();
        self.argmax_into(dim, &mut out)?;
        Ok(out)
    }

    /// Resizes to `shape` for reuse, keeping the allocation when it is large
    /// enough. Old contents stay: the caller overwrites every element.
    pub(crate) fn resize_for_overwrite(&mut self, shape: Shape) {
        self.shape = shape;
        self.data.resize(shape.numel(), S::ZERO);
    }

    /// Makes this tensor a copy of `shape` and `data`, reusing its allocation.
    pub(crate) fn assign(&mut self, shape: Shape, data: &[S]) {
        self.shape = shape;
        self.data.resize(data.len(), S::ZERO);
        crate::copy::copy_values(&mut self.data, data);
    }
}

impl<S: Scalar> std::fmt::Debug for Tensor<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Tensor{} {:?}", self.shape, self.data)
    }
}
