//! What `[robot]` and `[estimate]` say for each kind of robot: the only part of a scene that
//! differs per kind ([`SceneRobot`]). Which kind a scene is comes from `robot.kind`, its preset,
//! or a `[robot.platform]` table ([`kind_of`]); everything else in the scene format is the same
//! for every kind.

use super::SceneError;
use super::build::{field, model_error};
use super::spec::{BranchSpec, EstimateSpec, RobotSpec};
use crate::engine::{BasePose, EngineRobot};
use crate::robot::{
    Branch, Mechanism, PRESET_NAMES, PlatformBranch, PlatformDescription, PlatformRobot, Robot,
    RobotDescription, RobotKind, STANDARD_GRAVITY,
};

/// The names `[robot] preset` takes for a platform robot.
pub const PLATFORM_PRESETS: [&str; 2] = ["three_rrr", "four_rrr"];

/// A kind of robot as a scene describes it.
pub trait SceneRobot<const D: usize>: EngineRobot<D> + super::registry::RegistryKind<D> {
    /// The robot `[robot]` describes.
    fn from_spec(spec: &RobotSpec) -> Result<Self, SceneError>;
    /// The controller's kinematics: this robot changed as `[estimate]` says.
    fn estimate(&self, spec: &EstimateSpec) -> Result<Self, SceneError>;
    /// Its description as JSON (a recording's settings).
    fn described(&self) -> serde_json::Value;
    /// The robot written out as `[robot]` (no preset: every branch, the platform, gravity,
    /// damping, the payload), as sweeps change it.
    fn write_out(&self) -> RobotSpec;
    /// The scene of this kind inside `scene`, or the kind it is of instead.
    fn from_any(scene: super::AnyScene) -> Result<super::Prepared<Self, D>, RobotKind>;
    /// The scene of this kind `scene` is, if it is of this kind.
    fn of_any(scene: &super::AnyScene) -> Option<&super::Prepared<Self, D>>;
}

/// The kind of robot `[robot]` describes: `kind` when given (checked against the preset and
/// the tables), else the preset's, else `platform` with a `platform` table or attachment
/// points, else `point`.
pub fn kind_of(spec: &RobotSpec) -> Result<RobotKind, SceneError> {
    let by_preset = match spec.preset.as_deref() {
        None => None,
        Some(p) if PRESET_NAMES.contains(&p) => Some(RobotKind::Point),
        Some(p) if PLATFORM_PRESETS.contains(&p) => Some(RobotKind::Platform),
        Some(p) => {
            return Err(field(
                "robot.preset",
                format!(
                    "unknown preset `{p}` (point robots: {}; platform robots: {})",
                    PRESET_NAMES.join(", "),
                    PLATFORM_PRESETS.join(", ")
                ),
            ));
        }
    };
    let attached = spec.branches.iter().flatten().any(|b| b.attach.is_some());
    let by_tables = (spec.platform.is_some() || attached).then_some(RobotKind::Platform);
    let kind = spec
        .kind
        .or(by_preset)
        .or(by_tables)
        .unwrap_or(RobotKind::Point);
    if let Some(p) = by_preset.filter(|p| *p != kind) {
        return Err(field(
            "robot.preset",
            format!(
                "`{}` is a {p} robot, but robot.kind is `{kind}`",
                spec.preset.as_deref().unwrap_or_default()
            ),
        ));
    }
    if kind == RobotKind::Point && spec.platform.is_some() {
        return Err(field("robot.platform", "a point robot has no platform"));
    }
    Ok(kind)
}

/// The base pose, finite and within a turn.
fn check_base_pose(base: &BasePose) -> Result<(), SceneError> {
    BasePose::new(base.translation, base.angle).map_err(|_| {
        let which = match base.angle.is_finite() {
            true => "translation",
            false => "angle",
        };
        field(
            format!("robot.base_pose.{which}"),
            "must be finite (m, rad)",
        )
    })?;
    super::build::radians("robot.base_pose.angle", base.angle)
}

/// Every branch a point robot's: no attachment point.
fn point_links(branches: &[BranchSpec], at: &str) -> Result<Vec<Branch>, SceneError> {
    branches
        .iter()
        .enumerate()
        .map(|(i, b)| match b.attach {
            Some(_) => Err(field(
                format!("{at}[{i}].attach"),
                "a point robot's branches meet at the end effector: no attachment point",
            )),
            None => Ok(b.links()),
        })
        .collect()
}

/// Every branch a platform robot's: each with its attachment point.
fn platform_links(branches: &[BranchSpec], at: &str) -> Result<Vec<PlatformBranch>, SceneError> {
    branches
        .iter()
        .enumerate()
        .map(|(i, b)| match b.attach {
            Some(attach) => Ok(PlatformBranch {
                links: b.links(),
                attach,
            }),
            None => Err(field(
                format!("{at}[{i}].attach"),
                "missing: a platform robot's branch needs its attachment point (platform frame, m)",
            )),
        })
        .collect()
}

/// `relative_error`, a fraction in (-1, 1].
fn relative_error(spec: &EstimateSpec) -> Result<f64, SceneError> {
    let e = spec.relative_error.unwrap_or(0.0);
    if !(e.is_finite() && e > -1.0 && e <= 1.0) {
        return Err(field(
            "estimate.relative_error",
            format!("must be a fraction in (-1, 1] (0.1 is 10 %), got {e}"),
        ));
    }
    Ok(e)
}

/// A per-branch list of `n` entries, or the error at `path`.
fn per_branch<'a, T>(
    list: &'a Option<Vec<T>>,
    n: usize,
    path: &str,
) -> Result<Option<&'a [T]>, SceneError> {
    match list {
        Some(l) if l.len() != n => Err(field(path, format!("needs {n} entries, got {}", l.len()))),
        Some(l) => Ok(Some(l)),
        None => Ok(None),
    }
}

/// The links changed as `[estimate]` says: every length scaled, then the given lengths and
/// base points.
fn estimated_links(links: &mut [Branch], spec: &EstimateSpec) -> Result<(), SceneError> {
    let scale = 1.0 + relative_error(spec)?;
    let n = links.len();
    for br in links.iter_mut() {
        br.a *= scale;
        br.b *= scale;
        br.a_c *= scale;
        br.b_c *= scale;
    }
    if let Some(l) = per_branch(&spec.lengths, n, "estimate.lengths")? {
        for (br, [a, b]) in links.iter_mut().zip(l) {
            br.a_c *= a / br.a;
            br.b_c *= b / br.b;
            br.a = *a;
            br.b = *b;
        }
    }
    if let Some(bases) = per_branch(&spec.bases, n, "estimate.bases")? {
        for (br, p) in links.iter_mut().zip(bases) {
            br.base = *p;
        }
    }
    Ok(())
}

/// The branches `estimate.branches` gives instead of the truth's, `n` of them.
fn estimate_branches(spec: &EstimateSpec, n: usize) -> Result<Option<&[BranchSpec]>, SceneError> {
    let branches = per_branch(&spec.branches, n, "estimate.branches")?;
    if branches.is_none() && spec.payload.is_some() {
        return Err(field("estimate.payload", "only with `estimate.branches`"));
    }
    if branches.is_none() && spec.platform.is_some() {
        return Err(field("estimate.platform", "only with `estimate.branches`"));
    }
    Ok(branches)
}

/// `[robot]` written out from its parts.
fn written(
    kind: RobotKind,
    branches: Vec<BranchSpec>,
    platform: Option<crate::robot::Platform>,
    (gravity, damping): ([f64; 2], crate::robot::JointDamping),
    payload: Option<crate::robot::Payload>,
) -> RobotSpec {
    RobotSpec {
        kind: Some(kind),
        branches: Some(branches),
        platform,
        gravity: Some(gravity),
        payload,
        damping: Some(damping),
        ..RobotSpec::default()
    }
}

impl SceneRobot<2> for Robot {
    fn from_spec(spec: &RobotSpec) -> Result<Self, SceneError> {
        let mut robot = match (&spec.preset, &spec.branches) {
            (Some(name), None) => Robot::preset(name)
                .ok_or_else(|| field("robot.preset", format!("unknown preset `{name}`")))?
                .into_description(),
            (None, Some(branches)) => RobotDescription {
                branches: point_links(branches, "robot.branches")?,
                gravity: STANDARD_GRAVITY,
                payload: None,
                damping: Default::default(),
            },
            (Some(_), Some(_)) => {
                return Err(field(
                    "robot",
                    "give either `preset` or `branches`, not both",
                ));
            }
            (None, None) => return Err(field("robot", "needs `preset` or `branches`")),
        };
        if let Some(g) = spec.gravity {
            robot.gravity = g;
        }
        if spec.payload.is_some() {
            robot.payload = spec.payload.clone();
        }
        if let Some(d) = spec.damping {
            robot.damping = d;
        }
        check_base_pose(&spec.base_pose)?;
        Robot::new(robot).map_err(|e| model_error("robot", e))
    }

    fn estimate(&self, spec: &EstimateSpec) -> Result<Self, SceneError> {
        if spec.attach.is_some() {
            return Err(field(
                "estimate.attach",
                "a point robot has no attachment points",
            ));
        }
        if spec.platform.is_some() {
            return Err(field("estimate.platform", "a point robot has no platform"));
        }
        let mut est = self.description().clone();
        if let Some(branches) = estimate_branches(spec, self.n())? {
            est.branches = point_links(branches, "estimate.branches")?;
            est.payload = spec.payload.clone();
        }
        estimated_links(&mut est.branches, spec)?;
        if let Some(d) = spec.damping {
            est.damping = d;
        }
        Robot::new(est).map_err(|e| model_error("estimate", e))
    }

    fn described(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or_default()
    }

    fn from_any(scene: super::AnyScene) -> Result<super::Prepared<Self, 2>, RobotKind> {
        match scene {
            super::AnyScene::Point(p) => Ok(p),
            other => Err(other.kind()),
        }
    }

    fn of_any(scene: &super::AnyScene) -> Option<&super::Prepared<Self, 2>> {
        match scene {
            super::AnyScene::Point(p) => Some(p),
            super::AnyScene::Platform(_) => None,
        }
    }

    fn write_out(&self) -> RobotSpec {
        let d = self.description();
        written(
            RobotKind::Point,
            d.branches.iter().map(BranchSpec::of).collect(),
            None,
            (d.gravity, d.damping),
            d.payload.clone(),
        )
    }
}

impl SceneRobot<3> for PlatformRobot {
    fn from_spec(spec: &RobotSpec) -> Result<Self, SceneError> {
        let mut desc: PlatformDescription = match (&spec.preset, &spec.branches, &spec.platform) {
            (Some(p), None, None) => match p.as_str() {
                "three_rrr" => PlatformRobot::three_rrr(),
                "four_rrr" => PlatformRobot::four_rrr(),
                other => {
                    return Err(field("robot.preset", format!("unknown preset `{other}`")));
                }
            }
            .description()
            .clone(),
            (None, Some(branches), Some(platform)) => PlatformDescription {
                branches: platform_links(branches, "robot.branches")?,
                platform: platform.clone(),
                gravity: STANDARD_GRAVITY,
                damping: Default::default(),
            },
            (Some(_), _, _) => {
                return Err(field(
                    "robot.preset",
                    "give a preset or the branches and the platform, not both",
                ));
            }
            (None, None, _) => return Err(field("robot", "needs `preset` or `branches`")),
            (None, Some(_), None) => {
                return Err(field(
                    "robot.platform",
                    "missing: a platform robot written out needs its platform (mass, com, \
                     inertia)",
                ));
            }
        };
        if let Some(g) = spec.gravity {
            desc.gravity = g;
        }
        if let Some(d) = spec.damping {
            desc.damping = d;
        }
        check_base_pose(&spec.base_pose)?;
        let robot = PlatformRobot::new(desc).map_err(|e| model_error("robot", e))?;
        match &spec.payload {
            Some(p) => robot
                .with_payload(p.mass)
                .map_err(|e| model_error("robot", e)),
            None => Ok(robot),
        }
    }

    fn estimate(&self, spec: &EstimateSpec) -> Result<Self, SceneError> {
        let mut desc = self.description().clone();
        let n = desc.branches.len();
        if let Some(branches) = estimate_branches(spec, n)? {
            desc.branches = platform_links(branches, "estimate.branches")?;
            if let Some(p) = &spec.platform {
                desc.platform = p.clone();
            }
        }
        let mut links: Vec<Branch> = desc.branches.iter().map(|b| b.links.clone()).collect();
        estimated_links(&mut links, spec)?;
        let scale = 1.0 + relative_error(spec)?;
        let attach = per_branch(&spec.attach, n, "estimate.attach")?;
        for (i, (br, links)) in desc.branches.iter_mut().zip(links).enumerate() {
            br.links = links;
            br.attach = match attach {
                Some(a) => a[i],
                None => [br.attach[0] * scale, br.attach[1] * scale],
            };
        }
        if let Some(d) = spec.damping {
            desc.damping = d;
        }
        let robot = PlatformRobot::new(desc).map_err(|e| model_error("estimate", e))?;
        match &spec.payload {
            Some(p) => robot
                .with_payload(p.mass)
                .map_err(|e| model_error("estimate", e)),
            None => Ok(robot),
        }
    }

    fn described(&self) -> serde_json::Value {
        serde_json::to_value(self.description()).unwrap_or_default()
    }

    fn from_any(scene: super::AnyScene) -> Result<super::Prepared<Self, 3>, RobotKind> {
        match scene {
            super::AnyScene::Platform(p) => Ok(p),
            other => Err(other.kind()),
        }
    }

    fn of_any(scene: &super::AnyScene) -> Option<&super::Prepared<Self, 3>> {
        match scene {
            super::AnyScene::Platform(p) => Some(p),
            super::AnyScene::Point(_) => None,
        }
    }

    fn write_out(&self) -> RobotSpec {
        let d = self.description();
        written(
            RobotKind::Platform,
            d.branches.iter().map(BranchSpec::of_platform).collect(),
            Some(d.platform.clone()),
            (d.gravity, d.damping),
            None,
        )
    }
}
