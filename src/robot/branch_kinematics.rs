//! One branch as a serial RR arm: its inverse kinematics (algebraic, with the sines and cosines
//! of its angles), the branch Jacobian `J_i` and its inverse `W_i` (eqs. 4-5), and `W_i'` in
//! closed form.
//!
//! Each branch's tip is `P_i = A_i + a_i u(theta_i) + b_i u(theta_i + phi_i)`, and the loop
//! constraint is `P_i = X` for every branch. With `J_i = dP_i / d(theta_i, phi_i)`, eq. (4) reads
//! `[theta_i', phi_i'] = J_i^-1 X'`.

use super::{Branch, ModelError};
use nalgebra::{Matrix2, SMatrix, Vector2};

/// Sines and cosines of one branch's angles: `theta_i`, `theta_i + phi_i` and `phi_i`. The
/// inverse kinematics produces them algebraically (no trigonometric call), and every Jacobian
/// and dynamics term is written in them, so a forward-dynamics evaluation needs two `atan2`
/// per branch and nothing else transcendental.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BranchTrig {
    /// `sin theta`.
    pub s1: f64,
    /// `cos theta`.
    pub c1: f64,
    /// `sin(theta + phi)`.
    pub s12: f64,
    /// `cos(theta + phi)`.
    pub c12: f64,
    /// `sin phi`.
    pub sp: f64,
    /// `cos phi`.
    pub cp: f64,
}

impl BranchTrig {
    /// `(theta, phi)`, principal values.
    pub fn angles(&self) -> (f64, f64) {
        (self.s1.atan2(self.c1), self.sp.atan2(self.cp))
    }

    /// `(theta, phi)` continued from a nearby configuration whose angles are `reference`
    /// and whose sines and cosines are `at`: those angles plus the rotations from there. A
    /// rotation under ~7 degrees (an RK4 stage from the start of its step) needs no `atan2`;
    /// the result equals `angles()` continued by whole turns to ~1 ulp.
    pub fn angles_near(&self, at: &BranchTrig, reference: (f64, f64)) -> (f64, f64) {
        let d_theta = small_atan2(
            self.s1 * at.c1 - self.c1 * at.s1,
            self.c1 * at.c1 + self.s1 * at.s1,
        );
        let d_phi = small_atan2(
            self.sp * at.cp - self.cp * at.sp,
            self.cp * at.cp + self.sp * at.sp,
        );
        (reference.0 + d_theta, reference.1 + d_phi)
    }

    /// From the angles (two `sin_cos` calls; `phi`'s by the difference formulas).
    pub fn of(theta: f64, phi: f64) -> Self {
        let (s1, c1) = theta.sin_cos();
        let (s12, c12) = (theta + phi).sin_cos();
        Self {
            s1,
            c1,
            s12,
            c12,
            sp: s12 * c1 - c12 * s1,
            cp: c12 * c1 + s12 * s1,
        }
    }
}

/// `atan2(y, x)` for an angle of at most `atan(1/8)` by the odd Taylor series of `atan(y/x)`
/// to `z^17` (truncation below 3e-18 relative), `atan2` itself otherwise.
fn small_atan2(y: f64, x: f64) -> f64 {
    const SERIES: [f64; 9] = [
        1.0,
        -1.0 / 3.0,
        1.0 / 5.0,
        -1.0 / 7.0,
        1.0 / 9.0,
        -1.0 / 11.0,
        1.0 / 13.0,
        -1.0 / 15.0,
        1.0 / 17.0,
    ];
    if !(x > 0.0 && y.abs() <= 0.125 * x) {
        return y.atan2(x);
    }
    let z = y / x;
    let z2 = z * z;
    z * SERIES.iter().rev().fold(0.0, |acc, c| acc * z2 + c)
}

/// The state of one branch along the task motion `(X, X')`, for a task of dimension `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchMotion<const D: usize = 2> {
    /// `theta_i'`.
    pub theta_dot: f64,
    /// `phi_i'`.
    pub phi_dot: f64,
    /// `W_i`, this branch's two rows of `W` (eq. 5): `J_i^-1` for a point robot,
    /// `J_i^-1 G_i` with the tip's Jacobian `G_i` for a platform.
    pub w: SMatrix<f64, 2, D>,
    /// `W_i'` in closed form: `-W_i J_i' W_i` for a point robot, `J_i^-1 (G_i' - J_i' W_i)`
    /// in general.
    pub w_dot: SMatrix<f64, 2, D>,
    /// Sines and cosines of the angles (the cache the model's terms are written in).
    pub trig: BranchTrig,
}

impl<const D: usize> Default for BranchMotion<D> {
    fn default() -> Self {
        Self {
            theta_dot: 0.0,
            phi_dot: 0.0,
            w: SMatrix::zeros(),
            w_dot: SMatrix::zeros(),
            trig: BranchTrig::default(),
        }
    }
}

impl<const D: usize> BranchMotion<D> {
    /// `theta_i` (principal value).
    pub fn theta(&self) -> f64 {
        self.trig.angles().0
    }
    /// `phi_i`.
    pub fn phi(&self) -> f64 {
        self.trig.angles().1
    }
}

/// Branches whose `|sin phi|` is below this are treated as singular.
pub const BRANCH_SINGULAR_EPS: f64 = 1e-9;

impl Branch {
    /// Elbow point `A_i + a_i u(theta)`.
    pub fn elbow_point(&self, theta: f64) -> Vector2<f64> {
        self.base_point() + self.a * Vector2::new(theta.cos(), theta.sin())
    }

    /// Tip point `P_i(theta, phi)`.
    pub fn tip(&self, theta: f64, phi: f64) -> Vector2<f64> {
        let t = theta + phi;
        self.elbow_point(theta) + self.b * Vector2::new(t.cos(), t.sin())
    }

    /// `J_i = dP_i / d(theta_i, phi_i)`.
    pub fn jacobian(&self, theta: f64, phi: f64) -> Matrix2<f64> {
        self.jacobian_trig(&BranchTrig::of(theta, phi))
    }

    /// `J_i` from the angles' sines and cosines.
    pub fn jacobian_trig(&self, t: &BranchTrig) -> Matrix2<f64> {
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        Matrix2::new(
            -self.a * s1 - self.b * s12,
            -self.b * s12,
            self.a * c1 + self.b * c12,
            self.b * c12,
        )
    }

    /// `W_i = J_i^-1` in closed form (`det J_i = a b sin phi`), or the singularity.
    pub fn inverse_jacobian(
        &self,
        theta: f64,
        phi: f64,
        index: usize,
    ) -> Result<Matrix2<f64>, ModelError> {
        self.inverse_jacobian_trig(&BranchTrig::of(theta, phi), index)
    }

    /// `W_i = J_i^-1` from the angles' sines and cosines.
    pub fn inverse_jacobian_trig(
        &self,
        t: &BranchTrig,
        index: usize,
    ) -> Result<Matrix2<f64>, ModelError> {
        let sp = t.sp;
        if sp.is_nan() || sp.abs() <= BRANCH_SINGULAR_EPS {
            return Err(ModelError::BranchSingular {
                branch: index + 1,
                sin_phi: sp.abs(),
            });
        }
        let j = self.jacobian_trig(t);
        let det = self.a * self.b * sp;
        Ok(Matrix2::new(j[(1, 1)], -j[(0, 1)], -j[(1, 0)], j[(0, 0)]) / det)
    }

    /// `J_i'` moving at `(theta', phi')`: `dJ/dtheta theta' + dJ/dphi phi'`.
    pub fn jacobian_rate_trig(&self, t: &BranchTrig, td: f64, pd: f64) -> Matrix2<f64> {
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        let (a, b) = (self.a, self.b);
        let w12 = td + pd;
        Matrix2::new(
            -a * c1 * td - b * c12 * w12,
            -b * c12 * w12,
            -a * s1 * td - b * s12 * w12,
            -b * s12 * w12,
        )
    }

    /// Inverse kinematics in the branch's working mode: `X -> (theta_i, phi_i)`, principal values.
    pub fn ik(&self, x: &Vector2<f64>, index: usize) -> Result<(f64, f64), ModelError> {
        self.ik_trig(x, index).map(|t| t.angles())
    }

    /// As [`Branch::ik`], with the angles' sines and cosines found algebraically: `cos phi` by
    /// the law of cosines, `u(theta)` by solving `X - A = (a I + b R(phi)) u(theta)` (a scaled
    /// rotation, inverted in closed form), `u(theta + phi) = R(phi) u(theta)`.
    /// The angles themselves are [`BranchTrig::angles`] (two `atan2`), left to the callers that
    /// need them.
    pub fn ik_trig(&self, x: &Vector2<f64>, index: usize) -> Result<BranchTrig, ModelError> {
        if !(x[0].is_finite() && x[1].is_finite()) {
            return Err(ModelError::NonFinite {
                what: "end-effector position",
            });
        }
        let d = x - self.base_point();
        let r2 = d.norm_squared();
        let c = (r2 - self.a * self.a - self.b * self.b) / (2.0 * self.a * self.b);
        let unreachable = |reason| ModelError::Unreachable {
            branch: index + 1,
            x: x[0],
            y: x[1],
            reason,
        };
        if !c.is_finite() {
            // Only an invalid description gets here (`Robot::validate` rejects it first).
            return Err(ModelError::NonFinite {
                what: "inverse kinematics (link lengths or base point not finite and positive)",
            });
        }
        if c > 1.0 {
            return Err(unreachable("farther than a + b from the base"));
        }
        if c < -1.0 {
            return Err(unreachable("nearer than |a - b| to the base"));
        }
        if r2 <= f64::EPSILON * (self.a * self.a + self.b * self.b) {
            return Err(unreachable("on the base point, where theta is undefined"));
        }
        let (a, b) = (self.a, self.b);
        let cp = c;
        let sp = self.elbow.sign() * (1.0 - c * c).max(0.0).sqrt();
        // (a I + b R(phi))^-1 = (a I + b R(phi))^T / r^2, since (a + b cp)^2 + (b sp)^2 = r^2.
        let (p, q) = (a + b * cp, b * sp);
        let (c1, s1) = ((p * d[0] + q * d[1]) / r2, (-q * d[0] + p * d[1]) / r2);
        let (c12, s12) = (cp * c1 - sp * s1, sp * c1 + cp * s1);
        Ok(BranchTrig {
            s1,
            c1,
            s12,
            c12,
            sp,
            cp,
        })
    }

    /// Joint angles, rates, `W_i` and `W_i'` of this branch along `(X, X')`.
    pub fn motion(
        &self,
        x: &Vector2<f64>,
        xdot: &Vector2<f64>,
        index: usize,
    ) -> Result<BranchMotion, ModelError> {
        self.motion_trig(&self.ik_trig(x, index)?, xdot, index)
    }

    /// As [`Branch::motion`] with the sines and cosines at `X` given.
    pub fn motion_trig(
        &self,
        trig: &BranchTrig,
        xdot: &Vector2<f64>,
        index: usize,
    ) -> Result<BranchMotion, ModelError> {
        let w = self.inverse_jacobian_trig(trig, index)?;
        let rates = w * xdot;
        let (td, pd) = (rates[0], rates[1]);
        let j_dot = self.jacobian_rate_trig(trig, td, pd);
        let w_dot = -w * j_dot * w;
        Ok(BranchMotion {
            theta_dot: td,
            phi_dot: pd,
            w,
            w_dot,
            trig: *trig,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::{Configuration, Mechanism, Robot};

    /// A deterministic uniform generator (xorshift64*), enough for test points.
    struct Uniform(u64);
    impl Uniform {
        fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            let mut x = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            self.0 = x;
            let bits = x.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11;
            lo + (hi - lo) * bits as f64 / (1u64 << 53) as f64
        }
    }

    /// `count` points within 4 cm of a preset's home where every branch reaches and S is well
    /// conditioned.
    fn states_near_home(robot: &Robot, home: Vector2<f64>, count: usize) -> Vec<Vector2<f64>> {
        let mut rng = Uniform(7);
        let mut out = Vec::new();
        while out.len() < count {
            let x = home + Vector2::new(rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04));
            let Ok(q) = robot.ik(&x) else { continue };
            let s = robot.singularity_at(&q, &x);
            if s.cond_s <= 20.0 && s.min_abs_sin_phi >= 0.2 {
                out.push(x);
            }
        }
        out
    }

    #[test]
    fn the_inverse_kinematics_sines_and_cosines_are_those_of_its_angles_and_close_the_loop()
    -> Result<(), ModelError> {
        for name in crate::robot::PRESET_NAMES {
            let (Some(robot), Some(home)) = (Robot::preset(name), Robot::preset_home(name)) else {
                return Err(ModelError::BadRobotParameter {
                    field: "preset",
                    reason: format!("`{name}` is listed but has no robot or home"),
                });
            };
            for x in states_near_home(&robot, home, 50) {
                for (i, br) in robot.branches().iter().enumerate() {
                    let t = br.ik_trig(&x, i)?;
                    let (theta, phi) = t.angles();
                    let exact = BranchTrig::of(theta, phi);
                    for (got, want) in [
                        (t.s1, theta.sin()),
                        (t.c1, theta.cos()),
                        (t.s12, (theta + phi).sin()),
                        (t.c12, (theta + phi).cos()),
                        (t.sp, phi.sin()),
                        (t.cp, phi.cos()),
                        (exact.sp, phi.sin()),
                        (exact.cp, phi.cos()),
                    ] {
                        assert!(
                            (got - want).abs() < 1e-12,
                            "{name} branch {i}: {got} vs {want}"
                        );
                    }
                    assert!((br.tip(theta, phi) - x).norm() < 1e-12);
                    assert!(phi * br.elbow.sign() > 0.0, "{name}: working mode kept");
                }
            }
        }
        Ok(())
    }

    /// Largest `|angles_near - (atan2 continued by whole turns)|` over `samples` rotations of up to
    /// `max_step` rad from references up to two turns away from the principal values.
    fn angles_near_error(max_step: f64, samples: usize) -> Result<f64, ModelError> {
        let pi = std::f64::consts::PI;
        let mut rng = Uniform(11);
        let mut worst: f64 = 0.0;
        for _ in 0..samples {
            let (t0, p0) = (rng.uniform(-pi, pi), rng.uniform(-pi, pi));
            let turns = 2.0 * pi * (rng.uniform(-2.0, 3.0).floor());
            let reference = (t0 + turns, p0 - turns);
            let (dt, dp) = (
                rng.uniform(-max_step, max_step),
                rng.uniform(-max_step, max_step),
            );
            let now = BranchTrig::of(t0 + dt, p0 + dp);
            let (theta, phi) = now.angles_near(&BranchTrig::of(t0, p0), reference);
            let (mut q, mut r) = (Configuration::zeros(1)?, Configuration::zeros(1)?);
            let (a, b) = now.angles();
            q.set(0, a, b);
            r.set(0, reference.0, reference.1);
            q.unwrap_near(&r);
            worst = worst.max((theta - q.theta(0)).abs().max((phi - q.phi(0)).abs()));
        }
        Ok(worst)
    }

    #[test]
    fn angles_near_equal_the_continued_atan2_to_round_off() -> Result<(), ModelError> {
        // Up to 0.1 rad the series is taken; up to 1 rad mostly atan2 itself.
        let small = angles_near_error(0.1, 50_000)?;
        let large = angles_near_error(1.0, 50_000)?;
        println!("angles_near: max difference {small:.2e} rad (steps <= 0.1), {large:.2e} (<= 1)");
        // Measured 3.6e-15 for both: one ulp of angles two turns out (16..32 rad).
        assert!(small > 1.2e-15 && small < 1e-14, "{small}");
        assert!(large > 1.2e-15 && large < 1e-14, "{large}");
        Ok(())
    }
}
