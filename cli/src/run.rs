//! `run`: a scene on one or both models. Outputs are checked before the run (writable, within
//! the size limit), streamed while it runs (CSV rows and the recording), and completed when it
//! ends, is interrupted (SIGINT, SIGTERM) or stops on a fault.

use super::progress::Progress;
use super::signals::Interrupts;
use super::{Outputs, load};
use anyhow::Context;
use parallel_npd::record::{
    CsvStream, RecordError, RecordingTarget, RerunStream, RunInfo, plot_error, plot_path,
};
use parallel_npd::runner::{
    DecimatedTrace, ModelKind, RunSummary, Sample, SampleSink, Stop, SummaryBuilder, Trace,
};
use parallel_npd::scene::{ModelChoice, Prepared};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Samples kept in memory per run for the figures: memory stays flat in the run's length.
const KEPT_SAMPLES: usize = 20_000;

/// What a run is asked for on the command line.
pub(crate) struct Request {
    pub model: Option<ModelChoice>,
    pub duration: Option<f64>,
    pub record_every: Option<usize>,
    pub max_output: f64,
}

pub(crate) fn run(
    path: &Path,
    req: Request,
    out: Outputs,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let mut p = load(path)?;
    if let Some(n) = req.record_every {
        anyhow::ensure!(n >= 1, "--record-every must be at least 1, got {n}");
        p = p.with_record_every(n)?;
    }
    let out = out.or_scene(&p.scene().outputs);
    let duration = req.duration.unwrap_or(p.scene().simulation.duration);
    p.check_duration(duration)?;
    let runs = models(req.model.unwrap_or(p.scene().simulation.model));
    check_size(&p, runs.len(), duration, &out, req.max_output)?;
    check_outputs(&out)?;
    let mut sinks = Streams::open(&p, &out, runs.len() > 1)?;
    sinks.introduce(path, &p)?;
    let start = Instant::now();
    let bar = Progress::new(runs.len() as u64);
    let mut results = Vec::new();
    let mut ended = Stop::Finished;
    for (i, &model) in runs.iter().enumerate() {
        let expected = expected_samples(&p, duration);
        sinks.begin(model, expected);
        let mut sink = RunSink {
            model,
            streams: &mut sinks,
            kept: DecimatedTrace::new(model, KEPT_SAMPLES),
            summary: p.summary_builder(model),
            progress: &mut |done, total| bar.update(i as u64, model.as_str(), done, total),
            stop,
            failed: None,
        };
        let end = p.run_into(model, duration, &mut sink)?;
        if let Some(e) = sink.failed.take() {
            return Err(e.into());
        }
        let summary = sink.summary.finish(&end.saturation);
        results.push((summary, sink.kept.into_trace()));
        sinks.flush()?;
        let stopped = end.stop.is_interrupted();
        if ended.is_finished() {
            ended = end.stop;
        }
        if stopped {
            break;
        }
    }
    bar.finish();
    let wall = start.elapsed().as_secs_f64();
    let (summaries, traces): (Vec<RunSummary>, Vec<Trace>) = results.into_iter().unzip();
    if let Some(t) = ended.time() {
        let text = format!("run stopped: {ended}");
        sinks.note(t, &text, !ended.is_interrupted())?;
    }
    sinks.summary(&serde_json::to_string_pretty(&summaries)?)?;
    write_plots(path, &traces, &out)?;
    report(path, &p, &summaries, &out, wall, &ended)?;
    #[cfg(feature = "web_viewer")]
    if out.serve_web && ended.is_finished() {
        return Ok(serve_until_stopped(stop));
    }
    Ok(finish_code(&ended, stop))
}

/// The exit code of a run that ended with `ended`, saying why it stopped early.
fn finish_code(ended: &Stop, stop: &Interrupts) -> i32 {
    if let Stop::Fault(e) = ended {
        eprintln!("run stopped: {e} (outputs written up to that point)");
    }
    super::stop_code(ended, stop)
}

/// The web viewer reads from this process: it keeps serving until a stop signal.
#[cfg(feature = "web_viewer")]
fn serve_until_stopped(stop: &Interrupts) -> i32 {
    eprintln!("serving the run to the web viewer; Ctrl-C to stop");
    while !stop.requested() {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    0
}

fn models(choice: ModelChoice) -> Vec<ModelKind> {
    match choice {
        ModelChoice::Engine => vec![ModelKind::Engine],
        ModelChoice::Analytic => vec![ModelKind::Analytic],
        ModelChoice::Both => vec![ModelKind::Engine, ModelKind::Analytic],
    }
}

fn expected_samples(p: &Prepared, duration: f64) -> usize {
    let steps = (duration / p.scene().simulation.dt).round();
    (steps / p.record_every() as f64) as usize + 2
}

/// Refuses, before the run, outputs whose estimated size passes `max_bytes`.
fn check_size(
    p: &Prepared,
    runs: usize,
    duration: f64,
    out: &Outputs,
    max_bytes: f64,
) -> anyhow::Result<()> {
    let n = expected_samples(p, duration) as f64 * runs as f64;
    let m = p.robot().n() as f64;
    // Measured on the shipped scenes: ~17 bytes per CSV value; in a recording ~60 bytes per
    // scalar and ~100 per drawn point, plus the path re-logged about 200 times.
    let csv = n * 17.0 * (12.0 + m);
    let rrd = n * (60.0 * (11.0 + m) + 100.0 * (2.0 * m + 1.0) + 200.0 * 8.0 * 0.5);
    let total = out.csv.as_ref().map_or(0.0, |_| csv) + out.rrd.as_ref().map_or(0.0, |_| rrd);
    anyhow::ensure!(
        total <= max_bytes,
        "the outputs of this run would take about {:.2e} bytes ({n:.3e} samples), more than \
         --max-output = {max_bytes:.2e}; raise --max-output, record fewer samples \
         (--record-every) or shorten the run (--duration)",
        total
    );
    Ok(())
}

fn prepare_output(path: &Path) -> anyhow::Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    }
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Finds output problems before the run: directories that cannot be made, files that cannot
/// be written, no viewer at `--connect`.
fn check_outputs(out: &Outputs) -> anyhow::Result<()> {
    for f in [&out.rrd, &out.csv].into_iter().flatten() {
        prepare_output(f)?;
    }
    if let Some(d) = &out.plots {
        std::fs::create_dir_all(d)
            .with_context(|| format!("cannot create plot directory {}", d.display()))?;
    }
    if let Some(addr) = &out.connect {
        parallel_npd::record::probe_viewer_address(addr)?;
    }
    Ok(())
}

/// The streamed outputs of a run: CSV rows and recordings, written as samples arrive.
struct Streams {
    csv: Option<CsvStream>,
    recordings: Vec<RerunStream>,
}

impl Streams {
    fn open(p: &Prepared, out: &Outputs, both: bool) -> anyhow::Result<Self> {
        let csv = out
            .csv
            .as_ref()
            .map(|f| CsvStream::create(f, p.robot().n()))
            .transpose()?;
        let mut targets: Vec<RecordingTarget> = Vec::new();
        targets.extend(out.rrd.iter().map(|f| RecordingTarget::File(f.clone())));
        if out.spawn {
            if which_rerun() {
                targets.push(RecordingTarget::Spawn);
            } else {
                eprintln!(
                    "--spawn: the rerun viewer is not installed (pip install rerun-sdk==0.36.3); recording not shown"
                );
            }
        }
        targets.extend(
            out.connect
                .iter()
                .map(|a| RecordingTarget::Connect(a.clone())),
        );
        #[cfg(feature = "web_viewer")]
        if out.serve_web {
            targets.push(RecordingTarget::ServeWeb);
        }
        let recordings = targets
            .iter()
            .map(|t| RerunStream::open(t, p.robot(), both))
            .collect::<Result<_, _>>()?;
        Ok(Self { csv, recordings })
    }

    /// What the recordings know before the run: the scene and its settings, the events at
    /// known times, a path target's reference.
    fn introduce(&mut self, path: &Path, p: &Prepared) -> anyhow::Result<()> {
        self.describe(&run_info(path, p)?)?;
        for (t, text) in p.events()? {
            self.note(t, &text, false)?;
        }
        if p.target().as_path().is_some() {
            let points: Vec<[f64; 2]> = p
                .target()
                .points()
                .iter()
                .map(|(_, x)| [x.x, x.y])
                .collect();
            for r in &self.recordings {
                r.reference_path(&points)?;
            }
        }
        Ok(())
    }

    fn describe(&self, info: &RunInfo) -> Result<(), RecordError> {
        self.recordings.iter().try_for_each(|r| r.describe(info))
    }

    fn note(&mut self, t: f64, text: &str, warning: bool) -> Result<(), RecordError> {
        self.recordings
            .iter_mut()
            .try_for_each(|r| r.note(t, text, warning))?;
        self.flush()
    }

    fn summary(&mut self, json: &str) -> Result<(), RecordError> {
        self.recordings.iter().try_for_each(|r| r.summary(json))?;
        self.flush()
    }

    fn begin(&mut self, model: ModelKind, expected: usize) {
        self.recordings
            .iter_mut()
            .for_each(|r| r.begin(model, expected));
    }

    fn write(&mut self, model: ModelKind, s: &Sample) -> Result<(), RecordError> {
        if let Some(c) = &mut self.csv {
            c.write(model, s)?;
        }
        self.recordings.iter_mut().try_for_each(|r| r.log(s))
    }

    fn flush(&mut self) -> Result<(), RecordError> {
        if let Some(c) = &mut self.csv {
            c.flush()?;
        }
        self.recordings.iter_mut().try_for_each(|r| r.flush())
    }
}

/// One model's run: samples streamed out, summarised, and kept (decimated) for the figures.
struct RunSink<'a> {
    model: ModelKind,
    streams: &'a mut Streams,
    kept: DecimatedTrace,
    summary: SummaryBuilder,
    progress: &'a mut dyn FnMut(u64, u64),
    stop: &'a Interrupts,
    failed: Option<RecordError>,
}

impl SampleSink for RunSink<'_> {
    fn record(&mut self, s: &Sample) {
        self.summary.add(s);
        self.kept.push(s);
        if self.failed.is_none()
            && let Err(e) = self.streams.write(self.model, s)
        {
            self.failed = Some(e);
        }
    }
    fn progress(&mut self, done: u64, total: u64) {
        (self.progress)(done, total);
    }
    fn stop_requested(&self) -> bool {
        self.failed.is_some() || self.stop.requested()
    }
}

fn write_plots(path: &Path, traces: &[Trace], out: &Outputs) -> anyhow::Result<()> {
    let Some(d) = &out.plots else { return Ok(()) };
    let stem = path
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().to_string());
    let ext = out.plots_format.as_deref().unwrap_or("png");
    plot_error(
        &d.join(format!("{stem}_fig3_error.{ext}")),
        &format!("{stem}: end-effector position error (Fig. 3)"),
        traces,
    )?;
    plot_path(
        &d.join(format!("{stem}_fig4_path.{ext}")),
        &format!("{stem}: end-effector path (Fig. 4)"),
        traces,
    )?;
    Ok(())
}

fn report(
    path: &Path,
    p: &Prepared,
    summaries: &[RunSummary],
    out: &Outputs,
    wall: f64,
    ended: &Stop,
) -> anyhow::Result<()> {
    let simulated = summaries.iter().map(|s| s.duration_s).fold(0.0, f64::max);
    let realtime = simulated * summaries.len() as f64 / wall;
    let interrupted = ended.is_interrupted();
    if out.json {
        let json = serde_json::json!({
            "scene": path.display().to_string(),
            "runs": summaries,
            "final_error_m": summaries.first().map(|s| s.final_error_m),
            "settle_time_1mm_s": summaries.first().and_then(|s| s.settle_time_1mm_s),
            "peak_torque_nm": summaries.first().map(|s| s.peak_torque_nm.clone()),
            "max_loop_gap_m": summaries.iter().find_map(|s| s.max_loop_gap_m),
            "saturated_samples": summaries.iter().map(|s| s.saturated_samples).sum::<u64>(),
            "wall_s": wall,
            "realtime_factor": realtime,
            "interrupted": interrupted,
            "time_reached_s": ended.time().unwrap_or(simulated),
            "failure": (!ended.is_finished()).then(|| ended.to_string()),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
        return Ok(());
    }
    println!("{}: {}", path.display(), p.scene().description);
    print_table(summaries);
    println!("wall time {wall:.2} s, real-time factor {realtime:.1}");
    if interrupted {
        println!("interrupted at t = {simulated:.3} s: every output is complete up to there");
    }
    if let Some(r) = &out.rrd {
        println!("open the recording with: rerun {}", r.display());
    }
    Ok(())
}

fn print_table(summaries: &[RunSummary]) {
    println!(
        "{:<9} {:>12} {:>14} {:>28} {:>12}",
        "model", "final |X~|", "settle 1 mm", "peak torque per actuator", "loop gap"
    );
    for s in summaries {
        let peaks: Vec<String> = s.peak_torque_nm.iter().map(|v| format!("{v:.3}")).collect();
        println!(
            "{:<9} {:>10.3e} m {:>14} {:>26} Nm {:>12}",
            s.model.as_str(),
            s.final_error_m,
            s.settle_time_1mm_s
                .map_or("never".to_string(), |t| format!("{t:.2} s")),
            peaks.join(" "),
            s.max_loop_gap_m
                .map_or("-".to_string(), |g| format!("{g:.2e} m"))
        );
    }
    for s in summaries.iter().filter(|s| s.saturated_samples > 0) {
        println!(
            "{}: torque limits hit in {} control samples (per actuator: {:?})",
            s.model, s.saturated_samples, s.saturation_per_actuator
        );
    }
}

/// The scene, its resolved settings and the versions, for the recording's properties.
fn run_info(path: &Path, p: &Prepared) -> anyhow::Result<RunInfo> {
    let git = std::process::Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let settings = serde_json::json!({
        "description": p.scene().description,
        "robot": p.robot(),
        "estimated": p.estimated(),
        "base_pose": p.scene().robot.base_pose,
        "controller": p.scene().controller,
        "simulation": p.scene().simulation,
        "limits": p.scene().limits,
        "parallel_npd": env!("CARGO_PKG_VERSION"),
        "git": git,
        "rapier2d": "0.36",
        "engine_precision": if cfg!(feature = "f64") { "f64" } else { "f32" },
    });
    Ok(RunInfo {
        scene_file: path.display().to_string(),
        scene_text: std::fs::read_to_string(path).unwrap_or_default(),
        settings_json: serde_json::to_string_pretty(&settings)?,
    })
}

fn which_rerun() -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join("rerun").is_file()))
}

impl Outputs {
    /// Each output the command line does not name comes from the scene's `[outputs]` (already
    /// confined to the working directory by the scene parser).
    fn or_scene(mut self, scene: &parallel_npd::scene::OutputSpec) -> Self {
        let path = |s: &Option<String>| s.as_ref().map(PathBuf::from);
        self.rrd = self.rrd.or_else(|| path(&scene.rrd));
        self.csv = self.csv.or_else(|| path(&scene.csv));
        self.plots = self.plots.or_else(|| path(&scene.plots));
        self
    }
}
