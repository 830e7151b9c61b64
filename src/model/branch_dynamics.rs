//! Euler-Lagrange model of one branch as a serial two-link arm (eq. 1 per branch):
//! `M-bar_i(phi) [theta'', phi''] + C-bar_i [theta', phi'] + G-bar_i = tau_i`.

use crate::robot::{Branch, BranchParams, BranchTrig, Real};
use nalgebra::{Matrix2, Vector2};

/// `M-bar_i`, `C-bar_i`, `G-bar_i` of one branch at one state (`T` the scalar: `f64`, or
/// four samples in SIMD lanes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchDynamics<T = f64> {
    /// Inertia matrix (symmetric positive definite).
    pub m: Matrix2<T>,
    /// Coriolis/centrifugal matrix, in the Christoffel form (so `M' - 2C` is skew).
    pub c: Matrix2<T>,
    /// Gravity torques `dU/dq`.
    pub g: Vector2<T>,
}

/// The branch's dynamics at `(theta, phi)` with rates `(theta', phi')` under `gravity`.
pub fn branch_dynamics(
    br: &Branch,
    theta: f64,
    phi: f64,
    theta_dot: f64,
    phi_dot: f64,
    gravity: &Vector2<f64>,
) -> BranchDynamics {
    branch_dynamics_trig(br, &BranchTrig::of(theta, phi), theta_dot, phi_dot, gravity)
}

/// As [`branch_dynamics`], from the angles' sines and cosines (no trigonometric call); for
/// any scalar.
pub(crate) fn branch_dynamics_trig<T: Real>(
    br: &impl BranchParams<T>,
    t: &BranchTrig<T>,
    theta_dot: T,
    phi_dot: T,
    gravity: &Vector2<T>,
) -> BranchDynamics<T> {
    let ((a, _), (ac, bc)) = (br.lengths(), br.com());
    let ((m1, m2), (i1, i2)) = (br.masses(), br.inertias());
    let two = T::of(2.0);
    let (sp, cp) = (t.sp, t.cp);
    let m11 = m1 * ac * ac + i1 + m2 * (a * a + bc * bc + two * a * bc * cp) + i2;
    let m12 = m2 * (bc * bc + a * bc * cp) + i2;
    let m22 = m2 * bc * bc + i2;
    let h = m2 * a * bc * sp;
    let c = Matrix2::new(
        -h * phi_dot,
        -h * (theta_dot + phi_dot),
        h * theta_dot,
        T::zero(),
    );
    // G = dU/dq with U = -m1 g.p_c1 - m2 g.p_c2.
    let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
    let dpc1 = Vector2::new(-s1, c1) * ac;
    let dpc2_dphi = Vector2::new(-s12, c12) * bc;
    let dpc2_dtheta = Vector2::new(-s1, c1) * a + dpc2_dphi;
    let g = Vector2::new(
        -m1 * gravity.dot(&dpc1) - m2 * gravity.dot(&dpc2_dtheta),
        -m2 * gravity.dot(&dpc2_dphi),
    );
    BranchDynamics {
        m: Matrix2::new(m11, m12, m12, m22),
        c,
        g,
    }
}

/// Potential energy `U_i = -m1 g.p_c1 - m2 g.p_c2` of a branch (absolute positions).
pub fn branch_potential(br: &Branch, theta: f64, phi: f64, gravity: &Vector2<f64>) -> f64 {
    let u1 = Vector2::new(theta.cos(), theta.sin());
    let u12 = Vector2::new((theta + phi).cos(), (theta + phi).sin());
    let pc1 = br.base_point() + br.a_c * u1;
    let pc2 = br.base_point() + br.a * u1 + br.b_c * u12;
    -br.m1 * gravity.dot(&pc1) - br.m2 * gravity.dot(&pc2)
}
