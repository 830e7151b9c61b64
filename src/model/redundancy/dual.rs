//! The solver behind [`Resolution`] for any task dimension `D` (2 for a point robot's `F`, 3
//! for a platform's wrench): `S` read row by row ([`ForceRows`]: one per drive, `D` values), the
//! closed-form weighted least norm, and the exact bounded minimizer by Newton's method on the
//! `D` multipliers of the dual (concave, piecewise quadratic; Newton ends on the right piece,
//! where its step is exact).

use super::{Resolution, ResolutionError, setting};
use crate::robot::{
    ActuationJacobian, LANES, LaneFaults, MAX_BRANCHES, Real, inverse_lanes, small_determinant,
    small_inverse,
};
use nalgebra::{SMatrix, SVector};

impl Resolution {
    /// Rows for every drive and room in `tau` for every drive's torque.
    fn check_rows(&self, rows: usize, tau: &[f64]) -> Result<(), ResolutionError> {
        self.check_len("S rows", rows)?;
        if tau.len() < self.m {
            return Err(setting(
                "tau",
                format!("needs {} entries, got {}", self.m, tau.len()),
            ));
        }
        Ok(())
    }

    /// `tau = W^-1 S (S^T W^-1 S)^-1 F` from the rows of `S`.
    pub(super) fn min_norm_rows<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.check_rows(s.count(), tau)?;
        let lambda = self.least_norm_multipliers(s, f)?;
        let rows = (0..self.m).map(|i| (s.row(i), self.weights[i]));
        torques_of(rows, &lambda, tau);
        Ok(())
    }

    /// `(S^T W^-1 S)^-1 F`: the multipliers of the unbounded least-norm torque (and the start
    /// of the bounded search).
    fn least_norm_multipliers<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
    ) -> Result<SVector<f64, D>, ResolutionError> {
        let inverse = small_inverse(&self.gram(s, &[true; MAX_BRANCHES]));
        Ok(inverse.ok_or(ResolutionError::Singular)? * f)
    }

    /// `sum over the free drives of s_i s_i^T / w_i`: the dual's curvature.
    fn gram<const D: usize>(&self, s: &impl ForceRows<D>, free: &[bool]) -> SMatrix<f64, D, D> {
        let free = (0..self.m).filter(|i| free[*i]);
        weighted_gram(free.map(|i| (s.row(i), self.weights[i])))
    }

    /// `W`'s diagonal when this resolution is the closed-form least norm (no limits, no
    /// preload), the form [`least_norm_lanes`] computes; `None` otherwise.
    pub(crate) fn unbounded_weights(&self) -> Option<&[f64]> {
        let unbounded =
            self.preload.is_none() && self.limits[..self.m].iter().all(|l| l.is_infinite());
        unbounded.then_some(&self.weights[..self.m])
    }

    /// `S^T tau`.
    fn force_of<const D: usize>(&self, s: &impl ForceRows<D>, tau: &[f64]) -> SVector<f64, D> {
        (0..self.m).fold(SVector::zeros(), |f, i| f + s.row(i) * tau[i])
    }

    /// The bounded minimizer from the rows of `S` (see [`Resolution::solve`]).
    pub(super) fn solve_rows<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> Result<(), ResolutionError> {
        self.check_rows(s.count(), tau)?;
        if !f.iter().all(|v| v.is_finite()) {
            return Err(setting("force", "must be finite"));
        }
        // Without limits or a preload the optimum is the closed form.
        if self.preload.is_none() && self.limits[..self.m].iter().all(|l| l.is_infinite()) {
            return self.min_norm_rows(s, f, tau);
        }
        self.check_bounds()?;
        self.check_reachable(s, f)?;
        let mut lambda = self.least_norm_multipliers(s, f)?;
        // `|S^T S|`, the scale of the residual's round-off.
        let sts = (0..self.m)
            .fold(SMatrix::<f64, D, D>::zeros(), |g, i| {
                let r = s.row(i);
                g + r * r.transpose()
            })
            .norm();
        for _ in 0..(8 * MAX_BRANCHES + 16) {
            let free = self.torques_at(s, &lambda, tau);
            let r = f - self.force_of(s, tau);
            let tol = 1e-12 * (1.0 + f.norm()) * (1.0 + sts);
            if r.norm() <= tol {
                return Ok(());
            }
            lambda = self.newton_step(s, f, &lambda, &r, &free, tau);
        }
        // The bounds contain a torque for F (checked above), so Newton has reached its piece;
        // what is left is round-off of the last step.
        self.torques_at(s, &lambda, tau);
        Ok(())
    }

    /// Every drive's bounds are an interval (a preload below its limit).
    fn check_bounds(&self) -> Result<(), ResolutionError> {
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
        Ok(())
    }

    /// `tau(lambda)`: each drive at `s_i . lambda / w_i`, clamped to its bounds; which are free.
    fn torques_at<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        lambda: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> [bool; MAX_BRANCHES] {
        let mut free = [false; MAX_BRANCHES];
        for i in 0..self.m {
            let (lo, hi) = self.bounds(i);
            let t = s.row(i).dot(lambda) / self.weights[i];
            tau[i] = t.clamp(lo, hi);
            free[i] = t > lo && t < hi;
        }
        free
    }

    /// The dual `g(lambda) = lambda . F + sum_i (w_i/2 tau_i^2 - tau_i s_i . lambda)` at the
    /// box-clamped minimizer `tau(lambda)`: concave, piecewise quadratic, its gradient
    /// `F - S^T tau(lambda)`.
    fn dual<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
        lambda: &SVector<f64, D>,
        tau: &mut [f64],
    ) -> f64 {
        self.torques_at(s, lambda, tau);
        let mut g = lambda.dot(f);
        for (i, t) in tau.iter().enumerate().take(self.m) {
            g += 0.5 * self.weights[i] * t * t - t * s.row(i).dot(lambda);
        }
        g
    }

    /// One damped Newton step on the dual from `lambda` with residual `r`: the free drives'
    /// curvature (regularized when fewer than `D` of them span the task space), halved until
    /// the dual rises.
    fn newton_step<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
        lambda: &SVector<f64, D>,
        r: &SVector<f64, D>,
        free: &[bool],
        tau: &mut [f64],
    ) -> SVector<f64, D> {
        let g = self.gram(s, free);
        let scale = self
            .gram(s, &[true; MAX_BRANCHES])
            .norm()
            .max(f64::MIN_POSITIVE);
        let well_posed = small_determinant(&g).abs() > 1e-12 * scale.powi(D as i32);
        let step = match small_inverse(&g).filter(|_| well_posed) {
            Some(inv) => inv * r,
            None => small_inverse(&(g + SMatrix::<f64, D, D>::identity() * 1e-6 * scale))
                .map_or(*r / scale, |i| i * r),
        };
        let g0 = self.dual(s, f, lambda, tau);
        let mut alpha = 1.0;
        for _ in 0..60 {
            let next = lambda + step * alpha;
            if self.dual(s, f, &next, tau) >= g0 - 1e-15 * g0.abs() {
                return next;
            }
            alpha *= 0.5;
        }
        lambda + step * alpha
    }

    /// `F` within the zonotope `{S^T tau : tau within the bounds}`, checked along the normals
    /// of its facets (perpendicular to one drive's row for `D = 2`, to two drives' rows for
    /// `D = 3`): the support function along a direction `d` is
    /// `sum_i max(d . s_i lo_i, d . s_i hi_i)`.
    fn check_reachable<const D: usize>(
        &self,
        s: &impl ForceRows<D>,
        f: &SVector<f64, D>,
    ) -> Result<(), ResolutionError> {
        let mut result = Ok(());
        for_each_facet_normal(s, self.m, |n| {
            let len = n.norm();
            if len == 0.0 || result.is_err() {
                return;
            }
            for d in [n / len, -n / len] {
                let reachable: f64 = (0..self.m)
                    .map(|j| {
                        let (lo, hi) = self.bounds(j);
                        let k = s.row(j).dot(&d);
                        (k * lo).max(k * hi)
                    })
                    .sum();
                let asked = d.dot(f);
                let tol = 1e-12 * (1.0 + asked.abs() + reachable.abs());
                if asked > reachable + tol {
                    result = Err(ResolutionError::Infeasible {
                        force: f.iter().copied().collect(),
                        direction: d.iter().copied().collect(),
                        asked,
                        reachable,
                    });
                    return;
                }
            }
        });
        result
    }
}

/// `sum_i s_i s_i^T / w_i` over the rows `s_i` with their weights `w_i`; for any scalar.
fn weighted_gram<T: Real, const D: usize>(
    rows: impl Iterator<Item = (SVector<T, D>, T)>,
) -> SMatrix<T, D, D> {
    let mut g = SMatrix::<T, D, D>::zeros();
    for (r, w) in rows {
        g += r * r.transpose() / w;
    }
    g
}

/// `tau_i = s_i . lambda / w_i` into `tau` for the rows `s_i` with their weights `w_i`: the
/// torques of the multipliers `lambda`; for any scalar.
fn torques_of<T: Real, const D: usize>(
    rows: impl Iterator<Item = (SVector<T, D>, T)>,
    lambda: &SVector<T, D>,
    tau: &mut [T],
) {
    for (t, (r, w)) in tau.iter_mut().zip(rows) {
        *t = r.dot(lambda) / w;
    }
}

/// The unbounded weighted least norm `tau = W^-1 S (S^T W^-1 S)^-1 F` ([`Resolution::solve`]
/// of a resolution without limits or preload) for up to four robots in SIMD lanes, from the
/// rows of `S` and `W`'s diagonal in lanes, into `tau`: each lane computes what its scalar
/// solve computes, and a lane the scalar solve refuses (a non-finite force, a singular `S`)
/// gets its error in `faults`. `D` of 2 or 3.
pub(crate) fn least_norm_lanes<T: Real, const D: usize>(
    rows: &[SVector<T, D>],
    weights: &[T],
    f: &SVector<T, D>,
    tau: &mut [T],
    faults: &mut LaneFaults<ResolutionError>,
) {
    for l in 0..LANES.min(T::LANES) {
        if !f.iter().all(|v| v.lane(l).is_finite()) {
            faults.set(l, setting("force", "must be finite"));
        }
    }
    let weighted = || rows.iter().copied().zip(weights.iter().copied());
    let Some((inverse, det)) = inverse_lanes(&weighted_gram(weighted())) else {
        return;
    };
    for l in 0..LANES.min(T::LANES) {
        if det.lane(l) == 0.0 {
            faults.set(l, ResolutionError::Singular);
        }
    }
    torques_of(weighted(), &(inverse * f), tau);
}

/// The rows of `S`, one per drive, each `D` values (`s_i`, the drive's share of the force).
pub(super) trait ForceRows<const D: usize> {
    /// Number of rows.
    fn count(&self) -> usize;
    /// Row `i`.
    fn row(&self, i: usize) -> SVector<f64, D>;
}

impl<const D: usize> ForceRows<D> for ActuationJacobian<D> {
    fn count(&self) -> usize {
        self.m()
    }
    fn row(&self, i: usize) -> SVector<f64, D> {
        ActuationJacobian::row(self, i).transpose()
    }
}

/// Calls `visit` with the normal of every facet the first `m` rows span: the perpendicular of
/// each row in the plane, the cross product of each pair in space.
fn for_each_facet_normal<const D: usize>(
    s: &impl ForceRows<D>,
    m: usize,
    mut visit: impl FnMut(SVector<f64, D>),
) {
    match D {
        2 => {
            for i in 0..m {
                let r = s.row(i);
                visit(SVector::from_fn(|k, _| if k == 0 { -r[1] } else { r[0] }));
            }
        }
        3 => {
            for i in 0..m {
                let a = s.row(i);
                for j in i + 1..m {
                    let b = s.row(j);
                    visit(SVector::from_fn(|k, _| {
                        let (p, q) = ((k + 1) % 3, (k + 2) % 3);
                        a[p] * b[q] - a[q] * b[p]
                    }));
                }
            }
        }
        _ => {}
    }
}
