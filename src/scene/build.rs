//! From a parsed [`Scene`] to runnable pieces, with every semantic check.

use super::spec::*;
use crate::control::Target;
use crate::robot::{ModelError, Robot};
use nalgebra::{DMatrix, Matrix2, Vector2};
use thiserror::Error;

/// The longest run a scene may ask for, in steps (about four months at dt = 1 ms).
pub const MAX_STEPS: f64 = 1e10;

/// A scene that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq, Error)]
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

pub(super) fn model_error(prefix: &str, e: ModelError) -> SceneError {
    match &e {
        ModelError::BadBranchParameter {
            branch, field: f, ..
        } => field(
            format!("{prefix}.branches[{}].{f}", branch - 1),
            e.to_string(),
        ),
        ModelError::BadRobotParameter { field: f, .. } => {
            field(format!("{prefix}.{f}"), e.to_string())
        }
        _ => field(prefix, e.to_string()),
    }
}

/// A validated scene, ready to run.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// The file's contents.
    pub scene: Scene,
    /// The true robot.
    pub robot: Robot,
    /// The controller's kinematics.
    pub estimated: Robot,
    /// Set points.
    pub target: Target,
    /// `X(t0)`.
    pub x0: Vector2<f64>,
    /// `X'(t0)`.
    pub xdot0: Vector2<f64>,
    /// Physics steps per control period.
    pub substeps: usize,
    /// Non-fatal findings (eq. 21 violated, ...).
    pub warnings: Vec<String>,
}

pub(super) fn diag(d: &Diagonal, n: usize, path: &str) -> Result<Vec<f64>, SceneError> {
    let v = match d {
        Diagonal::Scalar(s) => vec![*s; n],
        Diagonal::Entries(e) if e.len() == n => e.clone(),
        Diagonal::Entries(e) => {
            return Err(field(path, format!("needs {n} entries, got {}", e.len())));
        }
    };
    if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
        return Err(field(
            path,
            format!("gains must be finite and positive, got {x}"),
        ));
    }
    Ok(v)
}

/// A diagonal gain as a matrix (`n x n`).
pub(super) fn diag_matrix(d: &Diagonal, n: usize, path: &str) -> Result<DMatrix<f64>, SceneError> {
    Ok(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(diag(
        d, n, path,
    )?)))
}

/// A diagonal `Kp` as a 2x2 matrix.
pub(super) fn diag_kp(d: &Diagonal) -> Result<Matrix2<f64>, SceneError> {
    let kp = diag(d, 2, "controller.kp")?;
    Ok(Matrix2::new(kp[0], 0.0, 0.0, kp[1]))
}

pub(super) fn positive(v: f64, path: &str, allow_zero: bool) -> Result<f64, SceneError> {
    if v.is_finite() && (v > 0.0 || (allow_zero && v == 0.0)) {
        Ok(v)
    } else {
        Err(field(
            path,
            format!(
                "must be finite and {}, got {v}",
                if allow_zero { ">= 0" } else { "> 0" }
            ),
        ))
    }
}

impl Prepared {
    /// Checks everything that can be checked before a run.
    pub fn new(scene: Scene) -> Result<Self, SceneError> {
        let robot = Self::true_robot(&scene.robot)?;
        let estimated = Self::estimate(&robot, scene.estimate.as_ref())?;
        let x0 = Vector2::from(scene.initial.x);
        let xdot0 = Vector2::from(scene.initial.xdot);
        if !(x0.iter().chain(xdot0.iter()).all(|v| v.is_finite())) {
            return Err(field("initial", "values must be finite"));
        }
        let limits = scene.limits;
        for (name, v) in [
            ("limits.max_cond_s", limits.max_cond_s),
            ("limits.min_sin_phi", limits.min_sin_phi),
            ("limits.max_loop_gap", limits.max_loop_gap),
        ] {
            positive(v, name, false)?;
        }
        let check_point = |x: &Vector2<f64>, path: &str| -> Result<(), SceneError> {
            let q = robot
                .ik(x)
                .map_err(|e| field(path, format!("unreachable: {e}")))?;
            let s = robot.singularity(&q);
            if s.cond_s.is_nan()
                || s.cond_s > limits.max_cond_s
                || s.min_abs_sin_phi < limits.min_sin_phi
            {
                return Err(field(
                    path,
                    format!(
                        "too near a singularity: cond(S) = {:.3e}, min |sin phi| = {:.3e}",
                        s.cond_s, s.min_abs_sin_phi
                    ),
                ));
            }
            Ok(())
        };
        check_point(&x0, "initial.x")?;
        let target = match (&scene.target.x, &scene.target.schedule) {
            (Some(x), None) => Target::fixed(Vector2::from(*x)),
            (None, Some(s)) if !s.is_empty() => Target::schedule(s),
            (None, Some(_)) => return Err(field("target.schedule", "is empty")),
            (Some(_), Some(_)) => {
                return Err(field("target", "give either `x` or `schedule`, not both"));
            }
            (None, None) => return Err(field("target", "needs `x` or `schedule`")),
        };
        for (i, (t, x)) in target.points().iter().enumerate() {
            let path = if scene.target.x.is_some() {
                "target.x".to_string()
            } else {
                format!("target.schedule[{i}]")
            };
            if !(t.is_finite() && *t >= 0.0) {
                return Err(field(
                    path,
                    format!("time must be finite and >= 0, got {t}"),
                ));
            }
            check_point(x, &path)?;
            estimated.ik(x).map_err(|e| {
                field(
                    &path,
                    format!("unreachable in the estimated kinematics: {e}"),
                )
            })?;
        }
        let sim = &scene.simulation;
        positive(sim.dt, "simulation.dt", false)?;
        positive(sim.duration, "simulation.duration", false)?;
        positive(sim.control_period, "simulation.control_period", false)?;
        let steps = sim.duration / sim.dt;
        if steps > MAX_STEPS {
            return Err(field(
                "simulation.duration",
                format!(
                    "{:e} s at dt = {:e} s is {steps:.3e} steps; at most {MAX_STEPS:.0e}",
                    sim.duration, sim.dt
                ),
            ));
        }
        if sim.solver_iterations == 0 {
            return Err(field("simulation.solver_iterations", "must be at least 1"));
        }
        let ratio = sim.control_period / sim.dt;
        let substeps = ratio.round();
        if substeps < 1.0 || (ratio - substeps).abs() > 1e-9 * ratio.max(1.0) {
            return Err(field(
                "simulation.control_period",
                format!(
                    "{} s is not a multiple of dt = {} s",
                    sim.control_period, sim.dt
                ),
            ));
        }
        let mut p = Self {
            scene,
            robot,
            estimated,
            target,
            x0,
            xdot0,
            substeps: substeps as usize,
            warnings: vec![],
        };
        // Build the controller once to surface gain errors now.
        p.controller()?;
        if let Some(r) = p.theorem4()?
            && !r.mu_satisfies_21
        {
            p.warnings.push(format!("controller.mu = {} violates eq. (21): the bound at X_d is {:.4e} (terms {:.4e}, {:.4e}, {:.4e})", r.mu, r.mu_bound, r.mu_bounds[0], r.mu_bounds[1], r.mu_bounds[2]));
        }
        Ok(p)
    }

    fn true_robot(spec: &RobotSpec) -> Result<Robot, SceneError> {
        let mut robot = match (&spec.preset, &spec.branches) {
            (Some(name), None) => Robot::preset(name).ok_or_else(|| {
                field(
                    "robot.preset",
                    format!(
                        "unknown preset `{name}` (known: {})",
                        crate::robot::PRESET_NAMES.join(", ")
                    ),
                )
            })?,
            (None, Some(branches)) => Robot {
                branches: branches.clone(),
                gravity: [0.0, -9.8],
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
        if !(spec.base_pose.translation.iter().all(|v| v.is_finite())
            && spec.base_pose.angle.is_finite())
        {
            return Err(field("robot.base_pose", "must be finite"));
        }
        robot.validate().map_err(|e| model_error("robot", e))?;
        Ok(robot)
    }

    fn estimate(truth: &Robot, spec: Option<&EstimateSpec>) -> Result<Robot, SceneError> {
        let mut est = truth.clone();
        let Some(spec) = spec else { return Ok(est) };
        if let Some(e) = spec.relative_error {
            if !(e.is_finite() && e > -1.0) {
                return Err(field(
                    "estimate.relative_error",
                    format!("must be finite and > -1, got {e}"),
                ));
            }
            for br in &mut est.branches {
                br.a *= 1.0 + e;
                br.b *= 1.0 + e;
                br.a_c *= 1.0 + e;
                br.b_c *= 1.0 + e;
            }
        }
        if let Some(l) = &spec.lengths {
            if l.len() != est.n() {
                return Err(field(
                    "estimate.lengths",
                    format!("needs {} entries, got {}", est.n(), l.len()),
                ));
            }
            for (br, [a, b]) in est.branches.iter_mut().zip(l) {
                br.a_c *= a / br.a;
                br.b_c *= b / br.b;
                br.a = *a;
                br.b = *b;
            }
        }
        if let Some(bases) = &spec.bases {
            if bases.len() != est.n() {
                return Err(field(
                    "estimate.bases",
                    format!("needs {} entries, got {}", est.n(), bases.len()),
                ));
            }
            for (br, p) in est.branches.iter_mut().zip(bases) {
                br.base = *p;
            }
        }
        est.validate().map_err(|e| model_error("estimate", e))?;
        Ok(est)
    }
}
