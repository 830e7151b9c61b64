//! Radial basis function network, eqs. (9)-(10): `y = V^T sigma(x)` with
//! `sigma = [1, sigma_1(x), .., sigma_N2(x)]` and Gaussian neurons
//! `sigma_j(x) = prod_i exp(-(x_i - c_ji)^2 / (2 p_ji^2))`.

use crate::robot::{Real, exp_of};
use nalgebra::DMatrix;
use simba::simd::SimdBool;

/// Largest number of neurons (fixed-size buffers on the stack).
pub const MAX_NEURONS: usize = 256;

/// Centres and widths of the N2 neurons over N1 inputs, and N3 outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct RbfNetwork {
    centres: DMatrix<f64>,
    widths: DMatrix<f64>,
    outputs: usize,
    /// Per neuron, its N1 centre coordinates followed by its N1 values of `2 p^2`: one
    /// contiguous run per neuron, so eq. (9) reads memory in order.
    rows: Vec<f64>,
    /// Set when the centres are evenly spaced on a line and share one width (the paper's
    /// diagonal layout): eq. (9) then needs two `exp` instead of one per neuron.
    line: Option<Line>,
}

/// Centres `c_j = c_0 + j d` (to round-off) of one width `p`. With `u = x - c_0` and
/// `w = 1 / (2 p^2)`, `sigma_j = exp(-w |u - j d|^2) = A B^j C_j` where `A = exp(-w |u|^2)`,
/// `B = exp(2 w d.u)` and `C_j = exp(-j^2 w |d|^2)` depends on the network alone.
#[derive(Debug, Clone, PartialEq)]
struct Line<T = f64> {
    /// `c_0`.
    origin: Vec<T>,
    /// `d`.
    step: Vec<T>,
    /// `w`.
    w: T,
    /// `C_j`, one per neuron.
    c: Vec<T>,
}

/// Largest exponent magnitude the factored form may meet: the factors stay far from overflow
/// and underflow (|ln| of the extreme doubles is ~709), so their product is as accurate as
/// the direct `exp`, to a few ulps of the exponents' size.
const LINE_MAX_EXPONENT: f64 = 600.0;

impl Line {
    /// The line through the centres when they are evenly spaced (each within `64 eps` of the
    /// largest coordinate) and every width is the same; at least three neurons.
    fn of(centres: &DMatrix<f64>, widths: &DMatrix<f64>) -> Option<Self> {
        let (n2, n1) = centres.shape();
        let p = widths[(0, 0)];
        if n2 < 3 || widths.iter().any(|q| *q != p) {
            return None;
        }
        let origin: Vec<f64> = centres.row(0).iter().copied().collect();
        let step: Vec<f64> = (0..n1)
            .map(|i| (centres[(n2 - 1, i)] - origin[i]) / (n2 - 1) as f64)
            .collect();
        let scale = centres.iter().fold(1.0_f64, |m, c| m.max(c.abs()));
        let tolerance = 64.0 * f64::EPSILON * scale;
        let on_line = (0..n2).all(|j| {
            (0..n1).all(|i| (centres[(j, i)] - (origin[i] + j as f64 * step[i])).abs() <= tolerance)
        });
        let w = 1.0 / (2.0 * p * p);
        let d2: f64 = step.iter().map(|d| d * d).sum();
        let last = (n2 - 1) as f64;
        if !on_line || last * last * w * d2 > LINE_MAX_EXPONENT {
            return None;
        }
        let c = (0..n2)
            .map(|j| (-((j * j) as f64) * w * d2).exp())
            .collect();
        Some(Self { origin, step, w, c })
    }
}

impl<T: Real> Line<T> {
    /// `sigma_1..sigma_N2` into `out` by the factored form, and the lanes where `x` is so far
    /// from the centres that a factor would leave the safe range (their values are not to be
    /// used).
    fn activations(&self, x: &[T], out: &mut [T]) -> T::SimdBool {
        let (mut u2, mut du) = (T::zero(), T::zero());
        for ((xi, o), d) in x.iter().zip(&self.origin).zip(&self.step) {
            let u = *xi - *o;
            u2 += u * u;
            du += *d * u;
        }
        let (a, b) = (self.w * u2, T::of(2.0) * self.w * du);
        let limit = T::of(LINE_MAX_EXPONENT);
        let last = T::of((self.c.len() - 1) as f64);
        let outside = a.simd_gt(limit) | (b.simd_abs() * last).simd_gt(limit);
        if outside.all() {
            return outside;
        }
        let (mut head, ratio) = (exp_of(-a), exp_of(b));
        for (o, c) in out.iter_mut().zip(&self.c) {
            *o = head * *c;
            head *= ratio;
        }
        outside
    }

    /// The lines of several networks of one shape, network `l` in lane `l` (`None` unless
    /// every one is a line).
    fn pack(lines: &[Option<&Line>]) -> Option<Self> {
        let lines: Vec<&Line> = lines.iter().copied().collect::<Option<_>>()?;
        let first = *lines.first()?;
        if lines.iter().any(|l| l.c.len() != first.c.len()) {
            return None;
        }
        let of = |f: fn(&Line) -> &[f64]| -> Vec<T> {
            (0..f(first).len())
                .map(|k| T::from_lanes(|l| f(lines[l.min(lines.len() - 1)])[k]))
                .collect()
        };
        Some(Self {
            origin: of(|l| &l.origin),
            step: of(|l| &l.step),
            w: T::from_lanes(|l| lines[l.min(lines.len() - 1)].w),
            c: of(|l| &l.c),
        })
    }
}

/// A network that cannot be built, or that does not fit its law.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RbfError {
    /// Centres and widths of different shapes.
    #[error("network: centres are {centres:?} but widths are {widths:?}")]
    Shapes {
        /// `(N2, N1)` of the centres.
        centres: (usize, usize),
        /// `(N2, N1)` of the widths.
        widths: (usize, usize),
    },
    /// No neuron, or more than [`MAX_NEURONS`].
    #[error("network: needs 1..={MAX_NEURONS} neurons, got {0}")]
    Neurons(usize),
    /// A grid of more than [`MAX_NEURONS`] neurons.
    #[error("network: a grid of {per_axis}^{inputs} neurons exceeds {MAX_NEURONS}")]
    GridTooLarge {
        /// Centres per input axis.
        per_axis: usize,
        /// Inputs N1.
        inputs: usize,
    },
    /// A centre that is not finite.
    #[error("network: centres must be finite")]
    NonFiniteCentre,
    /// A width that is not finite and positive.
    #[error("network: widths must be finite and positive")]
    BadWidth,
    /// No output.
    #[error("network: needs at least one output")]
    NoOutput,
    /// A network whose inputs and outputs do not fit the robot (the neural PD takes the 2N
    /// joint angles and gives N torques).
    #[error(
        "network: takes {inputs} inputs and gives {outputs} outputs; this robot needs \
         {need_inputs} and {need_outputs}"
    )]
    Size {
        /// Its inputs.
        inputs: usize,
        /// Its outputs.
        outputs: usize,
        /// The inputs the law needs.
        need_inputs: usize,
        /// The outputs the law needs.
        need_outputs: usize,
    },
    /// Initial weights of the wrong number or not finite.
    #[error("network: initial weights: needs {needs} finite values, got {got}")]
    InitialWeights {
        /// `(N2 + 1) N3`.
        needs: usize,
        /// How many were given.
        got: usize,
    },
}

impl RbfNetwork {
    /// From explicit centres and widths (`N2 x N1` each).
    pub fn explicit(
        centres: DMatrix<f64>,
        widths: DMatrix<f64>,
        outputs: usize,
    ) -> Result<Self, RbfError> {
        if centres.shape() != widths.shape() {
            return Err(RbfError::Shapes {
                centres: centres.shape(),
                widths: widths.shape(),
            });
        }
        if centres.nrows() == 0 || centres.nrows() > MAX_NEURONS {
            return Err(RbfError::Neurons(centres.nrows()));
        }
        if !centres.iter().all(|c| c.is_finite()) {
            return Err(RbfError::NonFiniteCentre);
        }
        if !widths.iter().all(|p| p.is_finite() && *p > 0.0) {
            return Err(RbfError::BadWidth);
        }
        if outputs == 0 {
            return Err(RbfError::NoOutput);
        }
        let n1 = centres.ncols();
        let mut rows = Vec::with_capacity(2 * n1 * centres.nrows());
        for j in 0..centres.nrows() {
            rows.extend(centres.row(j).iter());
            rows.extend(widths.row(j).iter().map(|p| 2.0 * p * p));
        }
        let line = Line::of(&centres, &widths);
        Ok(Self {
            centres,
            widths,
            outputs,
            rows,
            line,
        })
    }

    /// The paper's layout: `n2` centres evenly spaced on the diagonal from `[span,..,span]` to
    /// `[-span,..,-span]`, all widths `width` (Section IV: span 10, width 5).
    pub fn diagonal(
        inputs: usize,
        n2: usize,
        span: f64,
        width: f64,
        outputs: usize,
    ) -> Result<Self, RbfError> {
        // Checked before anything is allocated: a scene may ask for a billion neurons.
        if n2 == 0 || n2 > MAX_NEURONS {
            return Err(RbfError::Neurons(n2));
        }
        let centres = DMatrix::from_fn(n2, inputs, |j, _| {
            if n2 == 1 {
                0.0
            } else {
                span - 2.0 * span * j as f64 / (n2 - 1) as f64
            }
        });
        Self::explicit(centres, DMatrix::from_element(n2, inputs, width), outputs)
    }

    /// A full grid with `per_axis` centres on every input axis between `lo` and `hi`.
    pub fn grid(
        inputs: usize,
        per_axis: usize,
        lo: f64,
        hi: f64,
        width: f64,
        outputs: usize,
    ) -> Result<Self, RbfError> {
        let n2 = per_axis
            .checked_pow(inputs as u32)
            .filter(|n| *n <= MAX_NEURONS)
            .ok_or(RbfError::GridTooLarge { per_axis, inputs })?;
        let step = if per_axis > 1 {
            (hi - lo) / (per_axis - 1) as f64
        } else {
            0.0
        };
        let centres = DMatrix::from_fn(n2, inputs, |j, i| {
            let digit = (j / per_axis.pow(i as u32)) % per_axis;
            lo + step * digit as f64
        });
        Self::explicit(centres, DMatrix::from_element(n2, inputs, width), outputs)
    }

    /// N1.
    pub fn inputs(&self) -> usize {
        self.centres.ncols()
    }
    /// N2.
    pub fn neurons(&self) -> usize {
        self.centres.nrows()
    }
    /// N3.
    pub fn outputs(&self) -> usize {
        self.outputs
    }
    /// Number of weights, `(N2 + 1) N3`; stored column-major (`V[j, k]` at `j + (N2+1) k`).
    pub fn weight_count(&self) -> usize {
        (self.neurons() + 1) * self.outputs
    }
    /// Centres.
    pub fn centres(&self) -> &DMatrix<f64> {
        &self.centres
    }

    /// `sigma(x) = [1, sigma_1, .., sigma_N2]` into `out[..N2+1]`. Evenly spaced centres on
    /// a line with one width (the paper's layout) take the factored form of eq. (9), two
    /// `exp` in all; equal to the direct form to ~1e-14 relative (`tests/control/controllers.rs`).
    pub fn activations(&self, x: &[f64], out: &mut [f64]) {
        out[0] = 1.0;
        let n1 = self.inputs();
        let x = &x[..n1];
        if let Some(line) = &self.line
            && !line.activations(x, &mut out[1..=self.neurons()])
        {
            return;
        }
        self.activations_direct(x, out);
    }

    /// Eq. (9) neuron by neuron, one `exp` each, into `out[1..=N2]`.
    pub fn activations_direct(&self, x: &[f64], out: &mut [f64]) {
        direct_activations(&self.rows, self.inputs(), x, out);
    }

    /// `y = V^T sigma` (eq. 10) into `out[..N3]`.
    pub fn output(&self, weights: &[f64], sigma: &[f64], out: &mut [f64]) {
        network_output(weights, sigma, out);
    }
}

/// Eq. (9) neuron by neuron into `out[1..=N2]` (`out[0] = 1`), for any scalar; `rows` as
/// [`RbfNetwork`] keeps them.
fn direct_activations<T: Real>(rows: &[T], n1: usize, x: &[T], out: &mut [T]) {
    out[0] = T::one();
    let x = &x[..n1];
    for (o, row) in out[1..].iter_mut().zip(rows.chunks_exact(2 * n1)) {
        let (centre, two_p2) = row.split_at(n1);
        let mut e = T::zero();
        for ((xi, c), w) in x.iter().zip(centre).zip(two_p2) {
            let d = *xi - *c;
            e += d * d / *w;
        }
        *o = exp_of(-e);
    }
}

/// `y = V^T sigma` (eq. 10) into `out`, `V` column-major with `sigma.len()` rows.
fn network_output<T: Real>(weights: &[T], sigma: &[T], out: &mut [T]) {
    for (o, column) in out.iter_mut().zip(weights.chunks_exact(sigma.len())) {
        *o = column
            .iter()
            .zip(sigma)
            .fold(T::zero(), |acc, (v, s)| acc + *v * *s);
    }
}

/// Several networks of one shape in the lanes of `T` (network `l` in lane `l`): eq. (9) and
/// (10) for four samples at once, by the same code as [`RbfNetwork`]'s.
#[derive(Debug, Clone)]
pub struct RbfLanes<T> {
    inputs: usize,
    neurons: usize,
    rows: Vec<T>,
    line: Option<Line<T>>,
}

impl<T: Real> RbfLanes<T> {
    /// `networks[l]` in lane `l` (the last repeated into lanes beyond): `None` when they differ
    /// in shape or only some are on a line.
    pub fn pack(networks: &[&RbfNetwork]) -> Option<Self> {
        let first = *networks.first()?;
        let same = |n: &&RbfNetwork| {
            n.centres.shape() == first.centres.shape()
                && n.outputs == first.outputs
                && n.line.is_some() == first.line.is_some()
        };
        if !networks.iter().all(same) {
            return None;
        }
        let at = |l: usize| networks[l.min(networks.len() - 1)];
        let lines: Vec<Option<&Line>> = networks.iter().map(|n| n.line.as_ref()).collect();
        let line = match first.line {
            Some(_) => Some(Line::pack(&lines)?),
            None => None,
        };
        Some(Self {
            inputs: first.inputs(),
            neurons: first.neurons(),
            rows: (0..first.rows.len())
                .map(|k| T::from_lanes(|l| at(l).rows[k]))
                .collect(),
            line,
        })
    }
    /// N2.
    pub fn neurons(&self) -> usize {
        self.neurons
    }
    /// As [`RbfNetwork::activations`] in every lane: the factored form where the lane's own
    /// input allows it, the direct one elsewhere, so a lane's values never depend on the
    /// others'.
    pub fn activations(&self, x: &[T], out: &mut [T]) {
        out[0] = T::one();
        let x = &x[..self.inputs];
        let n = self.neurons;
        let Some(line) = &self.line else {
            return direct_activations(&self.rows, self.inputs, x, out);
        };
        let outside = line.activations(x, &mut out[1..=n]);
        if outside.none() {
            return;
        }
        let mut direct = [T::zero(); MAX_NEURONS + 1];
        direct_activations(&self.rows, self.inputs, x, &mut direct[..=n]);
        for (o, d) in out[1..=n].iter_mut().zip(&direct[1..=n]) {
            *o = d.select(outside, *o);
        }
    }
    /// As [`RbfNetwork::output`].
    pub fn output(&self, weights: &[T], sigma: &[T], out: &mut [T]) {
        network_output(weights, sigma, out);
    }
}
