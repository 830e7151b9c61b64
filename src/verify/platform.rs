//! A platform robot's engine run against its analytic model: the same law towards the same
//! target from the same pose, compared sample by sample.

use crate::control::{PlatformLaw, PlatformTarget};
use crate::runner::{
    PlatformRun, PlatformRunSettings, SetupError, run_platform_engine, run_platform_model,
};

/// How far two platform runs are apart.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlatformAgreement {
    /// Samples compared (the shorter run's length).
    pub samples: usize,
    /// Largest distance between the two platforms' origins, m.
    pub max_position_m: f64,
    /// Largest difference of their orientations, rad.
    pub max_angle_rad: f64,
    /// Largest loop gap of either run, m.
    pub max_loop_gap_m: f64,
}

/// Compares `a` and `b` at their common samples (same times: the same `dt`).
pub fn compare_platform_runs(a: &PlatformRun, b: &PlatformRun) -> PlatformAgreement {
    let mut out = PlatformAgreement {
        samples: a.samples.len().min(b.samples.len()),
        max_position_m: 0.0,
        max_angle_rad: 0.0,
        max_loop_gap_m: 0.0,
    };
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        let d = sa.x - sb.x;
        out.max_position_m = out.max_position_m.max(d.fixed_rows::<2>(0).norm());
        out.max_angle_rad = out.max_angle_rad.max(d[2].abs());
        out.max_loop_gap_m = out.max_loop_gap_m.max(sa.loop_gap.max(sb.loop_gap));
    }
    out
}

/// Runs `law` on the engine and on the analytic model with the same settings: `(engine,
/// model)`. The law's state starts afresh in each.
pub fn run_platform_both(
    robot: &crate::robot::PlatformRobot,
    law: &dyn PlatformLaw,
    target: &PlatformTarget,
    settings: &PlatformRunSettings,
) -> Result<(PlatformRun, PlatformRun), SetupError> {
    let mut model_settings = settings.clone();
    model_settings.dt = settings.engine.dt;
    Ok((
        run_platform_engine(robot, law, target, settings)?,
        run_platform_model(robot, law, target, &model_settings)?,
    ))
}
