//! Robots with a moving platform: k >= 3 RRR branches from base points `A_i`, each ending in a
//! revolute joint at an attachment point `c_i` given in the platform frame, so that the task
//! coordinates are the platform's pose `X = (x, y, psi)` (m, m, rad). The 3-RRR (k = 3,
//! exactly actuated) and the redundantly actuated 4-RRR (k = 4) are the presets.
//!
//! Kinematics (the platform analogue of eqs. 1-3): with `R(psi)` the platform's rotation and
//! `E` the quarter turn, branch i's tip must be at `P_i(X) = (x, y) + R(psi) c_i`; its angles
//! follow in closed form from the two-link inverse kinematics, and its rates from
//! `J_i q_i' = G_i X'` with `G_i = [I_2 | E R(psi) c_i]`, so `W_i = J_i^-1 G_i` (2 x 3).
//! `W` stacks every branch's rows in the crate's order `q = [theta_1..theta_k, phi_1..phi_k]`,
//! `S` is its actuated (theta) rows (k x 3), and `W' = J_i^-1 (G_i' - J_i' W_i)` per branch.
//! The dimension of `X` is carried by the types ([`PlatformPose`], `k x 3` matrices).

use super::{Branch, JointDamping, ModelError};
use nalgebra::{Dyn, Matrix2, OMatrix, SVector, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// A platform pose `(x, y, psi)`: m, m, rad.
pub type PlatformPose = Vector3<f64>;

/// A `k x 3` matrix: one row per branch (or per joint), one column per task coordinate.
pub type TaskMatrix = OMatrix<f64, Dyn, nalgebra::U3>;

/// The rigid platform: its mass, centre of mass (platform frame) and inertia about it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Platform {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the platform frame, m.
    #[serde(default)]
    pub com: [f64; 2],
    /// Inertia about the centre of mass, kg m^2.
    pub inertia: f64,
}

/// One RRR branch of a platform robot: its two links (as a point robot's branch) and where its
/// last joint sits on the platform. Written as one table: a point robot's branch fields and
/// `attach`, any other field refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "BranchTable", into = "BranchTable")]
pub struct PlatformBranch {
    /// The two links, base point and elbow mode.
    pub links: Branch,
    /// The attachment point `c_i` in the platform frame, m.
    pub attach: [f64; 2],
}

/// A platform branch as written (serde's `flatten` would let unknown fields through).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BranchTable {
    base: [f64; 2],
    attach: [f64; 2],
    a: f64,
    b: f64,
    a_c: f64,
    b_c: f64,
    m1: f64,
    m2: f64,
    i1: f64,
    i2: f64,
    elbow: super::ElbowMode,
}

impl From<BranchTable> for PlatformBranch {
    fn from(t: BranchTable) -> Self {
        let links = Branch {
            base: t.base,
            a: t.a,
            b: t.b,
            a_c: t.a_c,
            b_c: t.b_c,
            m1: t.m1,
            m2: t.m2,
            i1: t.i1,
            i2: t.i2,
            elbow: t.elbow,
        };
        Self {
            links,
            attach: t.attach,
        }
    }
}

impl From<PlatformBranch> for BranchTable {
    fn from(p: PlatformBranch) -> Self {
        let l = p.links;
        Self {
            base: l.base,
            attach: p.attach,
            a: l.a,
            b: l.b,
            a_c: l.a_c,
            b_c: l.b_c,
            m1: l.m1,
            m2: l.m2,
            i1: l.i1,
            i2: l.i2,
            elbow: l.elbow,
        }
    }
}

/// What describes a platform robot, as written: any values; [`PlatformRobot::new`] checks them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformDescription {
    /// The branches (at least 3).
    pub branches: Vec<PlatformBranch>,
    /// The platform.
    pub platform: Platform,
    /// Gravity in m/s^2.
    pub gravity: [f64; 2],
    /// Optional viscous joint damping (every base and every elbow joint; the platform's own
    /// revolute joints are frictionless).
    #[serde(default)]
    pub damping: JointDamping,
}

/// A checked platform robot: 3 to [`super::MAX_BRANCHES`] valid branches, a platform of
/// positive mass and inertia, finite gravity, no two attachment points equal.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformRobot {
    desc: PlatformDescription,
}

/// Every branch's angles and the Jacobians at one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatformMotion {
    /// `theta_i`, rad.
    pub theta: Vec<f64>,
    /// `phi_i`, rad.
    pub phi: Vec<f64>,
    /// `W` (2k x 3): all joint rates from `X'`, rows `[theta_1..theta_k, phi_1..phi_k]`.
    pub w: TaskMatrix,
    /// `S` (k x 3): the actuated rows of `W`.
    pub s: TaskMatrix,
}

impl PlatformMotion {
    /// Branch i's `W_i` (2 x 3): its `(theta_i', phi_i')` from `X'`.
    pub fn branch_w(&self, i: usize) -> nalgebra::Matrix2x3<f64> {
        branch_rows(&self.w, i)
    }

    /// All joint rates `q' = W X'`, ordered `[theta_1'..theta_k', phi_1'..phi_k']`, rad/s.
    pub fn joint_rates(&self, xdot: &Vector3<f64>) -> nalgebra::DVector<f64> {
        &self.w * xdot
    }
}

/// `(S^T)^+ u = S (S^T S)^-1 u` (eq. 13 in three task coordinates): the least-norm torques
/// whose task-space force is `u` (N, N, N m). Fails where `S` loses rank.
pub fn pinv_transpose_mul(
    s: &TaskMatrix,
    u: &Vector3<f64>,
) -> Result<nalgebra::DVector<f64>, ModelError> {
    let inv = (s.transpose() * s)
        .try_inverse()
        .ok_or(ModelError::SingularS {
            cond: f64::INFINITY,
            limit: f64::INFINITY,
        })?;
    Ok(s * (inv * u))
}

/// A unit internal force of a redundantly actuated platform robot (k > 3): a torque in the null
/// space of `S^T` (it produces no wrench on the platform). With `reference` (k values), the
/// reference's part in the null space, normalised: continuous along a motion and of the
/// reference's sign. Without, the largest column of the null-space projector
/// `I - S (S^T S)^-1 S^T`, its largest entry positive (for one redundant actuator, the null
/// space itself with that sign). `None` when `S` loses rank or has no null space.
pub fn internal_force_direction(
    s: &TaskMatrix,
    reference: Option<&nalgebra::DVector<f64>>,
) -> Option<nalgebra::DVector<f64>> {
    let k = s.nrows();
    if k <= 3 || reference.is_some_and(|r| r.len() != k) {
        return None;
    }
    let inv = (s.transpose() * s).try_inverse()?;
    let unit = |v: nalgebra::DVector<f64>| {
        let n = v.norm();
        (n > 1e-9).then(|| v / n)
    };
    if let Some(r) = reference {
        return unit(r - s * (inv * s.tr_mul(r)));
    }
    let projector = nalgebra::DMatrix::identity(k, k) - s * inv * s.transpose();
    let column = (0..k)
        .map(|j| projector.column(j).into_owned())
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))?;
    let largest = column
        .iter()
        .copied()
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))?;
    unit(column * largest.signum())
}

/// Rows `i` and `k + i` of a `2k x 3` matrix (`W` or `W'`): branch i's block.
pub fn branch_rows(m: &TaskMatrix, i: usize) -> nalgebra::Matrix2x3<f64> {
    let k = m.nrows() / 2;
    nalgebra::Matrix2x3::new(
        m[(i, 0)],
        m[(i, 1)],
        m[(i, 2)],
        m[(k + i, 0)],
        m[(k + i, 1)],
        m[(k + i, 2)],
    )
}

/// The most Newton steps of [`PlatformRobot::fk_near`].
pub const FK_MAX_ITERATIONS: usize = 50;

/// [`PlatformRobot::fk_near`] stops when the actuated angles agree to this, rad.
pub const FK_TOLERANCE: f64 = 1e-12;

fn rotation(psi: f64) -> Matrix2<f64> {
    let (s, c) = psi.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// The quarter turn `E` applied to `v`.
fn quarter_turn(v: Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-v[1], v[0])
}

impl PlatformRobot {
    /// Checks `desc`: an error names the branch and field, or the platform's field.
    pub fn new(desc: PlatformDescription) -> Result<Self, ModelError> {
        let k = desc.branches.len();
        if !(3..=super::MAX_BRANCHES).contains(&k) {
            return Err(ModelError::BadRobotParameter {
                field: "branches",
                reason: format!(
                    "a platform robot has 3 to {} branches, got {k}",
                    super::MAX_BRANCHES
                ),
            });
        }
        for (i, b) in desc.branches.iter().enumerate() {
            b.links.validate(i)?;
            if !b.attach.iter().all(|v| v.is_finite()) {
                return Err(ModelError::NonFinite {
                    what: "branches.attach",
                });
            }
        }
        check_platform(&desc)?;
        Ok(Self { desc })
    }

    /// The description it was made from.
    pub fn description(&self) -> &PlatformDescription {
        &self.desc
    }

    /// The number of branches `k` (= the number of actuators).
    pub fn k(&self) -> usize {
        self.desc.branches.len()
    }

    /// The branches.
    pub fn branches(&self) -> &[PlatformBranch] {
        &self.desc.branches
    }

    /// The platform's mass properties.
    pub fn platform(&self) -> &Platform {
        &self.desc.platform
    }

    /// Gravity as a vector, m/s^2.
    pub fn gravity_vec(&self) -> Vector2<f64> {
        Vector2::from(self.desc.gravity)
    }

    /// Viscous joint damping.
    pub fn damping(&self) -> JointDamping {
        self.desc.damping
    }

    /// The same robot under `gravity` (m/s^2, finite): the engine builder gives the robot the
    /// world's gravity turned into its frame.
    pub fn with_gravity(&self, gravity: [f64; 2]) -> Result<Self, ModelError> {
        let mut desc = self.desc.clone();
        desc.gravity = gravity;
        Self::new(desc)
    }

    /// The branches as open chains: a point-robot description of the same links, gravity and
    /// damping without the loop closure (what the engine builder inserts before it closes every
    /// branch on the platform).
    pub fn chains(&self) -> Result<super::Robot, ModelError> {
        super::Robot::new(super::RobotDescription {
            branches: self.desc.branches.iter().map(|b| b.links.clone()).collect(),
            gravity: self.desc.gravity,
            payload: None,
            damping: self.desc.damping,
        })
    }

    /// The same robot carrying a point payload of `mass` kg (finite, >= 0) at the platform's
    /// origin: the platform's mass, centre of mass and inertia about it combined (parallel
    /// axes).
    pub fn with_payload(&self, mass: f64) -> Result<Self, ModelError> {
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(ModelError::BadRobotParameter {
                field: "payload.mass",
                reason: format!("must be finite and >= 0 kg, got {mass}"),
            });
        }
        let mut desc = self.desc.clone();
        let p = &mut desc.platform;
        let m = p.mass + mass;
        let com = Vector2::from(p.com) * (p.mass / m);
        p.inertia +=
            p.mass * (Vector2::from(p.com) - com).norm_squared() + mass * com.norm_squared();
        p.com = [com[0], com[1]];
        p.mass = m;
        Self::new(desc)
    }

    /// The platform's centre of mass in the world at pose `x`, m.
    pub fn platform_com(&self, x: &PlatformPose) -> Vector2<f64> {
        Vector2::new(x[0], x[1]) + rotation(x[2]) * Vector2::from(self.desc.platform.com)
    }

    /// The world velocity of a point fixed on the platform at `r` (platform frame, m) under the
    /// twist `xdot`: `v + psi' E R(psi) r`.
    pub fn platform_point_velocity(
        &self,
        r: &Vector2<f64>,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
    ) -> Vector2<f64> {
        Vector2::new(xdot[0], xdot[1]) + xdot[2] * quarter_turn(rotation(x[2]) * r)
    }

    /// Branch i's attachment point in the world at pose `x`: `(x, y) + R(psi) c_i`.
    pub fn attachment_point(&self, i: usize, x: &PlatformPose) -> Vector2<f64> {
        let c = Vector2::from(self.desc.branches[i].attach);
        Vector2::new(x[0], x[1]) + rotation(x[2]) * c
    }

    /// Inverse kinematics in every branch's working mode, with `W` and `S` (closed form).
    pub fn ik(&self, x: &PlatformPose) -> Result<PlatformMotion, ModelError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "platform pose",
            });
        }
        let k = self.k();
        let mut m = PlatformMotion {
            theta: Vec::with_capacity(k),
            phi: Vec::with_capacity(k),
            w: TaskMatrix::zeros(2 * k),
            s: TaskMatrix::zeros(k),
        };
        for i in 0..k {
            let links = &self.desc.branches[i].links;
            let (theta, phi) = links.ik(&self.attachment_point(i, x), i)?;
            let wi = links.inverse_jacobian(theta, phi, i)? * self.g_matrix(i, x[2]);
            m.w.set_row(i, &wi.row(0));
            m.w.set_row(k + i, &wi.row(1));
            m.s.set_row(i, &wi.row(0));
            m.theta.push(theta);
            m.phi.push(phi);
        }
        Ok(m)
    }

    /// `S` (k x 3) at measured joint angles `q` and platform orientation `psi` (rad): row i is
    /// the first row of `J_i(q_i)^-1 G_i(psi)`. With estimated kinematics this is the neural
    /// PD's `S-hat`, eq. (18), evaluated where the sensors say the robot is.
    pub fn s_at(&self, q: &super::Configuration, psi: f64) -> Result<TaskMatrix, ModelError> {
        if q.n() != self.k() {
            return Err(ModelError::BadRobotParameter {
                field: "q",
                reason: format!("{} branches measured, the robot has {}", q.n(), self.k()),
            });
        }
        let mut s = TaskMatrix::zeros(self.k());
        for (i, br) in self.desc.branches.iter().enumerate() {
            let wi = br.links.inverse_jacobian(q.theta(i), q.phi(i), i)? * self.g_matrix(i, psi);
            s.set_row(i, &wi.row(0));
        }
        Ok(s)
    }

    /// `G_i = [I_2 | E R(psi) c_i]`: branch i's tip velocity from the platform's twist.
    fn g_matrix(&self, i: usize, psi: f64) -> nalgebra::Matrix2x3<f64> {
        let arm = quarter_turn(rotation(psi) * Vector2::from(self.desc.branches[i].attach));
        nalgebra::Matrix2x3::new(1.0, 0.0, arm[0], 0.0, 1.0, arm[1])
    }

    /// `W'` (2k x 3) at pose `x` moving at `xdot`: per branch `J_i^-1 (G_i' - J_i' W_i)`,
    /// with `G_i' = [0 | -R(psi) c_i psi']`.
    pub fn w_dot(&self, x: &PlatformPose, xdot: &Vector3<f64>) -> Result<TaskMatrix, ModelError> {
        self.w_dot_at(&self.ik(x)?, x, xdot)
    }

    /// As [`Self::w_dot`], from the motion [`Self::ik`] already found at `x`.
    pub fn w_dot_at(
        &self,
        m: &PlatformMotion,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
    ) -> Result<TaskMatrix, ModelError> {
        let k = self.k();
        let mut w_dot = TaskMatrix::zeros(2 * k);
        for i in 0..k {
            let links = &self.desc.branches[i].links;
            let (theta, phi) = (m.theta[i], m.phi[i]);
            let wi = m.branch_w(i);
            let rates = wi * xdot;
            let j_dot = branch_jacobian_rate(links, theta, phi, rates[0], rates[1]);
            let arm = rotation(x[2]) * Vector2::from(self.desc.branches[i].attach);
            let g_dot = nalgebra::Matrix2x3::new(0.0, 0.0, -arm[0], 0.0, 0.0, -arm[1]) * xdot[2];
            let wdi = links.inverse_jacobian(theta, phi, i)? * (g_dot - j_dot * wi);
            w_dot.set_row(i, &wdi.row(0));
            w_dot.set_row(k + i, &wdi.row(1));
        }
        Ok(w_dot)
    }

    /// The pose whose actuated angles are `theta`, by Gauss-Newton from `start` (the last
    /// solution): `dX = (S^T S)^-1 S^T (theta - theta(X))`. An error when a branch cannot
    /// reach, `S` loses rank on the way, or it does not converge in [`FK_MAX_ITERATIONS`].
    pub fn fk_near(&self, theta: &[f64], start: &PlatformPose) -> Result<PlatformPose, ModelError> {
        if theta.len() != self.k() || !theta.iter().all(|t| t.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "actuated angles",
            });
        }
        let mut x = *start;
        for _ in 0..FK_MAX_ITERATIONS {
            let m = self.ik(&x)?;
            let residual = nalgebra::DVector::from_iterator(
                self.k(),
                theta
                    .iter()
                    .zip(&m.theta)
                    .map(|(want, have)| super::wrap_to_pi(want - have)),
            );
            if residual.amax() < FK_TOLERANCE {
                return Ok(x);
            }
            let normal = m.s.transpose() * &m.s;
            let step = normal.try_inverse().ok_or_else(|| ModelError::NoAssembly {
                reason: "S lost rank on the way (a platform singularity)".into(),
            })? * (m.s.transpose() * residual);
            x += step;
        }
        Err(ModelError::NoAssembly {
            reason: format!("Newton did not converge in {FK_MAX_ITERATIONS} steps"),
        })
    }

    /// The length that makes the task coordinates commensurable: the mean distance of the
    /// attachment points from the platform's origin, m. A rotation `psi` moves the attachment
    /// points by about `L psi`, so norms, gains and tolerances of the platform treat
    /// `(x, y, L psi)`, all in metres.
    pub fn characteristic_length(&self) -> f64 {
        let b = &self.desc.branches;
        b.iter()
            .map(|b| Vector2::from(b.attach).norm())
            .sum::<f64>()
            / b.len() as f64
    }

    /// The platform singularity measure: the smallest singular value of `S diag(1, 1, 1/L)`
    /// over its largest ([`Self::characteristic_length`] `L`; 1 is isotropic, 0 where `S`
    /// loses rank: the platform moves with the actuators locked).
    pub fn platform_conditioning(&self, m: &PlatformMotion) -> f64 {
        let mut scaled = m.s.clone();
        let l = self.characteristic_length();
        scaled.column_mut(2).scale_mut(1.0 / l);
        let sv = scaled.singular_values();
        let max = sv.max();
        if max > 0.0 { sv.min() / max } else { 0.0 }
    }
}

/// `J_i'` of a two-link branch moving at `(theta', phi')`.
fn branch_jacobian_rate(
    links: &Branch,
    theta: f64,
    phi: f64,
    theta_dot: f64,
    phi_dot: f64,
) -> Matrix2<f64> {
    let (s1, c1) = theta.sin_cos();
    let (s12, c12) = (theta + phi).sin_cos();
    let w12 = theta_dot + phi_dot;
    Matrix2::new(
        -links.a * c1 * theta_dot - links.b * c12 * w12,
        -links.b * c12 * w12,
        -links.a * s1 * theta_dot - links.b * s12 * w12,
        -links.b * s12 * w12,
    )
}

fn check_platform(desc: &PlatformDescription) -> Result<(), ModelError> {
    let p = &desc.platform;
    let bad = |field, reason: &str| ModelError::BadRobotParameter {
        field,
        reason: reason.to_string(),
    };
    if !(p.mass.is_finite() && p.mass > 0.0) {
        return Err(bad("platform.mass", "must be a positive number of kg"));
    }
    if !(p.inertia.is_finite() && p.inertia > 0.0) {
        return Err(bad(
            "platform.inertia",
            "must be a positive number of kg m^2",
        ));
    }
    if !p.com.iter().all(|v| v.is_finite()) {
        return Err(bad("platform.com", "must be finite (m, platform frame)"));
    }
    if !desc.gravity.iter().all(|v| v.is_finite()) {
        return Err(bad("gravity", "must be finite (m/s^2)"));
    }
    for (field, v) in [
        ("damping.active", desc.damping.active),
        ("damping.passive", desc.damping.passive),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(field, "must be finite and >= 0 (N m s/rad)"));
        }
    }
    let attach: Vec<SVector<f64, 2>> = desc
        .branches
        .iter()
        .map(|b| Vector2::from(b.attach))
        .collect();
    for (i, a) in attach.iter().enumerate() {
        if attach[..i].iter().any(|b| (a - b).norm() < 1e-9) {
            return Err(bad(
                "branches.attach",
                "two branches share an attachment point (the platform would turn freely)",
            ));
        }
    }
    Ok(())
}

/// Link geometry and inertia of Table I for a platform branch at `base`, attached at `attach`.
fn table_i_platform_branch(base: [f64; 2], attach: [f64; 2]) -> PlatformBranch {
    PlatformBranch {
        links: super::table_i_branch(base, super::ElbowMode::Positive),
        attach,
    }
}

/// `n` points on a circle of `radius` (m), the first at `start` (rad).
fn on_circle(n: usize, radius: f64, start: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            let a = start + std::f64::consts::TAU * i as f64 / n as f64;
            [radius * a.cos(), radius * a.sin()]
        })
        .collect()
}

/// The platform of both presets: 0.3 kg, centre of mass at its origin, 1.5e-4 kg m^2 (a disc
/// of radius 0.03 m).
const PRESET_PLATFORM: Platform = Platform {
    mass: 0.3,
    com: [0.0, 0.0],
    inertia: 1.5e-4,
};

fn preset(bases: Vec<[f64; 2]>, attach: Vec<[f64; 2]>) -> PlatformRobot {
    let branches = bases
        .into_iter()
        .zip(attach)
        .map(|(b, c)| table_i_platform_branch(b, c))
        .collect();
    PlatformRobot {
        desc: PlatformDescription {
            branches,
            platform: PRESET_PLATFORM,
            gravity: super::STANDARD_GRAVITY,
            damping: JointDamping::default(),
        },
    }
}

impl PlatformRobot {
    /// The symmetric 3-RRR (exactly actuated): Table I links from base points on a circle of
    /// 0.15 m at 90, 210 and 330 degrees, attached at 0.04 m from the platform's origin at the
    /// same angles; home pose `(0, 0, 0)`.
    pub fn three_rrr() -> Self {
        let start = std::f64::consts::FRAC_PI_2;
        preset(on_circle(3, 0.15, start), on_circle(3, 0.04, start))
    }

    /// The redundantly actuated 4-RRR (four actuators, three degrees of freedom) of the square
    /// layout: Table I links from the corners of a square of half side 0.12 m, attached at the
    /// corners of a square of half side 0.03 m on the platform; home pose `(0, 0, 0)`.
    pub fn four_rrr() -> Self {
        let start = std::f64::consts::FRAC_PI_4;
        let corner = |half: f64| on_circle(4, half * std::f64::consts::SQRT_2, start);
        preset(corner(0.12), corner(0.03))
    }
}
