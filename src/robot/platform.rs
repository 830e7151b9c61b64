//! Robots with a moving platform: k >= 3 RRR branches from base points `A_i`, each ending in a
//! revolute joint at an attachment point `c_i` given in the platform frame, so that the task
//! coordinates are the platform's pose `X = (x, y, psi)` (m, m, rad). The 3-RRR (k = 3,
//! exactly actuated) and the redundantly actuated 4-RRR (k = 4) are the presets.
//!
//! Kinematics (the platform analogue of eqs. 1-3): with `R(psi)` the platform's rotation and
//! `E` the quarter turn, branch i's tip must be at `P_i(X) = (x, y) + R(psi) c_i`; its angles
//! follow in closed form from the two-link inverse kinematics, and its rates from
//! `J_i q_i' = G_i X'` with `G_i = [I_2 | E R(psi) c_i]`, so `W_i = J_i^-1 G_i` (2 x 3) and
//! `W_i' = J_i^-1 (G_i' - J_i' W_i)`. This is the platform's [`Mechanism`]: `S`, the joint
//! rates, the task-space model and every law are the crate's generic ones at `D = 3`.

use super::branch_kinematics::check_regular;
use super::platform_kinematics::{
    PlatformMass, platform_columns_of, platform_motion, platform_s_row, platform_terms_of,
    point_at, quarter_turn, rotation_of,
};
use super::{
    ActuationJacobian, Branch, BranchMotion, BranchTrig, EndEffectorList, EndEffectorTerms,
    JointDamping, MAX_BRANCHES, Mechanism, ModelError, RobotKind,
};
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// A platform pose `(x, y, psi)`: m, m, rad.
pub type PlatformPose = Vector3<f64>;

/// The rigid platform: its mass, centre of mass (platform frame) and inertia about it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Platform {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the platform frame, m.
    #[serde(default, deserialize_with = "super::exact::array")]
    pub com: [f64; 2],
    /// Inertia about the centre of mass, kg m^2.
    pub inertia: f64,
}

/// One RRR branch of a platform robot: its two links (as a point robot's branch) and where its
/// last joint sits on the platform. Written as one table: a point robot's branch fields and
/// `attach`, any other field refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "super::BranchSpec", into = "super::BranchSpec")]
pub struct PlatformBranch {
    /// The two links, base point and elbow mode.
    pub links: Branch,
    /// The attachment point `c_i` in the platform frame, m.
    pub attach: [f64; 2],
}

impl TryFrom<super::BranchSpec> for PlatformBranch {
    type Error = String;
    fn try_from(b: super::BranchSpec) -> Result<Self, String> {
        let attach = b
            .attach
            .ok_or("a platform robot's branch needs `attach` (m)")?;
        Ok(Self {
            links: b.links(),
            attach,
        })
    }
}

impl From<PlatformBranch> for super::BranchSpec {
    fn from(p: PlatformBranch) -> Self {
        Self::of_platform(&p)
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
    #[serde(deserialize_with = "super::exact::array")]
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
    /// Every branch's links, as [`Mechanism::branches`] gives them.
    links: Vec<Branch>,
    /// [`PlatformRobot::characteristic_length`].
    length: f64,
}

/// The most Newton steps of [`PlatformRobot::fk_gauss_newton`].
pub const FK_MAX_ITERATIONS: usize = 50;

/// [`PlatformRobot::fk_gauss_newton`] stops when the actuated angles agree to this, rad.
pub const FK_TOLERANCE: f64 = 1e-12;

/// `R(psi)`, its sine and cosine by libm (as every lane of [`super::PlatformLanes`] finds them).
pub(crate) fn rotation(psi: f64) -> Matrix2<f64> {
    rotation_of(psi.sin_cos())
}

impl PlatformRobot {
    /// Checks `desc`: an error names the branch and field, or the platform's field.
    pub fn new(desc: PlatformDescription) -> Result<Self, ModelError> {
        let k = desc.branches.len();
        if !(3..=MAX_BRANCHES).contains(&k) {
            return Err(ModelError::BadRobotParameter {
                field: "branches",
                reason: format!("a platform robot has 3 to {MAX_BRANCHES} branches, got {k}"),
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
        Ok(Self::trusted(desc))
    }

    /// A robot from a description known to be valid.
    fn trusted(desc: PlatformDescription) -> Self {
        let links = desc.branches.iter().map(|b| b.links.clone()).collect();
        let length = desc
            .branches
            .iter()
            .map(|b| Vector2::from(b.attach).norm())
            .sum::<f64>()
            / desc.branches.len() as f64;
        Self {
            desc,
            links,
            length,
        }
    }

    /// The description it was made from.
    pub fn description(&self) -> &PlatformDescription {
        &self.desc
    }

    /// The branches as written: links and attachment points.
    pub fn platform_branches(&self) -> &[PlatformBranch] {
        &self.desc.branches
    }

    /// The platform's mass properties.
    pub fn platform(&self) -> &Platform {
        &self.desc.platform
    }

    /// The branches as open chains: a point-robot description of the same links, gravity and
    /// damping without the loop closure (what the engine builder inserts before it closes every
    /// branch on the platform).
    pub fn chains(&self) -> Result<super::Robot, ModelError> {
        super::Robot::new(super::RobotDescription {
            branches: self.links.clone(),
            gravity: self.desc.gravity,
            payload: None,
            damping: self.desc.damping,
        })
    }

    /// The platform's centre of mass in the world at pose `x`, m.
    pub fn platform_com(&self, x: &PlatformPose) -> Vector2<f64> {
        point_at(x, &rotation(x[2]), &Vector2::from(self.desc.platform.com))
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
        point_at(
            x,
            &rotation(x[2]),
            &Vector2::from(self.desc.branches[i].attach),
        )
    }

    /// Branch i's attachment point `c_i` in the platform's frame, m.
    fn attach(&self, i: usize) -> Vector2<f64> {
        Vector2::from(self.desc.branches[i].attach)
    }

    /// The platform's mass properties as the kernels read them.
    pub(crate) fn mass_properties(&self) -> PlatformMass<f64> {
        let p = &self.desc.platform;
        PlatformMass {
            mass: p.mass,
            com: Vector2::from(p.com),
            inertia: p.inertia,
        }
    }

    /// The length that makes the task coordinates commensurable: the mean distance of the
    /// attachment points from the platform's origin, m. A rotation `psi` moves the attachment
    /// points by about `L psi`, so norms, gains and tolerances of the platform treat
    /// `(x, y, L psi)`, all in metres.
    pub fn characteristic_length(&self) -> f64 {
        self.length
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

    /// The pose whose actuated angles are `theta`, by Gauss-Newton from `start` (the last
    /// solution): `dX = (S^T S)^-1 S^T (theta - theta(X))`. An error when a branch cannot
    /// reach, `S` loses rank on the way, or it does not converge in [`FK_MAX_ITERATIONS`].
    pub fn fk_gauss_newton(
        &self,
        theta: &[f64],
        start: &PlatformPose,
    ) -> Result<PlatformPose, ModelError> {
        let k = self.n();
        if theta.len() != k || !theta.iter().all(|t| t.is_finite()) {
            return Err(ModelError::NonFinite {
                what: "actuated angles",
            });
        }
        let mut x = *start;
        let mut trig = [BranchTrig::default(); MAX_BRANCHES];
        for _ in 0..FK_MAX_ITERATIONS {
            self.ik_trig(&x, &mut trig[..k])?;
            let mut residual = [0.0; MAX_BRANCHES];
            for (r, (want, t)) in residual.iter_mut().zip(theta.iter().zip(&trig[..k])) {
                *r = super::wrap_to_pi(want - t.angles().0);
            }
            if residual[..k].iter().all(|r| r.abs() < FK_TOLERANCE) {
                return Ok(x);
            }
            let s = self.s_from_trig(&trig[..k], &x)?;
            let step = super::small_inverse(&s.sts()).ok_or_else(|| ModelError::NoAssembly {
                reason: "S lost rank on the way (a platform singularity)".into(),
            })? * s.st_mul(&residual[..k]);
            x += step;
        }
        Err(ModelError::NoAssembly {
            reason: format!("Newton did not converge in {FK_MAX_ITERATIONS} steps"),
        })
    }
}

/// The platform's own `M_p`, `C_p`, `G_p` at `(x, xdot)` (see [`platform_terms_of`]).
fn platform_terms(
    robot: &PlatformRobot,
    x: &PlatformPose,
    xdot: &Vector3<f64>,
) -> EndEffectorTerms<3> {
    platform_terms_of(
        &robot.mass_properties(),
        &rotation(x[2]),
        xdot[2],
        &robot.gravity_vec(),
    )
}

/// The platform robot: branch i's tip at its attachment point `(x, y) + R(psi) c_i`, the
/// platform's mass, centre of mass and inertia in the end effector's terms.
impl Mechanism<3> for PlatformRobot {
    const KIND: RobotKind = RobotKind::Platform;
    type Lanes<T: super::Real> = super::PlatformLanes<T>;

    fn branches(&self) -> &[Branch] {
        &self.links
    }
    fn gravity_vec(&self) -> Vector2<f64> {
        Vector2::from(self.desc.gravity)
    }
    fn damping(&self) -> JointDamping {
        self.desc.damping
    }
    fn tip(&self, i: usize, x: &PlatformPose) -> Vector2<f64> {
        self.attachment_point(i, x)
    }
    fn attachment(&self, i: usize, x: &PlatformPose) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        let c = Vector2::from(self.desc.branches.get(i)?.attach);
        Some((c, rotation(x[2])))
    }
    fn motions_from_trig(
        &self,
        trig: &[BranchTrig],
        x: &PlatformPose,
        xdot: &Vector3<f64>,
        out: &mut [BranchMotion<3>],
    ) -> Result<(), ModelError> {
        let rot = rotation(x[2]);
        for (i, (br, t)) in self.links.iter().zip(trig).enumerate() {
            check_regular(t.sp, i)?;
            out[i] = platform_motion(br, t, (&rot, &self.attach(i)), xdot);
        }
        Ok(())
    }
    fn s_from_trig(
        &self,
        trig: &[BranchTrig],
        x: &PlatformPose,
    ) -> Result<ActuationJacobian<3>, ModelError> {
        let rot = rotation(x[2]);
        let mut s = ActuationJacobian::zeros(self.n());
        for (i, (br, t)) in self.links.iter().zip(trig).enumerate() {
            check_regular(t.sp, i)?;
            s.rows[i] = platform_s_row(br, t, (&rot, &self.attach(i)));
        }
        Ok(s)
    }
    fn outline(&self, x: &PlatformPose) -> Vec<Vector2<f64>> {
        let mut pts: Vec<Vector2<f64>> =
            (0..self.n()).map(|i| self.attachment_point(i, x)).collect();
        if let Some(first) = pts.first().copied() {
            pts.push(first);
        }
        pts
    }
    fn end_effector(&self, x: &PlatformPose, xdot: &Vector3<f64>) -> EndEffectorTerms<3> {
        platform_terms(self, x, xdot)
    }
    fn end_effector_potential(&self, x: &PlatformPose) -> f64 {
        -self.desc.platform.mass * self.gravity_vec().dot(&self.platform_com(x))
    }
    fn task_scale(&self) -> Vector3<f64> {
        Vector3::new(1.0, 1.0, self.length)
    }
    fn fk_near(&self, theta: &[f64], guess: &PlatformPose) -> Result<PlatformPose, ModelError> {
        self.fk_gauss_newton(theta, guess)
    }
    fn with_added_payload(&self, mass: f64) -> Result<Self, ModelError> {
        self.with_payload(mass)
    }
    fn with_gravity(&self, g: [f64; 2]) -> Result<Self, ModelError> {
        let mut desc = self.desc.clone();
        desc.gravity = g;
        Self::new(desc)
    }
    fn with_damping(&self, damping: JointDamping) -> Result<Self, ModelError> {
        let mut desc = self.desc.clone();
        desc.damping = damping;
        Self::new(desc)
    }
    fn end_effector_parameters(&self) -> EndEffectorList<f64> {
        let p = &self.desc.platform;
        let r = Vector2::from(p.com);
        EndEffectorList {
            values: [
                p.mass,
                p.mass * r[0],
                p.mass * r[1],
                p.inertia + p.mass * r.norm_squared(),
            ],
            count: 4,
        }
    }
    fn end_effector_columns(
        &self,
        x: &PlatformPose,
        xdot: &Vector3<f64>,
        xr: (&Vector3<f64>, &Vector3<f64>),
    ) -> EndEffectorList<Vector3<f64>> {
        EndEffectorList {
            values: platform_columns_of(&rotation(x[2]), xdot[2], xr, &self.gravity_vec()),
            count: 4,
        }
    }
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
    let attach: Vec<Vector2<f64>> = desc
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
    PlatformRobot::trusted(PlatformDescription {
        branches,
        platform: PRESET_PLATFORM,
        gravity: super::STANDARD_GRAVITY,
        damping: JointDamping::default(),
    })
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
