//! One branch as a serial RR arm: its inverse kinematics (algebraic, with the sines and cosines
//! of its angles), the branch Jacobian `J_i` and its inverse `W_i` (eqs. 4-5), and `W_i'` in
//! closed form.
//!
//! Each branch's tip is `P_i = A_i + a_i u(theta_i) + b_i u(theta_i + phi_i)`, and the loop
//! constraint is `P_i = X` for every branch. With `J_i = dP_i / d(theta_i, phi_i)`, eq. (4) reads
//! `[theta_i', phi_i'] = J_i^-1 X'`.

use super::{Branch, ModelError, Real, atan2_of, mul};
use nalgebra::{Matrix2, SMatrix, Vector2};
use simba::simd::SimdBool;

/// Sines and cosines of one branch's angles: `theta_i`, `theta_i + phi_i` and `phi_i`. The
/// inverse kinematics produces them algebraically (no trigonometric call), and every Jacobian
/// and dynamics term is written in them, so a forward-dynamics evaluation needs two `atan2`
/// per branch and nothing else transcendental.
///
/// `T` is the scalar: `f64`, or the same branch of four samples in SIMD lanes ([`Real`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchTrig<T = f64> {
    /// `sin theta`.
    pub s1: T,
    /// `cos theta`.
    pub c1: T,
    /// `sin(theta + phi)`.
    pub s12: T,
    /// `cos(theta + phi)`.
    pub c12: T,
    /// `sin phi`.
    pub sp: T,
    /// `cos phi`.
    pub cp: T,
}

impl<T: Real> BranchTrig<T> {
    /// `(theta, phi)`, principal values, in `(-pi, pi]` ([`atan2_of`]: lanes have the scalar's
    /// bits).
    pub fn principal_angles(&self) -> (T, T) {
        (atan2_of(self.s1, self.c1), atan2_of(self.sp, self.cp))
    }

    /// `(theta, phi)` continued from a nearby configuration whose angles are `reference`
    /// and whose sines and cosines are `at`: those angles plus the rotations from there. A
    /// rotation under ~7 degrees (an RK4 stage from the start of its step) needs no `atan2`;
    /// the result equals `angles()` continued by whole turns to ~1 ulp. For any scalar.
    pub fn angles_near(&self, at: &BranchTrig<T>, reference: (T, T)) -> (T, T) {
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
}

impl<T: Real> Default for BranchTrig<T> {
    fn default() -> Self {
        let z = T::zero();
        Self {
            s1: z,
            c1: z,
            s12: z,
            c12: z,
            sp: z,
            cp: z,
        }
    }
}

impl BranchTrig {
    /// `(theta, phi)`, principal values ([`BranchTrig::principal_angles`]).
    pub fn angles(&self) -> (f64, f64) {
        self.principal_angles()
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
/// to `z^17` (truncation below 3e-18 relative), [`atan2_of`] otherwise.
fn small_atan2<T: Real>(y: T, x: T) -> T {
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
    // Lanes by lane: the series where the rotation is small, `atan2` elsewhere.
    let small = x.simd_gt(T::zero()) & y.simd_abs().simd_le(T::of(0.125) * x);
    if small.none() {
        return atan2_of(y, x);
    }
    let z = y / x;
    let z2 = z * z;
    let series = z * SERIES
        .iter()
        .rev()
        .fold(T::zero(), |acc, c| acc * z2 + T::of(*c));
    if small.all() {
        return series;
    }
    series.select(small, atan2_of(y, x))
}

/// The state of one branch along the task motion `(X, X')`, for a task of dimension `D`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchMotion<const D: usize = 2, T = f64> {
    /// `theta_i'`.
    pub theta_dot: T,
    /// `phi_i'`.
    pub phi_dot: T,
    /// `W_i`, this branch's two rows of `W` (eq. 5): `J_i^-1` for a point robot,
    /// `J_i^-1 G_i` with the tip's Jacobian `G_i` for a platform.
    pub w: SMatrix<T, 2, D>,
    /// `W_i'` in closed form: `-W_i J_i' W_i` for a point robot, `J_i^-1 (G_i' - J_i' W_i)`
    /// in general.
    pub w_dot: SMatrix<T, 2, D>,
    /// Sines and cosines of the angles (the cache the model's terms are written in).
    pub trig: BranchTrig<T>,
}

impl<const D: usize, T: Real> Default for BranchMotion<D, T> {
    fn default() -> Self {
        Self {
            theta_dot: T::zero(),
            phi_dot: T::zero(),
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
        jacobian(self, t)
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
        check_regular(t.sp, index)?;
        Ok(inverse_jacobian(self, t))
    }

    /// `J_i'` moving at `(theta', phi')`: `dJ/dtheta theta' + dJ/dphi phi'`.
    pub fn jacobian_rate_trig(&self, t: &BranchTrig, td: f64, pd: f64) -> Matrix2<f64> {
        jacobian_rate(self, t, td, pd)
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
        let reach = reach(self, x);
        check_reach(self, x, &reach, index)?;
        Ok(trig_at(self, &reach))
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
        check_regular(trig.sp, index)?;
        Ok(motion(self, trig, xdot))
    }
}

/// A branch's constants as the kernels read them: one [`Branch`] (`T = f64`), or the same
/// branch of up to four robots in SIMD lanes ([`BranchLanes`]).
pub trait BranchParams<T: Real> {
    /// Base point `A_i`, m.
    fn base_at(&self) -> Vector2<T>;
    /// Link lengths `(a_i, b_i)`, m.
    fn lengths(&self) -> (T, T);
    /// Centre-of-mass distances `(a_ci, b_ci)`, m.
    fn com(&self) -> (T, T);
    /// Link masses `(m_1i, m_2i)`, kg.
    fn masses(&self) -> (T, T);
    /// Link inertias about their centres `(I_1i, I_2i)`, kg m^2.
    fn inertias(&self) -> (T, T);
    /// `+1` or `-1`: the sign of `sin phi` in the working mode.
    fn elbow_sign(&self) -> T;
}

impl BranchParams<f64> for Branch {
    fn base_at(&self) -> Vector2<f64> {
        self.base_point()
    }
    fn lengths(&self) -> (f64, f64) {
        (self.a, self.b)
    }
    fn com(&self) -> (f64, f64) {
        (self.a_c, self.b_c)
    }
    fn masses(&self) -> (f64, f64) {
        (self.m1, self.m2)
    }
    fn inertias(&self) -> (f64, f64) {
        (self.i1, self.i2)
    }
    fn elbow_sign(&self) -> f64 {
        self.elbow.sign()
    }
}

/// The same branch of several robots, one per lane of `T` (see [`Real`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchLanes<T> {
    base: Vector2<T>,
    lengths: (T, T),
    com: (T, T),
    masses: (T, T),
    inertias: (T, T),
    elbow_sign: T,
}

impl<T: Real> BranchLanes<T> {
    /// Lane `l` holds `branch(l)`: valid branches, as every robot's are.
    pub fn pack<'a>(branch: impl Fn(usize) -> &'a Branch) -> Self {
        let lanes = |f: fn(&Branch) -> f64| T::from_lanes(|l| f(branch(l)));
        Self {
            base: Vector2::new(lanes(|b| b.base[0]), lanes(|b| b.base[1])),
            lengths: (lanes(|b| b.a), lanes(|b| b.b)),
            com: (lanes(|b| b.a_c), lanes(|b| b.b_c)),
            masses: (lanes(|b| b.m1), lanes(|b| b.m2)),
            inertias: (lanes(|b| b.i1), lanes(|b| b.i2)),
            elbow_sign: lanes(|b| b.elbow.sign()),
        }
    }
}

impl<T: Real> BranchParams<T> for BranchLanes<T> {
    fn base_at(&self) -> Vector2<T> {
        self.base
    }
    fn lengths(&self) -> (T, T) {
        self.lengths
    }
    fn com(&self) -> (T, T) {
        self.com
    }
    fn masses(&self) -> (T, T) {
        self.masses
    }
    fn inertias(&self) -> (T, T) {
        self.inertias
    }
    fn elbow_sign(&self) -> T {
        self.elbow_sign
    }
}

/// `J_i` (eq. 4) from the angles' sines and cosines.
pub(crate) fn jacobian<T: Real>(br: &impl BranchParams<T>, t: &BranchTrig<T>) -> Matrix2<T> {
    let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
    let (a, b) = br.lengths();
    Matrix2::new(-a * s1 - b * s12, -b * s12, a * c1 + b * c12, b * c12)
}

/// `W_i = J_i^-1` in closed form (`det J_i = a b sin phi`), unchecked: see [`check_regular`].
pub(crate) fn inverse_jacobian<T: Real>(
    br: &impl BranchParams<T>,
    t: &BranchTrig<T>,
) -> Matrix2<T> {
    let j = jacobian(br, t);
    let (a, b) = br.lengths();
    let det = a * b * t.sp;
    Matrix2::new(j[(1, 1)], -j[(0, 1)], -j[(1, 0)], j[(0, 0)]) / det
}

/// Refuses a branch at (or within [`BRANCH_SINGULAR_EPS`] of) its singularity, `index` 0-based.
pub(crate) fn check_regular(sp: f64, index: usize) -> Result<(), ModelError> {
    if sp.is_nan() || sp.abs() <= BRANCH_SINGULAR_EPS {
        return Err(ModelError::BranchSingular {
            branch: index + 1,
            sin_phi: sp.abs(),
        });
    }
    Ok(())
}

/// `J_i'` moving at `(theta', phi')`: `dJ/dtheta theta' + dJ/dphi phi'`.
pub(crate) fn jacobian_rate<T: Real>(
    br: &impl BranchParams<T>,
    t: &BranchTrig<T>,
    td: T,
    pd: T,
) -> Matrix2<T> {
    let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
    let (a, b) = br.lengths();
    let w12 = td + pd;
    Matrix2::new(
        -a * c1 * td - b * c12 * w12,
        -b * c12 * w12,
        -a * s1 * td - b * s12 * w12,
        -b * s12 * w12,
    )
}

/// The law of cosines at a tip position: `X - A_i`, `r^2 = |X - A_i|^2` and `cos phi_i`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Reach<T> {
    d: Vector2<T>,
    r2: T,
    cos_phi: T,
}

impl<T: Real> Reach<T> {
    /// `cos phi` by the law of cosines.
    pub(crate) fn cos_phi(&self) -> T {
        self.cos_phi
    }
    /// `|X - A_i|^2`, m^2.
    pub(crate) fn r2(&self) -> T {
        self.r2
    }
    /// Lane `l`'s values.
    pub(crate) fn lane(&self, l: usize) -> Reach<f64> {
        Reach {
            d: Vector2::new(self.d[0].lane(l), self.d[1].lane(l)),
            r2: self.r2.lane(l),
            cos_phi: self.cos_phi.lane(l),
        }
    }
}

/// [`Reach`] of the tip position `x`, unchecked: see [`check_reach`].
pub(crate) fn reach<T: Real>(br: &impl BranchParams<T>, x: &Vector2<T>) -> Reach<T> {
    let (a, b) = br.lengths();
    let d = x - br.base_at();
    let r2 = d.norm_squared();
    let cos_phi = (r2 - a * a - b * b) / (T::of(2.0) * a * b);
    Reach { d, r2, cos_phi }
}

/// Refuses a tip position `x` the branch cannot reach (or a non-finite one); `index` 0-based.
pub(crate) fn check_reach(
    br: &Branch,
    x: &Vector2<f64>,
    reach: &Reach<f64>,
    index: usize,
) -> Result<(), ModelError> {
    if !(x[0].is_finite() && x[1].is_finite()) {
        return Err(ModelError::NonFinite {
            what: "end-effector position",
        });
    }
    let c = reach.cos_phi;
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
    if reach.r2 <= f64::EPSILON * (br.a * br.a + br.b * br.b) {
        return Err(unreachable("on the base point, where theta is undefined"));
    }
    Ok(())
}

/// The angles' sines and cosines of a checked [`Reach`] (see [`Branch::ik_trig`]).
pub(crate) fn trig_at<T: Real>(br: &impl BranchParams<T>, reach: &Reach<T>) -> BranchTrig<T> {
    let (a, b) = br.lengths();
    let Reach { d, r2, cos_phi: cp } = *reach;
    let sp = br.elbow_sign() * (T::one() - cp * cp).simd_max(T::zero()).simd_sqrt();
    // (a I + b R(phi))^-1 = (a I + b R(phi))^T / r^2, since (a + b cp)^2 + (b sp)^2 = r^2.
    let (p, q) = (a + b * cp, b * sp);
    let (c1, s1) = ((p * d[0] + q * d[1]) / r2, (-q * d[0] + p * d[1]) / r2);
    let (c12, s12) = (cp * c1 - sp * s1, sp * c1 + cp * s1);
    BranchTrig {
        s1,
        c1,
        s12,
        c12,
        sp,
        cp,
    }
}

/// Joint rates (eq. 4), `W_i` and `W_i'` of a regular branch moving at `X'` (unchecked: see
/// [`check_regular`]).
pub(crate) fn motion<T: Real>(
    br: &impl BranchParams<T>,
    trig: &BranchTrig<T>,
    xdot: &Vector2<T>,
) -> BranchMotion<2, T> {
    let w = inverse_jacobian(br, trig);
    let rates = mul(&w, xdot);
    let (td, pd) = (rates[0], rates[1]);
    let j_dot = jacobian_rate(br, trig, td, pd);
    let w_dot = mul(&mul(&-w, &j_dot), &w);
    BranchMotion {
        theta_dot: td,
        phi_dot: pd,
        w,
        w_dot,
        trig: *trig,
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
