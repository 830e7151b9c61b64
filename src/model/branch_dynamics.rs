//! Euler-Lagrange model of one branch as a serial two-link arm (eq. 1 per branch):
//! `M-bar_i(phi) [theta'', phi''] + C-bar_i [theta', phi'] + G-bar_i = tau_i`.

use crate::robot::{Branch, BranchTrig};
use nalgebra::{Matrix2, Vector2};

/// `M-bar_i`, `C-bar_i`, `G-bar_i` of one branch at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BranchDynamics {
    /// Inertia matrix (symmetric positive definite).
    pub m: Matrix2<f64>,
    /// Coriolis/centrifugal matrix, in the Christoffel form (so `M' - 2C` is skew).
    pub c: Matrix2<f64>,
    /// Gravity torques `dU/dq`.
    pub g: Vector2<f64>,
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

/// As [`branch_dynamics`], from the angles' sines and cosines (no trigonometric call).
pub(crate) fn branch_dynamics_trig(
    br: &Branch,
    t: &BranchTrig,
    theta_dot: f64,
    phi_dot: f64,
    gravity: &Vector2<f64>,
) -> BranchDynamics {
    let (a, bc, ac) = (br.a, br.b_c, br.a_c);
    let (sp, cp) = (t.sp, t.cp);
    let m11 = br.m1 * ac * ac + br.i1 + br.m2 * (a * a + bc * bc + 2.0 * a * bc * cp) + br.i2;
    let m12 = br.m2 * (bc * bc + a * bc * cp) + br.i2;
    let m22 = br.m2 * bc * bc + br.i2;
    let h = br.m2 * a * bc * sp;
    let c = Matrix2::new(-h * phi_dot, -h * (theta_dot + phi_dot), h * theta_dot, 0.0);
    // G = dU/dq with U = -m1 g.p_c1 - m2 g.p_c2.
    let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
    let dpc1 = ac * Vector2::new(-s1, c1);
    let dpc2_dphi = bc * Vector2::new(-s12, c12);
    let dpc2_dtheta = a * Vector2::new(-s1, c1) + dpc2_dphi;
    let g = Vector2::new(
        -br.m1 * gravity.dot(&dpc1) - br.m2 * gravity.dot(&dpc2_dtheta),
        -br.m2 * gravity.dot(&dpc2_dphi),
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
