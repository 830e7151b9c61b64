//! What a platform sweep varies, and one draw applied to a scene: the platform's inertia and
//! geometry, the controller's estimate, the start and the target, the gains, the camera and
//! the drives.

use super::super::SweepError;
use crate::scene::Diagonal;
use crate::scene::platform::{PlatformEstimateSpec, PlatformPrepared, PlatformScene};
use nalgebra::Vector2;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One swept parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformVary {
    /// What it changes.
    pub param: PlatformParam,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

/// What a platform sweep can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PlatformParam {
    /// The true platform's mass, kg.
    #[serde(rename = "platform.mass")]
    PlatformMass,
    /// The true platform's inertia about its centre of mass, kg m^2.
    #[serde(rename = "platform.inertia")]
    PlatformInertia,
    /// The true platform's centre of mass moved off its origin by this many m, in a random
    /// direction.
    #[serde(rename = "platform.com_offset")]
    PlatformComOffset,
    /// The true attachment points' distances from the platform's origin times this factor.
    #[serde(rename = "robot.attach_scale")]
    AttachScale,
    /// The estimate's attachment points each moved by this many m, in random directions.
    #[serde(rename = "estimate.attach")]
    EstimateAttach,
    /// The estimate's link lengths and attachment radii times `1 + v`.
    #[serde(rename = "estimate.relative_error")]
    EstimateRelativeError,
    /// `X(t0)`'s position moved by this many m, in a random direction.
    #[serde(rename = "initial.offset")]
    InitialOffset,
    /// `X(t0)`'s orientation turned by this many rad.
    #[serde(rename = "initial.psi")]
    InitialPsi,
    /// Every target pose (a schedule's, or a path's centre) moved by this many m, all in one
    /// random direction.
    #[serde(rename = "target.offset")]
    TargetOffset,
    /// Every target orientation (a path's mean one) turned by this many rad.
    #[serde(rename = "target.psi")]
    TargetPsi,
    /// Every entry of the law's `kp` times this factor.
    #[serde(rename = "controller.kp_scale")]
    KpScale,
    /// The neural PD's `mu`.
    #[serde(rename = "controller.mu")]
    Mu,
    /// The model-based laws' `omega`, rad/s.
    #[serde(rename = "controller.omega")]
    Omega,
    /// The camera's noise, m (the orientation's: over `L`); a camera seeing every step when
    /// the scene has none.
    #[serde(rename = "sensing.camera.noise")]
    CameraNoise,
    /// The camera's latency, frames (rounded).
    #[serde(rename = "sensing.camera.latency")]
    CameraLatency,
    /// The drives' lag, s.
    #[serde(rename = "actuation.lag")]
    ActuatorLag,
}

impl PlatformParam {
    /// The name in files and CSV columns.
    pub fn name(self) -> &'static str {
        match self {
            PlatformParam::PlatformMass => "platform.mass",
            PlatformParam::PlatformInertia => "platform.inertia",
            PlatformParam::PlatformComOffset => "platform.com_offset",
            PlatformParam::AttachScale => "robot.attach_scale",
            PlatformParam::EstimateAttach => "estimate.attach",
            PlatformParam::EstimateRelativeError => "estimate.relative_error",
            PlatformParam::InitialOffset => "initial.offset",
            PlatformParam::InitialPsi => "initial.psi",
            PlatformParam::TargetOffset => "target.offset",
            PlatformParam::TargetPsi => "target.psi",
            PlatformParam::KpScale => "controller.kp_scale",
            PlatformParam::Mu => "controller.mu",
            PlatformParam::Omega => "controller.omega",
            PlatformParam::CameraNoise => "sensing.camera.noise",
            PlatformParam::CameraLatency => "sensing.camera.latency",
            PlatformParam::ActuatorLag => "actuation.lag",
        }
    }

    /// Whether its values must be > 0 (a mass, an inertia, a factor, a gain).
    fn positive(self) -> bool {
        matches!(
            self,
            PlatformParam::PlatformMass
                | PlatformParam::PlatformInertia
                | PlatformParam::AttachScale
                | PlatformParam::KpScale
                | PlatformParam::Mu
                | PlatformParam::Omega
                | PlatformParam::ActuatorLag
        )
    }

    /// Whether it cannot be negative (a noise, a latency).
    fn non_negative(self) -> bool {
        matches!(
            self,
            PlatformParam::CameraNoise | PlatformParam::CameraLatency
        )
    }

    /// Whether it is a distance (m, >= 0).
    fn distance(self) -> bool {
        matches!(
            self,
            PlatformParam::PlatformComOffset
                | PlatformParam::EstimateAttach
                | PlatformParam::InitialOffset
                | PlatformParam::TargetOffset
        )
    }
}

/// Checks the `[[vary]]` entries against each other and against the base scene's law (a gain
/// it does not have cannot vary).
pub(super) fn check_vary(vary: &[PlatformVary], base: &PlatformPrepared) -> Result<(), SweepError> {
    if vary.is_empty() {
        return Err(SweepError::field("vary", "needs at least one parameter"));
    }
    let c = &base.scene().controller;
    for (i, v) in vary.iter().enumerate() {
        let at = |f: &str| format!("vary[{i}].{f}");
        if !(v.lo.is_finite() && v.hi.is_finite() && v.lo <= v.hi) {
            return Err(SweepError::field(at("hi"), "needs finite lo <= hi"));
        }
        if v.param.positive() && v.lo <= 0.0 {
            return Err(SweepError::field(
                at("lo"),
                "must be > 0 for this parameter",
            ));
        }
        if v.param.distance() && v.lo < 0.0 {
            return Err(SweepError::field(at("lo"), "a distance (m): must be >= 0"));
        }
        if v.param.non_negative() && v.lo < 0.0 {
            return Err(SweepError::field(
                at("lo"),
                "must be >= 0 for this parameter",
            ));
        }
        let has = match v.param {
            PlatformParam::KpScale => c.kp.is_some(),
            PlatformParam::Mu => c.mu.is_some(),
            PlatformParam::Omega => c.omega.is_some(),
            _ => true,
        };
        if !has {
            return Err(SweepError::field(
                at("param"),
                format!(
                    "{}: the scene's law ({}) has no such gain",
                    v.param.name(),
                    c.law.name()
                ),
            ));
        }
    }
    Ok(())
}

/// Writes the base robot out in `scene` (a preset becomes its branches and platform), so that
/// the draws can change it.
pub(super) fn write_out_robot(scene: &mut PlatformScene, base: &PlatformPrepared) {
    let d = base.robot().description();
    scene.robot.preset = None;
    scene.robot.branches = Some(d.branches.clone());
    scene.robot.platform = Some(d.platform.clone());
    scene.robot.gravity = Some(d.gravity);
    scene.robot.damping = Some(d.damping);
}

fn random_direction(rng: &mut ChaCha8Rng) -> Vector2<f64> {
    let a = rng.random::<f64>() * std::f64::consts::TAU;
    Vector2::new(a.cos(), a.sin())
}

/// One draw applied to `scene`.
pub(super) fn apply(
    scene: &mut PlatformScene,
    param: PlatformParam,
    value: f64,
    rng: &mut ChaCha8Rng,
) {
    match param {
        PlatformParam::PlatformMass
        | PlatformParam::PlatformInertia
        | PlatformParam::PlatformComOffset
        | PlatformParam::AttachScale => apply_robot(scene, param, value, rng),
        PlatformParam::EstimateAttach | PlatformParam::EstimateRelativeError => {
            apply_estimate(scene, param, value, rng);
        }
        PlatformParam::InitialOffset
        | PlatformParam::InitialPsi
        | PlatformParam::TargetOffset
        | PlatformParam::TargetPsi => apply_poses(scene, param, value, rng),
        PlatformParam::KpScale | PlatformParam::Mu | PlatformParam::Omega => {
            apply_gain(scene, param, value);
        }
        PlatformParam::CameraNoise | PlatformParam::CameraLatency => {
            let sensing = scene.sensing.get_or_insert_with(Default::default);
            let camera = sensing.camera.get_or_insert_with(Default::default);
            if param == PlatformParam::CameraNoise {
                camera.noise = value;
            } else {
                camera.latency = value.round().max(0.0) as u32;
            }
        }
        PlatformParam::ActuatorLag => {
            scene.actuation.get_or_insert_with(Default::default).lag = Some(value);
        }
    }
}

fn apply_robot(scene: &mut PlatformScene, param: PlatformParam, value: f64, rng: &mut ChaCha8Rng) {
    let robot = &mut scene.robot;
    match param {
        PlatformParam::PlatformMass => {
            if let Some(p) = &mut robot.platform {
                p.mass = value;
            }
        }
        PlatformParam::PlatformInertia => {
            if let Some(p) = &mut robot.platform {
                p.inertia = value;
            }
        }
        PlatformParam::PlatformComOffset => {
            let d = value * random_direction(rng);
            if let Some(p) = &mut robot.platform {
                p.com = [d[0], d[1]];
            }
        }
        _ => {
            for b in robot.branches.iter_mut().flatten() {
                b.attach = [b.attach[0] * value, b.attach[1] * value];
            }
        }
    }
}

fn apply_estimate(
    scene: &mut PlatformScene,
    param: PlatformParam,
    value: f64,
    rng: &mut ChaCha8Rng,
) {
    if param == PlatformParam::EstimateRelativeError {
        scene
            .estimate
            .get_or_insert_with(empty_estimate)
            .relative_error = Some(value);
        return;
    }
    let truth: Vec<[f64; 2]> = scene
        .robot
        .branches
        .iter()
        .flatten()
        .map(|b| b.attach)
        .collect();
    let moved = truth
        .iter()
        .map(|a| {
            let d = value * random_direction(rng);
            [a[0] + d[0], a[1] + d[1]]
        })
        .collect();
    scene.estimate.get_or_insert_with(empty_estimate).attach = Some(moved);
}

/// The start or every target pose moved (`*.offset`, one random direction per draw) or turned
/// (`*.psi`).
fn apply_poses(scene: &mut PlatformScene, param: PlatformParam, value: f64, rng: &mut ChaCha8Rng) {
    let shift = match param {
        PlatformParam::InitialOffset | PlatformParam::TargetOffset => {
            let d = value * random_direction(rng);
            [d[0], d[1], 0.0]
        }
        _ => [0.0, 0.0, value],
    };
    let moved = |x: &mut [f64; 3]| {
        for (v, s) in x.iter_mut().zip(shift) {
            *v += s;
        }
    };
    if matches!(
        param,
        PlatformParam::InitialOffset | PlatformParam::InitialPsi
    ) {
        moved(&mut scene.initial.x);
        return;
    }
    let target = &mut scene.target;
    if let Some(x) = &mut target.x {
        moved(x);
    }
    for step in target.schedule.iter_mut().flatten() {
        moved(&mut step.x);
    }
    if let Some(p) = &mut target.path {
        p.center = [p.center[0] + shift[0], p.center[1] + shift[1]];
        p.psi += shift[2];
    }
}

fn apply_gain(scene: &mut PlatformScene, param: PlatformParam, value: f64) {
    let c = &mut scene.controller;
    match param {
        PlatformParam::KpScale => {
            c.kp = c.kp.take().map(|kp| match kp {
                Diagonal::Scalar(s) => Diagonal::Scalar(s * value),
                Diagonal::Entries(e) => Diagonal::Entries(e.iter().map(|v| v * value).collect()),
            });
        }
        PlatformParam::Mu => c.mu = Some(value),
        _ => c.omega = Some(value),
    }
}

fn empty_estimate() -> PlatformEstimateSpec {
    PlatformEstimateSpec {
        relative_error: None,
        attach: None,
        bases: None,
    }
}
