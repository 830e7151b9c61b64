//! Gain matrices checked once, where they are built: sized to the robot, finite, symmetric and
//! positive definite (what Theorem 4 assumes of `Kp`, `Kd` and `Kv`).

use nalgebra::{DMatrix, SMatrix};
use thiserror::Error;

/// A gain that cannot be used, naming it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{name}: {problem}")]
#[non_exhaustive]
pub struct GainError {
    /// The gain's name as in the paper and in scene files (`kp`, `kd`, `kv`, `mu`, ...).
    pub name: &'static str,
    /// What is wrong with it.
    pub problem: GainProblem,
}

/// What is wrong with a gain.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum GainProblem {
    /// A matrix of the wrong size.
    #[error("must be {want} x {want}, got {rows} x {cols}")]
    Size {
        /// The size it must have.
        want: usize,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
    },
    /// A value that is not finite.
    #[error("must be finite, got {0}")]
    NonFinite(f64),
    /// A matrix that is not symmetric.
    #[error("must be symmetric")]
    NotSymmetric,
    /// A matrix that is not positive definite.
    #[error("must be positive definite")]
    NotPositiveDefinite,
    /// A scalar outside its range.
    #[error("must be finite and {bound}, got {value}")]
    OutOfRange {
        /// The value.
        value: f64,
        /// `> 0` or `>= 0`.
        bound: &'static str,
    },
}

fn bad(name: &'static str, problem: GainProblem) -> GainError {
    GainError { name, problem }
}

/// Checks that `k` is `dim x dim`, finite, symmetric and positive definite.
pub(crate) fn spd_matrix(
    name: &'static str,
    k: &DMatrix<f64>,
    dim: usize,
) -> Result<(), GainError> {
    if k.shape() != (dim, dim) {
        let (rows, cols) = k.shape();
        return Err(bad(
            name,
            GainProblem::Size {
                want: dim,
                rows,
                cols,
            },
        ));
    }
    if let Some(v) = k.iter().find(|v| !v.is_finite()) {
        return Err(bad(name, GainProblem::NonFinite(*v)));
    }
    let scale = k.amax().max(f64::MIN_POSITIVE);
    if (k - k.transpose()).amax() > 1e-12 * scale {
        return Err(bad(name, GainProblem::NotSymmetric));
    }
    if k.clone().cholesky().is_none() {
        return Err(bad(name, GainProblem::NotPositiveDefinite));
    }
    Ok(())
}

/// As [`spd_matrix`] for a `D x D` task-space gain.
pub(crate) fn spd_task_matrix<const D: usize>(
    name: &'static str,
    k: &SMatrix<f64, D, D>,
) -> Result<(), GainError> {
    spd_matrix(name, &DMatrix::from_column_slice(D, D, k.as_slice()), D)
}

/// `v` if it is finite and positive (or `>= 0` with `allow_zero`), else what is wrong.
pub(crate) fn finite_positive(v: f64, allow_zero: bool) -> Result<f64, GainProblem> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
        Ok(v)
    } else {
        let bound = if allow_zero { ">= 0" } else { "> 0" };
        Err(GainProblem::OutOfRange { value: v, bound })
    }
}

/// A scalar gain: finite and positive (or `>= 0` with `allow_zero`).
pub(crate) fn scalar(name: &'static str, v: f64, allow_zero: bool) -> Result<f64, GainError> {
    finite_positive(v, allow_zero).map_err(|problem| bad(name, problem))
}
