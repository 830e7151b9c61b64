//! The task-space model, eq. (8): `M X'' + C X' + G = S^T tau_a`, with
//! `M = M_e + W^T M-bar W`, `C = C_e + W^T M-bar W' + W^T C-bar W`, `G = G_e + W^T G-bar`,
//! `M_e`, `C_e`, `G_e` the end effector's own terms (a point payload, or a platform; see
//! [`Mechanism::end_effector`]). Written once for any kind of robot.
//!
//! `M-bar` is block diagonal (one block per branch), so every product is a sum over branches of
//! products with the branch's `2 x D` block `W_i`, and nothing here allocates.

use super::branch_dynamics::{branch_dynamics_trig, branch_potential};
use crate::robot::{
    BranchMotion, BranchParams, Configuration, EndEffectorTerms, LANES, LaneFaults, MAX_BRANCHES,
    Mechanism, MechanismLanes, ModelError, Real, mul, trig_of,
};
use nalgebra::{SMatrix, SVector, Vector2};

/// `M`, `C`, `G` of eq. (8) at one state, plus the generalized force of the joint damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSpace<const D: usize = 2, T = f64> {
    /// Task-space inertia (Property 1: symmetric positive definite).
    pub m: SMatrix<T, D, D>,
    /// Task-space Coriolis matrix (Property 2: `M' = C + C^T`).
    pub c: SMatrix<T, D, D>,
    /// Task-space gravity `G_e + W^T G-bar` (the end effector's and the branches' weight).
    pub g: SVector<T, D>,
    /// `W^T tau_damping` of the robot's viscous joint damping (zero without damping).
    pub damping_force: SVector<T, D>,
}

/// Eq. (8) at `(X, X')` from the branch motions there (see [`Mechanism::motions`]).
pub fn task_space<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    xdot: &SVector<f64, D>,
    motions: &[BranchMotion<D>],
) -> TaskSpace<D> {
    let damping = robot.damping();
    assemble(
        robot.branches(),
        &robot.gravity_vec(),
        (damping.active, damping.passive),
        robot.end_effector(x, xdot),
        motions,
    )
}

/// Eq. (8)'s terms from the branches' solved motions, for any scalar: the end effector's own
/// terms `end` plus each branch's `W_i^T M-bar_i W_i`, `W_i^T (M-bar_i W_i' + C-bar_i W_i)`,
/// `W_i^T G-bar_i`, and the joints' viscous damping `(active, passive)` (N m s/rad) through
/// `W_i^T`.
pub(crate) fn assemble<T: Real, const D: usize>(
    branches: &[impl BranchParams<T>],
    gravity: &Vector2<T>,
    (active, passive): (T, T),
    end: EndEffectorTerms<D, T>,
    motions: &[BranchMotion<D, T>],
) -> TaskSpace<D, T> {
    let (mut m, mut c, mut g) = (end.m, end.c, end.g);
    for (br, mo) in branches.iter().zip(motions) {
        let d = branch_dynamics_trig(br, &mo.trig, mo.theta_dot, mo.phi_dot, gravity);
        let wt = mo.w.transpose();
        m += mul(&mul(&wt, &d.m), &mo.w);
        c += mul(&wt, &(mul(&d.m, &mo.w_dot) + mul(&d.c, &mo.w)));
        g += mul(&wt, &d.g);
    }
    let n = branches.len().min(motions.len());
    TaskSpace {
        m,
        c,
        g,
        damping_force: damping_force_of(&motions[..n], (active, passive)),
    }
}

/// `W^T tau_damping`: the joints' viscous damping `(active, passive)` (N m s/rad) at the
/// branches' rates, through each `W_i^T`; for any scalar.
pub(crate) fn damping_force_of<T: Real, const D: usize>(
    motions: &[BranchMotion<D, T>],
    (active, passive): (T, T),
) -> SVector<T, D> {
    motions.iter().fold(SVector::zeros(), |f, mo| {
        let tau_damp = Vector2::new(-active * mo.theta_dot, -passive * mo.phi_dot);
        f + mul(&mo.w.transpose(), &tau_damp)
    })
}

/// Eq. (8) at `(X, X')`, solving the inverse kinematics of every branch; the motions come along.
pub fn task_space_at<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    xdot: &SVector<f64, D>,
) -> Result<(TaskSpace<D>, [BranchMotion<D>; MAX_BRANCHES]), ModelError> {
    let mut motions = [BranchMotion::default(); MAX_BRANCHES];
    robot.motions(x, xdot, &mut motions[..robot.n()])?;
    Ok((task_space(robot, x, xdot, &motions[..robot.n()]), motions))
}

/// Forward dynamics `X'' = M^-1 (S^T tau_a + W^T tau_damping - C X' - G)`.
pub fn forward_dynamics<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    xdot: &SVector<f64, D>,
    tau_a: &[f64],
) -> Result<SVector<f64, D>, ModelError> {
    let (_, motions) = task_space_at(robot, x, xdot)?;
    forward_dynamics_from(robot, &motions[..robot.n()], (x, xdot), tau_a)
}

/// As [`forward_dynamics`], from branch motions already solved at `(X, X')` (see
/// [`Mechanism::motions`]), so a caller that also needs `q` solves the inverse kinematics once.
pub fn forward_dynamics_from<R: Mechanism<D>, const D: usize>(
    robot: &R,
    motions: &[BranchMotion<D>],
    state: (&SVector<f64, D>, &SVector<f64, D>),
    tau_a: &[f64],
) -> Result<SVector<f64, D>, ModelError> {
    forward_dynamics_with(robot, motions, state, tau_a, &SVector::zeros())
}

/// As [`forward_dynamics_from`] with an external force `f_ext` on the end effector (for a
/// platform a wrench: force at its origin, N, and moment, N m): `M X'' + C X' + G = S^T tau_a
/// + f_ext` (a task-space force does virtual work `f_ext . dX`, so it enters eq. 8 as is).
pub fn forward_dynamics_with<R: Mechanism<D>, const D: usize>(
    robot: &R,
    motions: &[BranchMotion<D>],
    (x, xdot): (&SVector<f64, D>, &SVector<f64, D>),
    tau_a: &[f64],
    f_ext: &SVector<f64, D>,
) -> Result<SVector<f64, D>, ModelError> {
    let ts = task_space(robot, x, xdot, motions);
    let st_tau: SVector<f64, D> = motions
        .iter()
        .zip(tau_a)
        .map(|(mo, t)| *t * mo.w.row(0).transpose())
        .sum();
    let rhs = st_tau + f_ext + ts.damping_force - mul(&ts.c, xdot) - ts.g;
    let chol = ts.m.cholesky().ok_or(ModelError::NonFinite {
        what: "task-space inertia M (not positive definite)",
    })?;
    let a = chol.solve(&rhs);
    if !a.iter().all(|v| v.is_finite()) {
        // Only reachable from a description that the constructors reject (e.g. NaN gravity).
        return Err(ModelError::NonFinite {
            what: "acceleration X'' (is the description valid?)",
        });
    }
    Ok(a)
}

/// [`forward_dynamics_with`] for up to four robots of one kind in SIMD lanes: the same terms
/// ([`assemble`]) and the same Cholesky solve (nalgebra's, whose unchecked form takes lanes),
/// with the scalar path's refusals (an inertia not positive definite, a non-finite `X''`) made
/// lane by lane into `faults`.
pub fn forward_dynamics_lanes<L: MechanismLanes<D, T>, T: Real, const D: usize>(
    robot: &L,
    motions: &[BranchMotion<D, T>],
    (x, xdot): (&SVector<T, D>, &SVector<T, D>),
    tau_a: &[T],
    f_ext: &SVector<T, D>,
    faults: &mut LaneFaults<ModelError>,
) -> SVector<T, D> {
    let ts = assemble(
        robot.branches(),
        robot.gravity(),
        robot.damping(),
        robot.end_effector(x, xdot),
        motions,
    );
    let st_tau: SVector<T, D> = motions
        .iter()
        .zip(tau_a)
        .map(|(mo, t)| mo.w.row(0).transpose() * *t)
        .sum();
    let rhs = st_tau + f_ext + ts.damping_force - mul(&ts.c, xdot) - ts.g;
    let chol = nalgebra::Cholesky::new_unchecked(ts.m);
    let a = chol.solve(&rhs);
    let l = chol.l_dirty();
    for lane in 0..LANES.min(T::LANES) {
        if !(0..D).all(|k| l[(k, k)].lane(lane) > 0.0) {
            faults.set(
                lane,
                ModelError::NonFinite {
                    what: "task-space inertia M (not positive definite)",
                },
            );
        } else if !a.iter().all(|v| v.lane(lane).is_finite()) {
            faults.set(
                lane,
                ModelError::NonFinite {
                    what: "acceleration X'' (is the description valid?)",
                },
            );
        }
    }
    a
}

/// The potential energy of the branches and the end effector at `X`, J.
pub fn potential_energy<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
) -> Result<f64, ModelError> {
    let q = robot.ik(x)?;
    let g = robot.gravity_vec();
    let branches: f64 = robot
        .branches()
        .iter()
        .enumerate()
        .map(|(i, br)| branch_potential(br, q.theta(i), q.phi(i), &g))
        .sum();
    Ok(branches + robot.end_effector_potential(x))
}

/// Kinetic plus potential energy `1/2 X'^T M X' + sum_i U_i + U_e`, J.
pub fn mechanical_energy<R: Mechanism<D>, const D: usize>(
    robot: &R,
    x: &SVector<f64, D>,
    xdot: &SVector<f64, D>,
) -> Result<f64, ModelError> {
    let (ts, _) = task_space_at(robot, x, xdot)?;
    Ok(0.5 * xdot.dot(&(ts.m * xdot)) + potential_energy(robot, x)?)
}

/// The task-space gravity `G = G_e + W^T G-bar` (eq. 8) at joint angles `q` and task
/// coordinates `x` (a platform's `G_i` and weight depend on its orientation; a point robot's
/// only on `q`), the payload included.
pub fn gravity_at<R: Mechanism<D>, const D: usize>(
    robot: &R,
    q: &Configuration,
    x: &SVector<f64, D>,
) -> Result<SVector<f64, D>, ModelError> {
    let n = robot.n();
    let trig = trig_of(n, q)?;
    let zero = SVector::zeros();
    let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
    robot.motions_from_trig(&trig[..n], x, &zero, &mut motions[..n])?;
    let g_vec = robot.gravity_vec();
    let mut g = robot.end_effector(x, &zero).g;
    for (br, mo) in robot.branches().iter().zip(&motions[..n]) {
        // One set of sines and cosines for both W_i and G-bar_i.
        let d = branch_dynamics_trig(br, &mo.trig, 0.0, 0.0, &g_vec);
        g += mo.w.transpose() * d.g;
    }
    Ok(g)
}
