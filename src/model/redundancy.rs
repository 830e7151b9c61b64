//! Redundancy resolution: which actuator torques `tau` (m of them) produce a task-space force
//! `F` through `S^T tau = F` (eq. 7 with the passive joints free), when a redundantly actuated
//! robot (m > 2) has a whole affine family of them.
//!
//! - [`Resolution::min_norm`]: the weighted minimum-norm solution in closed form,
//!   `tau = W^-1 S (S^T W^-1 S)^-1 F` (the `(S^T)^+ F` of eq. 13 for `W = I`);
//! - [`Resolution::solve`] with torque limits and a one-sided preload (every drive kept loaded to
//!   its side by at least `p` N m, as in antagonistic preloading against backlash): the exact
//!   minimizer of `1/2 tau^T W tau` over `S^T tau = F` and the bounds, by Newton's method on the
//!   task-space multipliers of its dual (the dual is concave and piecewise quadratic in 2
//!   unknowns; Newton ends on the right piece, where its step is exact). A force the bounds
//!   cannot produce is reported with the direction and the margin by which it is out of reach,
//!   never clipped silently.
//!
//! Written once for any task dimension `D` (a point robot's force, a platform's wrench with
//! `D` = 3 multipliers); the settings (weights, limits, preload) do not depend on it.

mod dual;

pub(crate) use dual::least_norm_lanes;

use crate::robot::{ActuationJacobian, MAX_BRANCHES};
use nalgebra::SVector;

/// Why no torque produces the force.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ResolutionError {
    /// `S` has rank < 2 (a singular pose): some forces are produced by no torque at all.
    #[error("S is singular: no torque produces a force along every direction")]
    Singular,
    /// The force is outside what the bounds allow: along the unit direction `direction` it
    /// asks `asked` N (or N m) where at most `reachable` can be produced.
    #[error(
        "the force {} is out of reach of the torque bounds: along {} it asks {asked:.4} where at \
         most {reachable:.4} can be produced",
        listed(force, 4),
        listed(direction, 3)
    )]
    Infeasible {
        /// The force asked (2 values for a point robot, 3 for a platform's wrench).
        force: Vec<f64>,
        /// The unit direction along which it is out of reach.
        direction: Vec<f64>,
        /// `direction . F`.
        asked: f64,
        /// The largest `direction . S^T tau` the bounds allow.
        reachable: f64,
    },
    /// A setting that cannot be used (weights, bounds, preload, sizes).
    #[error("{field}: {reason}")]
    Setting {
        /// The setting.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

/// `(a, b, ...)` with `digits` decimals.
fn listed(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    format!("({})", parts.join(", "))
}

fn setting(field: &'static str, reason: impl Into<String>) -> ResolutionError {
    ResolutionError::Setting {
        field,
        reason: reason.into(),
    }
}

/// How torques are chosen for a force: weights, limits, preload. Checked when built.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolution {
    m: usize,
    /// `W`'s diagonal (positive).
    weights: [f64; MAX_BRANCHES],
    /// The limits `|tau_i| <= limit_i` (infinite: none).
    limits: [f64; MAX_BRANCHES],
    /// The one-sided preload: side `+1` or `-1` per drive and the least magnitude, N m.
    preload: Option<([f64; MAX_BRANCHES], f64)>,
}

impl Resolution {
    /// Unweighted, unlimited, no preload, for `m` actuators (2..=[`MAX_BRANCHES`]).
    pub fn new(m: usize) -> Result<Self, ResolutionError> {
        if !(2..=MAX_BRANCHES).contains(&m) {
            return Err(setting(
                "actuators",
                format!("needs 2..={MAX_BRANCHES}, got {m}"),
            ));
        }
        Ok(Self {
            m,
            weights: [1.0; MAX_BRANCHES],
            limits: [f64::INFINITY; MAX_BRANCHES],
            preload: None,
        })
    }

    /// With the weights `W` (finite, positive, one per actuator): a larger weight spares that
    /// drive.
    pub fn with_weights(mut self, weights: &[f64]) -> Result<Self, ResolutionError> {
        self.check_len("weights", weights.len())?;
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(setting(
                "weights",
                format!("must be finite and > 0, got {w}"),
            ));
        }
        self.weights[..self.m].copy_from_slice(weights);
        Ok(self)
    }

    /// Number of actuators `m`.
    pub fn actuators(&self) -> usize {
        self.m
    }

    /// With torque limits `|tau_i| <= limits_i`, N m (positive; infinity for none).
    pub fn with_limits(mut self, limits: &[f64]) -> Result<Self, ResolutionError> {
        self.check_len("limits", limits.len())?;
        if let Some(l) = limits.iter().find(|l| l.is_nan() || **l <= 0.0) {
            return Err(setting("limits", format!("must be > 0 N m, got {l}")));
        }
        self.limits[..self.m].copy_from_slice(limits);
        Ok(self)
    }

    /// With every drive `i` kept on side `sides_i` (+1 or -1) by at least `magnitude` N m
    /// (finite, >= 0), whatever the force.
    pub fn with_preload(mut self, sides: &[f64], magnitude: f64) -> Result<Self, ResolutionError> {
        self.check_len("preload sides", sides.len())?;
        if sides.iter().any(|s| *s != 1.0 && *s != -1.0) {
            return Err(setting("preload sides", "each must be +1 or -1"));
        }
        if !(magnitude.is_finite() && magnitude >= 0.0) {
            return Err(setting(
                "preload",
                format!("must be finite and >= 0 N m, got {magnitude}"),
            ));
        }
        let mut s = [1.0; MAX_BRANCHES];
        s[..self.m].copy_from_slice(sides);
        self.preload = Some((s, magnitude));
        Ok(self)
    }

    /// The sides of the internal force a preload loads: the signs of the unit internal force
    /// ([`ActuationJacobian::internal_direction`]: the all-ones torque projected onto the null
    /// space of `S^T`, or at a symmetric pose the projector's largest column).
    pub fn null_space_sides<const D: usize>(
        s: &ActuationJacobian<D>,
    ) -> Result<Vec<f64>, ResolutionError> {
        let m = s.m();
        let mut n = [0.0; MAX_BRANCHES];
        if !s.internal_direction(None, &mut n[..m]) {
            return Err(ResolutionError::Singular);
        }
        Ok(n[..m]
            .iter()
            .map(|v| if *v < 0.0 { -1.0 } else { 1.0 })
            .collect())
    }

    fn check_len(&self, field: &'static str, n: usize) -> Result<(), ResolutionError> {
        if n != self.m {
            return Err(setting(field, format!("needs {} entries, got {n}", self.m)));
        }
        Ok(())
    }

    /// The bounds of drive `i`: its limits, narrowed to its side by the preload.
    fn bounds(&self, i: usize) -> (f64, f64) {
        let (lo, hi) = (-self.limits[i], self.limits[i]);
        match self.preload {
            Some((sides, p)) if sides[i] > 0.0 => (lo.max(p), hi),
            Some((_, p)) => (lo, hi.min(-p)),
            None => (lo, hi),
        }
    }

    /// `tau = W^-1 S (S^T W^-1 S)^-1 F` into `tau`: every torque that produces `F`, the one of
    /// least weighted norm (limits and preload ignored).
    pub fn min_norm<const D: usize>(
        &self,
        s: &ActuationJacobian<D>,
        f: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.min_norm_rows(s, f, tau)
    }

    /// The torque of least weighted norm that produces `F` within the bounds, into `tau`;
    /// the error when no torque within them does.
    pub fn solve<const D: usize>(
        &self,
        s: &ActuationJacobian<D>,
        f: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.solve_rows(s, f, tau)
    }
}
