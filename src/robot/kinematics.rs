//! Kinematics of the closed chain: inverse kinematics per branch, forward kinematics from the
//! active joints, and the Jacobians `W`, `S` of eqs. (4)-(6) with `W-dot` in closed form.
//!
//! Each branch's tip is `P_i = A_i + a_i u(theta_i) + b_i u(theta_i + phi_i)`, and the loop
//! constraint is `P_i = X` for every branch. With the branch Jacobian
//! `J_i = dP_i / d(theta_i, phi_i)`, eq. (4) reads `[theta_i', phi_i'] = J_i^-1 X'`, so the rows of
//! `W` are the rows of the `J_i^-1` and `S` collects their first rows.
//!
//! The per-branch pieces are in `branch_kinematics`, `S` in `actuation`.

use super::{
    ActuationJacobian, Branch, BranchMotion, BranchTrig, EndEffectorList, EndEffectorTerms,
    JointDamping, Mechanism, ModelError, Robot, RobotKind,
};
use nalgebra::{Matrix2, Vector2};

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

impl Robot {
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
        let e1 = self.branches()[0].elbow_point(theta[0]);
        let e2 = self.branches()[1].elbow_point(theta[1]);
        let side = |x: &Vector2<f64>| {
            let (u, v) = (e2 - e1, x - e1);
            u[0] * v[1] - u[1] * v[0]
        };
        let [c0, c1] = candidates;
        let c0_left = side(&c0).total_cmp(&side(&c1)).is_gt();
        let (left, right) = if c0_left { (c0, c1) } else { (c1, c0) };
        let x = match mode {
            AssemblyMode::Left => left,
            AssemblyMode::Right => right,
        };
        self.check_closure(theta, &x, tol)?;
        Ok(x)
    }

    /// Forward kinematics choosing the assembly nearest to `guess`, the other branches checked
    /// to close within `tol` m.
    pub fn fk_near_within(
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
        let e1 = self.branches()[0].elbow_point(theta[0]);
        let e2 = self.branches()[1].elbow_point(theta[1]);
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
        let (b1, b2) = (self.branches()[0].b, self.branches()[1].b);
        let e1 = self.branches()[0].elbow_point(theta[0]);
        let e2 = self.branches()[1].elbow_point(theta[1]);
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
        for (i, br) in self.branches().iter().enumerate().skip(2) {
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

/// The tolerance (m) within which [`Mechanism::fk_near`] of a point robot checks that the
/// branches beyond the first two close on the end effector.
pub const POINT_FK_TOLERANCE: f64 = 1e-9;

/// The point robot: every branch's tip is the end effector `X` itself (`G_i = I`, so
/// `W_i = J_i^-1`), and the end effector carries the payload as a point mass.
impl Mechanism<2> for Robot {
    const KIND: RobotKind = RobotKind::Point;
    type Lanes<T: super::Real> = super::PointLanes<T>;

    fn branches(&self) -> &[Branch] {
        &self.description().branches
    }
    fn gravity_vec(&self) -> Vector2<f64> {
        Vector2::from(self.description().gravity)
    }
    fn damping(&self) -> JointDamping {
        self.description().damping
    }
    fn tip(&self, _i: usize, x: &Vector2<f64>) -> Vector2<f64> {
        *x
    }
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig],
        _x: &Vector2<f64>,
        xdot: &Vector2<f64>,
        out: &mut [BranchMotion],
    ) -> Result<(), ModelError> {
        for (i, (br, tr)) in self.branches().iter().zip(trig).enumerate() {
            out[i] = br.motion_trig(tr, xdot, i)?;
        }
        Ok(())
    }
    fn s_from_trig(
        &self,
        trig: &[BranchTrig],
        _x: &Vector2<f64>,
    ) -> Result<ActuationJacobian, ModelError> {
        let mut s = ActuationJacobian::zeros(self.n());
        for (i, (br, t)) in self.branches().iter().zip(trig).enumerate() {
            s.rows[i] = br.inverse_jacobian_trig(t, i)?.row(0).into_owned();
        }
        Ok(s)
    }
    fn end_effector(&self, _x: &Vector2<f64>, _xdot: &Vector2<f64>) -> EndEffectorTerms<2> {
        let mp = self.payload_mass();
        EndEffectorTerms {
            m: Matrix2::identity() * mp,
            c: Matrix2::zeros(),
            g: -mp * self.gravity_vec(),
        }
    }
    fn end_effector_potential(&self, x: &Vector2<f64>) -> f64 {
        -self.payload_mass() * self.gravity_vec().dot(x)
    }
    fn task_scale(&self) -> Vector2<f64> {
        Vector2::new(1.0, 1.0)
    }
    fn fk_near(&self, theta: &[f64], guess: &Vector2<f64>) -> Result<Vector2<f64>, ModelError> {
        self.fk_near_within(theta, guess, POINT_FK_TOLERANCE)
    }
    fn with_added_payload(&self, mass: f64) -> Result<Self, ModelError> {
        self.clone().with_payload_mass(self.payload_mass() + mass)
    }
    fn with_gravity(&self, g: [f64; 2]) -> Result<Self, ModelError> {
        let mut desc = self.description().clone();
        desc.gravity = g;
        Robot::new(desc)
    }
    fn with_damping(&self, damping: JointDamping) -> Result<Self, ModelError> {
        let mut desc = self.description().clone();
        desc.damping = damping;
        Robot::new(desc)
    }
    fn end_effector_parameters(&self) -> EndEffectorList<f64> {
        let mut values = [0.0; super::MAX_END_EFFECTOR_PARAMETERS];
        values[0] = self.payload_mass();
        EndEffectorList { values, count: 1 }
    }
    fn end_effector_columns(
        &self,
        _x: &Vector2<f64>,
        _xdot: &Vector2<f64>,
        (_, xr_ddot): (&Vector2<f64>, &Vector2<f64>),
    ) -> EndEffectorList<Vector2<f64>> {
        payload_columns(xr_ddot, &self.gravity_vec())
    }
}

/// A point payload's regressor column `X_r'' - g` (its mass the parameter), for any scalar.
pub(crate) fn payload_columns<T: super::Real>(
    xr_ddot: &Vector2<T>,
    g: &Vector2<T>,
) -> EndEffectorList<Vector2<T>> {
    let mut values = [Vector2::zeros(); super::MAX_END_EFFECTOR_PARAMETERS];
    values[0] = xr_ddot - g;
    EndEffectorList { values, count: 1 }
}
