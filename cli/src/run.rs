//! `run`: a scene of any kind of robot on one or both models, through the library's
//! `scene::Run` (outputs checked before the run, streamed while it runs, completed when it
//! ends, is interrupted or stops on a fault). Here: the arguments, the progress bar, the table
//! or JSON, the exit code.

use super::progress::Progress;
use super::signals::Interrupts;
use super::{Outputs, load};
use parallel_npd::record::{PlotFormat, RecordingTarget};
use parallel_npd::runner::{Observer, Stop};
use parallel_npd::scene::{ModelChoice, Prepared, Run, RunReport, SceneRobot};

/// What a run is asked for on the command line.
pub(crate) struct Request {
    pub model: Option<ModelChoice>,
    pub duration: Option<f64>,
    pub record_every: Option<usize>,
    pub accuracy: Option<parallel_npd::runner::Accuracy>,
    pub max_output: f64,
    pub estimate: Option<std::path::PathBuf>,
}

/// The bar and the signals, as the library's run sees them.
pub(crate) struct Watch<'a> {
    pub bar: &'a Progress,
    pub stop: &'a Interrupts,
}

impl Observer for Watch<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.bar.update(done, total);
    }
    fn stop_requested(&self) -> bool {
        self.stop.requested()
    }
}

pub(crate) fn run(
    scene: &str,
    req: Request,
    out: Outputs,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let mut p = match &req.estimate {
        Some(file) => {
            use parallel_npd::scene::{Kind, Source};
            let source = Source::resolve(scene, Kind::Scene)?;
            parallel_npd::scene::open_with_estimate(&source, &Source::File(file.clone()))?
        }
        None => load(scene)?,
    };
    if let Some(n) = req.record_every {
        p = p.with_record_every(n)?;
    }
    if let Some(a) = req.accuracy {
        p = p.with_accuracy(a);
    }
    parallel_npd::for_any_scene!(&p, p => run_scene(p, &req, &out, stop))
}

/// `run` of a scene of kind `R`.
fn run_scene<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    req: &Request,
    out: &Outputs,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let mut run = Run::new(p).max_output(req.max_output);
    if let Some(m) = req.model {
        run = run.models(m);
    }
    if let Some(d) = req.duration {
        run = run.duration(d)?;
    }
    let run = with_outputs(run, out)?;
    let run = if out.no_outputs {
        run
    } else {
        run.scene_outputs()
    };
    let bar = Progress::new();
    let report = run.execute(&Watch { bar: &bar, stop })?;
    bar.finish();
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    print_report(&report, p, out)?;
    #[cfg(feature = "web_viewer")]
    if out.serve_web && report.stop.is_finished() {
        return Ok(serve_until_stopped(stop));
    }
    if let Stop::Fault(e) = &report.stop {
        eprintln!("run stopped: {e} (outputs written up to that point)");
    }
    Ok(super::stop_code(&report.stop, stop))
}

/// The outputs the command line names.
fn with_outputs<'a, R: SceneRobot<D>, const D: usize>(
    mut run: Run<'a, R, D>,
    out: &Outputs,
) -> anyhow::Result<Run<'a, R, D>> {
    if let Some(f) = &out.csv {
        run = run.csv(f);
    }
    if let Some(d) = &out.plots {
        let format: PlotFormat = out
            .plots_format
            .as_deref()
            .unwrap_or("png")
            .parse()
            .map_err(anyhow::Error::msg)?;
        run = run.plots(d, format);
    }
    if let Some(f) = &out.rrd {
        run = run.recording(RecordingTarget::File(f.clone()));
    }
    if out.spawn {
        run = run.recording(RecordingTarget::Spawn);
    }
    if let Some(a) = &out.connect {
        run = run.recording(RecordingTarget::Connect(a.clone()));
    }
    #[cfg(feature = "web_viewer")]
    if out.serve_web {
        run = run.recording(RecordingTarget::ServeWeb);
    }
    Ok(run)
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

fn print_report<R: SceneRobot<D>, const D: usize>(
    report: &RunReport<D>,
    p: &Prepared<R, D>,
    out: &Outputs,
) -> anyhow::Result<()> {
    let note = &p.scene().note;
    if out.json {
        let mut v = report.to_json();
        if let Some(n) = note {
            v["note"] = serde_json::json!(n);
        }
        out!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    out!("{}: {}", report.scene, p.scene().description);
    print_table(report)?;
    if let Some(n) = note {
        out!("note: {n}");
    }
    out!(
        "wall time {:.2} s, real-time factor {:.1}",
        report.wall_s,
        report.realtime_factor()
    );
    if report.stop.is_interrupted() {
        out!(
            "interrupted at t = {:.3} s: every output is complete up to there",
            report.simulated_s()
        );
    }
    let rrd = out.rrd.clone().or_else(|| {
        let paths = (!out.no_outputs).then(|| Run::new(p).scene_output_paths());
        paths.and_then(|p| {
            p.into_iter()
                .find(|f| f.extension().is_some_and(|e| e == "rrd"))
        })
    });
    if let Some(r) = rrd {
        // The version the recording is written with; newer viewers read it too (checked up
        // to 0.46.1), older ones do not.
        out!(
            "open the recording with rerun {v} or newer (pip install rerun-sdk=={v}): rerun {}",
            r.display(),
            v = viewer_version(),
        );
    }
    Ok(())
}

/// The settle column's heading: the scene's tube (`[metrics] tube`, and a platform's angle
/// tube), in mm and mrad.
fn settle_heading<const D: usize>(report: &RunReport<D>) -> String {
    use super::inspect::short;
    let Some(s) = report.runs.first().map(|r| &r.summary) else {
        return "settle".into();
    };
    let mm = short(1e3 * s.tube_radius_m);
    match s.angle_tube_rad {
        Some(a) => format!("settle {mm} mm, {} mrad", short(1e3 * a)),
        None => format!("settle {mm} mm"),
    }
}

fn print_table<const D: usize>(report: &RunReport<D>) -> anyhow::Result<()> {
    let angle = D > 2;
    out!(
        "{:<9} {:>12}{} {:>16} {:>28} {:>12}",
        "model",
        "final |X~|",
        if angle { "   final |psi~|" } else { "" },
        settle_heading(report),
        "peak torque per actuator",
        "loop gap"
    );
    for s in report.runs.iter().map(|r| &r.summary) {
        let peaks: Vec<String> = s.peak_torque_nm.iter().map(|v| format!("{v:.3}")).collect();
        let psi = s
            .final_angle_error_rad
            .map_or(String::new(), |a| format!(" {a:>10.3e} rad"));
        out!(
            "{:<9} {:>10.3e} m{psi} {:>16} {:>26} Nm {:>12}",
            s.model.as_str(),
            s.final_error_m,
            s.tube_entry_s
                .map_or("never".to_string(), |t| format!("{t:.2} s")),
            peaks.join(" "),
            s.max_loop_gap_m
                .map_or("-".to_string(), |g| format!("{g:.2e} m"))
        );
    }
    for s in report.runs.iter().map(|r| &r.summary) {
        if s.saturated_samples > 0 {
            out!(
                "{}: torque limits hit in {} control samples (per actuator: {:?})",
                s.model,
                s.saturated_samples,
                s.saturation_per_actuator
            );
        }
    }
    Ok(())
}

/// The viewer release that opens this build's recordings (`pip install rerun-sdk==VERSION`).
pub(crate) fn viewer_version() -> String {
    parallel_npd::build_info()
        .rerun
        .unwrap_or_else(|| "matching".into())
}
