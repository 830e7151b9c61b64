//! From a parsed [`Scene`] to runnable pieces, for every kind of robot ([`SceneRobot`]). The
//! checks themselves live in the library's constructors (robot, target, gains, runners); here
//! they are called once and their errors given the scene's field paths.

use super::robots::SceneRobot;
use super::spec::*;
use crate::control::{ControlError, Heading, Target, TargetError, TargetPoint, Trajectory};
use crate::robot::{Mechanism, ModelError, Robot, RobotKind};
use crate::runner::{ControlSampling, SetupError};
use nalgebra::{SVector, Vector2};
use thiserror::Error;

/// The longest run a scene may ask for, in steps (about four months at dt = 1 ms).
pub const MAX_STEPS: f64 = 1e10;

/// A scene that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file cannot be read.
    #[error("{file}: {reason}")]
    Io {
        /// Path.
        file: String,
        /// OS error.
        reason: String,
    },
    /// TOML syntax or type error.
    #[error("{file}:{line}:{col}: {reason}")]
    Syntax {
        /// Path.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What the parser said.
        reason: String,
    },
    /// A value that parses but makes no sense.
    #[error("`{path}`: {reason}")]
    Field {
        /// Dotted field path, e.g. `controller.kp`.
        path: String,
        /// Why.
        reason: String,
    },
}

pub(super) fn field(path: impl Into<String>, reason: impl Into<String>) -> SceneError {
    SceneError::Field {
        path: path.into(),
        reason: reason.into(),
    }
}

/// A model error under the scene section `prefix` (`robot` or `estimate`).
pub(super) fn model_error(prefix: &str, e: ModelError) -> SceneError {
    match &e {
        // The path names the field: the message says only the value and why.
        ModelError::BadBranchParameter {
            branch,
            field: f,
            value,
            reason,
        } => field(
            format!("{prefix}.branches[{}].{f}", branch - 1),
            format!("{value}: {reason}"),
        ),
        ModelError::BadRobotParameter { field: f, reason } => {
            field(format!("{prefix}.{f}"), reason.clone())
        }
        _ => field(prefix, e.to_string()),
    }
}

/// A controller error at its field in `[controller]`.
pub(super) fn control_error(e: ControlError) -> SceneError {
    match &e {
        ControlError::Gain(g) => field(format!("controller.{}", g.name), g.problem.to_string()),
        ControlError::Setting { field: f, reason } if f.starts_with("actuation") => {
            field(*f, reason.clone())
        }
        ControlError::Setting { field: f, reason } => {
            field(format!("controller.{f}"), reason.clone())
        }
        ControlError::Network(_) => field("controller.network", e.to_string()),
        ControlError::Kinematics(m) => model_error("estimate", m.clone()),
        ControlError::Resolution(_) => field("controller", e.to_string()),
    }
}

/// A runner set-up error at its field in `[simulation]` or `[limits]`.
pub(super) fn setup_error(e: SetupError) -> SceneError {
    match e {
        SetupError::Model(m) => model_error("robot", m),
        SetupError::Control(c) => control_error(c),
        SetupError::Setting { field: f, reason } if f.starts_with("max_") || f == "min_sin_phi" => {
            field(format!("limits.{f}"), reason)
        }
        SetupError::Setting { field: f, reason } if f.starts_with("disturbance") => {
            field(f, reason)
        }
        SetupError::Setting { field: f, reason } => field(format!("simulation.{f}"), reason),
        SetupError::Engine(e) => field("robot", e.to_string()),
    }
}

/// A validated scene of a robot of kind `R` (task coordinates of dimension `D`), ready to run:
/// only [`Prepared::new`] (and the loaders built on it) make one, so every value in it has been
/// checked. Change a scene by editing its [`Scene`] and preparing it again.
#[derive(Debug, Clone)]
pub struct Prepared<R = Robot, const D: usize = 2> {
    pub(super) scene: Scene,
    pub(super) robot: R,
    pub(super) estimated: R,
    pub(super) target: Target<D>,
    pub(super) x0: SVector<f64, D>,
    pub(super) xdot0: SVector<f64, D>,
    pub(super) substeps: usize,
    pub(super) warnings: Vec<String>,
    origin: Origin,
}

/// Where a prepared scene came from: its name in messages and the text it was parsed from.
#[derive(Debug, Clone)]
struct Origin {
    name: String,
    text: Option<String>,
}

/// Finite and positive (or `>= 0` with `allow_zero`), or an error at `path`.
pub(super) fn positive(v: f64, path: &str, allow_zero: bool) -> Result<f64, SceneError> {
    crate::control::finite_positive(v, allow_zero).map_err(|p| field(path, p.to_string()))
}

/// What the task coordinates of `kind` are, for messages: `[x, y] (m)` or `[x, y, psi] (m, m,
/// rad)`.
pub(super) fn coordinates_of(kind: RobotKind) -> String {
    let c = kind.coordinates();
    let names: Vec<&str> = c.iter().map(|(n, _)| *n).collect();
    let units: Vec<&str> = c.iter().map(|(_, u)| *u).collect();
    format!("[{}] ({})", names.join(", "), units.join(", "))
}

/// `v` as the task coordinates of a robot of `kind` (`D` of them, finite), or the error at
/// `path` saying how many it needs.
pub(super) fn task_vector<const D: usize>(
    v: &[f64],
    path: &str,
    kind: RobotKind,
) -> Result<SVector<f64, D>, SceneError> {
    if v.len() != D {
        return Err(field(
            path,
            format!(
                "a {kind} robot's task coordinates are {} values {}, got {}",
                D,
                coordinates_of(kind),
                v.len()
            ),
        ));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(field(path, format!("values must be finite, got {bad}")));
    }
    Ok(SVector::from_column_slice(v))
}

impl<R: SceneRobot<D>, const D: usize> Prepared<R, D> {
    /// Checks everything that can be checked before a run; `scene` must describe a robot of
    /// kind `R`.
    pub fn new(scene: Scene) -> Result<Self, SceneError> {
        let kind = super::robots::kind_of(&scene.robot)?;
        if kind != R::KIND {
            return Err(field(
                "robot",
                format!("describes a {kind} robot, not a {} robot", R::KIND),
            ));
        }
        let robot = R::from_spec(&scene.robot)?;
        let estimated = match &scene.estimate {
            Some(e) => robot.estimate(e)?,
            None => robot.clone(),
        };
        let x0 = task_vector::<D>(&scene.initial.x, "initial.x", kind)?;
        let xdot0 = match &scene.initial.xdot {
            Some(v) => task_vector::<D>(v, "initial.xdot", kind)?,
            None => SVector::zeros(),
        };
        if D > 2 {
            radians("initial.x", x0[D - 1])?;
        }
        let check = PointCheck::<R, D> {
            robot: &robot,
            estimated: &estimated,
            monitor: crate::runner::FaultMonitor::new(scene.limits).map_err(setup_error)?,
        };
        check.reachable(&x0, "initial.x")?;
        let target = target::<D>(&scene.target, kind)?;
        check.targets(&target, &scene)?;
        let substeps = check_simulation(&scene.simulation)?;
        crate::runner::Disturbances::new(&scene.disturbance).map_err(setup_error)?;
        positive(scene.metrics.window, "metrics.window", true)?;
        positive(scene.metrics.tube, "metrics.tube", false)?;
        positive(scene.metrics.angle_tube, "metrics.angle_tube", false)?;
        let offsets = scene.robot.encoder_offsets.is_some()
            || scene
                .estimate
                .as_ref()
                .is_some_and(|e| e.encoder_offsets.is_some());
        if (scene.sensing.is_some() || offsets)
            && scene.simulation.control == ControlSampling::Continuous
        {
            let what = if offsets {
                "encoder offsets need"
            } else {
                "`[sensing]` needs"
            };
            return Err(field(
                "simulation.control",
                format!("`continuous` evaluates the law on the true state; {what} `zoh`"),
            ));
        }
        check_outputs(&scene.outputs)?;
        let mut p = Self {
            scene,
            robot,
            estimated,
            target,
            x0,
            xdot0,
            substeps,
            warnings: vec![],
            origin: Origin {
                name: "scene".into(),
                text: None,
            },
        };
        // Build the controller once to surface gain errors now.
        p.controller()?;
        p.warn_about_eq21()?;
        Ok(p)
    }

    /// Named `name` in messages and outputs, parsed from `text`.
    pub(super) fn with_origin(mut self, name: &str, text: &str) -> Self {
        self.origin = Origin {
            name: name.to_string(),
            text: Some(text.to_string()),
        };
        self
    }

    /// With `record_every` steps between records instead of the scene's (at least 1).
    pub fn with_record_every(mut self, n: usize) -> Result<Self, SceneError> {
        if n == 0 {
            return Err(field("record_every", "must be at least 1"));
        }
        self.scene.simulation.record_every = Some(n);
        Ok(self)
    }

    /// With the engine's accuracy preset `a` instead of the scene's solver iterations and
    /// joints (both always valid, so nothing else changes).
    pub fn with_accuracy(mut self, a: crate::runner::Accuracy) -> Self {
        self.scene.simulation = self.scene.simulation.clone().with_accuracy(Some(a));
        self
    }

    /// The scene as parsed (every field as written, defaults filled in).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The true robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }
    /// The controller's kinematics (the truth when the scene has no `[estimate]`).
    pub fn estimated(&self) -> &R {
        &self.estimated
    }
    /// The desired motion.
    pub fn target(&self) -> &Target<D> {
        &self.target
    }
    /// `X(t0)`, m (rad).
    pub fn x0(&self) -> SVector<f64, D> {
        self.x0
    }
    /// `X'(t0)`, m/s (rad/s).
    pub fn xdot0(&self) -> SVector<f64, D> {
        self.xdot0
    }
    /// Physics steps per control period.
    pub fn substeps(&self) -> usize {
        self.substeps
    }
    /// The control period, s (`simulation.control_period`, default the step).
    pub fn control_period(&self) -> f64 {
        self.scene.simulation.dt * self.substeps as f64
    }
    /// Non-fatal findings (eq. 21 violated, ...).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }
    /// Its name in messages: the file it was read from (`scene` when built in code).
    pub fn name(&self) -> &str {
        &self.origin.name
    }
    /// The text it was parsed from, or the scene written back as TOML when built in code.
    pub fn text(&self) -> String {
        self.origin
            .text
            .clone()
            .unwrap_or_else(|| toml::to_string(&self.scene).unwrap_or_default())
    }

    fn warn_about_eq21(&mut self) -> Result<(), SceneError> {
        if let Some(r) = self.theorem4()?
            && !r.mu_satisfies_21
        {
            self.warnings.push(format!(
                "controller.mu = {} violates eq. (21): the bound at X_d is {:.4e} (terms {:.4e}, \
                 {:.4e}, {:.4e})",
                r.mu, r.mu_bound, r.mu_bounds[0], r.mu_bounds[1], r.mu_bounds[2]
            ));
        }
        Ok(())
    }
}

/// Reachability and distance to singularity of scene points.
struct PointCheck<'a, R, const D: usize> {
    robot: &'a R,
    estimated: &'a R,
    monitor: crate::runner::FaultMonitor,
}

impl<R: Mechanism<D>, const D: usize> PointCheck<'_, R, D> {
    fn reachable(&self, x: &SVector<f64, D>, path: &str) -> Result<(), SceneError> {
        let q = self
            .robot
            .ik(x)
            .map_err(|e| field(path, format!("unreachable: {e}")))?;
        let measure = self.robot.singularity_at(&q, x);
        self.monitor
            .check_singularity(&measure, 0.0)
            .map(|_| ())
            .map_err(|_| {
                let (limits, r) = (self.monitor.limits(), crate::robot::readable);
                field(
                    path,
                    format!(
                        "too near a singularity: cond(S) = {} (limits.max_cond_s = {}), min |sin \
                         phi| = {} (limits.min_sin_phi = {})",
                        crate::robot::measured(measure.cond_s),
                        r(limits.max_cond_s),
                        crate::robot::measured(measure.min_abs_sin_phi),
                        r(limits.min_sin_phi)
                    ),
                )
            })
    }

    fn reachable_estimated(&self, x: &SVector<f64, D>, path: &str) -> Result<(), SceneError> {
        self.estimated.ik(x).map(|_| ()).map_err(|e| {
            field(
                path,
                format!("unreachable in the estimated kinematics: {e}"),
            )
        })
    }

    /// Every point of the target reachable and away from singularities (in the estimated
    /// kinematics too for the joint PD, the one law that turns `X_d` into joint angles).
    fn targets(&self, target: &Target<D>, scene: &Scene) -> Result<(), SceneError> {
        for (i, (t, x)) in target.points().iter().enumerate() {
            let path = match (&scene.target.x, &scene.target.path) {
                (Some(_), _) => "target.x".to_string(),
                (None, Some(_)) => {
                    let values: Vec<String> = x.iter().map(|v| format!("{v:.4}")).collect();
                    format!(
                        "target.path (at t = {t:.3} s, X_d = ({}))",
                        values.join(", ")
                    )
                }
                (None, None) => format!("target.schedule[{i}]"),
            };
            self.reachable(x, &path)?;
            if scene.controller.law == Law::JointPd {
                self.reachable_estimated(x, &path)?;
            }
        }
        Ok(())
    }
}

fn target<const D: usize>(spec: &TargetSpec, kind: RobotKind) -> Result<Target<D>, SceneError> {
    let given = [
        spec.x.is_some(),
        spec.schedule.is_some(),
        spec.path.is_some(),
    ];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(field(
            "target",
            "give exactly one of `x`, `schedule` or `path`",
        ));
    }
    if let Some(p) = &spec.path {
        return path_target(p, kind);
    }
    let (points, path) = match (&spec.x, &spec.schedule) {
        (Some(x), _) => (
            vec![TargetPoint {
                t: 0.0,
                x: task_vector::<D>(x, "target.x", kind)?,
            }],
            "target.x",
        ),
        (None, s) => {
            let points = s
                .iter()
                .flatten()
                .enumerate()
                .map(|(i, p)| {
                    let x = task_vector::<D>(&p.x, &format!("target.schedule[{i}].x"), kind)?;
                    Ok(TargetPoint { t: p.t, x })
                })
                .collect::<Result<Vec<_>, SceneError>>()?;
            (points, "target.schedule")
        }
    };
    if D > 2 {
        for p in &points {
            radians(path, p.x[D - 1])?;
        }
    }
    Target::schedule(&points).map_err(|e| match e {
        TargetError::BadPoint { index, reason } if path == "target.schedule" => {
            field(format!("target.schedule[{index}]"), reason)
        }
        TargetError::BadPoint { reason, .. } => field(path, reason),
        TargetError::Empty => field(path, "is empty"),
        e => field(path, e.to_string()),
    })
}

fn path_target<const D: usize>(p: &PathSpec, kind: RobotKind) -> Result<Target<D>, SceneError> {
    let need = |v: Option<f64>, name: &str| {
        v.ok_or_else(|| {
            field(
                format!("target.path.{name}"),
                format!("missing: a `{:?}` path needs it", p.kind).to_lowercase(),
            )
        })
    };
    let point = |v: Option<[f64; 2]>, name: &str| {
        need(v.map(|_| 0.0), name).map(|_| Vector2::from(v.unwrap_or_default()))
    };
    let pose = |v: &Option<Vec<f64>>, name: &str| {
        need(v.as_ref().map(|_| 0.0), name).and_then(|_| {
            task_vector::<D>(
                v.as_deref().unwrap_or_default(),
                &format!("target.path.{name}"),
                kind,
            )
        })
    };
    for (name, angle) in [
        ("phase", p.phase),
        ("psi", p.psi),
        ("psi_amplitude", p.psi_amplitude),
    ] {
        if let Some(a) = angle {
            radians(&format!("target.path.{name}"), a)?;
        }
    }
    let turning = p.psi.is_some() || p.psi_amplitude.is_some() || p.psi_period.is_some();
    let holds_pose = matches!(p.kind, PathKind::MinJerk | PathKind::Fourier);
    if turning && (D < 3 || holds_pose) {
        let why = if D < 3 {
            format!("a {kind} robot has no orientation to turn")
        } else {
            "a minimum-jerk move's `from` and `to` (a Fourier series' coefficients) hold the \
             orientation"
                .into()
        };
        return Err(field("target.path.psi", why));
    }
    let path = match p.kind {
        PathKind::Circle => Trajectory::circle(
            point(p.centre, "centre")?,
            need(p.radius, "radius")?,
            need(p.period, "period")?,
            p.phase.unwrap_or(0.0),
        ),
        PathKind::Lemniscate => Trajectory::lemniscate(
            point(p.centre, "centre")?,
            need(p.half_width, "half_width")?,
            need(p.period, "period")?,
        ),
        PathKind::MinJerk => Trajectory::min_jerk(
            pose(&p.from, "from")?,
            pose(&p.to, "to")?,
            p.start.unwrap_or(0.0),
            need(p.duration, "duration")?,
        ),
        PathKind::Fourier => {
            let rows = |v: &Option<Vec<Vec<f64>>>, name: &str| {
                need(v.as_ref().map(|_| 0.0), name)?;
                v.iter()
                    .flatten()
                    .enumerate()
                    .map(|(l, row)| {
                        task_vector::<D>(row, &format!("target.path.{name}[{l}]"), kind)
                    })
                    .collect::<Result<Vec<_>, SceneError>>()
            };
            Trajectory::fourier(
                pose(&p.offset, "offset")?,
                &rows(&p.sine, "sine")?,
                &rows(&p.cosine, "cosine")?,
                need(p.period, "period")?,
            )
        }
    };
    let path_error = |e: TargetError| match e {
        TargetError::Trajectory { field: f, reason } => field(format!("target.path.{f}"), reason),
        e => field("target.path", e.to_string()),
    };
    let mut path = path.map_err(path_error)?;
    if D > 2 && !holds_pose {
        let heading = Heading {
            psi0: p.psi.unwrap_or(0.0),
            amplitude: p.psi_amplitude.unwrap_or(0.0),
            period: p.psi_period.or(p.period).unwrap_or(1.0),
        };
        path = path.with_heading(heading).map_err(path_error)?;
    }
    Ok(Target::path(path))
}

/// An angle within one turn either way, rad: a larger one is almost surely in degrees.
pub(super) fn radians(path: &str, angle: f64) -> Result<(), SceneError> {
    if angle.abs() > std::f64::consts::TAU {
        return Err(field(
            path,
            format!("{angle} rad is beyond +-2 pi: angles are in radians"),
        ));
    }
    Ok(())
}

/// A scene's output paths stay under the working directory: a scene file from someone else must
/// not write elsewhere (paths given on the command line are the user's own choice).
fn check_outputs(out: &OutputSpec) -> Result<(), SceneError> {
    use std::path::{Component, Path};
    for (name, p) in [
        ("outputs.rrd", &out.rrd),
        ("outputs.csv", &out.csv),
        ("outputs.plots", &out.plots),
    ] {
        let Some(p) = p else { continue };
        let escapes = Path::new(p)
            .components()
            .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir));
        if p.is_empty() || escapes {
            return Err(field(
                name,
                format!(
                    "must stay under the working directory (a relative path without `..`), got `{p}`"
                ),
            ));
        }
        if !resolves_under_working_directory(Path::new(p)) {
            return Err(field(
                name,
                format!(
                    "`{p}` leads out of the working directory through a symbolic link; \
                     give the path on the command line to write there"
                ),
            ));
        }
    }
    Ok(())
}

/// Whether `p` (relative) stays under the working directory once the links of the part of it
/// that exists are followed.
fn resolves_under_working_directory(p: &std::path::Path) -> bool {
    let Ok(cwd) = std::env::current_dir().and_then(|d| d.canonicalize()) else {
        return true;
    };
    let mut existing = cwd.join(p);
    while std::fs::symlink_metadata(&existing).is_err() {
        if !existing.pop() {
            return true;
        }
    }
    existing
        .canonicalize()
        .map_or(true, |r| r.starts_with(&cwd))
}

/// Checks the `[simulation]` settings; returns the physics steps per control period.
/// The smallest step a scene may take, s: below it a second of simulated time is more than a
/// million steps (minutes of wall time on the engine), almost surely a unit slip.
const MIN_DT: f64 = 1e-6;

fn check_simulation(sim: &SimulationSpec) -> Result<usize, SceneError> {
    use super::readable;
    positive(sim.dt, "simulation.dt", false)?;
    if sim.dt < MIN_DT {
        return Err(field(
            "simulation.dt",
            format!(
                "{} s is below the smallest step, {} s",
                readable(sim.dt),
                readable(MIN_DT)
            ),
        ));
    }
    positive(sim.duration, "simulation.duration", false)?;
    let control_period = sim.control_period.unwrap_or(sim.dt);
    positive(control_period, "simulation.control_period", false)?;
    let steps = sim.duration / sim.dt;
    if steps < 1.0 {
        return Err(field(
            "simulation.duration",
            format!(
                "{} s is shorter than one step (dt = {} s)",
                readable(sim.duration),
                readable(sim.dt)
            ),
        ));
    }
    if steps > MAX_STEPS {
        return Err(field(
            "simulation.duration",
            format!(
                "{} s at dt = {} s is {steps:.3e} steps; at most {MAX_STEPS:.0e}",
                readable(sim.duration),
                readable(sim.dt)
            ),
        ));
    }
    let max_iter = crate::runner::MAX_SOLVER_ITERATIONS;
    if !(1..=max_iter).contains(&sim.solver_iterations) {
        return Err(field(
            "simulation.solver_iterations",
            format!("must be in 1..={max_iter}, got {}", sim.solver_iterations),
        ));
    }
    if sim.stabilization_iterations > max_iter {
        return Err(field(
            "simulation.stabilization_iterations",
            format!(
                "must be in 0..={max_iter}, got {}",
                sim.stabilization_iterations
            ),
        ));
    }
    if sim.record_every == Some(0) {
        return Err(field("simulation.record_every", "must be at least 1"));
    }
    if control_period > sim.duration {
        return Err(field(
            "simulation.control_period",
            format!(
                "{} s is longer than the run ({} s): the law would act once",
                readable(control_period),
                readable(sim.duration)
            ),
        ));
    }
    let ratio = control_period / sim.dt;
    let substeps = ratio.round();
    if substeps < 1.0 || (ratio - substeps).abs() > 1e-9 * ratio.max(1.0) {
        return Err(field(
            "simulation.control_period",
            format!("{control_period} s is not a multiple of dt = {} s", sim.dt),
        ));
    }
    Ok(substeps as usize)
}
