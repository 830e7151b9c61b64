//! The actuation Jacobian `S` of eq. (6) (the first rows of the branches' `W_i`), the products
//! the controllers need (eqs. 7, 13, 14), and the distance to a singularity.

use super::{MAX_BRANCHES, ModelError, sym2_eigenvalues};
use nalgebra::{Matrix2, RowVector2, Vector2};

/// How far a configuration is from a singularity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SingularityMeasure {
    /// Condition number of S (ratio of its singular values).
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

/// The actuation Jacobian `S` (eq. 6), `m x 2`, stored as rows in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuationJacobian {
    pub(super) n: usize,
    pub(super) rows: [RowVector2<f64>; MAX_BRANCHES],
}

impl ActuationJacobian {
    /// All rows zero, for `n` branches (`n <= MAX_BRANCHES`, as every validated robot has).
    pub(crate) fn zeros(n: usize) -> Self {
        Self {
            n: n.min(MAX_BRANCHES),
            rows: [RowVector2::zeros(); MAX_BRANCHES],
        }
    }
    /// From rows (tests, estimates).
    pub fn from_rows(rows: &[RowVector2<f64>]) -> Result<Self, ModelError> {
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
    pub fn row(&self, i: usize) -> RowVector2<f64> {
        self.rows[i]
    }
    /// `S^T S`.
    pub fn sts(&self) -> Matrix2<f64> {
        self.rows[..self.n].iter().map(|r| r.transpose() * r).sum()
    }
    /// `S^T K S` for an `m x m` gain `K` (the damping terms of eq. 21).
    pub fn st_k_s(&self, k: &nalgebra::DMatrix<f64>) -> Matrix2<f64> {
        let mut out = Matrix2::zeros();
        for i in 0..self.n {
            for j in 0..self.n {
                out += k[(i, j)] * self.rows[i].transpose() * self.rows[j];
            }
        }
        out
    }
    /// `S^T tau_a`.
    pub fn st_mul(&self, tau: &[f64]) -> Vector2<f64> {
        self.rows[..self.n]
            .iter()
            .zip(tau)
            .map(|(r, t)| *t * r.transpose())
            .sum()
    }
    /// `S v` into `out` (the active joint rates for `v = X'`, eq. 4).
    pub fn mul(&self, v: &Vector2<f64>, out: &mut [f64]) {
        for (o, r) in out.iter_mut().zip(&self.rows[..self.n]) {
            *o = r.dot(&v.transpose());
        }
    }
    /// `(S^T)^+ u = S (S^T S)^-1 u` (eq. 13) into `out`; fails when S has rank < 2.
    pub fn pinv_t_mul(&self, u: &Vector2<f64>, out: &mut [f64]) -> Result<(), ModelError> {
        let inv = self
            .sts()
            .try_inverse()
            .ok_or_else(|| ModelError::SingularS {
                cond: self.cond(),
                limit: f64::INFINITY,
            })?;
        self.mul(&(inv * u), out);
        Ok(())
    }
    /// The internal-force part of `tau` into `out`: its component in the null space of `S^T`,
    /// `tau - (S^T)^+ S^T tau`, which strains the closed loops without moving the end effector
    /// (only redundantly actuated robots, N > 2, have one). Fails when S has rank < 2.
    pub fn internal_part(&self, tau: &[f64], out: &mut [f64]) -> Result<(), ModelError> {
        self.pinv_t_mul(&self.st_mul(tau), out)?;
        for (o, t) in out.iter_mut().zip(tau) {
            *o = t - *o;
        }
        Ok(())
    }
    /// Condition number (ratio of largest to smallest singular value); infinite if rank < 2.
    pub fn cond(&self) -> f64 {
        let (lo, hi) = sym2_eigenvalues(&self.sts());
        if lo <= 0.0 {
            f64::INFINITY
        } else {
            (hi / lo).sqrt()
        }
    }
    /// Spectral norm of `self - other` (`k_Delta` of eq. 17).
    pub fn diff_norm2(&self, other: &Self) -> f64 {
        let mut m = Matrix2::zeros();
        for i in 0..self.n {
            let d = self.rows[i] - other.rows[i];
            m += d.transpose() * d;
        }
        sym2_eigenvalues(&m).1.max(0.0).sqrt()
    }
}
