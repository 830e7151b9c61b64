//! The task suite (feature `sweep`): every robot of a suite file on every task (set point,
//! paths, payload pick-up, a push, a real camera), under every law, on either or both models,
//! in parallel; one row of tracking metrics per run. A robot is a scene of any kind; a platform
//! robot's rows add the orientation's errors, and its paths may turn the platform
//! ([`Task::heading`]).

use crate::robot::RobotKind;
use crate::runner::{
    Disturbance, ModelKind, Observer, RunSummary, Sample, SampleSink, SummaryBuilder,
};
use crate::scene::{
    self, AnyScene, ControllerSpec, PathSpec, Prepared, SceneError, SceneRobot, SensingSpec, Source,
};
use crate::sweep::SweepError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// A suite file (`scenes/suite/suite.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    /// What the suite asks.
    pub description: String,
    /// The robots' base scenes (relative to the suite file, and under its directory or the
    /// working directory unless a root is allowed: [`crate::scene::Roots`]): robot, X(t0),
    /// X_d, the tuned neural PD, simulation settings.
    pub robots: Vec<String>,
    /// Length of every run, s.
    pub duration: f64,
    /// The tracking metrics start after this, s.
    #[serde(default = "default_window")]
    pub window: f64,
    /// The laws (default: each base scene's controller, named `neural_pd`).
    #[serde(default)]
    pub laws: Vec<SuiteLaw>,
    /// The tasks.
    pub tasks: Vec<Task>,
}

fn default_window() -> f64 {
    crate::runner::TRACKING_WINDOW_S
}

/// A law of the suite: its name in the rows, and its controller for point robots (`scene` or
/// `controller`) and for platform robots (`platform`): the same `[controller]` tables, given
/// per kind because gains are (a platform's `Kp` has an angle row). An entry with none of the
/// three is each robot's own law; an entry for one kind of robot only runs on that kind.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteLaw {
    /// The name in the rows (`neural_pd`, `computed_torque`, ...).
    pub name: String,
    /// A scene file whose `[controller]` point robots use (relative to the suite file).
    #[serde(default)]
    pub scene: Option<String>,
    /// The point robots' controller, inline.
    #[serde(default)]
    pub controller: Option<ControllerSpec>,
    /// The platform robots' controller, inline.
    #[serde(default)]
    pub platform: Option<ControllerSpec>,
}

/// A platform's orientation along a task's path: `psi(t) = psi(t0) + amplitude sin(2 pi t /
/// period)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadingSpec {
    /// The swing, rad.
    pub amplitude: f64,
    /// The time of one swing, s (default: the path's period).
    #[serde(default)]
    pub period: Option<f64>,
}

/// A task: what it changes in a robot's base scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Its name in the table.
    pub name: String,
    /// A path to follow instead of the set point; without a `centre` it is centred on the
    /// base scene's X(t0) (the middle of the shipped robots' workspaces).
    #[serde(default)]
    pub path: Option<PathSpec>,
    /// Disturbances.
    #[serde(default)]
    pub disturbance: Vec<Disturbance>,
    /// Sensing.
    #[serde(default)]
    pub sensing: Option<SensingSpec>,
    /// The controller's estimate of the robot, instead of the base scene's (wrong kinematics,
    /// a wrong nominal model).
    #[serde(default)]
    pub estimate: Option<crate::scene::EstimateSpec>,
    /// The platform turning along the path (platform robots only; absent: its orientation
    /// held at the base scene's `X(t0)`).
    #[serde(default)]
    pub heading: Option<HeadingSpec>,
    /// The robots (base scenes' file stems) the task runs on (absent: every robot).
    #[serde(default)]
    pub robots: Option<Vec<String>>,
}

/// One run's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The robot (base scene's file stem).
    pub robot: String,
    /// The task.
    pub task: String,
    /// The law.
    pub law: String,
    /// The model.
    pub model: String,
    /// RMS `|X~|` after the window, m (a platform's `|(x~, y~)|`).
    pub rms_error_m: Option<f64>,
    /// Largest `|X~|` after the window, m (a platform's `|(x~, y~)|`).
    pub max_error_m: Option<f64>,
    /// RMS `|psi~|` after the window, rad (platform robots; none for point robots).
    pub rms_angle_error_rad: Option<f64>,
    /// Largest `|psi~|` after the window, rad (platform robots).
    pub max_angle_error_rad: Option<f64>,
    /// When it entered and stayed within 1 mm (and 1 mrad, on a platform robot), s.
    pub settle_time_1mm_s: Option<f64>,
    /// Largest `|tau_i|`, N m.
    pub peak_torque_nm: f64,
    /// RMS of the torque's internal-force part, N m.
    pub internal_force_nm: f64,
    /// The fault that stopped the run (its kind and time), if any.
    pub fault: Option<String>,
}

/// One run of the suite: which robot, task and law, and the scene that runs it.
#[derive(Debug, Clone)]
pub struct Case {
    /// The robot (its base scene's file stem).
    pub robot: String,
    /// The task's name.
    pub task: String,
    /// The law's name.
    pub law: String,
    /// The scene.
    pub scene: Box<AnyScene>,
}

/// A suite ready to run: one prepared scene per (robot, task, law).
pub struct Suite {
    /// The file.
    pub file: SuiteFile,
    /// Every run, robot by robot, then task by task, then law by law.
    pub cases: Vec<Case>,
}

impl Suite {
    /// Reads a suite file and prepares every case (an invalid combination is an error naming
    /// the robot, the task and the law).
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        Self::open(&Source::File(path.to_path_buf()))
    }

    /// Reads a suite from a file, the shipped suite or text, and the scenes it names (beside a
    /// file, among the shipped files for the shipped suite).
    pub fn open(source: &Source) -> Result<Self, SweepError> {
        Self::open_in(source, &scene::Roots::none())
    }

    /// As [`Suite::open`], also reading scenes from under `roots` (by default a suite's
    /// scenes must lie under its own directory).
    pub fn open_in(source: &Source, roots: &scene::Roots) -> Result<Self, SweepError> {
        let file: SuiteFile = scene::parse_toml(&source.read()?, &source.display_name())?;
        let mut bases = Vec::new();
        for robot in &file.robots {
            let base_source = source.beside_in(robot, roots)?;
            let base = scene::parse(&base_source.read()?, &base_source.display_name())?;
            bases.push((base_source.stem(), base));
        }
        check_task_robots(&file, &bases)?;
        let mut cases = Vec::new();
        for (name, base) in &bases {
            cases.extend(cases_of(&file, source, roots, name, base)?);
        }
        Ok(Self { file, cases })
    }

    /// Runs every case on `models`, in parallel on `threads` threads (0: all cores),
    /// reporting finished runs to `observer`; when it asks to stop, the runs in flight stop at
    /// their next step and the rows of the finished ones come back.
    pub fn run(
        &self,
        models: &[ModelKind],
        threads: usize,
        observer: &dyn Observer,
    ) -> Result<SuiteRows, SweepError> {
        let jobs: Vec<(usize, ModelKind)> = (0..self.cases.len())
            .flat_map(|c| models.iter().map(move |m| (c, *m)))
            .collect();
        let pool = crate::sweep::thread_pool(threads)?;
        let done = AtomicU64::new(0);
        let total = jobs.len() as u64;
        observer.progress(0, total);
        let rows: Vec<Option<Row>> = pool.install(|| {
            jobs.par_iter()
                .map(|(c, m)| {
                    if observer.stop_requested() {
                        return Ok(None);
                    }
                    let row = self.run_case(*c, *m, observer)?;
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    observer.progress(n, total);
                    Ok(row)
                })
                .collect::<Result<_, SweepError>>()
        })?;
        let interrupted = rows.iter().any(Option::is_none);
        Ok(SuiteRows {
            rows: rows.into_iter().flatten().collect(),
            interrupted,
        })
    }

    /// One case's row, or `None` when it was asked to stop before its end.
    fn run_case(
        &self,
        case: usize,
        model: ModelKind,
        observer: &dyn Observer,
    ) -> Result<Option<Row>, SweepError> {
        let c = &self.cases[case];
        let (s, fault) = match crate::for_any_scene!(&*c.scene, p => self.summary(p, model, observer))?
        {
            Some(run) => run,
            None => return Ok(None),
        };
        Ok(Some(Row {
            robot: c.robot.clone(),
            task: c.task.clone(),
            law: c.law.clone(),
            model: model.as_str().into(),
            rms_error_m: s.rms_error_m,
            max_error_m: s.max_error_after_window_m,
            rms_angle_error_rad: s.rms_angle_error_rad,
            max_angle_error_rad: s.max_angle_error_after_window_rad,
            settle_time_1mm_s: s.settle_time_1mm_s,
            peak_torque_nm: s.peak_torque_nm.iter().copied().fold(0.0, f64::max),
            internal_force_nm: s.internal_force_rms_nm,
            fault,
        }))
    }

    /// The summary of one run of `scene` on `model` and its fault, or `None` when it was
    /// asked to stop before its end.
    fn summary<R: SceneRobot<D>, const D: usize>(
        &self,
        scene: &Prepared<R, D>,
        model: ModelKind,
        observer: &dyn Observer,
    ) -> Result<Option<(RunSummary, Option<String>)>, SweepError> {
        let mut sink = Metrics {
            summary: scene.summary_builder(model).with_window(self.file.window),
            observer,
        };
        let end = scene.run_into(model, self.file.duration, &mut sink)?;
        if end.stop.is_interrupted() {
            return Ok(None);
        }
        let fault = end
            .fault()
            .map(|f| format!("{} at {:.3} s", f.kind(), f.time()));
        Ok(Some((sink.summary.finish(&end.saturation), fault)))
    }
}

/// The rows of a suite run, and whether it was stopped before every case finished.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteRows {
    /// One row per finished run, in case order.
    pub rows: Vec<Row>,
    /// Whether some runs did not finish (a stop was asked).
    pub interrupted: bool,
}

struct Metrics<'a> {
    summary: SummaryBuilder,
    observer: &'a dyn Observer,
}

impl<const D: usize> SampleSink<D> for Metrics<'_> {
    fn record(&mut self, s: &Sample<D>) {
        self.summary.add(s);
    }
    fn stop_requested(&self) -> bool {
        self.observer.stop_requested()
    }
}

/// Every task names robots of the suite, and a heading only platform robots.
fn check_task_robots(file: &SuiteFile, bases: &[(String, AnyScene)]) -> Result<(), SweepError> {
    for task in &file.tasks {
        let on: Vec<&(String, AnyScene)> = bases.iter().filter(|(n, _)| runs_on(task, n)).collect();
        if let Some(names) = &task.robots
            && let Some(unknown) = names.iter().find(|n| !bases.iter().any(|(b, _)| b == *n))
        {
            return Err(SweepError::field(
                format!("tasks.{}.robots", task.name),
                format!("`{unknown}` is not one of the suite's robots (their file stems)"),
            ));
        }
        if task.heading.is_some()
            && let Some((name, _)) = on.iter().find(|(_, b)| b.kind() != RobotKind::Platform)
        {
            return Err(SweepError::field(
                format!("tasks.{}.heading", task.name),
                format!("`{name}` has no platform to turn: limit the task with `robots`"),
            ));
        }
    }
    Ok(())
}

fn runs_on(task: &Task, robot: &str) -> bool {
    task.robots
        .as_ref()
        .is_none_or(|names| names.iter().any(|n| n == robot))
}

/// The cases of one robot: every task it runs, under every law for its kind.
fn cases_of(
    file: &SuiteFile,
    source: &Source,
    roots: &scene::Roots,
    name: &str,
    base: &AnyScene,
) -> Result<Vec<Case>, SweepError> {
    let mut cases = Vec::new();
    let laws = laws_for(file, source, roots, base)?;
    for task in file.tasks.iter().filter(|t| runs_on(t, name)) {
        for (law, controller) in &laws {
            let scene = case(base, task, controller, file.duration).map_err(|e| {
                SweepError::field(format!("{name} / {} / {law}", task.name), e.to_string())
            })?;
            cases.push(Case {
                robot: name.into(),
                task: task.name.clone(),
                law: law.clone(),
                scene: Box::new(scene),
            });
        }
    }
    Ok(cases)
}

/// The laws of the suite for one robot: each entry's controller for its kind (a point robot's
/// from its scene or inline, a platform robot's `platform`), or the robot's own for an entry
/// without any; an entry for the other kind only is left out.
fn laws_for(
    file: &SuiteFile,
    suite: &Source,
    roots: &scene::Roots,
    base: &AnyScene,
) -> Result<Vec<(String, ControllerSpec)>, SweepError> {
    let own = || base.scene().controller.clone();
    if file.laws.is_empty() {
        return Ok(vec![("neural_pd".into(), own())]);
    }
    let platform = base.kind() == RobotKind::Platform;
    let mut out = Vec::new();
    for l in &file.laws {
        let c = match (&l.scene, &l.controller, &l.platform) {
            (None, None, None) => own(),
            (_, _, Some(p)) if platform => p.clone(),
            _ if platform => continue,
            (Some(p), _, _) => {
                let law = suite.beside_in(p, roots)?;
                scene::parse(&law.read()?, &law.display_name())?
                    .scene()
                    .controller
                    .clone()
            }
            (None, Some(c), _) => c.clone(),
            (None, None, Some(_)) => continue,
        };
        out.push((l.name.clone(), c));
    }
    Ok(out)
}

/// The base scene with the task and the law in it: a path centred on `X(t0)` unless it says
/// where, a platform's orientation held at `X(t0)`'s or turning as the task's heading says.
fn case(
    base: &AnyScene,
    task: &Task,
    controller: &ControllerSpec,
    duration: f64,
) -> Result<AnyScene, SceneError> {
    let mut s = base.scene().clone();
    s.outputs = Default::default();
    s.controller = controller.clone();
    s.simulation.duration = duration;
    if let Some(p) = &task.path {
        let mut p = p.clone();
        let x0 = &s.initial.x;
        p.centre = p.centre.or(Some([x0[0], x0[1]]));
        if let Some(psi) = x0.get(2).filter(|_| p.kind != scene::PathKind::MinJerk) {
            p.psi = p.psi.or(Some(*psi));
            if let Some(h) = &task.heading {
                p.psi_amplitude = Some(h.amplitude);
                p.psi_period = h.period.or(p.psi_period);
            }
        }
        s.target.x = None;
        s.target.schedule = None;
        s.target.path = Some(p);
    }
    s.disturbance.extend(task.disturbance.iter().cloned());
    if task.sensing.is_some() {
        s.sensing = task.sensing.clone();
    }
    if task.estimate.is_some() {
        s.estimate = task.estimate.clone();
    }
    AnyScene::new(s)
}
