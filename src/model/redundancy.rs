//! Redundancy resolution: which actuator torques `tau` (m of them) produce a task-space force
//! `F` through `S^T tau = F` (eq. 7 with the passive joints free), when a redundantly actuated
//! robot (m > 2) has a whole affine family of them.
//!
//! - [`Resolution::min_norm`]: the weighted minimum-norm solution in closed form,
//!   `tau = W^-1 S (S^T W^-1 S)^-1 F` (the `(S^T)^+ F` of eq. 13 for `W = I`);
//! - [`Resolution::solve`] with torque limits and a one-sided preload (every drive kept loaded to
//!   its side by at least `p` N m, as in antagonistic preloading against backlash): the exact
//!   minimizer of `1/2 tau^T W tau` over `S^T tau = F` and the bounds, by Newton's method on the
//!   two task-space multipliers of its dual (the dual is concave and piecewise quadratic in 2
//!   unknowns; Newton ends on the right piece, where its step is exact). A force the bounds
//!   cannot produce is reported with the direction and the margin by which it is out of reach,
//!   never clipped silently.

use crate::robot::{ActuationJacobian, MAX_BRANCHES};
use nalgebra::{Matrix2, Vector2};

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
        "the force ({:.4}, {:.4}) is out of reach of the torque bounds: along ({:.3}, {:.3}) it \
         asks {asked:.4} where at most {reachable:.4} can be produced",
        force[0], force[1], direction[0], direction[1]
    )]
    Infeasible {
        /// The force asked.
        force: [f64; 2],
        /// The unit direction along which it is out of reach.
        direction: [f64; 2],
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

    /// The sides of the null space of `S^T` a preload loads: the signs of `N 1`, the all-ones
    /// torque projected onto it (for three branches the one internal force, up to its sign).
    pub fn null_space_sides(s: &ActuationJacobian) -> Result<Vec<f64>, ResolutionError> {
        let m = s.m();
        let ones = [1.0; MAX_BRANCHES];
        let mut n = [0.0; MAX_BRANCHES];
        s.internal_part(&ones[..m], &mut n[..m])
            .map_err(|_| ResolutionError::Singular)?;
        Ok(n[..m]
            .iter()
            .map(|v| if *v < 0.0 { -1.0 } else { 1.0 })
            .collect())
    }

    /// `S` with a row per drive and room in `tau` for every drive's torque.
    fn check_sizes(&self, s: &ActuationJacobian, tau: &[f64]) -> Result<(), ResolutionError> {
        self.check_len("S rows", s.m())?;
        if tau.len() < self.m {
            return Err(setting(
                "tau",
                format!("needs {} entries, got {}", self.m, tau.len()),
            ));
        }
        Ok(())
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
    pub fn min_norm(
        &self,
        s: &ActuationJacobian,
        f: &Vector2<f64>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.check_sizes(s, tau)?;
        let lambda = self
            .gram(s, &[true; MAX_BRANCHES])?
            .try_inverse()
            .ok_or(ResolutionError::Singular)?
            * f;
        for (i, t) in tau.iter_mut().enumerate().take(self.m) {
            *t = s.row(i).dot(&lambda.transpose()) / self.weights[i];
        }
        Ok(())
    }

    /// `sum over the free drives of s_i s_i^T / w_i`: the dual's curvature.
    fn gram(&self, s: &ActuationJacobian, free: &[bool]) -> Result<Matrix2<f64>, ResolutionError> {
        let mut g = Matrix2::zeros();
        for i in (0..self.m).filter(|i| free[*i]) {
            let r = s.row(i).transpose();
            g += r * r.transpose() / self.weights[i];
        }
        Ok(g)
    }

    /// The torque of least weighted norm that produces `F` within the bounds, into `tau`;
    /// the error when no torque within them does.
    pub fn solve(
        &self,
        s: &ActuationJacobian,
        f: &Vector2<f64>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.check_sizes(s, tau)?;
        if !f.iter().all(|v| v.is_finite()) {
            return Err(setting("force", "must be finite"));
        }
        // Without limits or a preload the optimum is the closed form.
        if self.preload.is_none() && self.limits[..self.m].iter().all(|l| l.is_infinite()) {
            return self.min_norm(s, f, tau);
        }
        for i in 0..self.m {
            let (lo, hi) = self.bounds(i);
            if lo > hi {
                let p = self.preload.map_or(0.0, |(_, p)| p);
                return Err(setting(
                    "preload",
                    format!(
                        "drive {}: a preload of {p} N m is above its limit of {} N m",
                        i + 1,
                        self.limits[i]
                    ),
                ));
            }
        }
        self.check_reachable(s, f)?;
        let mut lambda = self
            .gram(s, &[true; MAX_BRANCHES])?
            .try_inverse()
            .ok_or(ResolutionError::Singular)?
            * f;
        for _ in 0..(8 * MAX_BRANCHES + 16) {
            let free = self.torques_at(s, &lambda, tau);
            let r = f - s.st_mul(&tau[..self.m]);
            let tol = 1e-12 * (1.0 + f.norm()) * (1.0 + s.sts().norm());
            if r.norm() <= tol {
                return Ok(());
            }
            lambda = self.newton_step(s, f, &lambda, &r, &free, tau)?;
        }
        // The bounds contain a torque for F (checked above), so Newton has reached its piece;
        // what is left is round-off of the last step.
        self.torques_at(s, &lambda, tau);
        Ok(())
    }

    /// `tau(lambda)`: each drive at `s_i . lambda / w_i`, clamped to its bounds; which are free.
    fn torques_at(
        &self,
        s: &ActuationJacobian,
        lambda: &Vector2<f64>,
        tau: &mut [f64],
    ) -> [bool; MAX_BRANCHES] {
        let mut free = [false; MAX_BRANCHES];
        for i in 0..self.m {
            let (lo, hi) = self.bounds(i);
            let t = s.row(i).dot(&lambda.transpose()) / self.weights[i];
            tau[i] = t.clamp(lo, hi);
            free[i] = t > lo && t < hi;
        }
        free
    }

    /// The dual `g(lambda) = lambda . F + sum_i (w_i/2 tau_i^2 - tau_i s_i . lambda)` at the
    /// box-clamped minimizer `tau(lambda)`: concave, piecewise quadratic, its gradient
    /// `F - S^T tau(lambda)`.
    fn dual(
        &self,
        s: &ActuationJacobian,
        f: &Vector2<f64>,
        lambda: &Vector2<f64>,
        tau: &mut [f64],
    ) -> f64 {
        self.torques_at(s, lambda, tau);
        let mut g = lambda.dot(f);
        for (i, t) in tau.iter().enumerate().take(self.m) {
            g += 0.5 * self.weights[i] * t * t - t * s.row(i).dot(&lambda.transpose());
        }
        g
    }

    /// One damped Newton step on the dual from `lambda` with residual `r`: the free drives'
    /// curvature (regularized when fewer than two of them span the plane), halved until the
    /// dual rises.
    fn newton_step(
        &self,
        s: &ActuationJacobian,
        f: &Vector2<f64>,
        lambda: &Vector2<f64>,
        r: &Vector2<f64>,
        free: &[bool],
        tau: &mut [f64],
    ) -> Result<Vector2<f64>, ResolutionError> {
        let g = self.gram(s, free)?;
        let scale = self
            .gram(s, &[true; MAX_BRANCHES])?
            .norm()
            .max(f64::MIN_POSITIVE);
        let step = match g
            .try_inverse()
            .filter(|_| g.determinant().abs() > 1e-12 * scale * scale)
        {
            Some(inv) => inv * r,
            None => (g + Matrix2::identity() * 1e-6 * scale)
                .try_inverse()
                .map_or(*r / scale, |i| i * r),
        };
        let g0 = self.dual(s, f, lambda, tau);
        let mut alpha = 1.0;
        for _ in 0..60 {
            let next = lambda + alpha * step;
            if self.dual(s, f, &next, tau) >= g0 - 1e-15 * g0.abs() {
                return Ok(next);
            }
            alpha *= 0.5;
        }
        Ok(lambda + alpha * step)
    }

    /// `F` within the zonotope `{S^T tau : tau within the bounds}`, checked along the normals
    /// of its edges (each perpendicular to one drive's row of `S`): the support function along
    /// a direction `d` is `sum_i max(d . s_i lo_i, d . s_i hi_i)`.
    fn check_reachable(
        &self,
        s: &ActuationJacobian,
        f: &Vector2<f64>,
    ) -> Result<(), ResolutionError> {
        for i in 0..self.m {
            let r = s.row(i);
            let n = Vector2::new(-r[1], r[0]);
            let len = n.norm();
            if len == 0.0 {
                continue;
            }
            for d in [n / len, -n / len] {
                let reachable: f64 = (0..self.m)
                    .map(|j| {
                        let (lo, hi) = self.bounds(j);
                        let k = s.row(j).dot(&d.transpose());
                        (k * lo).max(k * hi)
                    })
                    .sum();
                let asked = d.dot(f);
                let tol = 1e-12 * (1.0 + asked.abs() + reachable.abs());
                if asked > reachable + tol {
                    return Err(ResolutionError::Infeasible {
                        force: [f[0], f[1]],
                        direction: [d[0], d[1]],
                        asked,
                        reachable,
                    });
                }
            }
        }
        Ok(())
    }
}
