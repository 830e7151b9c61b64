//! One run of a scene on one or both models with its outputs, the same for every front end (the
//! command-line tool, the Python package, a user's own `main`): the outputs are checked before
//! the run (writable, within the size limit), streamed while it runs (CSV rows, recordings), and
//! completed when it ends, is interrupted or stops on a fault; the figures are drawn at the end.
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! use parallel_npd::scene::{self, Run, Source};
//! let paper = scene::open_as::<parallel_npd::robot::Robot, 2>(&Source::resolve(
//!     "paper",
//!     scene::Kind::Scene,
//! )?)?;
//! let report = Run::new(&paper).duration(2.0)?.execute(&())?;
//! println!("{}", report.to_json());
//! # Ok(())
//! # }
//! ```

use super::outputs::Streams;
use super::robots::SceneRobot;
use super::{ModelChoice, Prepared, SceneError};
#[cfg(feature = "record")]
use crate::record::PlotFormat;
use crate::record::RecordError;
#[cfg(feature = "rerun")]
use crate::record::RecordingTarget;
use crate::runner::{
    DecimatedTrace, ModelKind, Observer, RunSummary, Sample, SampleSink, Stop, SummaryBuilder,
    Trace,
};
use serde::Serialize;
#[cfg(feature = "record")]
use std::path::PathBuf;
use std::time::Instant;

/// Samples kept in memory per model for the figures and the report, unless every sample is
/// asked for: memory stays flat in the run's length.
pub const KEPT_SAMPLES: usize = 20_000;

/// A run of a scene, set up step by step; [`Run::execute`] carries it out.
#[derive(Debug, Clone)]
pub struct Run<'a, R = crate::robot::Robot, const D: usize = 2> {
    pub(super) scene: &'a Prepared<R, D>,
    pub(super) models: ModelChoice,
    pub(super) duration: f64,
    keep_all: bool,
    max_output_bytes: f64,
    #[cfg_attr(not(any(feature = "record", feature = "rerun")), allow(dead_code))]
    pub(super) outputs: Outputs,
}

/// Where a run's samples go besides the report.
#[derive(Debug, Clone, Default)]
pub(super) struct Outputs {
    #[cfg(feature = "record")]
    pub(super) csv: Option<PathBuf>,
    #[cfg(feature = "record")]
    pub(super) plots: Option<(PathBuf, PlotFormat)>,
    #[cfg(feature = "rerun")]
    pub(super) recordings: Vec<RecordingTarget>,
}

/// Why a run could not be carried out. A fault of the simulation is not one: it ends the run
/// early and is the report's [`RunReport::stop`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The scene or a setting of the run.
    #[error("{0}")]
    Scene(#[from] SceneError),
    /// The outputs would be larger than allowed.
    #[error(
        "the outputs of this run would take about {estimate:.2e} bytes ({samples:.3e} samples), \
         more than --max-output = {limit:.2e}; raise --max-output, record fewer samples \
         (--record-every) or shorten the run (--duration)"
    )]
    TooLarge {
        /// Estimated bytes.
        estimate: f64,
        /// Samples recorded in all.
        samples: f64,
        /// The limit, bytes.
        limit: f64,
    },
    /// An output could not be opened or written.
    #[error(transparent)]
    Output(#[from] RecordError),
    /// Two outputs, or an output and the scene file, are one file.
    #[error("{second} would be written to `{}`, which is {first} too: give each its own file", path.display())]
    SameFile {
        /// What else the file is (the scene file, the CSV, a figure, the recording).
        first: String,
        /// The output that would write over it.
        second: String,
        /// The file.
        path: std::path::PathBuf,
    },
}

/// What a run did, per model and as a whole.
#[derive(Debug, Clone)]
pub struct RunReport<const D: usize = 2> {
    /// The scene's name (the file it was read from).
    pub scene: String,
    /// One entry per model that ran, in order (the engine first).
    pub runs: Vec<ModelRun<D>>,
    /// Why the run ended: the first model that did not finish says so.
    pub stop: Stop,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// What the run could not do but went on without (a viewer that is not installed).
    pub warnings: Vec<String>,
}

/// One model's part of a run.
#[derive(Debug, Clone)]
pub struct ModelRun<const D: usize = 2> {
    /// Its summary numbers (with the scene's `[metrics]`).
    pub summary: RunSummary,
    /// Its samples: every one with [`Run::keep_all_samples`], else at most [`KEPT_SAMPLES`]
    /// spread over the whole run.
    pub trace: Trace<D>,
}

impl<'a, R: SceneRobot<D>, const D: usize> Run<'a, R, D> {
    /// The scene's own run: its models and duration, no outputs, [`KEPT_SAMPLES`] kept per
    /// model, outputs up to 2e9 bytes.
    pub fn new(scene: &'a Prepared<R, D>) -> Self {
        Self {
            scene,
            models: scene.scene().simulation.model,
            duration: scene.scene().simulation.duration,
            keep_all: false,
            max_output_bytes: 2e9,
            outputs: Outputs::default(),
        }
    }

    /// On these models instead of the scene's.
    pub fn models(mut self, models: ModelChoice) -> Self {
        self.models = models;
        self
    }

    /// For `seconds` instead of the scene's duration (checked against the scene's step).
    pub fn duration(mut self, seconds: f64) -> Result<Self, SceneError> {
        self.scene.check_duration(seconds)?;
        self.duration = seconds;
        Ok(self)
    }

    /// Keeps every recorded sample in the report instead of [`KEPT_SAMPLES`] per model.
    pub fn keep_all_samples(mut self) -> Self {
        self.keep_all = true;
        self
    }

    /// Refuses, before it starts, a run whose outputs are estimated above `bytes`.
    pub fn max_output(mut self, bytes: f64) -> Self {
        self.max_output_bytes = bytes;
        self
    }

    /// Streams the trace of every model to a CSV file.
    #[cfg(feature = "record")]
    pub fn csv(mut self, path: impl Into<PathBuf>) -> Self {
        self.outputs.csv = Some(path.into());
        self
    }

    /// Draws Figs. 3 and 4 into `dir` when the run ends (`{scene}_fig3_error.{ext}`,
    /// `{scene}_fig4_path.{ext}`).
    #[cfg(feature = "record")]
    pub fn plots(mut self, dir: impl Into<PathBuf>, format: PlotFormat) -> Self {
        self.outputs.plots = Some((dir.into(), format));
        self
    }

    /// Streams a rerun recording to `target` (several targets may be given).
    #[cfg(feature = "rerun")]
    pub fn recording(mut self, target: RecordingTarget) -> Self {
        self.outputs.recordings.push(target);
        self
    }

    /// Adds the outputs the scene's `[outputs]` names, each one only if not given already;
    /// `{scene}` in a path is the scene file's name (so a copied scene writes its own files).
    #[cfg_attr(not(any(feature = "record", feature = "rerun")), allow(unused_mut))]
    pub fn scene_outputs(mut self) -> Self {
        let spec = &self.scene.scene().outputs;
        let stem = self.stem();
        let _path = |p: &String| std::path::PathBuf::from(p.replace("{scene}", &stem));
        #[cfg(feature = "record")]
        {
            if self.outputs.csv.is_none() {
                self.outputs.csv = spec.csv.as_ref().map(_path);
            }
            if self.outputs.plots.is_none() {
                self.outputs.plots = spec.plots.as_ref().map(|d| (_path(d), PlotFormat::Png));
            }
        }
        #[cfg(feature = "rerun")]
        if let Some(rrd) = &spec.rrd {
            let has_file = self
                .outputs
                .recordings
                .iter()
                .any(|t| matches!(t, RecordingTarget::File(_)));
            if !has_file {
                self.outputs
                    .recordings
                    .push(RecordingTarget::File(_path(rrd)));
            }
        }
        let _ = spec;
        self
    }

    /// Where the scene's `[outputs]` write, `{scene}` filled in: what [`Run::scene_outputs`]
    /// adds.
    pub fn scene_output_paths(&self) -> Vec<std::path::PathBuf> {
        let spec = &self.scene.scene().outputs;
        let stem = self.stem();
        [&spec.rrd, &spec.csv, &spec.plots]
            .into_iter()
            .flatten()
            .map(|p| std::path::PathBuf::from(p.replace("{scene}", &stem)))
            .collect()
    }

    /// The scene being run.
    pub fn scene(&self) -> &Prepared<R, D> {
        self.scene
    }

    /// The models that run, in order.
    pub fn model_list(&self) -> Vec<ModelKind> {
        self.models.models()
    }

    /// The run's length, s.
    pub fn length(&self) -> f64 {
        self.duration
    }

    /// Samples recorded per model.
    pub fn expected_samples(&self) -> usize {
        let steps = (self.duration / self.scene.scene().simulation.dt).round();
        (steps / self.scene.record_every() as f64) as usize + 2
    }

    /// The estimated size of every output together, bytes.
    #[cfg_attr(not(any(feature = "record", feature = "rerun")), allow(unused_mut))]
    pub fn estimated_output_bytes(&self) -> f64 {
        let samples = self.expected_samples() as f64 * self.model_list().len() as f64;
        let m = self.scene.robot().n();
        let mut total = 0.0;
        #[cfg(feature = "record")]
        if self.outputs.csv.is_some() {
            total += crate::record::estimated_csv_bytes(samples, m, D);
        }
        #[cfg(feature = "rerun")]
        {
            let files = self.outputs.recordings.iter();
            let files = files
                .filter(|t| matches!(t, RecordingTarget::File(_)))
                .count();
            total += files as f64 * crate::record::estimated_recording_bytes(samples, m, R::KIND);
        }
        let _ = (samples, m);
        total
    }

    /// Runs every model in turn. Outputs are checked and opened first; an `observer` stop ends
    /// the run at the next step with every output complete up to there.
    pub fn execute(&self, observer: &dyn Observer) -> Result<RunReport<D>, RunError> {
        self.check_size()?;
        self.check_distinct_files()?;
        let mut streams = Streams::open(self)?;
        streams.introduce(self.scene)?;
        let start = Instant::now();
        let models = self.model_list();
        let mut runs = Vec::new();
        let mut stop = Stop::Finished;
        for (i, &model) in models.iter().enumerate() {
            let (run, end) = self.run_model(model, i, &mut streams, observer)?;
            runs.push(run);
            let interrupted = end.is_interrupted();
            if stop.is_finished() {
                stop = end;
            }
            if interrupted {
                break;
            }
        }
        let summaries: Vec<&RunSummary> = runs.iter().map(|r| &r.summary).collect();
        streams.finish(
            &stop,
            &serde_json::to_string_pretty(&summaries).unwrap_or_default(),
        )?;
        let traces: Vec<Trace<D>> = runs.iter().map(|r| r.trace.clone()).collect();
        let mut warnings = streams.warnings();
        if !self.draw_figures(&traces, observer)? {
            warnings.push("figures not drawn: a stop was asked before they were done".into());
            if stop.is_finished() {
                let t = traces.iter().filter_map(|t| t.samples.last()).map(|s| s.t);
                stop = Stop::Interrupted {
                    t: t.fold(0.0, f64::max),
                };
            }
        }
        Ok(RunReport {
            scene: self.scene.name().to_string(),
            runs,
            stop,
            wall_s: start.elapsed().as_secs_f64(),
            warnings,
        })
    }

    fn check_size(&self) -> Result<(), RunError> {
        let estimate = self.estimated_output_bytes();
        if estimate > self.max_output_bytes {
            return Err(RunError::TooLarge {
                estimate,
                samples: self.expected_samples() as f64 * self.model_list().len() as f64,
                limit: self.max_output_bytes,
            });
        }
        Ok(())
    }

    /// Every file the run writes and the scene file it reads, named.
    fn files(&self) -> Vec<(String, std::path::PathBuf)> {
        let mut files = Vec::new();
        let input = std::path::Path::new(self.scene.name());
        if input.is_file() {
            files.push(("the scene file".to_string(), input.to_path_buf()));
        }
        #[cfg(feature = "record")]
        {
            if let Some(csv) = &self.outputs.csv {
                files.push(("the CSV".to_string(), csv.clone()));
            }
            if let Some((dir, format)) = &self.outputs.plots {
                for fig in ["fig3_error", "fig4_path"] {
                    let name = format!("{}_{fig}.{}", self.stem(), format.extension());
                    files.push((format!("the figure {name}"), dir.join(name)));
                }
            }
        }
        #[cfg(feature = "rerun")]
        for t in &self.outputs.recordings {
            if let RecordingTarget::File(f) = t {
                files.push(("the recording".to_string(), f.clone()));
            }
        }
        files
    }

    /// Refuses a run whose outputs would overwrite the scene file it was read from, or each
    /// other (the CSV and the recording in one file).
    fn check_distinct_files(&self) -> Result<(), RunError> {
        let files: Vec<(String, std::path::PathBuf)> = self.files();
        let ids: Vec<std::path::PathBuf> = files.iter().map(|(_, p)| file_identity(p)).collect();
        for (i, (second, path)) in files.iter().enumerate() {
            if let Some(j) = ids[..i].iter().position(|id| *id == ids[i]) {
                return Err(RunError::SameFile {
                    first: files[j].0.clone(),
                    second: second.clone(),
                    path: path.clone(),
                });
            }
        }
        Ok(())
    }

    /// One model's run: its samples summarised, kept and streamed out.
    fn run_model(
        &self,
        model: ModelKind,
        index: usize,
        streams: &mut Streams<R, D>,
        observer: &dyn Observer,
    ) -> Result<(ModelRun<D>, Stop), RunError> {
        streams.begin(model, self.expected_samples());
        let cap = if self.keep_all {
            usize::MAX
        } else {
            KEPT_SAMPLES
        };
        let mut sink = ModelSink {
            model,
            streams,
            kept: DecimatedTrace::new(model, cap),
            summary: self.scene.summary_builder(model),
            observer,
            offset: index as u64,
            runs: self.model_list().len() as u64,
            failed: None,
        };
        let end = self.scene.run_into(model, self.duration, &mut sink)?;
        if let Some(e) = sink.failed.take() {
            return Err(e.into());
        }
        let summary = sink.summary.finish(&end.saturation);
        let trace = sink.kept.into_trace();
        streams.flush()?;
        Ok((ModelRun { summary, trace }, end.stop))
    }

    /// Figs. 3 and 4, unless a stop is asked first (then false: not every figure drawn).
    fn draw_figures(&self, traces: &[Trace<D>], observer: &dyn Observer) -> Result<bool, RunError> {
        #[cfg(feature = "record")]
        if let Some((dir, format)) = &self.outputs.plots {
            let stem = self.stem();
            let ext = format.extension();
            if observer.stop_requested() {
                return Ok(false);
            }
            crate::record::plot_error(
                &dir.join(format!("{stem}_fig3_error.{ext}")),
                &format!("{stem}: end-effector position error (Fig. 3)"),
                traces,
            )?;
            if observer.stop_requested() {
                return Ok(false);
            }
            crate::record::plot_path(
                &dir.join(format!("{stem}_fig4_path.{ext}")),
                &format!("{stem}: end-effector path (Fig. 4)"),
                traces,
            )?;
        }
        let _ = (traces, observer);
        Ok(true)
    }

    /// The scene's name for output files: its file stem (`scene` when it has none that can be
    /// a file name).
    fn stem(&self) -> String {
        let stem = std::path::Path::new(self.scene.name())
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .filter(|s| !s.is_empty() && s != "." && s != "..");
        stem.unwrap_or_else(|| "scene".into())
    }
}

/// One model's samples: into the summary, the kept trace and the streams.
struct ModelSink<'a, R, const D: usize> {
    model: ModelKind,
    streams: &'a mut Streams<R, D>,
    kept: DecimatedTrace<D>,
    summary: SummaryBuilder,
    observer: &'a dyn Observer,
    offset: u64,
    runs: u64,
    failed: Option<RecordError>,
}

impl<R: SceneRobot<D>, const D: usize> SampleSink<D> for ModelSink<'_, R, D> {
    fn record(&mut self, s: &Sample<D>) {
        self.summary.add(s);
        self.kept.push(s);
        if self.failed.is_none()
            && let Err(e) = self.streams.write(self.model, s)
        {
            self.failed = Some(e);
        }
    }
    fn progress(&mut self, done: u64, total: u64) {
        // Every model's run as one span of `runs * total` steps.
        self.observer
            .progress(self.offset * total + done, self.runs * total);
    }
    fn stop_requested(&self) -> bool {
        self.failed.is_some() || self.observer.stop_requested()
    }
}

/// The summary numbers of the JSON report: the per-model summaries and the first model's
/// headline figures.
#[derive(Serialize)]
struct ReportJson<'a> {
    scene: &'a str,
    runs: Vec<&'a RunSummary>,
    final_error_m: Option<f64>,
    settle_time_1mm_s: Option<f64>,
    peak_torque_nm: Option<&'a [f64]>,
    max_loop_gap_m: Option<f64>,
    saturated_samples: u64,
    wall_s: f64,
    realtime_factor: f64,
    interrupted: bool,
    time_reached_s: f64,
    failure: Option<String>,
}

impl<const D: usize> RunReport<D> {
    /// Simulated time reached by the longest model run, s.
    pub fn simulated_s(&self) -> f64 {
        self.runs
            .iter()
            .map(|r| r.summary.duration_s)
            .fold(0.0, f64::max)
    }

    /// Simulated seconds per wall second, over every model run.
    pub fn realtime_factor(&self) -> f64 {
        self.simulated_s() * self.runs.len() as f64 / self.wall_s
    }

    /// The report as JSON: `scene`, `runs` (the per-model summaries), the first model's
    /// `final_error_m`, `settle_time_1mm_s` and `peak_torque_nm`, `max_loop_gap_m`,
    /// `saturated_samples`, `wall_s`, `realtime_factor`, `interrupted`, `time_reached_s` and
    /// `failure`.
    pub fn to_json(&self) -> serde_json::Value {
        let first = self.runs.first().map(|r| &r.summary);
        let json = ReportJson {
            scene: &self.scene,
            runs: self.runs.iter().map(|r| &r.summary).collect(),
            final_error_m: first.map(|s| s.final_error_m),
            settle_time_1mm_s: first.and_then(|s| s.settle_time_1mm_s),
            peak_torque_nm: first.map(|s| s.peak_torque_nm.as_slice()),
            max_loop_gap_m: self.runs.iter().find_map(|r| r.summary.max_loop_gap_m),
            saturated_samples: self.runs.iter().map(|r| r.summary.saturated_samples).sum(),
            wall_s: self.wall_s,
            realtime_factor: self.realtime_factor(),
            interrupted: self.stop.is_interrupted(),
            time_reached_s: self.stop.time().unwrap_or(self.simulated_s()),
            failure: (!self.stop.is_finished()).then(|| self.stop.to_string()),
        };
        serde_json::to_value(json).unwrap_or_default()
    }
}

/// Whether two paths name one file (made absolute, links followed; a file not made yet by
/// its directory's real path): an output over an input is refused with it.
pub fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    file_identity(a) == file_identity(b)
}

/// What a path names once made absolute and its links followed (those of its directory when
/// the file does not exist yet), so that two spellings of one file compare equal.
fn file_identity(p: &std::path::Path) -> std::path::PathBuf {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    if let Ok(real) = abs.canonicalize() {
        return real;
    }
    match (abs.parent().map(|d| d.canonicalize()), abs.file_name()) {
        (Some(Ok(dir)), Some(name)) => dir.join(name),
        _ => abs,
    }
}
