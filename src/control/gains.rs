//! Gain matrices checked once, where they are built: sized to the robot, finite, symmetric and
//! positive definite (what Theorem 4 assumes of `Kp`, `Kd` and `Kv`).

use nalgebra::{DMatrix, Matrix2};
use thiserror::Error;

/// A gain that cannot be used, naming it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{name}: {reason}")]
pub struct GainError {
    /// The gain's name as in the paper and in scene files (`kp`, `kd`, `kv`, `mu`, ...).
    pub name: &'static str,
    /// Why.
    pub reason: String,
}

fn bad(name: &'static str, reason: impl Into<String>) -> GainError {
    GainError {
        name,
        reason: reason.into(),
    }
}

/// Checks that `k` is `dim x dim`, finite, symmetric and positive definite.
pub fn spd_matrix(name: &'static str, k: &DMatrix<f64>, dim: usize) -> Result<(), GainError> {
    if k.shape() != (dim, dim) {
        return Err(bad(
            name,
            format!("must be {dim} x {dim}, got {} x {}", k.nrows(), k.ncols()),
        ));
    }
    if let Some(v) = k.iter().find(|v| !v.is_finite()) {
        return Err(bad(name, format!("must be finite, got {v}")));
    }
    let scale = k.amax().max(f64::MIN_POSITIVE);
    if (k - k.transpose()).amax() > 1e-12 * scale {
        return Err(bad(name, "must be symmetric"));
    }
    if k.clone().cholesky().is_none() {
        return Err(bad(name, "must be positive definite"));
    }
    Ok(())
}

/// As [`spd_matrix`] for the 2x2 task-space gain.
pub fn spd_matrix2(name: &'static str, k: &Matrix2<f64>) -> Result<(), GainError> {
    spd_matrix(name, &DMatrix::from_column_slice(2, 2, k.as_slice()), 2)
}

/// `v` if it is finite and positive (or `>= 0` with `allow_zero`), else why not.
pub fn finite_positive(v: f64, allow_zero: bool) -> Result<f64, String> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
        Ok(v)
    } else {
        let want = if allow_zero { ">= 0" } else { "> 0" };
        Err(format!("must be finite and {want}, got {v}"))
    }
}

/// A scalar gain: finite and positive (or `>= 0` with `allow_zero`).
pub fn scalar(name: &'static str, v: f64, allow_zero: bool) -> Result<f64, GainError> {
    finite_positive(v, allow_zero).map_err(|reason| bad(name, reason))
}
