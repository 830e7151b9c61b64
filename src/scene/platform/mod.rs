//! Scenes of platform robots (`X = (x, y, psi)`): the same file layout as a point robot's,
//! `[robot]` naming a platform preset or writing its branches (each with its `attach` point)
//! and `[robot.platform]`. [`PlatformPrepared`] is the checked scene; [`PlatformPrepared::run`]
//! runs it on one or both models and summarizes each run against the scene's tolerances.

mod laws;
mod report;
mod spec;

pub use report::{PlatformModelReport, PlatformReport, PlatformSummary};
pub use spec::*;

use super::build::{MAX_STEPS, SceneError, field, model_error};
use super::controllers::{diag, network_for};
use crate::control::{PlatformLaw, PlatformNeuralPdGains, PlatformTarget, RbfNetwork};
use crate::robot::{PlatformDescription, PlatformPose, PlatformRobot};
use crate::runner::{Observer, PlatformRunSettings};
use nalgebra::{DMatrix, DVector, Vector3};

/// The names `[robot] preset` takes for a platform robot.
pub const PLATFORM_PRESETS: [&str; 2] = ["three_rrr", "four_rrr"];

/// Whether scene text describes a platform robot: its `[robot]` names a platform preset or has
/// a `platform` table. Text that is not TOML is no platform scene (the point-robot parser then
/// reports the syntax error).
pub fn is_platform_scene(text: &str) -> bool {
    let Ok(value) = text.parse::<toml::Table>() else {
        return false;
    };
    let Some(robot) = value.get("robot").and_then(|r| r.as_table()) else {
        return false;
    };
    robot.contains_key("platform")
        || robot
            .get("preset")
            .and_then(|p| p.as_str())
            .is_some_and(|p| PLATFORM_PRESETS.contains(&p))
}

/// Parses and checks platform-scene text; `file` names it in errors, its stem is `{scene}` in
/// output paths.
pub fn parse_platform(text: &str, file: &str) -> Result<PlatformPrepared, SceneError> {
    let scene: PlatformScene = super::parse_toml(text, file)?;
    let name = std::path::Path::new(file)
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    PlatformPrepared::new(scene, &name)
}

/// A checked platform scene: the robot, the estimate, the target and the law all build, the
/// initial pose is reachable, every setting is in range.
#[derive(Debug, Clone)]
pub struct PlatformPrepared {
    scene: PlatformScene,
    name: String,
    robot: PlatformRobot,
    estimated: PlatformRobot,
    target: PlatformTarget,
    disturbances: crate::runner::Disturbances,
    sensing: Option<crate::control::sensing::PlatformSensingSpec>,
    torque_limits: Option<Vec<f64>>,
    drives: Option<crate::control::DriveModel>,
}

impl PlatformPrepared {
    /// Checks `scene`; `name` is its `{scene}` in output paths.
    pub fn new(scene: PlatformScene, name: &str) -> Result<Self, SceneError> {
        let robot = true_robot(&scene.robot)?;
        let estimated = estimate(&robot, scene.estimate.as_ref())?;
        let target = target(&scene.target)?;
        let x0 = Vector3::from(scene.initial.x);
        robot.ik(&x0).map_err(|e| model_error("initial.x", e))?;
        check_simulation(&scene.simulation)?;
        scene
            .limits
            .check()
            .map_err(|e| field("limits", e.to_string()))?;
        for (path, v) in [
            (
                "metrics.position_tolerance",
                scene.metrics.position_tolerance,
            ),
            ("metrics.angle_tolerance", scene.metrics.angle_tolerance),
        ] {
            super::build::positive(v, path, false)?;
        }
        let disturbances = crate::runner::Disturbances::new(&scene.disturbance)
            .map_err(|e| field("disturbance", e.to_string()))?;
        let sim = &scene.simulation;
        let sensing = scene
            .sensing
            .as_ref()
            .map(|s| super::sensing::channels(s, sim.dt, sim.duration))
            .transpose()?
            .map(
                |(camera, encoders, seed)| crate::control::sensing::PlatformSensingSpec {
                    camera,
                    encoders,
                    seed,
                },
            );
        let torque_limits = laws::torque_limits(&scene.controller, robot.k())?;
        let drives = drives(&scene)?;
        let p = Self {
            torque_limits,
            drives,
            scene,
            name: name.to_string(),
            robot,
            estimated,
            target,
            disturbances,
            sensing,
        };
        p.law()?;
        Ok(p)
    }

    /// The scene as written.
    pub fn scene(&self) -> &PlatformScene {
        &self.scene
    }
    /// Its name (`{scene}` in output paths).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The true robot.
    pub fn robot(&self) -> &PlatformRobot {
        &self.robot
    }
    /// The kinematics the controller believes in.
    pub fn estimated(&self) -> &PlatformRobot {
        &self.estimated
    }
    /// The target.
    pub fn target(&self) -> &PlatformTarget {
        &self.target
    }
    /// The initial pose.
    pub fn x0(&self) -> PlatformPose {
        Vector3::from(self.scene.initial.x)
    }

    /// The run settings of the scene, `duration` (s) if given instead of the scene's.
    pub fn settings(&self, duration: Option<f64>) -> PlatformRunSettings {
        let sim = &self.scene.simulation;
        let mut s = PlatformRunSettings::new(self.x0(), duration.unwrap_or(sim.duration));
        s.dt = sim.dt;
        s.engine.dt = sim.dt;
        s.engine.solver_iterations = sim.solver_iterations;
        s.engine.joints = sim.joints;
        s.limits = self.scene.limits;
        s.disturbances = self.disturbances.clone();
        s.sensing = self.sensing;
        s.torque_limits = self.torque_limits.clone();
        s.drives = self.drives.clone();
        s
    }

    /// Records every `n`-th step instead of the scene's `record_every` (`n >= 1`).
    pub fn with_record_every(mut self, n: usize) -> Result<Self, SceneError> {
        if n == 0 {
            return Err(field("record_every", "must be >= 1"));
        }
        self.scene.simulation.record_every = Some(n);
        Ok(self)
    }

    /// Samples between two recorded ones (`simulation.record_every`, default every 10 ms).
    pub fn record_every(&self) -> usize {
        let sim = &self.scene.simulation;
        sim.record_every
            .unwrap_or_else(|| ((0.01 / sim.dt).round() as usize).max(1))
    }

    /// A fresh instance of the scene's law.
    pub fn law(&self) -> Result<Box<dyn PlatformLaw>, SceneError> {
        laws::build(self)
    }

    /// Runs the scene on `models` (the scene's own when none), for `duration` s (the scene's
    /// when none), reporting progress to `observer` and stopping when it asks.
    pub fn run(
        &self,
        models: Option<super::ModelChoice>,
        duration: Option<f64>,
        observer: &dyn Observer,
    ) -> Result<PlatformReport, SceneError> {
        report::run(
            self,
            models.unwrap_or(self.scene.simulation.model),
            duration,
            observer,
        )
    }
}

impl PlatformPrepared {
    /// The neural PD's gains, network and the proof's constant `c` (`controller.c`, default 1),
    /// when the scene's law is `neural_pd`.
    pub fn neural_gains(
        &self,
    ) -> Result<Option<(PlatformNeuralPdGains, RbfNetwork, f64)>, SceneError> {
        let c = &self.scene.controller;
        if c.law != super::Law::NeuralPd {
            return Ok(None);
        }
        laws::check_fields(c)?;
        let k = self.robot.k();
        let kp = laws::kp_matrix(c)?;
        let need = |v: Option<f64>, name: &str| {
            v.ok_or_else(|| field(format!("controller.{name}"), "missing: neural_pd needs it"))
        };
        let spec = c
            .network
            .as_ref()
            .ok_or_else(|| field("controller.network", "missing: neural_pd needs it"))?;
        let network = network_for(spec, k)?;
        let kv =
            c.kv.as_ref()
                .ok_or_else(|| field("controller.kv", "missing: neural_pd needs it"))?;
        let diagonal = |d, n, path| -> Result<DMatrix<f64>, SceneError> {
            Ok(DMatrix::from_diagonal(&DVector::from_vec(diag(
                d, n, path,
            )?)))
        };
        let gains = PlatformNeuralPdGains {
            kp,
            kd: diagonal(laws::kd(c)?, k, "controller.kd")?,
            kv: diagonal(kv, network.neurons() + 1, "controller.kv")?,
            kappa1: need(c.kappa1, "kappa1")?,
            kappa2: need(c.kappa2, "kappa2")?,
            mu: need(c.mu, "mu")?,
        };
        let proof_c = super::build::positive(c.c.unwrap_or(1.0), "controller.c", false)?;
        Ok(Some((gains, network, proof_c)))
    }

    /// Theorem 4 (21, 28, 17) in the scaled coordinates, worst over `poses`; none unless the
    /// law is `neural_pd`.
    fn theorem4_over(
        &self,
        poses: &[PlatformPose],
    ) -> Result<Option<crate::analysis::Theorem4Report>, SceneError> {
        let Some((gains, _, c)) = self.neural_gains()? else {
            return Ok(None);
        };
        let reports = poses
            .iter()
            .map(|x| crate::analysis::platform_theorem4(&self.robot, &self.estimated, &gains, x, c))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| model_error("target", e))?;
        Ok(crate::analysis::Theorem4Report::worst(&reports))
    }

    /// Theorem 4 at the target poses (the worst of them), for `neural_pd` scenes.
    pub fn theorem4(&self) -> Result<Option<crate::analysis::Theorem4Report>, SceneError> {
        self.theorem4_over(&self.target.poses())
    }

    /// Theorem 4, worst over the poses `run` passed through.
    pub fn theorem4_along(
        &self,
        run: &crate::runner::PlatformRun,
    ) -> Result<Option<crate::analysis::Theorem4Report>, SceneError> {
        let poses: Vec<PlatformPose> = run.samples.iter().map(|s| s.x).collect();
        self.theorem4_over(&poses)
    }
}

/// The drives of `[actuation]`: a lag shorter than the run, a rate limit; no inner damping.
fn drives(scene: &PlatformScene) -> Result<Option<crate::control::DriveModel>, SceneError> {
    let Some(a) = &scene.actuation else {
        return Ok(None);
    };
    if a.inner_damping {
        return Err(field(
            "actuation.inner_damping",
            "a platform scene's law runs at every step: there is no inner loop to close",
        ));
    }
    let duration = scene.simulation.duration;
    if let Some(lag) = a.lag.filter(|l| *l >= duration) {
        return Err(field(
            "actuation.lag",
            format!(
                "a time constant of {lag} s is not shorter than the run ({duration} s): it is \
                 in seconds"
            ),
        ));
    }
    crate::control::DriveModel::new(a.lag, a.rate_limit, None)
        .map(Some)
        .map_err(super::build::control_error)
}

/// The robot `[robot]` describes.
fn true_robot(spec: &PlatformRobotSpec) -> Result<PlatformRobot, SceneError> {
    let mut desc: PlatformDescription = match (&spec.preset, &spec.branches, &spec.platform) {
        (Some(p), None, None) => match p.as_str() {
            "three_rrr" => PlatformRobot::three_rrr(),
            "four_rrr" => PlatformRobot::four_rrr(),
            other => {
                return Err(field(
                    "robot.preset",
                    format!(
                        "`{other}` is not a platform preset (expected {})",
                        PLATFORM_PRESETS.join(" or ")
                    ),
                ));
            }
        }
        .description()
        .clone(),
        (None, Some(branches), Some(platform)) => PlatformDescription {
            branches: branches.clone(),
            platform: platform.clone(),
            gravity: crate::robot::STANDARD_GRAVITY,
            damping: Default::default(),
        },
        (Some(_), _, _) => {
            return Err(field(
                "robot.preset",
                "give a preset or the branches and the platform, not both",
            ));
        }
        (None, _, _) => {
            return Err(field(
                "robot",
                "needs a platform `preset`, or `branches` (each with `attach`) and `platform`",
            ));
        }
    };
    if let Some(g) = spec.gravity {
        desc.gravity = g;
    }
    if let Some(d) = spec.damping {
        desc.damping = d;
    }
    PlatformRobot::new(desc).map_err(|e| model_error("robot", e))
}

/// The controller's kinematics: the true robot changed as `[estimate]` says.
fn estimate(
    robot: &PlatformRobot,
    spec: Option<&PlatformEstimateSpec>,
) -> Result<PlatformRobot, SceneError> {
    let Some(spec) = spec else {
        return Ok(robot.clone());
    };
    let mut desc = robot.description().clone();
    let k = desc.branches.len();
    for (path, list) in [
        ("estimate.attach", &spec.attach),
        ("estimate.bases", &spec.bases),
    ] {
        if let Some(l) = list
            && l.len() != k
        {
            return Err(field(
                path,
                format!("needs {k} points (m), got {}", l.len()),
            ));
        }
    }
    let scale = 1.0 + spec.relative_error.unwrap_or(0.0);
    for (i, br) in desc.branches.iter_mut().enumerate() {
        if let Some(a) = &spec.attach {
            br.attach = a[i];
        }
        if let Some(b) = &spec.bases {
            br.links.base = b[i];
        }
        br.links.a *= scale;
        br.links.b *= scale;
        br.links.a_c *= scale;
        br.links.b_c *= scale;
        br.attach = [br.attach[0] * scale, br.attach[1] * scale];
    }
    PlatformRobot::new(desc).map_err(|e| model_error("estimate", e))
}

fn target(spec: &PlatformTargetSpec) -> Result<PlatformTarget, SceneError> {
    let made = match (&spec.x, &spec.schedule, &spec.path) {
        (Some(x), None, None) => PlatformTarget::fixed(Vector3::from(*x)),
        (None, Some(steps), None) => {
            PlatformTarget::schedule(steps.iter().map(|s| (s.t, Vector3::from(s.x))).collect())
        }
        (None, None, Some(path)) => return path_target(path),
        _ => {
            return Err(field(
                "target",
                "give one pose `x`, a `schedule` or a `path`",
            ));
        }
    };
    made.map_err(|e| field("target", e.to_string()))
}

fn path_target(p: &PlatformPathSpec) -> Result<PlatformTarget, SceneError> {
    let center = nalgebra::Vector2::from(p.center);
    let need = |v: Option<f64>, name: &str| {
        v.ok_or_else(|| {
            field(
                format!("target.path.{name}"),
                "missing: the path's kind needs it",
            )
        })
    };
    let position = match p.kind {
        PlatformPathKind::Circle => {
            crate::control::Trajectory::circle(center, need(p.radius, "radius")?, p.period, 0.0)
        }
        PlatformPathKind::Lemniscate => crate::control::Trajectory::lemniscate(
            center,
            need(p.half_width, "half_width")?,
            p.period,
        ),
    }
    .map_err(|e| field("target.path", e.to_string()))?;
    let heading = crate::control::Heading {
        psi0: p.psi,
        amplitude: p.psi_amplitude,
        period: p.psi_period.unwrap_or(p.period),
    };
    PlatformTarget::path(position, heading).map_err(|e| field("target.path", e.to_string()))
}

fn check_simulation(sim: &PlatformSimulationSpec) -> Result<(), SceneError> {
    super::build::positive(sim.dt, "simulation.dt", false)?;
    super::build::positive(sim.duration, "simulation.duration", false)?;
    let steps = sim.duration / sim.dt;
    if steps > MAX_STEPS {
        return Err(field(
            "simulation.duration",
            format!("{steps:.0} steps of dt: more than {MAX_STEPS}"),
        ));
    }
    if !(1..=crate::runner::MAX_SOLVER_ITERATIONS).contains(&sim.solver_iterations) {
        return Err(field(
            "simulation.solver_iterations",
            format!("must be in 1..={}", crate::runner::MAX_SOLVER_ITERATIONS),
        ));
    }
    if sim.record_every == Some(0) {
        return Err(field("simulation.record_every", "must be >= 1"));
    }
    Ok(())
}

/// Where a platform run's outputs go.
#[derive(Debug, Clone, Default)]
pub struct PlatformOutputs {
    /// A CSV of the recorded samples (feature `record`).
    pub csv: Option<std::path::PathBuf>,
    /// A rerun recording (feature `rerun`).
    #[cfg(feature = "rerun")]
    pub recording: Option<crate::record::RecordingTarget>,
}

impl PlatformPrepared {
    /// The outputs `[outputs]` names, `{scene}` replaced by the scene's name.
    pub fn scene_outputs(&self) -> PlatformOutputs {
        let path = |p: &Option<String>| {
            p.as_ref()
                .map(|p| std::path::PathBuf::from(p.replace("{scene}", &self.name)))
        };
        let o = &self.scene.outputs;
        PlatformOutputs {
            csv: path(&o.csv),
            #[cfg(feature = "rerun")]
            recording: path(&o.rrd).map(crate::record::RecordingTarget::File),
        }
    }

    /// Makes the directories of `outputs` and opens each file once, so that an output that
    /// cannot be written is refused before the run rather than after it.
    pub fn prepare_outputs(
        &self,
        outputs: &PlatformOutputs,
    ) -> Result<(), crate::record::RecordError> {
        #[cfg_attr(not(feature = "rerun"), allow(unused_mut))]
        let mut files: Vec<&std::path::Path> = outputs.csv.iter().map(|p| p.as_path()).collect();
        #[cfg(feature = "rerun")]
        if let Some(crate::record::RecordingTarget::File(p)) = &outputs.recording {
            files.push(p);
        }
        for f in files {
            let what = f.display().to_string();
            let failed = |e: std::io::Error| {
                crate::record::RecordError::new(
                    crate::record::OutputKind::File(e.kind()),
                    what.clone(),
                    e.to_string(),
                )
            };
            if let Some(d) = f.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(d).map_err(|e| {
                    crate::record::RecordError::new(
                        crate::record::OutputKind::File(e.kind()),
                        d.display().to_string(),
                        format!("cannot create output directory: {e}"),
                    )
                })?;
            }
            std::fs::File::create(f).map_err(failed)?;
        }
        Ok(())
    }

    /// Writes `report`'s runs to `outputs` (their directories made), every
    /// [`Self::record_every`]-th sample; the paths written.
    pub fn write_outputs(
        &self,
        report: &PlatformReport,
        outputs: &PlatformOutputs,
    ) -> Result<Vec<String>, crate::record::RecordError> {
        #[cfg_attr(not(any(feature = "record", feature = "rerun")), allow(unused_mut))]
        let mut written = Vec::new();
        #[cfg(any(feature = "record", feature = "rerun"))]
        {
            let runs: Vec<_> = report
                .models
                .iter()
                .map(|m| (m.summary.model, &m.run))
                .collect();
            let every = self.record_every();
            let make_dir = |p: &std::path::Path| match p.parent() {
                Some(d) if !d.as_os_str().is_empty() => std::fs::create_dir_all(d)
                    .map_err(crate::record::io_failed(&d.display().to_string())),
                _ => Ok(()),
            };
            #[cfg(feature = "record")]
            if let Some(p) = &outputs.csv {
                make_dir(p)?;
                crate::record::write_platform_csv(p, &runs, every)?;
                written.push(p.display().to_string());
            }
            #[cfg(feature = "rerun")]
            if let Some(t) = &outputs.recording {
                if let crate::record::RecordingTarget::File(p) = t {
                    make_dir(p)?;
                    written.push(p.display().to_string());
                }
                crate::record::record_platform(t, &self.robot, &runs, every)?;
            }
        }
        #[cfg(not(any(feature = "record", feature = "rerun")))]
        let _ = (report, outputs);
        Ok(written)
    }
}
