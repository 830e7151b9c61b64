//! Kinematics of the closed chain: inverse kinematics per branch, forward kinematics from the
//! active joints, and the Jacobians `W`, `S` of eqs. (4)-(6) with `W-dot` in closed form.
//!
//! Each branch's tip is `P_i = A_i + a_i u(theta_i) + b_i u(theta_i + phi_i)`, and the loop
//! constraint is `P_i = X` for every branch. With the branch Jacobian
//! `J_i = dP_i / d(theta_i, phi_i)`, eq. (4) reads `[theta_i', phi_i'] = J_i^-1 X'`, so the rows of
//! `W` are the rows of the `J_i^-1` and `S` collects their first rows.

use super::{Branch, MAX_BRANCHES, ModelError, Robot};
use nalgebra::{Matrix2, RowVector2, Vector2};
use std::f64::consts::PI;

/// Symmetric 2x2 eigenvalues `(min, max)`.
pub fn sym2_eigenvalues(m: &Matrix2<f64>) -> (f64, f64) {
    let tr = m[(0, 0)] + m[(1, 1)];
    let d = m[(0, 0)] - m[(1, 1)];
    let off = 0.5 * (m[(0, 1)] + m[(1, 0)]);
    let r = (0.25 * d * d + off * off).sqrt();
    (0.5 * tr - r, 0.5 * tr + r)
}

/// The angle equal to `a` modulo 2 pi in `[-pi, pi)`: principal values, and the shortest
/// difference between two angles.
pub fn wrap_to_pi(a: f64) -> f64 {
    if (-PI..PI).contains(&a) {
        return a;
    }
    (a + PI).rem_euclid(2.0 * PI) - PI
}

/// Joint angles of every branch, `q = [theta_1..theta_N, phi_1..phi_N]`, in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    n: usize,
    q: [f64; 2 * MAX_BRANCHES],
}

impl Configuration {
    /// All zeros for `n` branches.
    pub fn zeros(n: usize) -> Self {
        assert!(n <= MAX_BRANCHES, "at most {MAX_BRANCHES} branches");
        Self {
            n,
            q: [0.0; 2 * MAX_BRANCHES],
        }
    }
    /// From a slice `[theta..., phi...]` of length `2n`.
    pub fn from_slice(q: &[f64]) -> Self {
        let mut c = Self::zeros(q.len() / 2);
        c.q[..q.len()].copy_from_slice(q);
        c
    }
    /// Number of branches.
    pub fn n(&self) -> usize {
        self.n
    }
    /// `theta_i` (0-based branch).
    pub fn theta(&self, i: usize) -> f64 {
        self.q[i]
    }
    /// `phi_i` (0-based branch).
    pub fn phi(&self, i: usize) -> f64 {
        self.q[self.n + i]
    }
    /// Set `theta_i` and `phi_i`.
    pub fn set(&mut self, i: usize, theta: f64, phi: f64) {
        self.q[i] = theta;
        self.q[self.n + i] = phi;
    }
    /// The active joints `q_a = [theta_1..theta_N]`.
    pub fn active(&self) -> &[f64] {
        &self.q[..self.n]
    }
    /// The whole `q` as a slice of length `2N`.
    pub fn as_slice(&self) -> &[f64] {
        &self.q[..2 * self.n]
    }
    /// Mutable `q`.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.q[..2 * self.n]
    }
    /// Shift every angle by a multiple of 2 pi so that it is the nearest to `reference`:
    /// keeps `q` continuous along a run (the network of eq. 16 is fed `q`).
    pub fn unwrap_near(&mut self, reference: &Configuration) {
        for (v, r) in self.q[..2 * self.n]
            .iter_mut()
            .zip(&reference.q[..2 * self.n])
        {
            *v = *r + wrap_to_pi(*v - *r);
        }
    }
}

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

/// The state of one branch along the end-effector motion `(X, X')`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BranchMotion {
    /// `theta_i'`.
    pub theta_dot: f64,
    /// `phi_i'`.
    pub phi_dot: f64,
    /// `W_i = J_i^-1`, this branch's two rows of `W` (eq. 5).
    pub w: Matrix2<f64>,
    /// `W_i'` in closed form, `-W_i J_i' W_i`.
    pub w_dot: Matrix2<f64>,
    /// Sines and cosines of the angles.
    pub trig: BranchTrig,
}

impl BranchMotion {
    /// `theta_i` (principal value).
    pub fn theta(&self) -> f64 {
        self.trig.angles().0
    }
    /// `phi_i`.
    pub fn phi(&self) -> f64 {
        self.trig.angles().1
    }
}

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

    /// As [`Branch::motion`], at known joint angles.
    pub fn motion_at(
        &self,
        theta: f64,
        phi: f64,
        xdot: &Vector2<f64>,
        index: usize,
    ) -> Result<BranchMotion, ModelError> {
        self.motion_trig(&BranchTrig::of(theta, phi), xdot, index)
    }

    fn motion_trig(
        &self,
        trig: &BranchTrig,
        xdot: &Vector2<f64>,
        index: usize,
    ) -> Result<BranchMotion, ModelError> {
        let w = self.inverse_jacobian_trig(trig, index)?;
        let rates = w * xdot;
        let (td, pd) = (rates[0], rates[1]);
        let (s1, c1, s12, c12) = (trig.s1, trig.c1, trig.s12, trig.c12);
        let (a, b) = (self.a, self.b);
        // J' = dJ/dtheta theta' + dJ/dphi phi'.
        let w12 = td + pd;
        let j_dot = Matrix2::new(
            -a * c1 * td - b * c12 * w12,
            -b * c12 * w12,
            -a * s1 * td - b * s12 * w12,
            -b * s12 * w12,
        );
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

/// Assembly mode of the forward kinematics through branches 1 and 2: the side of the line from
/// elbow 1 to elbow 2 on which the end effector lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AssemblyMode {
    /// `(E2 - E1) x (X - E1) > 0`.
    Left,
    /// `(E2 - E1) x (X - E1) < 0`.
    Right,
}

/// The actuation Jacobian `S` (eq. 6), `m x 2`, stored as rows in a fixed-size buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuationJacobian {
    n: usize,
    rows: [RowVector2<f64>; MAX_BRANCHES],
}

impl ActuationJacobian {
    /// From rows (tests, estimates).
    pub fn from_rows(rows: &[RowVector2<f64>]) -> Self {
        let mut s = Self {
            n: rows.len(),
            rows: [RowVector2::zeros(); MAX_BRANCHES],
        };
        s.rows[..rows.len()].copy_from_slice(rows);
        s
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
        let inv = self.sts().try_inverse().ok_or(ModelError::SingularS {
            cond: self.cond(),
            limit: f64::INFINITY,
        })?;
        self.mul(&(inv * u), out);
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
    /// Frobenius norm.
    pub fn norm_f(&self) -> f64 {
        (0..self.n)
            .map(|i| self.rows[i].norm_squared())
            .sum::<f64>()
            .sqrt()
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

impl Robot {
    /// Inverse kinematics of every branch (principal values).
    pub fn ik(&self, x: &Vector2<f64>) -> Result<Configuration, ModelError> {
        let mut q = Configuration::zeros(self.n());
        for (i, br) in self.branches.iter().enumerate() {
            let (t, p) = br.ik(x, i)?;
            q.set(i, t, p);
        }
        Ok(q)
    }

    /// Motion of every branch along `(X, X')`, into `out[..N]`.
    pub fn motions(
        &self,
        x: &Vector2<f64>,
        xdot: &Vector2<f64>,
        out: &mut [BranchMotion],
    ) -> Result<(), ModelError> {
        for (i, br) in self.branches.iter().enumerate() {
            out[i] = br.motion(x, xdot, i)?;
        }
        Ok(())
    }

    /// `S` at joint angles `q` (only `theta_i`, `phi_i` and the link lengths enter).
    pub fn s_matrix(&self, q: &Configuration) -> Result<ActuationJacobian, ModelError> {
        let mut s = ActuationJacobian {
            n: self.n(),
            rows: [RowVector2::zeros(); MAX_BRANCHES],
        };
        for (i, br) in self.branches.iter().enumerate() {
            s.rows[i] = br
                .inverse_jacobian(q.theta(i), q.phi(i), i)?
                .row(0)
                .into_owned();
        }
        Ok(s)
    }

    /// `S`, failing when its condition number exceeds `max_cond`.
    pub fn s_matrix_checked(
        &self,
        q: &Configuration,
        max_cond: f64,
    ) -> Result<ActuationJacobian, ModelError> {
        let s = self.s_matrix(q)?;
        let cond = s.cond();
        if cond.is_nan() || cond > max_cond {
            return Err(ModelError::SingularS {
                cond,
                limit: max_cond,
            });
        }
        Ok(s)
    }

    /// The full `W` (eq. 5), `2N x 2`, rows ordered as `q`. Allocates; for reports and tests.
    pub fn w_matrix(&self, q: &Configuration) -> Result<nalgebra::DMatrix<f64>, ModelError> {
        let n = self.n();
        let mut w = nalgebra::DMatrix::zeros(2 * n, 2);
        for (i, br) in self.branches.iter().enumerate() {
            let wi = br.inverse_jacobian(q.theta(i), q.phi(i), i)?;
            w.row_mut(i).copy_from(&wi.row(0));
            w.row_mut(n + i).copy_from(&wi.row(1));
        }
        Ok(w)
    }

    /// Joint rates `q' = W X'` (eq. 4) at `q`.
    pub fn joint_rates(
        &self,
        q: &Configuration,
        xdot: &Vector2<f64>,
    ) -> Result<Configuration, ModelError> {
        let mut qd = Configuration::zeros(self.n());
        for (i, br) in self.branches.iter().enumerate() {
            let r = br.inverse_jacobian(q.theta(i), q.phi(i), i)? * xdot;
            qd.set(i, r[0], r[1]);
        }
        Ok(qd)
    }

    /// `W^T tau` for joint torques `tau = [tau_a; tau_p]` (eq. 7's left side): the generalized
    /// force on the end effector.
    pub fn generalized_force(
        &self,
        q: &Configuration,
        tau: &[f64],
    ) -> Result<Vector2<f64>, ModelError> {
        let n = self.n();
        let mut f = Vector2::zeros();
        for (i, br) in self.branches.iter().enumerate() {
            let wi = br.inverse_jacobian(q.theta(i), q.phi(i), i)?;
            f += wi.transpose() * Vector2::new(tau[i], tau[n + i]);
        }
        Ok(f)
    }

    /// Condition of S and branch singularity distance at `q`.
    pub fn singularity(&self, q: &Configuration) -> SingularityMeasure {
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        for (i, t) in trig.iter_mut().enumerate().take(self.n()) {
            *t = BranchTrig::of(q.theta(i), q.phi(i));
        }
        self.singularity_trig(&trig[..self.n()])
    }

    /// As [`Robot::singularity`], from every branch's sines and cosines.
    pub fn singularity_trig(&self, trig: &[BranchTrig]) -> SingularityMeasure {
        let min_abs_sin_phi = trig
            .iter()
            .map(|t| t.sp.abs())
            .fold(f64::INFINITY, f64::min);
        let mut s = ActuationJacobian {
            n: self.n(),
            rows: [RowVector2::zeros(); MAX_BRANCHES],
        };
        let mut singular = false;
        for (i, (br, t)) in self.branches.iter().zip(trig).enumerate() {
            match br.inverse_jacobian_trig(t, i) {
                Ok(w) => s.rows[i] = w.row(0).into_owned(),
                Err(_) => singular = true,
            }
        }
        let cond_s = if singular { f64::INFINITY } else { s.cond() };
        SingularityMeasure {
            cond_s,
            min_abs_sin_phi,
        }
    }

    /// The end effector from the active joints `theta`, closed form through branches 1 and 2
    /// (intersection of the circles of radius `b_1`, `b_2` about the elbows), in the given
    /// assembly mode; the other branches are checked to close within `tol` m.
    pub fn fk(
        &self,
        theta: &[f64],
        mode: AssemblyMode,
        tol: f64,
    ) -> Result<Vector2<f64>, ModelError> {
        let candidates = self.fk_candidates(theta)?;
        let e1 = self.branches[0].elbow_point(theta[0]);
        let e2 = self.branches[1].elbow_point(theta[1]);
        let side = |x: &Vector2<f64>| {
            let (u, v) = (e2 - e1, x - e1);
            u[0] * v[1] - u[1] * v[0]
        };
        let x = match mode {
            AssemblyMode::Left => candidates
                .into_iter()
                .max_by(|p, q| side(p).total_cmp(&side(q))),
            AssemblyMode::Right => candidates
                .into_iter()
                .min_by(|p, q| side(p).total_cmp(&side(q))),
        }
        .expect("two candidates");
        self.check_closure(theta, &x, tol)?;
        Ok(x)
    }

    /// Forward kinematics choosing the assembly nearest to `guess`.
    pub fn fk_near(
        &self,
        theta: &[f64],
        guess: &Vector2<f64>,
        tol: f64,
    ) -> Result<Vector2<f64>, ModelError> {
        let [p, q] = self.fk_candidates(theta)?;
        let x = if (p - guess).norm() <= (q - guess).norm() {
            p
        } else {
            q
        };
        self.check_closure(theta, &x, tol)?;
        Ok(x)
    }

    /// The assembly mode a point is in.
    pub fn assembly_mode(&self, theta: &[f64], x: &Vector2<f64>) -> AssemblyMode {
        let e1 = self.branches[0].elbow_point(theta[0]);
        let e2 = self.branches[1].elbow_point(theta[1]);
        let (u, v) = (e2 - e1, x - e1);
        if u[0] * v[1] - u[1] * v[0] >= 0.0 {
            AssemblyMode::Left
        } else {
            AssemblyMode::Right
        }
    }

    fn fk_candidates(&self, theta: &[f64]) -> Result<[Vector2<f64>; 2], ModelError> {
        if theta.len() != self.n() || !theta.iter().all(|t| t.is_finite()) {
            return Err(ModelError::NoAssembly {
                reason: format!("need {} finite active angles", self.n()),
            });
        }
        let (b1, b2) = (self.branches[0].b, self.branches[1].b);
        let e1 = self.branches[0].elbow_point(theta[0]);
        let e2 = self.branches[1].elbow_point(theta[1]);
        let d = e2 - e1;
        let l = d.norm();
        if l < 1e-12 || l > b1 + b2 || l < (b1 - b2).abs() {
            return Err(ModelError::NoAssembly {
                reason: format!(
                    "elbows 1 and 2 are {l:.6} m apart, links reach {:.6}..{:.6} m",
                    (b1 - b2).abs(),
                    b1 + b2
                ),
            });
        }
        let along = (l * l + b1 * b1 - b2 * b2) / (2.0 * l);
        let h = (b1 * b1 - along * along).max(0.0).sqrt();
        let u = d / l;
        let perp = Vector2::new(-u[1], u[0]);
        let mid = e1 + along * u;
        Ok([mid + h * perp, mid - h * perp])
    }

    fn check_closure(&self, theta: &[f64], x: &Vector2<f64>, tol: f64) -> Result<(), ModelError> {
        for (i, br) in self.branches.iter().enumerate().skip(2) {
            let gap = ((x - br.elbow_point(theta[i])).norm() - br.b).abs();
            if gap > tol {
                return Err(ModelError::NoAssembly {
                    reason: format!("branch {} misses the end effector by {gap:.3e} m", i + 1),
                });
            }
        }
        Ok(())
    }
}
