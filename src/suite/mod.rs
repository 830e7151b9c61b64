//! The task suite (feature `sweep`): every robot of a suite file on every task (set point,
//! paths, payload pick-up, a push, a real camera), under every law, on either or both models,
//! in parallel; one row of tracking metrics per run.

use crate::runner::{
    Disturbance, ModelKind, Observer, RunSummary, Sample, SampleSink, SummaryBuilder,
};
use crate::scene::{self, ControllerSpec, PathSpec, Prepared, SceneError, SensingSpec, Source};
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
    pub laws: Vec<crate::sweep::LawEntry>,
    /// The tasks.
    pub tasks: Vec<Task>,
}

fn default_window() -> f64 {
    crate::runner::TRACKING_WINDOW_S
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
    /// RMS `|X~|` after the window, m.
    pub rms_error_m: Option<f64>,
    /// Largest `|X~|` after the window, m.
    pub max_error_m: Option<f64>,
    /// When it entered and stayed within 1 mm, s.
    pub settle_time_1mm_s: Option<f64>,
    /// Largest `|tau_i|`, N m.
    pub peak_torque_nm: f64,
    /// RMS of the torque's internal-force part, N m.
    pub internal_force_nm: f64,
    /// The fault that stopped the run (its kind and time), if any.
    pub fault: Option<String>,
}

/// A suite ready to run: one prepared scene per (robot, task, law).
pub struct Suite {
    /// The file.
    pub file: SuiteFile,
    /// (robot, task, law, scene).
    pub cases: Vec<(String, String, String, Prepared)>,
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
        let mut cases = Vec::new();
        for robot in &file.robots {
            let base_source = source.beside_in(robot, roots)?;
            let base = scene::parse(&base_source.read()?, &base_source.display_name())?;
            let name = base_source.stem();
            let laws = laws(&file, source, roots, &base)?;
            for task in &file.tasks {
                for (law, controller) in &laws {
                    let scene = case(&base, task, controller, file.duration).map_err(|e| {
                        SweepError::field(format!("{name} / {} / {law}", task.name), e.to_string())
                    })?;
                    cases.push((name.clone(), task.name.clone(), law.clone(), scene));
                }
            }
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
        let (robot, task, law, scene) = &self.cases[case];
        let mut sink = Metrics {
            summary: scene.summary_builder(model).with_window(self.file.window),
            observer,
        };
        let end = scene.run_into(model, self.file.duration, &mut sink)?;
        if end.stop.is_interrupted() {
            return Ok(None);
        }
        let s: RunSummary = sink.summary.finish(&end.saturation);
        Ok(Some(Row {
            robot: robot.clone(),
            task: task.clone(),
            law: law.clone(),
            model: model.as_str().into(),
            rms_error_m: s.rms_error_m,
            max_error_m: s.max_error_after_window_m,
            settle_time_1mm_s: s.settle_time_1mm_s,
            peak_torque_nm: s.peak_torque_nm.iter().copied().fold(0.0, f64::max),
            internal_force_nm: s.internal_force_rms_nm,
            fault: end
                .fault()
                .map(|f| format!("{} at {:.3} s", f.kind(), f.time())),
        }))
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

impl SampleSink for Metrics<'_> {
    fn record(&mut self, s: &Sample) {
        self.summary.add(s);
    }
    fn stop_requested(&self) -> bool {
        self.observer.stop_requested()
    }
}

/// The laws of the suite for one robot: each entry's controller (from its scene or inline),
/// or the robot's own.
fn laws(
    file: &SuiteFile,
    suite: &Source,
    roots: &scene::Roots,
    base: &Prepared,
) -> Result<Vec<(String, ControllerSpec)>, SweepError> {
    if file.laws.is_empty() {
        return Ok(vec![("neural_pd".into(), base.scene().controller.clone())]);
    }
    file.laws
        .iter()
        .map(|l| {
            let c = match (&l.scene, &l.controller) {
                (Some(p), _) => {
                    let law = suite.beside_in(p, roots)?;
                    scene::parse(&law.read()?, &law.display_name())?
                        .scene()
                        .controller
                        .clone()
                }
                (None, Some(c)) => c.clone(),
                (None, None) => base.scene().controller.clone(),
            };
            Ok((l.name.clone(), c))
        })
        .collect()
}

/// The base scene with the task and the law in it.
fn case(
    base: &Prepared,
    task: &Task,
    controller: &ControllerSpec,
    duration: f64,
) -> Result<Prepared, SceneError> {
    let mut s = base.scene().clone();
    s.outputs = Default::default();
    s.controller = controller.clone();
    s.simulation.duration = duration;
    if let Some(p) = &task.path {
        let mut p = p.clone();
        p.centre = p.centre.or(Some([base.x0().x, base.x0().y]));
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
    Prepared::new(s)
}
