//! `[controller]` of a platform scene into a law: each law's fields checked (the ones it needs
//! present, every other one absent, so that a misplaced gain is an error naming it).

use super::super::build::{SceneError, control_error, field};
use super::super::controllers::diag;
use super::super::registry::{PlatformLawContext, build_registered_platform};
use super::super::spec::Law;
use super::super::spec::LawParams;
use super::super::spec::{Diagonal, GravityModel};
use super::{PlatformControllerSpec, PlatformPrepared};
use crate::control::{
    GainRule, PlatformAugmentedPd, PlatformComputedTorque, PlatformJointPd, PlatformLaw,
    PlatformNeuralPd, PlatformPdGravity, PlatformPreload, PlatformSlotineLi, PlatformZeroTorque,
};
use crate::model::Resolution;
use nalgebra::{Matrix3, Vector3};

/// The fields each law reads.
fn fields_of(law: &Law) -> &'static [&'static str] {
    match law {
        Law::NeuralPd => &[
            "kp",
            "kd",
            "kv",
            "kappa1",
            "kappa2",
            "mu",
            "network",
            "c",
            "torque_limit",
            "preload",
        ],
        Law::PdGravity => &["kp", "kd", "gravity_model", "torque_limit", "preload"],
        Law::JointPd => &["kq", "kd", "torque_limit", "preload"],
        Law::ComputedTorque | Law::AugmentedPd => {
            &["omega", "zeta", "torque_limit", "drive_preload", "preload"]
        }
        Law::SlotineLi => &[
            "omega",
            "zeta",
            "gamma",
            "torque_limit",
            "drive_preload",
            "preload",
        ],
        Law::ZeroTorque => &["torque_limit", "preload"],
        _ => &["params", "torque_limit", "preload"],
    }
}

/// Every field present in `c` that its law does not read is an error naming it.
pub(super) fn check_fields(c: &PlatformControllerSpec) -> Result<(), SceneError> {
    let present = [
        ("kp", c.kp.is_some()),
        ("kd", c.kd.is_some()),
        ("kq", c.kq.is_some()),
        ("kv", c.kv.is_some()),
        ("kappa1", c.kappa1.is_some()),
        ("kappa2", c.kappa2.is_some()),
        ("mu", c.mu.is_some()),
        ("network", c.network.is_some()),
        ("c", c.c.is_some()),
        ("omega", c.omega.is_some()),
        ("zeta", c.zeta.is_some()),
        ("gamma", c.gamma.is_some()),
        ("gravity_model", c.gravity_model.is_some()),
        ("torque_limit", c.torque_limit.is_some()),
        ("drive_preload", c.drive_preload.is_some()),
        ("params", c.params.is_some()),
        ("preload", c.preload.is_some()),
    ];
    let reads = fields_of(&c.law);
    match present.iter().find(|(n, p)| *p && !reads.contains(n)) {
        Some((name, _)) => Err(field(
            format!("controller.{name}"),
            format!("not used by {}: remove it", c.law.name()),
        )),
        None => Ok(()),
    }
}

/// `Kp` of `controller.kp` (three entries, or one for all).
pub(super) fn kp_matrix(c: &PlatformControllerSpec) -> Result<Matrix3<f64>, SceneError> {
    let kp =
        c.kp.as_ref()
            .ok_or_else(|| field("controller.kp", "missing: the law needs it"))?;
    let kp = diag(kp, 3, "controller.kp")?;
    Ok(Matrix3::from_diagonal(&Vector3::new(kp[0], kp[1], kp[2])))
}

/// `controller.kd`, which the PD laws need.
pub(super) fn kd(c: &PlatformControllerSpec) -> Result<&Diagonal, SceneError> {
    c.kd.as_ref().ok_or_else(|| {
        field(
            "controller.kd",
            format!("missing: {} needs it", c.law.name()),
        )
    })
}

/// The gain rule of `omega` (rad/s) and `zeta`.
fn rule(c: &PlatformControllerSpec) -> Result<GainRule, SceneError> {
    let need = |v: Option<f64>, name: &str, unit: &str| {
        v.ok_or_else(|| {
            field(
                format!("controller.{name}"),
                format!("missing: {} needs it{unit}", c.law.name()),
            )
        })
    };
    let omega = need(c.omega, "omega", " (rad/s)")?;
    let zeta = need(c.zeta, "zeta", "")?;
    GainRule::new(omega, zeta).map_err(|e| field("controller", e.to_string()))
}

/// `controller.torque_limit`, one value per actuator (N m, > 0).
pub(super) fn torque_limits(
    c: &PlatformControllerSpec,
    k: usize,
) -> Result<Option<Vec<f64>>, SceneError> {
    let Some(d) = &c.torque_limit else {
        return Ok(None);
    };
    let limits = diag(d, k, "controller.torque_limit")?;
    if let Some(l) = limits.iter().find(|l| l.is_nan() || **l <= 0.0) {
        return Err(field(
            "controller.torque_limit",
            format!("must be > 0 N m, got {l}"),
        ));
    }
    Ok(Some(limits))
}

/// How a model-based law distributes its wrench: within `torque_limit`, every drive held to
/// its side of the internal force at `x_d` by `drive_preload`.
fn resolution(
    p: &PlatformPrepared,
    x_d: &crate::robot::PlatformPose,
) -> Result<Resolution, SceneError> {
    let c = &p.scene.controller;
    let k = p.robot.k();
    let mut r = Resolution::new(k).map_err(|e| field("controller", e.to_string()))?;
    let limits = torque_limits(c, k)?;
    if let Some(l) = &limits {
        r = r
            .with_limits(l)
            .map_err(|e| field("controller.torque_limit", e.to_string()))?;
    }
    let Some(preload) = c.drive_preload else {
        return Ok(r);
    };
    let at = |e: String| field("controller.drive_preload", e);
    if k < 4 {
        return Err(at(format!(
            "needs a redundant robot (more than 3 actuators); this one has {k}"
        )));
    }
    if let Some(l) = limits.iter().flatten().find(|l| **l <= preload) {
        return Err(at(format!(
            "a preload of {preload} N m leaves no room under a torque limit of {l} N m"
        )));
    }
    let s = p
        .estimated
        .ik(x_d)
        .map_err(|e| at(format!("at X_d: {e}")))?
        .s;
    let sides = Resolution::platform_null_space_sides(&s).map_err(|e| at(e.to_string()))?;
    r.with_preload(&sides, preload)
        .map_err(|e| at(e.to_string()))
}

/// A fresh instance of the scene's law, with the scene's `preload` added.
pub(super) fn build(p: &PlatformPrepared) -> Result<Box<dyn PlatformLaw>, SceneError> {
    let law = bare(p)?;
    match p.scene.controller.preload {
        None => Ok(law),
        Some(magnitude) => {
            let at = p.target.reference(0.0).x;
            let law = PlatformPreload::new(law, magnitude, p.estimated.clone(), &at)
                .map_err(|e| field("controller.preload", e.to_string()))?;
            Ok(Box::new(law))
        }
    }
}

/// A fresh instance of the scene's law alone.
fn bare(p: &PlatformPrepared) -> Result<Box<dyn PlatformLaw>, SceneError> {
    let c = &p.scene.controller;
    check_fields(c)?;
    let estimated = p.estimated.clone();
    // The force-unit gains are scaled by the inertia at the first target pose.
    let x_d = p.target.reference(0.0).x;
    Ok(match &c.law {
        Law::JointPd => {
            let k = p.robot.k();
            let kq =
                c.kq.as_ref()
                    .ok_or_else(|| field("controller.kq", "missing: joint_pd needs it"))?;
            let kd = diag(kd(c)?, k, "controller.kd")?;
            let law = PlatformJointPd::new(diag(kq, k, "controller.kq")?, kd, estimated);
            Box::new(law.map_err(control_error)?)
        }
        Law::PdGravity => {
            let kd = diag(kd(c)?, 3, "controller.kd")?;
            let kd = Matrix3::from_diagonal(&Vector3::new(kd[0], kd[1], kd[2]));
            let model = match c.gravity_model.unwrap_or_default() {
                GravityModel::True => p.robot.clone(),
                GravityModel::Estimated => estimated,
            };
            let law = PlatformPdGravity::new(kp_matrix(c)?, kd, model);
            Box::new(law.map_err(control_error)?)
        }
        Law::NeuralPd => {
            let (gains, network, _) = p
                .neural_gains()?
                .ok_or_else(|| field("controller.law", "neural_pd: its gains did not build"))?;
            let law = PlatformNeuralPd::new(gains, network, estimated);
            Box::new(law.map_err(control_error)?)
        }
        Law::ComputedTorque => {
            let law = PlatformComputedTorque::new(estimated, rule(c)?)
                .with_resolution(resolution(p, &x_d)?);
            Box::new(law.map_err(control_error)?)
        }
        Law::AugmentedPd => {
            let r = resolution(p, &x_d)?;
            let law = PlatformAugmentedPd::new(estimated, rule(c)?, &x_d)
                .and_then(|l| l.with_resolution(r));
            Box::new(law.map_err(control_error)?)
        }
        Law::SlotineLi => {
            let gamma = c
                .gamma
                .ok_or_else(|| field("controller.gamma", "missing: slotine_li needs it"))?;
            let r = resolution(p, &x_d)?;
            let law = PlatformSlotineLi::new(estimated, rule(c)?, &x_d, gamma)
                .and_then(|l| l.with_resolution(r));
            Box::new(law.map_err(control_error)?)
        }
        Law::ZeroTorque => Box::new(PlatformZeroTorque::new(p.robot.k())),
        other => registered(p, other.name())?,
    })
}

/// A law registered for platform robots under `name`, its parameters read by its own type.
fn registered(p: &PlatformPrepared, name: &str) -> Result<Box<dyn PlatformLaw>, SceneError> {
    let c = &p.scene.controller;
    let at = PlatformLawContext::new(&p.estimated, &p.target, p.scene.simulation.dt);
    let empty = LawParams::default();
    let params = c.params.as_ref().unwrap_or(&empty);
    match build_registered_platform(name, params, &at) {
        Some(Ok(law)) => Ok(law),
        Some(Err((path, reason))) if path.is_empty() => Err(field("controller.params", reason)),
        Some(Err((path, reason))) => Err(field(format!("controller.params.{path}"), reason)),
        None => Err(field(
            "controller.law",
            format!(
                "`{name}` is no built-in law and no law registered for platform robots \
                 (built in: {})",
                Law::BUILT_IN.map(|l| l.name().to_string()).join(", ")
            ),
        )),
    }
}
