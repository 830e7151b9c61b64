//! The actuation Jacobian `S` of eq. (6) (the first rows of the branches' `W_i`), the products
//! the controllers need (eqs. 7, 13, 14), and the distance to a singularity: written once for
//! any task dimension `D` (2 for a point robot, 3 for a platform).

use super::dim::{inverse_lanes, mul, small_inverse, sym_eigen_range};
use super::{LANES, LaneFaults, MAX_BRANCHES, ModelError, Real};
use nalgebra::{DMatrix, SMatrix, SVector};

/// How far a configuration is from a singularity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SingularityMeasure {
    /// Condition number of S in the task metric (ratio of its singular values; for a platform
    /// `S diag(1, 1, 1/L)`, so that a turn of the platform counts like a move of `L`).
    pub cond_s: f64,
    /// Smallest `|sin phi_i|` over the branches (0 at a branch singularity).
    pub min_abs_sin_phi: f64,
}

impl SingularityMeasure {
    /// A single distance in [0, 1]: the smaller of `1/cond(S)` and `min |sin phi_i|`.
    pub fn distance(&self) -> f64 {
        (1.0 / self.cond_s).min(self.min_abs_sin_phi)
    }
}

/// The actuation Jacobian `S` (eq. 6), `m x D`, stored as rows in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuationJacobian<const D: usize = 2> {
    pub(super) n: usize,
    pub(super) rows: [SMatrix<f64, 1, D>; MAX_BRANCHES],
}

impl<const D: usize> ActuationJacobian<D> {
    /// All rows zero, for `n` branches (at most [`MAX_BRANCHES`], as every validated robot
    /// has; more are cut).
    pub fn zeros(n: usize) -> Self {
        Self {
            n: n.min(MAX_BRANCHES),
            rows: [SMatrix::zeros(); MAX_BRANCHES],
        }
    }
    /// From rows (tests, estimates).
    pub fn from_rows(rows: &[SMatrix<f64, 1, D>]) -> Result<Self, ModelError> {
        if rows.len() > MAX_BRANCHES {
            return Err(ModelError::BadRobotParameter {
                field: "branches",
                reason: format!("at most {MAX_BRANCHES} rows, got {}", rows.len()),
            });
        }
        let mut s = Self::zeros(rows.len());
        s.rows[..rows.len()].copy_from_slice(rows);
        Ok(s)
    }
    /// Number of rows m.
    pub fn m(&self) -> usize {
        self.n
    }
    /// Row i.
    pub fn row(&self, i: usize) -> SMatrix<f64, 1, D> {
        self.rows[i]
    }
    /// Sets row i (ignored when `i` is not below [`ActuationJacobian::m`]).
    pub fn set_row(&mut self, i: usize, row: SMatrix<f64, 1, D>) {
        if i < self.n {
            self.rows[i] = row;
        }
    }
    /// The rows in use.
    pub fn rows(&self) -> &[SMatrix<f64, 1, D>] {
        &self.rows[..self.n]
    }
    /// `S` as an `m x D` matrix (allocates; for reports and tests).
    pub fn to_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, D, |i, j| self.rows[i][j])
    }
    /// `S^T S`.
    pub fn sts(&self) -> SMatrix<f64, D, D> {
        sts_of(&self.rows[..self.n])
    }
    /// `S^T K S` for an `m x m` gain `K` (the damping terms of eq. 21).
    pub fn st_k_s(&self, k: &DMatrix<f64>) -> SMatrix<f64, D, D> {
        let mut out = SMatrix::zeros();
        for i in 0..self.n {
            for j in 0..self.n {
                out += k[(i, j)] * self.rows[i].transpose() * self.rows[j];
            }
        }
        out
    }
    /// `S^T tau_a`.
    pub fn st_mul(&self, tau: &[f64]) -> SVector<f64, D> {
        self.rows[..self.n]
            .iter()
            .zip(tau)
            .map(|(r, t)| *t * r.transpose())
            .sum()
    }
    /// `S v` into `out` (the active joint rates for `v = X'`, eq. 4).
    pub fn mul(&self, v: &SVector<f64, D>, out: &mut [f64]) {
        mul_of(&self.rows[..self.n], v, out);
    }
    /// `(S^T)^+ u = S (S^T S)^-1 u` (eq. 13) into `out`; fails when S has rank < D.
    pub fn pinv_t_mul(&self, u: &SVector<f64, D>, out: &mut [f64]) -> Result<(), ModelError> {
        let inv = small_inverse(&self.sts()).ok_or_else(|| ModelError::SingularS {
            cond: self.cond(),
            limit: f64::INFINITY,
        })?;
        self.mul(&(inv * u), out);
        Ok(())
    }
    /// The internal-force part of `tau` into `out`: its component in the null space of `S^T`,
    /// `tau - (S^T)^+ S^T tau`, which strains the closed loops without moving the end effector
    /// (only redundantly actuated robots, m > D, have one). Fails when S has rank < D.
    pub fn internal_part(&self, tau: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.pinv_t_mul(&self.st_mul(tau), out)?;
        for (o, t) in out.iter_mut().zip(tau) {
            *o = t - *o;
        }
        Ok(())
    }
    /// A unit internal force (a torque in the null space of `S^T`, which moves nothing) into
    /// `out`, when the robot is redundantly actuated (m > D) and S has full rank. With
    /// `reference` (m values) its part in the null space, normalised: continuous along a motion
    /// and of the reference's sign. Without, the all-ones torque projected there, or where
    /// that vanishes (a symmetric pose) the largest column of the projector
    /// `I - S (S^T S)^-1 S^T`, its largest entry positive. Whether there is one.
    pub fn internal_direction(&self, reference: Option<&[f64]>, out: &mut [f64]) -> bool {
        let m = self.n;
        if m <= D || out.len() < m || reference.is_some_and(|r| r.len() < m) {
            return false;
        }
        let ones = [1.0; MAX_BRANCHES];
        let start = reference.unwrap_or(&ones[..m]);
        if self.internal_part(&start[..m], &mut out[..m]).is_err() {
            return false;
        }
        let found = normalise(&mut out[..m])
            || (reference.is_none()
                && self.largest_projector_column(&mut out[..m])
                && normalise(&mut out[..m]));
        found && self.project_again(&mut out[..m])
    }
    /// Projects a unit vector of the null space onto it once more and normalises it: a
    /// projection that cancelled most of its input (near a symmetric pose) leaves rounding of
    /// the input's size, which the second one removes (iterative refinement).
    fn project_again(&self, n: &mut [f64]) -> bool {
        let mut once = [0.0; MAX_BRANCHES];
        once[..n.len()].copy_from_slice(n);
        self.internal_part(&once[..n.len()], n).is_ok() && normalise(n)
    }
    /// The largest column of the null-space projector, its largest entry positive.
    fn largest_projector_column(&self, out: &mut [f64]) -> bool {
        let m = out.len();
        let mut best = (0.0, [0.0; MAX_BRANCHES]);
        for j in 0..m {
            let mut e = [0.0; MAX_BRANCHES];
            e[j] = 1.0;
            let mut col = [0.0; MAX_BRANCHES];
            if self.internal_part(&e[..m], &mut col[..m]).is_err() {
                return false;
            }
            let norm = col[..m].iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > best.0 {
                best = (norm, col);
            }
        }
        let largest = best.1[..m]
            .iter()
            .copied()
            .max_by(|a, b| a.abs().total_cmp(&b.abs()))
            .unwrap_or(0.0);
        for (o, v) in out.iter_mut().zip(&best.1[..m]) {
            *o = v * largest.signum();
        }
        best.0 > 0.0
    }
    /// Condition number (ratio of largest to smallest singular value); infinite if rank < D.
    pub fn cond(&self) -> f64 {
        let (lo, hi) = sym_eigen_range(&self.sts());
        if lo <= 0.0 {
            f64::INFINITY
        } else {
            (hi / lo).sqrt()
        }
    }
    /// The condition number of `S diag(1 / scale)`: `S` in the task metric, whose
    /// coordinates are commensurable (`scale` = [1, 1] for a point robot, [1, 1, L] for a
    /// platform; see [`super::Mechanism::task_scale`]).
    pub fn cond_scaled(&self, scale: &SVector<f64, D>) -> f64 {
        let mut scaled = *self;
        for r in scaled.rows[..self.n].iter_mut() {
            for j in 0..D {
                r[j] /= scale[j];
            }
        }
        scaled.cond()
    }
    /// Spectral norm of `self - other` (`k_Delta` of eq. 17).
    pub fn diff_norm2(&self, other: &Self) -> f64 {
        let mut m = SMatrix::<f64, D, D>::zeros();
        for i in 0..self.n {
            let d = self.rows[i] - other.rows[i];
            m += d.transpose() * d;
        }
        sym_eigen_range(&m).1.max(0.0).sqrt()
    }
}

/// `v / |v|` in place; false (and `v` unchanged) when `|v|` is below 1e-9.
fn normalise(v: &mut [f64]) -> bool {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let ok = norm > 1e-9;
    if ok {
        v.iter_mut().for_each(|x| *x /= norm);
    }
    ok
}

/// `S^T S` of rows `S_i`, for any scalar.
pub(crate) fn sts_of<T: Real, const D: usize>(rows: &[SMatrix<T, 1, D>]) -> SMatrix<T, D, D> {
    rows.iter().map(|r| mul(&r.transpose(), r)).sum()
}

/// cond(S) of rows `S_i` in lanes, for `D` of 2 or 3 ([`ActuationJacobian::cond`], operation
/// for operation: the extreme eigenvalues of `S^T S`, infinite where the smaller is not
/// positive).
pub(crate) fn cond_of<T: Real, const D: usize>(rows: &[SMatrix<T, 1, D>]) -> T {
    let (lo, hi) = super::dim::sym_eigen_range_lanes(&sts_of(rows));
    T::of(f64::INFINITY).select(lo.simd_le(T::zero()), (hi / lo).simd_sqrt())
}

/// `S v` of rows `S_i` into `out`, for any scalar.
pub(crate) fn mul_of<T: Real, const D: usize>(
    rows: &[SMatrix<T, 1, D>],
    v: &SVector<T, D>,
    out: &mut [T],
) {
    for (o, r) in out.iter_mut().zip(rows) {
        *o = r.dot(&v.transpose());
    }
}

/// `(S^T)^+ u = S (S^T S)^-1 u` (eq. 18's first term) in lanes, for `D` of 2 or 3; a lane whose
/// `S^T S` is singular gets the scalar path's error ([`ActuationJacobian::pinv_t_mul`]).
pub(crate) fn pinv_t_mul_lanes<T: Real, const D: usize>(
    rows: &[SMatrix<T, 1, D>],
    u: &SVector<T, D>,
    out: &mut [T],
    faults: &mut LaneFaults<ModelError>,
) {
    let Some((inv, det)) = inverse_lanes(&sts_of(rows)) else {
        return;
    };
    for l in 0..LANES.min(T::LANES) {
        if det.lane(l) == 0.0 {
            let lane: Vec<_> = rows.iter().map(|r| r.map(|v| v.lane(l))).collect();
            let cond = ActuationJacobian::from_rows(&lane).map_or(f64::INFINITY, |s| s.cond());
            faults.set(
                l,
                ModelError::SingularS {
                    cond,
                    limit: f64::INFINITY,
                },
            );
        }
    }
    mul_of(rows, &(inv * u), out);
}
