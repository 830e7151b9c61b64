//! What a kind of robot is, to every algorithm of the crate: [`Mechanism`].
//!
//! Every robot here is a set of planar RR branches from base points `A_i` whose tips are held
//! by the task coordinates `X` (dimension `D`): at the end effector itself for a point robot
//! (`X = (x, y)`, D = 2), at attachment points on a rigid platform for a platform robot
//! (`X = (x, y, psi)`, D = 3). A kind says only what truly differs: where branch i's tip must
//! be for a given `X` and the tip's Jacobian `G_i = dP_i / dX` (and `G_i'`), which give
//! `W_i = J_i^-1 G_i` (eq. 5); the end effector's or platform's own terms of `M`, `C`, `G`
//! (eq. 8) and of the regressor; the task metric; forward kinematics; a payload. The inverse
//! kinematics of every branch, `S` (eq. 6), the joint rates (eq. 4) and the distance to a
//! singularity are written once, here, against those.
//!
//! Pinocchio's joint models declare their sizes and every algorithm is written once against
//! the joint interface; nalgebra carries the dimensions in the types. Here `D` is a const
//! generic: `SVector<f64, D>` is `X`, `SMatrix<f64, 2, D>` a branch's `W_i`, and every hot path
//! is monomorphised, without allocation or a run-time shape check.

use super::{
    ActuationJacobian, Branch, BranchMotion, BranchTrig, Configuration, JointDamping, MAX_BRANCHES,
    ModelError, SingularityMeasure,
};
use nalgebra::{DMatrix, SMatrix, SVector, Vector2};

/// The kinds of robot the crate knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum RobotKind {
    /// Branches meeting at one point, the end effector: `X = (x, y)`.
    Point,
    /// Branches holding a rigid platform: `X = (x, y, psi)`.
    Platform,
}

impl RobotKind {
    /// `point` or `platform`, as in scene files and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            RobotKind::Point => "point",
            RobotKind::Platform => "platform",
        }
    }
    /// The dimension of the task coordinates `X`.
    pub fn task_dim(self) -> usize {
        match self {
            RobotKind::Point => 2,
            RobotKind::Platform => 3,
        }
    }
    /// The task coordinates' names and units, in order.
    pub fn coordinates(self) -> &'static [(&'static str, &'static str)] {
        match self {
            RobotKind::Point => &[("x", "m"), ("y", "m")],
            RobotKind::Platform => &[("x", "m"), ("y", "m"), ("psi", "rad")],
        }
    }
}

impl std::fmt::Display for RobotKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The end effector's (or the platform's) own terms of eq. (8) at one state: its inertia,
/// Coriolis matrix and weight in task coordinates (a point payload's `m_p I`, `0`, `-m_p g`;
/// a platform's `M_p`, `C_p`, `G_p`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndEffectorTerms<const D: usize, T = f64> {
    /// Inertia.
    pub m: SMatrix<T, D, D>,
    /// Coriolis matrix (with `M' = C + C^T`).
    pub c: SMatrix<T, D, D>,
    /// Weight (gravity force).
    pub g: SVector<T, D>,
}

/// The most dynamic parameters the end effector of any kind adds to the regressor.
pub const MAX_END_EFFECTOR_PARAMETERS: usize = 4;

/// A fixed-size list of at most [`MAX_END_EFFECTOR_PARAMETERS`] values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndEffectorList<T> {
    /// The values; the first `count` are used.
    pub values: [T; MAX_END_EFFECTOR_PARAMETERS],
    /// How many are used.
    pub count: usize,
}

impl<T: Copy> EndEffectorList<T> {
    /// The used values.
    pub fn as_slice(&self) -> &[T] {
        &self.values[..self.count]
    }
}

/// A kind of robot (see the module's documentation): what differs per kind, nothing else.
/// Implemented by [`super::Robot`] (D = 2) and [`super::PlatformRobot`] (D = 3); a third kind
/// is a third implementation.
pub trait Mechanism<const D: usize>:
    Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static
{
    /// Which kind this is.
    const KIND: RobotKind;
    /// Up to [`super::LANES`] robots of this kind in the SIMD lanes of `T` (four samples per
    /// core: [`super::PointLanes`], [`super::PlatformLanes`]).
    type Lanes<T: super::Real>: super::MechanismLanes<D, T, Robot = Self>;

    /// The branches: links, base points, working modes.
    fn branches(&self) -> &[Branch];
    /// Gravity, m/s^2.
    fn gravity_vec(&self) -> Vector2<f64>;
    /// Viscous joint damping.
    fn damping(&self) -> JointDamping;
    /// Where branch `i`'s tip must be when the task coordinates are `x` (the loop closure).
    fn tip(&self, i: usize, x: &SVector<f64, D>) -> Vector2<f64>;
    /// Every branch's motion (`W_i`, `W_i'`, joint rates) along `(x, xdot)` from the sines and
    /// cosines of its angles at `x` (see [`Mechanism::ik_trig`]), into `out[..N]`.
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig],
        x: &SVector<f64, D>,
        xdot: &SVector<f64, D>,
        out: &mut [BranchMotion<D>],
    ) -> Result<(), ModelError>;
    /// `S` (eq. 6) from the sines and cosines of the joint angles, with the task coordinates
    /// `x` where `G_i` depends on them (the orientation of a platform).
    fn s_from_trig(
        &self,
        trig: &[BranchTrig],
        x: &SVector<f64, D>,
    ) -> Result<ActuationJacobian<D>, ModelError>;
    /// The end effector's own terms of eq. (8) at `(x, xdot)`.
    fn end_effector(&self, x: &SVector<f64, D>, xdot: &SVector<f64, D>) -> EndEffectorTerms<D>;
    /// The end effector's potential energy at `x`, J.
    fn end_effector_potential(&self, x: &SVector<f64, D>) -> f64;
    /// The length of each task coordinate's unit in metres, so that norms, gains and
    /// tolerances treat commensurable values: `[1, 1]`, or `[1, 1, L]` for a platform whose
    /// turn `psi` moves its attachment points by about `L psi`.
    fn task_scale(&self) -> SVector<f64, D>;
    /// The task coordinates whose actuated angles are `theta`, in the assembly nearest to
    /// `guess`.
    fn fk_near(
        &self,
        theta: &[f64],
        guess: &SVector<f64, D>,
    ) -> Result<SVector<f64, D>, ModelError>;
    /// The same robot carrying `mass` kg more at the end effector (the platform's origin),
    /// rigidly attached.
    fn with_added_payload(&self, mass: f64) -> Result<Self, ModelError>;
    /// The same robot under gravity `g` (m/s^2, finite).
    fn with_gravity(&self, g: [f64; 2]) -> Result<Self, ModelError>;
    /// The same robot with viscous joint damping `damping` (finite, >= 0 N m s/rad).
    fn with_damping(&self, damping: JointDamping) -> Result<Self, ModelError>;
    /// The end effector's dynamic parameters (the regressor's last columns'): a point
    /// payload's mass; a platform's `m`, `m r_x`, `m r_y`, `J`.
    fn end_effector_parameters(&self) -> EndEffectorList<f64>;
    /// The regressor's columns of those parameters at `(x, xdot)` for the reference rates
    /// `(xr_dot, xr_ddot)`: the end effector's `M X_r'' + C X_r' + G`, split by parameter.
    fn end_effector_columns(
        &self,
        x: &SVector<f64, D>,
        xdot: &SVector<f64, D>,
        xr: (&SVector<f64, D>, &SVector<f64, D>),
    ) -> EndEffectorList<SVector<f64, D>>;

    /// Branch `i`'s attachment point `c_i` in the end effector's frame and `dP_i / dc_i` at
    /// `x` (a platform's `R(psi)`); `None` where the branches meet at one point. Calibration
    /// estimates `c_i` through it.
    fn attachment(
        &self,
        _i: usize,
        _x: &SVector<f64, D>,
    ) -> Option<(Vector2<f64>, nalgebra::Matrix2<f64>)> {
        None
    }

    /// The end effector's outline at `x`, a closed polygon to draw (a platform through its
    /// attachment points); empty for a point.
    fn outline(&self, _x: &SVector<f64, D>) -> Vec<Vector2<f64>> {
        Vec::new()
    }

    /// Number of branches N (= number of actuators m).
    fn n(&self) -> usize {
        self.branches().len()
    }

    /// Every branch's inverse kinematics at `x` as sines and cosines (no `atan2`), into
    /// `out[..N]`.
    fn ik_trig(&self, x: &SVector<f64, D>, out: &mut [BranchTrig]) -> Result<(), ModelError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "task coordinates X",
            });
        }
        for (i, (br, t)) in self.branches().iter().zip(out.iter_mut()).enumerate() {
            *t = br.ik_trig(&self.tip(i, x), i)?;
        }
        Ok(())
    }

    /// Every branch's motion along `(x, xdot)`, solving the inverse kinematics, into `out`.
    fn motions(
        &self,
        x: &SVector<f64, D>,
        xdot: &SVector<f64, D>,
        out: &mut [BranchMotion<D>],
    ) -> Result<(), ModelError> {
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        let n = self.n();
        self.ik_trig(x, &mut trig[..n])?;
        self.motions_from_trig(&trig[..n], x, xdot, out)
    }

    /// Inverse kinematics of every branch (principal values).
    fn ik(&self, x: &SVector<f64, D>) -> Result<Configuration, ModelError> {
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        let n = self.n();
        self.ik_trig(x, &mut trig[..n])?;
        let mut q = Configuration::zeros(n)?;
        for (i, t) in trig[..n].iter().enumerate() {
            let (theta, phi) = t.angles();
            q.set(i, theta, phi);
        }
        Ok(q)
    }

    /// `S` at joint angles `q` and task coordinates `x` (for a point robot only `q` enters):
    /// with an estimated robot, the `S-hat` of eq. (18) where the sensors say the robot is.
    fn s_at(
        &self,
        q: &Configuration,
        x: &SVector<f64, D>,
    ) -> Result<ActuationJacobian<D>, ModelError> {
        let trig = trig_of(self.n(), q)?;
        self.s_from_trig(&trig[..self.n()], x)
    }

    /// Joint rates `q' = W X'` (eq. 4) at `(q, x)`.
    fn joint_rates_at(
        &self,
        q: &Configuration,
        x: &SVector<f64, D>,
        xdot: &SVector<f64, D>,
    ) -> Result<Configuration, ModelError> {
        let n = self.n();
        let trig = trig_of(n, q)?;
        let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
        self.motions_from_trig(&trig[..n], x, xdot, &mut motions[..n])?;
        let mut qd = Configuration::zeros(n)?;
        for (i, mo) in motions[..n].iter().enumerate() {
            qd.set(i, mo.theta_dot, mo.phi_dot);
        }
        Ok(qd)
    }

    /// The whole `W` (eq. 5) at `(q, x)`, `2N x D`, rows ordered as `q`: the actuated joints'
    /// rates then the passive ones' per unit `X'`. Allocates; for reports and tests.
    fn w_at(&self, q: &Configuration, x: &SVector<f64, D>) -> Result<DMatrix<f64>, ModelError> {
        let n = self.n();
        let motions = self.motions_at(q, x)?;
        let mut w = DMatrix::zeros(2 * n, D);
        for (i, mo) in motions[..n].iter().enumerate() {
            w.row_mut(i).copy_from(&mo.w.row(0));
            w.row_mut(n + i).copy_from(&mo.w.row(1));
        }
        Ok(w)
    }

    /// `W^T tau` (eq. 7's left side) at `(q, x)` for joint torques `tau = [tau_a; tau_p]`
    /// (`2N` values, N m): the generalized force on the end effector, a platform's wrench.
    fn generalized_force_at(
        &self,
        q: &Configuration,
        x: &SVector<f64, D>,
        tau: &[f64],
    ) -> Result<SVector<f64, D>, ModelError> {
        let n = self.n();
        if tau.len() != 2 * n {
            return Err(ModelError::BadRobotParameter {
                field: "tau",
                reason: format!("needs {} joint torques (N m), got {}", 2 * n, tau.len()),
            });
        }
        let motions = self.motions_at(q, x)?;
        Ok((0..n)
            .map(|i| motions[i].w.transpose() * Vector2::new(tau[i], tau[n + i]))
            .sum())
    }

    /// Every branch's motion (at rest) at joint angles `q` and task coordinates `x`.
    #[doc(hidden)]
    fn motions_at(
        &self,
        q: &Configuration,
        x: &SVector<f64, D>,
    ) -> Result<[BranchMotion<D>; MAX_BRANCHES], ModelError> {
        let n = self.n();
        let trig = trig_of(n, q)?;
        let mut motions = [BranchMotion::<D>::default(); MAX_BRANCHES];
        self.motions_from_trig(&trig[..n], x, &SVector::zeros(), &mut motions[..n])?;
        Ok(motions)
    }

    /// The distance to a singularity from every branch's sines and cosines at `x`: the
    /// condition number of `S` in the task metric ([`Mechanism::task_scale`]) and the smallest
    /// `|sin phi_i|`.
    fn singularity_from_trig(
        &self,
        trig: &[BranchTrig],
        x: &SVector<f64, D>,
    ) -> SingularityMeasure {
        let min_abs_sin_phi = trig
            .iter()
            .map(|t| t.sp.abs())
            .fold(f64::INFINITY, f64::min);
        let cond_s = match self.s_from_trig(trig, x) {
            Ok(s) => s.cond_scaled(&self.task_scale()),
            Err(_) => f64::INFINITY,
        };
        SingularityMeasure {
            cond_s,
            min_abs_sin_phi,
        }
    }

    /// As [`Mechanism::singularity_from_trig`] at joint angles `q`.
    fn singularity_at(&self, q: &Configuration, x: &SVector<f64, D>) -> SingularityMeasure {
        match trig_of(self.n(), q) {
            Ok(trig) => self.singularity_from_trig(&trig[..self.n()], x),
            Err(_) => SingularityMeasure {
                cond_s: f64::INFINITY,
                min_abs_sin_phi: 0.0,
            },
        }
    }

    /// A task-space vector's size in metres: `|diag(task_scale) v|` (`|v|` for a point
    /// robot, `|(x, y, L psi)|` for a platform).
    fn task_norm(&self, v: &SVector<f64, D>) -> f64 {
        v.component_mul(&self.task_scale()).norm()
    }
}

/// The sines and cosines of every branch's angles in `q` (two `sin_cos` per branch).
pub(crate) fn trig_of(
    n: usize,
    q: &Configuration,
) -> Result<[BranchTrig; MAX_BRANCHES], ModelError> {
    if q.n() != n {
        return Err(ModelError::BadRobotParameter {
            field: "q",
            reason: format!("{} branches measured, the robot has {n}", q.n()),
        });
    }
    let mut trig = [BranchTrig::default(); MAX_BRANCHES];
    for (i, t) in trig.iter_mut().enumerate().take(n) {
        *t = BranchTrig::of(q.theta(i), q.phi(i));
    }
    Ok(trig)
}
