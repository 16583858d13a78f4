//! Weight initialisers, drawn from seeded, named generators.
//!
//! Every random draw comes from a [`Rng`] (PCG-64, `rand_pcg::Pcg64`, whose
//! output for a seed is fixed across releases) through the samplers in this
//! module, which are written out here rather than taken from a library whose
//! algorithms may change: the same seed gives the same weights in every
//! release of drl.
//!
//! | initialiser | PyTorch | distribution |
//! |---|---|---|
//! | [`Init::KaimingUniform`] | `kaiming_uniform_(a, mode="fan_in", nonlinearity="leaky_relu")` | U(±gain·√(3/fan_in)), gain = √(2/(1+a²)) |
//! | [`Init::UniformFanIn`] | Linear/Conv2d bias default | U(±1/√fan_in) |
//! | [`Init::XavierUniform`] | `xavier_uniform_(gain)` | U(±gain·√(6/(fan_in+fan_out))) |
//! | [`Init::Orthogonal`] | `orthogonal_(gain)` | gain·Q of the QR of a N(0,1) matrix |
//! | [`Init::Uniform`], [`Init::Normal`], [`Init::Constant`] | `uniform_`, `normal_`, `constant_` | as named |
//!
//! PyTorch's default for `nn.Linear` and `nn.Conv2d` is
//! [`LayerInit::pytorch`]: Kaiming-uniform with a = √5 for the weight (which
//! is U(±1/√fan_in)) and U(±1/√fan_in) for the bias.

use crate::error::{invalid, Result};
use drl_autograd::{Scalar, Tensor};
use rand::{RngCore, SeedableRng};

/// The generator every initialiser draws from: PCG-64 (O'Neill 2014), as
/// `rand_pcg::Pcg64`.
pub type Rng = rand_pcg::Pcg64;

/// A [`Rng`] from a 64-bit seed (`Pcg64::seed_from_u64`).
pub fn rng(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// A uniform draw in [0, 1) with 53 random bits.
pub fn uniform01(rng: &mut Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw (Box–Muller on two [`uniform01`] draws; the
/// second normal of the pair is discarded so that each call uses exactly
/// two 64-bit outputs).
pub fn standard_normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - uniform01(rng); // in (0, 1], so ln is finite
    let u2 = uniform01(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The fan-in and fan-out of a weight, as PyTorch's
/// `_calculate_fan_in_and_fan_out`: for `[out, in, k…]`, fan_in = in·∏k and
/// fan_out = out·∏k.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fans {
    /// Inputs feeding each output.
    pub fan_in: usize,
    /// Outputs fed by each input.
    pub fan_out: usize,
}

impl Fans {
    /// The fans of a weight of this shape (at least 2-D; a 1-D shape is
    /// treated as `[n, 1]`).
    pub fn of(dims: &[usize]) -> Fans {
        match dims {
            [] => Fans {
                fan_in: 1,
                fan_out: 1,
            },
            [n] => Fans {
                fan_in: 1,
                fan_out: *n,
            },
            [out, inp, rest @ ..] => {
                let field: usize = rest.iter().product();
                Fans {
                    fan_in: inp * field,
                    fan_out: out * field,
                }
            }
        }
    }
}

/// How to fill one tensor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// U(low, high).
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// N(mean, std²).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
    },
    /// U(±1/√fan_in) with the fan-in of the layer's weight: PyTorch's
    /// Linear and Conv2d bias default (and, numerically, its weight default).
    UniformFanIn,
    /// Kaiming (He et al. 2015) uniform, fan-in mode, for a leaky ReLU of
    /// slope `a`: U(±√(2/(1+a²))·√(3/fan_in)). a = √5 is PyTorch's layer default.
    KaimingUniform {
        /// The negative slope the gain is computed for.
        a: f64,
    },
    /// Xavier/Glorot (2010) uniform: U(±gain·√(6/(fan_in + fan_out))).
    XavierUniform {
        /// The gain.
        gain: f64,
    },
    /// Orthogonal (Saxe et al. 2014), as `torch.nn.init.orthogonal_`: the
    /// weight viewed as `[rows, rest]` is gain·Q, with Q from the QR
    /// decomposition of a N(0, 1) matrix (signs fixed so diag R > 0), so that
    /// WᵀW = gain²·I (rows ≥ rest) or WWᵀ = gain²·I (rows < rest).
    Orthogonal {
        /// The gain (CleanRL's PPO: √2 hidden, 0.01 policy head, 1 value head).
        gain: f64,
    },
    /// Every element equal to the value (`constant_`; 0 for CleanRL's biases).
    Constant(f64),
}

impl Init {
    /// Orthogonal with gain √2, CleanRL's `layer_init` default for hidden layers.
    pub fn orthogonal_sqrt2() -> Init {
        Init::Orthogonal {
            gain: std::f64::consts::SQRT_2,
        }
    }

    /// A tensor of `dims` drawn from this initialiser. `fans` are the fans of
    /// the layer's weight (for a bias, those of its weight, not of the bias).
    pub fn tensor<S: Scalar>(
        &self,
        dims: &[usize],
        fans: Fans,
        rng: &mut Rng,
    ) -> Result<Tensor<S>> {
        let n: usize = dims.iter().product();
        let data: Vec<f64> = match *self {
            Init::Uniform { low, high } => {
                if low.is_nan() || high.is_nan() || low > high {
                    return Err(invalid(
                        "Init::Uniform",
                        format!("low {low} is above high {high}"),
                    ));
                }
                uniform(n, low, high, rng)
            }
            Init::Normal { mean, std } => {
                if std.is_nan() || std < 0.0 {
                    return Err(invalid(
                        "Init::Normal",
                        format!("std must be ≥ 0, got {std}"),
                    ));
                }
                (0..n).map(|_| mean + std * standard_normal(rng)).collect()
            }
            Init::UniformFanIn => {
                let b = 1.0 / (fans.fan_in.max(1) as f64).sqrt();
                uniform(n, -b, b, rng)
            }
            Init::KaimingUniform { a } => {
                let gain = (2.0 / (1.0 + a * a)).sqrt();
                let b = gain * (3.0 / fans.fan_in.max(1) as f64).sqrt();
                uniform(n, -b, b, rng)
            }
            Init::XavierUniform { gain } => {
                let b = gain * (6.0 / (fans.fan_in + fans.fan_out).max(1) as f64).sqrt();
                uniform(n, -b, b, rng)
            }
            Init::Orthogonal { gain } => orthogonal(dims, gain, rng)?,
            Init::Constant(c) => vec![c; n],
        };
        let data = data.into_iter().map(S::from_f64).collect();
        Ok(Tensor::from_vec(dims, data)?)
    }
}

/// The initialisers of a layer's weight and bias.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayerInit {
    /// For the weight.
    pub weight: Init,
    /// For the bias.
    pub bias: Init,
}

impl LayerInit {
    /// PyTorch's default for `nn.Linear` and `nn.Conv2d`: Kaiming-uniform
    /// with a = √5 for the weight, U(±1/√fan_in) for the bias.
    pub fn pytorch() -> LayerInit {
        LayerInit {
            weight: Init::KaimingUniform { a: 5f64.sqrt() },
            bias: Init::UniformFanIn,
        }
    }

    /// CleanRL's `layer_init(layer, std, bias_const=0)`: orthogonal weight
    /// with gain `std`, constant bias.
    pub fn orthogonal(gain: f64, bias: f64) -> LayerInit {
        LayerInit {
            weight: Init::Orthogonal { gain },
            bias: Init::Constant(bias),
        }
    }

    /// Xavier-uniform weight with `gain`, zero bias.
    pub fn xavier(gain: f64) -> LayerInit {
        LayerInit {
            weight: Init::XavierUniform { gain },
            bias: Init::Constant(0.0),
        }
    }
}

impl Default for LayerInit {
    fn default() -> Self {
        LayerInit::pytorch()
    }
}

fn uniform(n: usize, low: f64, high: f64, rng: &mut Rng) -> Vec<f64> {
    (0..n)
        .map(|_| low + (high - low) * uniform01(rng))
        .collect()
}

/// gain·Q as `torch.nn.init.orthogonal_`, by modified Gram–Schmidt (run
/// twice for accuracy) on the columns of the tall orientation of the draw.
fn orthogonal(dims: &[usize], gain: f64, rng: &mut Rng) -> Result<Vec<f64>> {
    if dims.len() < 2 {
        return Err(invalid(
            "Init::Orthogonal",
            format!("needs a tensor of at least 2 dims, got {dims:?}"),
        ));
    }
    let rows = dims[0];
    let cols: usize = dims[1..].iter().product();
    if rows == 0 || cols == 0 {
        return Ok(Vec::new());
    }
    // A [rows, cols] N(0,1) matrix; work on its tall orientation [m, k], m ≥ k,
    // stored column by column (k columns of length m).
    let a: Vec<f64> = (0..rows * cols).map(|_| standard_normal(rng)).collect();
    let (m, k, tall_is_transposed) = if rows >= cols {
        (rows, cols, false)
    } else {
        (cols, rows, true)
    };
    let mut q = vec![0.0; m * k]; // column j at q[j*m..(j+1)*m]
    for j in 0..k {
        for i in 0..m {
            // element (i, j) of the tall matrix
            q[j * m + i] = if tall_is_transposed {
                a[j * cols + i]
            } else {
                a[i * cols + j]
            };
        }
    }
    for j in 0..k {
        let (done, rest) = q.split_at_mut(j * m);
        let col = &mut rest[..m];
        for _pass in 0..2 {
            for p in 0..j {
                let qp = &done[p * m..(p + 1) * m];
                let dot: f64 = qp.iter().zip(col.iter()).map(|(a, b)| a * b).sum();
                for (c, &v) in col.iter_mut().zip(qp) {
                    *c -= dot * v;
                }
            }
        }
        let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return Err(invalid("Init::Orthogonal", "degenerate random draw"));
        }
        for c in col.iter_mut() {
            *c /= norm;
        }
    }
    let mut out = vec![0.0; rows * cols];
    for j in 0..k {
        for i in 0..m {
            let v = gain * q[j * m + i];
            if tall_is_transposed {
                out[j * cols + i] = v; // W = Qᵀ: W[j, i]
            } else {
                out[i * cols + j] = v;
            }
        }
    }
    Ok(out)
}
