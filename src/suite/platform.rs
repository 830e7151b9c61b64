//! Platform robots in the task suite: a task and a law put into a platform scene, and the row
//! of one run (the position's errors in metres, the orientation's in radians, settled within
//! 1 mm and 1 mrad).

use super::{Case, Row, SuiteFile, Task};
use crate::robot::{PlatformRobot, TaskMatrix, pinv_transpose_mul};
use crate::runner::{
    ModelKind, Observer, PlatformRun, PlatformSample, run_platform_engine_observed,
    run_platform_model_observed,
};
use crate::scene::platform::{
    PlatformControllerSpec, PlatformEstimateSpec, PlatformPathKind, PlatformPathSpec,
    PlatformPrepared,
};
use crate::scene::{EstimateSpec, PathKind, PathSpec, SceneError};
use crate::sweep::SweepError;

/// The settling tolerances of a platform row: m and rad.
const TOLERANCE: (f64, f64) = (1e-3, 1e-3);

/// The laws of the suite for one platform robot: each entry's `platform` controller, or the
/// robot's own for an entry without any controller; an entry for point robots only is left
/// out.
pub(super) fn laws(
    file: &SuiteFile,
    base: &PlatformPrepared,
) -> Vec<(String, PlatformControllerSpec)> {
    let own = || base.scene().controller.clone();
    if file.laws.is_empty() {
        return vec![("neural_pd".into(), own())];
    }
    file.laws
        .iter()
        .filter_map(|l| match (&l.platform, &l.scene, &l.controller) {
            (Some(p), _, _) => Some((l.name.clone(), p.clone())),
            (None, None, None) => Some((l.name.clone(), own())),
            _ => None,
        })
        .collect()
}

fn scene_field(path: &str, reason: &str) -> SceneError {
    SceneError::Field {
        path: path.into(),
        reason: reason.into(),
    }
}

/// A task's path as a platform path centred on the task's centre or the base scene's `X(t0)`,
/// the orientation held at `X(t0)`'s or turning as the task's heading says.
fn path(
    task: &Task,
    p: &PathSpec,
    base: &PlatformPrepared,
) -> Result<PlatformPathSpec, SceneError> {
    let kind = match p.kind {
        PathKind::Circle => PlatformPathKind::Circle,
        PathKind::Lemniscate => PlatformPathKind::Lemniscate,
        _ => {
            return Err(scene_field(
                "path.kind",
                "a platform path is a circle or a lemniscate",
            ));
        }
    };
    let unused = [
        ("path.phase", p.phase.is_some()),
        ("path.from", p.from.is_some()),
        ("path.to", p.to.is_some()),
        ("path.start", p.start.is_some()),
        ("path.duration", p.duration.is_some()),
    ];
    if let Some((name, _)) = unused.iter().find(|(_, set)| *set) {
        return Err(scene_field(name, "not used by a platform path: remove it"));
    }
    let period = p
        .period
        .ok_or_else(|| scene_field("path.period", "missing: a platform path needs it (s)"))?;
    let x0 = base.x0();
    Ok(PlatformPathSpec {
        kind,
        center: p.centre.unwrap_or([x0[0], x0[1]]),
        radius: p.radius,
        half_width: p.half_width,
        period,
        psi: x0[2],
        psi_amplitude: task.heading.map_or(0.0, |h| h.amplitude),
        psi_period: task.heading.and_then(|h| h.period),
    })
}

/// A task's estimate for a platform robot: `relative_error` and `bases` carry over.
fn estimate(e: &EstimateSpec) -> Result<PlatformEstimateSpec, SceneError> {
    let point_only = [
        ("estimate.lengths", e.lengths.is_some()),
        ("estimate.branches", e.branches.is_some()),
        ("estimate.payload", e.payload.is_some()),
    ];
    if let Some((name, _)) = point_only.iter().find(|(_, set)| *set) {
        return Err(scene_field(
            name,
            "is for point robots: a platform robot takes `relative_error` and `bases`",
        ));
    }
    Ok(PlatformEstimateSpec {
        relative_error: e.relative_error,
        attach: None,
        bases: e.bases.clone(),
    })
}

/// The base scene with the task and the law in it.
pub(super) fn case(
    base: &PlatformPrepared,
    task: &Task,
    controller: &PlatformControllerSpec,
    duration: f64,
) -> Result<PlatformPrepared, SceneError> {
    let mut s = base.scene().clone();
    s.outputs = Default::default();
    s.controller = controller.clone();
    s.simulation.duration = duration;
    if let Some(p) = &task.path {
        s.target.x = None;
        s.target.schedule = None;
        s.target.path = Some(path(task, p, base)?);
    }
    s.disturbance.extend(task.disturbance.iter().cloned());
    if task.sensing.is_some() {
        s.sensing = task.sensing.clone();
    }
    if let Some(e) = &task.estimate {
        s.estimate = Some(estimate(e)?);
    }
    PlatformPrepared::new(s, base.name())
}

/// Stops a run when the suite is asked to; the suite reports progress by runs, not steps.
struct StopOnly<'a>(&'a dyn Observer);

impl Observer for StopOnly<'_> {
    fn stop_requested(&self) -> bool {
        self.0.stop_requested()
    }
}

/// One platform case's row on `model`, or `None` when it was asked to stop before its end.
pub(super) fn run_case(
    c: &Case,
    p: &PlatformPrepared,
    model: ModelKind,
    file: &SuiteFile,
    observer: &dyn Observer,
) -> Result<Option<Row>, SweepError> {
    let settings = p.settings(Some(file.duration));
    let law = p.law()?;
    let stop = StopOnly(observer);
    let run = match model {
        ModelKind::Engine => {
            run_platform_engine_observed(p.robot(), &*law, p.target(), &settings, &stop)
        }
        _ => run_platform_model_observed(p.robot(), &*law, p.target(), &settings, &stop),
    }
    .map_err(|e| {
        SweepError::field(
            format!("{} / {} / {}", c.robot, c.task, c.law),
            e.to_string(),
        )
    })?;
    if run.interrupted {
        return Ok(None);
    }
    let m = metrics(&run, p.robot(), file.window);
    Ok(Some(Row {
        robot: c.robot.clone(),
        task: c.task.clone(),
        law: c.law.clone(),
        model: model.as_str().into(),
        rms_error_m: m.rms.map(|r| r.0),
        max_error_m: m.max.map(|r| r.0),
        rms_angle_error_rad: m.rms.map(|r| r.1),
        max_angle_error_rad: m.max.map(|r| r.1),
        settle_time_1mm_s: m.settle,
        peak_torque_nm: m.peak_torque,
        internal_force_nm: m.internal_force,
        fault: run
            .fault
            .as_ref()
            .map(|f| format!("{} at {:.3} s", f.kind(), f.time())),
    }))
}

/// A platform run's numbers for its row.
struct Metrics {
    /// RMS `(|(x~, y~)|, |psi~|)` after the window.
    rms: Option<(f64, f64)>,
    /// Their largest after the window.
    max: Option<(f64, f64)>,
    settle: Option<f64>,
    peak_torque: f64,
    internal_force: f64,
}

fn errors(s: &PlatformSample) -> (f64, f64) {
    let e = s.x_desired - s.x;
    (e.fixed_rows::<2>(0).norm(), e[2].abs())
}

fn metrics(run: &PlatformRun, robot: &PlatformRobot, window: f64) -> Metrics {
    let after: Vec<(f64, f64)> = run
        .samples
        .iter()
        .filter(|s| s.t >= window)
        .map(errors)
        .collect();
    let n = after.len() as f64;
    let rms = (!after.is_empty()).then(|| {
        let (p, a) = after
            .iter()
            .fold((0.0, 0.0), |(p, a), e| (p + e.0 * e.0, a + e.1 * e.1));
        ((p / n).sqrt(), (a / n).sqrt())
    });
    let max = (!after.is_empty()).then(|| {
        after
            .iter()
            .fold((0.0f64, 0.0f64), |m, e| (m.0.max(e.0), m.1.max(e.1)))
    });
    // Settled: the first sample after the last one beyond either tolerance.
    let outside = |s: &PlatformSample| {
        let (p, a) = errors(s);
        p > TOLERANCE.0 || a > TOLERANCE.1
    };
    let settle = match run.samples.iter().rposition(outside) {
        None => run.samples.first().map(|s| s.t),
        Some(i) => run.samples.get(i + 1).map(|s| s.t),
    };
    let peak_torque = run
        .samples
        .iter()
        .flat_map(|s| s.tau.iter().map(|t| t.abs()))
        .fold(0.0, f64::max);
    let squares: f64 = run
        .samples
        .iter()
        .map(|s| internal_force(robot, s).powi(2))
        .sum();
    Metrics {
        rms,
        max,
        settle,
        peak_torque,
        internal_force: (squares / run.samples.len().max(1) as f64).sqrt(),
    }
}

/// `|tau - (S^T)^+ S^T tau|`: the part of the torque that produces no force on the platform
/// (0 on a non-redundant robot, and where `S` is singular).
fn internal_force(robot: &PlatformRobot, s: &PlatformSample) -> f64 {
    let Ok(motion) = robot.ik(&s.x) else {
        return 0.0;
    };
    let sm: &TaskMatrix = &motion.s;
    let tau = nalgebra::DVector::from_column_slice(&s.tau);
    let force = sm.tr_mul(&tau);
    match pinv_transpose_mul(sm, &force) {
        Ok(effective) => (tau - effective).norm(),
        Err(_) => 0.0,
    }
}
