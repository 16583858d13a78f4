//! Finite-difference gradient checks in f64.
//!
//! For a function f of some input tensors, the checks compare the gradient
//! that [`Tape::backward`] computes with central differences
//! (f(x + ε) − f(x − ε)) / 2ε. A non-scalar output y is reduced to the scalar
//! L = ⟨u, y⟩ with a fixed random u, so every output element is exercised.
//!
//! * [`gradcheck`] perturbs every input element in turn: exact but costs two
//!   evaluations per element.
//! * [`gradcheck_directional`] checks ⟨u, J v⟩ = ⟨Jᵀu, v⟩ along random
//!   directions v: two evaluations per direction whatever the input size,
//!   for large inputs such as conv weights.
//!
//! An element passes when |analytic − numeric| ≤ atol + rtol·|numeric|. The
//! defaults are PyTorch's `torch.autograd.gradcheck` (ε 1e-6, atol 1e-5,
//! rtol 1e-3).

use crate::error::{Error, Result};
use crate::tape::{Tape, Var};
use crate::tensor::Tensor;

/// Step and tolerances of a gradient check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradcheckOptions {
    /// The finite-difference step ε (default 1e-6).
    pub eps: f64,
    /// Absolute tolerance (default 1e-5).
    pub atol: f64,
    /// Relative tolerance (default 1e-3).
    pub rtol: f64,
    /// Seed of the random output weights u and directions v.
    pub seed: u64,
}

impl Default for GradcheckOptions {
    fn default() -> Self {
        GradcheckOptions {
            eps: 1e-6,
            atol: 1e-5,
            rtol: 1e-3,
            seed: 0x5eed,
        }
    }
}

/// What a passing check measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradcheckReport {
    /// How many analytic/numeric pairs were compared.
    pub checked: usize,
    /// The largest |analytic − numeric| seen.
    pub max_abs_error: f64,
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny named generator, so the
/// check's random weights are the same on every platform and release.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [−1, 1).
    fn next_signed(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
    }
}

/// Records the inputs as parameters, evaluates f, and returns L = ⟨u, y⟩ and y's size.
fn evaluate<F>(
    f: &F,
    tape: &mut Tape<f64>,
    inputs: &[Tensor<f64>],
    u: &mut Vec<f64>,
    seed: u64,
) -> Result<(Vec<Var>, Var, f64)>
where
    F: Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
{
    tape.reset();
    let vars: Vec<Var> = inputs.iter().map(|t| tape.param(t)).collect();
    let y = f(tape, &vars)?;
    let values = tape.value(y)?.data();
    if u.len() != values.len() {
        let mut rng = SplitMix64(seed);
        *u = (0..values.len()).map(|_| rng.next_signed()).collect();
    }
    let l = values.iter().zip(u.iter()).map(|(a, b)| a * b).sum();
    Ok((vars, y, l))
}

fn analytic_gradients<F>(
    f: &F,
    inputs: &[Tensor<f64>],
    u: &mut Vec<f64>,
    seed: u64,
) -> Result<Vec<Vec<f64>>>
where
    F: Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
{
    let mut tape = Tape::new();
    let (vars, y, _) = evaluate(f, &mut tape, inputs, u, seed)?;
    tape.backward_with_grad(y, u)?;
    vars.iter()
        .map(|&v| tape.grad(v).map(<[f64]>::to_vec))
        .collect()
}

fn scalar_at<F>(f: &F, inputs: &[Tensor<f64>], u: &mut Vec<f64>, seed: u64) -> Result<f64>
where
    F: Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
{
    let mut tape = Tape::new();
    Ok(evaluate(f, &mut tape, inputs, u, seed)?.2)
}

/// Checks every element of every input: the analytic gradient of ⟨u, f(x)⟩
/// against the central difference. Returns the first failing element as
/// [`Error::GradcheckFailed`], or a report.
pub fn gradcheck<F>(f: F, inputs: &[Tensor<f64>], opts: GradcheckOptions) -> Result<GradcheckReport>
where
    F: Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
{
    let mut u = Vec::new();
    let analytic = analytic_gradients(&f, inputs, &mut u, opts.seed)?;
    let mut work: Vec<Tensor<f64>> = inputs.to_vec();
    let mut report = GradcheckReport {
        checked: 0,
        max_abs_error: 0.0,
    };
    for (k, grad) in analytic.iter().enumerate() {
        for (e, &analytic) in grad.iter().enumerate() {
            let original = work[k].data()[e];
            work[k].data_mut()[e] = original + opts.eps;
            let plus = scalar_at(&f, &work, &mut u, opts.seed)?;
            work[k].data_mut()[e] = original - opts.eps;
            let minus = scalar_at(&f, &work, &mut u, opts.seed)?;
            work[k].data_mut()[e] = original;
            let numeric = (plus - minus) / (2.0 * opts.eps);
            compare(&mut report, k, e, analytic, numeric, opts)?;
        }
    }
    Ok(report)
}

/// Checks `directions` random directions v over all inputs at once:
/// ⟨Jᵀu, v⟩ from backward against (L(x + εv) − L(x − εv)) / 2ε.
pub fn gradcheck_directional<F>(
    f: F,
    inputs: &[Tensor<f64>],
    directions: usize,
    opts: GradcheckOptions,
) -> Result<GradcheckReport>
where
    F: Fn(&mut Tape<f64>, &[Var]) -> Result<Var>,
{
    let mut u = Vec::new();
    let analytic = analytic_gradients(&f, inputs, &mut u, opts.seed)?;
    let mut rng = SplitMix64(opts.seed ^ 0xd1e5_c7ed);
    let mut report = GradcheckReport {
        checked: 0,
        max_abs_error: 0.0,
    };
    for d in 0..directions {
        let v: Vec<Vec<f64>> = inputs
            .iter()
            .map(|t| (0..t.numel()).map(|_| rng.next_signed()).collect())
            .collect();
        let shifted = |sign: f64| -> Vec<Tensor<f64>> {
            inputs
                .iter()
                .zip(&v)
                .map(|(t, v)| {
                    let mut t = t.clone();
                    for (x, dv) in t.data_mut().iter_mut().zip(v) {
                        *x += sign * opts.eps * dv;
                    }
                    t
                })
                .collect()
        };
        let plus = scalar_at(&f, &shifted(1.0), &mut u, opts.seed)?;
        let minus = scalar_at(&f, &shifted(-1.0), &mut u, opts.seed)?;
        let numeric = (plus - minus) / (2.0 * opts.eps);
        let exact: f64 = analytic
            .iter()
            .zip(&v)
            .flat_map(|(g, v)| g.iter().zip(v).map(|(a, b)| a * b))
            .sum();
        compare(&mut report, 0, d, exact, numeric, opts)?;
    }
    Ok(report)
}

fn compare(
    report: &mut GradcheckReport,
    input: usize,
    element: usize,
    analytic: f64,
    numeric: f64,
    opts: GradcheckOptions,
) -> Result<()> {
    let err = (analytic - numeric).abs();
    let within = err <= opts.atol + opts.rtol * numeric.abs();
    if !within {
        return Err(Error::GradcheckFailed {
            input,
            element,
            analytic,
            numeric,
        });
    }
    report.checked += 1;
    report.max_abs_error = report.max_abs_error.max(err);
    Ok(())
}
