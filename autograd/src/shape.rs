//! Tensor shapes: up to four dimensions, row-major.

use crate::error::{invalid, Result};
use std::fmt;

/// The most dimensions a tensor may have (enough for NCHW images).
pub const MAX_DIMS: usize = 4;

/// The shape of a tensor: up to [`MAX_DIMS`] sizes, outermost first. A shape
/// with no dimensions is a scalar (one element).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Shape {
    dims: [usize; MAX_DIMS],
    ndim: u8,
}

impl Shape {
    /// The shape with these sizes; an error if there are more than four.
    pub fn new(dims: &[usize]) -> Result<Shape> {
        if dims.len() > MAX_DIMS {
            return Err(invalid(
                "shape",
                format!(
                    "{dims:?} has {} dims; at most {MAX_DIMS} are supported",
                    dims.len()
                ),
            ));
        }
        let mut out = Shape {
            dims: [1; MAX_DIMS],
            ndim: dims.len() as u8,
        };
        out.dims[..dims.len()].copy_from_slice(dims);
        Ok(out)
    }

    /// The 0-d shape of a scalar.
    pub const fn scalar() -> Shape {
        Shape {
            dims: [1; MAX_DIMS],
            ndim: 0,
        }
    }

    /// The sizes, outermost first.
    pub fn dims(&self) -> &[usize] {
        &self.dims[..self.ndim as usize]
    }

    /// The number of dimensions.
    pub fn ndim(&self) -> usize {
        self.ndim as usize
    }

    /// The number of elements (1 for a scalar).
    pub fn numel(&self) -> usize {
        self.dims().iter().product()
    }

    /// The size of dimension `d`, where negative `d` counts from the end.
    pub fn dim(&self, d: isize) -> Result<usize> {
        Ok(self.dims[self.resolve_dim("dim", d)?])
    }

    /// Turns a possibly negative dim into an index, or says why it is out of range.
    pub fn resolve_dim(&self, op: &'static str, d: isize) -> Result<usize> {
        let n = self.ndim() as isize;
        let r = if d < 0 { d + n } else { d };
        if r < 0 || r >= n {
            return Err(invalid(
                op,
                format!("dim {d} is out of range for a tensor of shape {self}"),
            ));
        }
        Ok(r as usize)
    }

    /// Splits the shape around dimension `d` into (elements before, size of d,
    /// elements after): the layout every reduction and slicing kernel uses.
    pub(crate) fn around(&self, d: usize) -> Axes {
        let dims = self.dims();
        Axes {
            outer: dims[..d].iter().product(),
            dim: dims[d],
            inner: dims[d + 1..].iter().product(),
        }
    }

    /// This shape with dimension `d` set to `size`.
    pub(crate) fn with_dim(&self, d: usize, size: usize) -> Shape {
        let mut s = *self;
        s.dims[d] = size;
        s
    }

    /// This shape with dimension `d` removed.
    pub(crate) fn without_dim(&self, d: usize) -> Shape {
        let mut dims = [1; MAX_DIMS];
        let mut k = 0;
        for (i, &v) in self.dims().iter().enumerate() {
            if i != d {
                dims[k] = v;
                k += 1;
            }
        }
        Shape {
            dims,
            ndim: k as u8,
        }
    }
}

/// A tensor seen as `[outer, dim, inner]` around one dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Axes {
    pub outer: usize,
    pub dim: usize,
    pub inner: usize,
}

impl fmt::Display for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.dims())
    }
}

impl fmt::Debug for Shape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.dims())
    }
}
