//! A platform's kernels written once over the scalar ([`Real`]): the attachment points, `G_i`,
//! each branch's `W_i = J_i^-1 G_i` and `W_i'`, and the platform's own terms of eq. (8).
//! [`super::PlatformRobot`] calls them with `T = f64`; [`super::PlatformLanes`] with four
//! platforms in SIMD lanes. The rotation `R(psi)` comes in as its sine and cosine, found by the
//! caller (libm's `sin_cos`, lane by lane, so every lane has the scalar path's bits).

use super::branch_kinematics::{inverse_jacobian, jacobian_rate};
use super::{BranchMotion, BranchParams, BranchTrig, EndEffectorTerms, Real, mul};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// `R(psi)` from `(sin psi, cos psi)`.
pub(crate) fn rotation_of<T: Real>((s, c): (T, T)) -> Matrix2<T> {
    Matrix2::new(c, -s, s, c)
}

/// The quarter turn `E` applied to `v`.
pub(crate) fn quarter_turn<T: Real>(v: Vector2<T>) -> Vector2<T> {
    Vector2::new(-v[1], v[0])
}

/// A point fixed on the platform at `c` (its frame) in the world at pose `x`:
/// `(x, y) + R(psi) c`.
pub(crate) fn point_at<T: Real>(x: &Vector3<T>, rot: &Matrix2<T>, c: &Vector2<T>) -> Vector2<T> {
    Vector2::new(x[0], x[1]) + mul(rot, c)
}

/// `G_i = [I_2 | E R(psi) c_i]`: branch i's tip velocity from the platform's twist.
pub(crate) fn g_matrix_of<T: Real>(rot: &Matrix2<T>, c: &Vector2<T>) -> Matrix2x3<T> {
    let arm = quarter_turn(mul(rot, c));
    let (one, zero) = (T::one(), T::zero());
    Matrix2x3::new(one, zero, arm[0], zero, one, arm[1])
}

/// Branch i's joint rates, `W_i = J_i^-1 G_i` and `W_i' = J_i^-1 (G_i' - J_i' W_i)` along the
/// twist `xdot`, its attachment point at `c` (unchecked: see `check_regular`).
pub(crate) fn platform_motion<T: Real>(
    br: &impl BranchParams<T>,
    t: &BranchTrig<T>,
    (rot, c): (&Matrix2<T>, &Vector2<T>),
    xdot: &Vector3<T>,
) -> BranchMotion<3, T> {
    let j_inv = inverse_jacobian(br, t);
    let w = mul(&j_inv, &g_matrix_of(rot, c));
    let rates = mul(&w, xdot);
    let j_dot = jacobian_rate(br, t, rates[0], rates[1]);
    let arm = mul(rot, c);
    let zero = T::zero();
    let g_dot = Matrix2x3::new(zero, zero, -arm[0], zero, zero, -arm[1]) * xdot[2];
    BranchMotion {
        theta_dot: rates[0],
        phi_dot: rates[1],
        w,
        w_dot: mul(&j_inv, &(g_dot - mul(&j_dot, &w))),
        trig: *t,
    }
}

/// Branch i's row of `S` (eq. 6): the first row of `J_i^-1 G_i` (unchecked).
pub(crate) fn platform_s_row<T: Real>(
    br: &impl BranchParams<T>,
    t: &BranchTrig<T>,
    (rot, c): (&Matrix2<T>, &Vector2<T>),
) -> nalgebra::RowVector3<T> {
    (inverse_jacobian(br, t) * g_matrix_of(rot, c))
        .row(0)
        .into_owned()
}

/// A platform's mass properties as the kernels read them: mass `m` (kg), centre of mass `r`
/// in its frame (m) and inertia `I` about it (kg m^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlatformMass<T> {
    pub(crate) mass: T,
    pub(crate) com: Vector2<T>,
    pub(crate) inertia: T,
}

/// The platform's own `M_p`, `C_p`, `G_p` at orientation `rot` turning at `psi_dot` under
/// gravity `g` (with `a = E R(psi) r` the centre of mass's velocity per unit `psi'`):
/// `M_p = m [[I_2, a], [a^T, |r|^2]] + I e_3 e_3^T`, `C_p = m [[0, a'], [0, 0]]` with
/// `a' = -R(psi) r psi'` (so `M_p' = C_p + C_p^T`, Property 2), `G_p = -m [g; g . a]`.
pub(crate) fn platform_terms_of<T: Real>(
    p: &PlatformMass<T>,
    rot: &Matrix2<T>,
    psi_dot: T,
    g: &Vector2<T>,
) -> EndEffectorTerms<3, T> {
    let rr = mul(rot, &p.com);
    let a = quarter_turn(rr);
    let a_dot = -rr * psi_dot;
    let m = p.mass;
    let zero = T::zero();
    #[rustfmt::skip]
    let mp = Matrix3::new(
        m, zero, m * a[0],
        zero, m, m * a[1],
        m * a[0], m * a[1], m * p.com.norm_squared() + p.inertia,
    );
    #[rustfmt::skip]
    let cp = Matrix3::new(
        zero, zero, m * a_dot[0],
        zero, zero, m * a_dot[1],
        zero, zero, zero,
    );
    EndEffectorTerms {
        m: mp,
        c: cp,
        g: Vector3::new(g[0], g[1], g.dot(&a)) * (-m),
    }
}

/// The platform's four regressor columns at the rotation `rot = R(psi)` turning at `psi_dot`:
/// with `u = E R e_x`, `v = E R e_y` (the centre of mass's velocity per unit `psi'` is
/// `u r_x + v r_y`), `M_p X_r'' + C_p X_r' + G_p` split by `m`, `m r_x`, `m r_y`, `J`.
pub(crate) fn platform_columns_of<T: Real>(
    rot: &Matrix2<T>,
    psi_dot: T,
    (xr_dot, xr_ddot): (&Vector3<T>, &Vector3<T>),
    g: &Vector2<T>,
) -> [Vector3<T>; 4] {
    let (s, c) = (rot[(1, 0)], rot[(0, 0)]);
    let a = Vector2::new(xr_ddot[0], xr_ddot[1]);
    let moment = |u: Vector2<T>, u_dot: Vector2<T>| {
        let f = u * xr_ddot[2] + u_dot * xr_dot[2];
        Vector3::new(f[0], f[1], u.dot(&a) - g.dot(&u))
    };
    let zero = T::zero();
    [
        Vector3::new(a[0] - g[0], a[1] - g[1], zero),
        moment(Vector2::new(-s, c), -Vector2::new(c, s) * psi_dot),
        moment(Vector2::new(-c, -s), Vector2::new(s, -c) * psi_dot),
        Vector3::new(zero, zero, xr_ddot[2]),
    ]
}
