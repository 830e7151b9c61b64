//! `sweep` and `merge`: the robustness campaigns of `parallel_npd::sweep` with a progress bar,
//! signals, a table of the results and the worst samples as rerun recordings.

use crate::signals::Interrupts;
use parallel_npd::record::{RecordingTarget, RerunStream, RunInfo};
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{Kind, Prepared, Roots, SceneRobot, Source};
use parallel_npd::sweep::{self, RunOptions, Shard, SweepError, SweepPlan};
use std::path::{Path, PathBuf};

/// What `parallel-npd sweep` was asked.
#[derive(clap::Args)]
pub(crate) struct Request {
    /// Random draws per grid cell (overrides the file's `samples`).
    #[arg(long, allow_negative_numbers = true)]
    pub samples: Option<u64>,
    /// Seed of every draw (overrides the file's).
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
    /// Worker threads (0: one per core). Results do not depend on it.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// Which model runs the samples: analytic or engine.
    #[arg(long, value_parser = crate::parse_model_kind)]
    pub model: Option<ModelKind>,
    /// The engine's accuracy preset for every sample (fast, balanced or precise) instead of
    /// the base scene's iterations and joints; a resume must name it again.
    #[arg(long, value_parser = clap::builder::ValueParser::new(str::parse::<parallel_npd::runner::Accuracy>))]
    pub accuracy: Option<parallel_npd::runner::Accuracy>,
    /// Length of each run, s (overrides the file's).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::finite)]
    pub duration: Option<f64>,
    /// Run the analytic model's samples one at a time instead of four to a core in SIMD lanes
    /// (the rows are the same; only slower).
    #[arg(long)]
    pub no_lanes: bool,
    /// Output directory (default: out/sweeps/NAME).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Finish the sweep already in --out.
    #[arg(long)]
    pub resume: bool,
    /// Run part K of N (samples with id % N == K - 1), e.g. as a SLURM array job.
    #[arg(long)]
    pub shard: Option<String>,
    /// Save the K worst samples of the first law side by side as a rerun recording.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
    pub record_worst: usize,
    /// Format of the figures.
    #[arg(long, value_parser = ["png", "svg"], default_value = "png")]
    pub plots_format: String,
    /// Print summary.json instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Largest estimated size of the sweep's files, bytes; a sweep past it does not start.
    #[arg(long, default_value_t = 2e9, allow_negative_numbers = true, value_parser = crate::finite)]
    pub max_output: f64,
    /// Another directory the sweep's scenes may come from (they must otherwise lie under the
    /// sweep file's own directory, links followed); may be given more than once.
    #[arg(long, value_name = "DIR")]
    pub allow_root: Vec<PathBuf>,
    /// Replace the base scene's `[estimate]` with the one in this file (as `identify
    /// kinematics --write` makes it); a resume must name it again.
    #[arg(long, value_name = "FILE")]
    pub estimate: Option<PathBuf>,
}

/// A bar and the signals, as a sweep sees them.
pub(crate) struct SweepBar<'a> {
    pub bar: indicatif::ProgressBar,
    pub stop: &'a Interrupts,
}

type Bar<'a> = SweepBar<'a>;

impl parallel_npd::runner::Observer for SweepBar<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(done);
        self.bar.set_message(rate_message(&self.bar, done, total));
    }
    fn stop_requested(&self) -> bool {
        self.stop.requested()
    }
}

/// A bar over `what` (samples, runs) on a terminal, hidden otherwise; its rate shows once the
/// first one is done, with three significant digits.
pub(crate) fn bar(what: &str) -> indicatif::ProgressBar {
    let target = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressDrawTarget::stderr()
    } else {
        indicatif::ProgressDrawTarget::hidden()
    };
    let bar = indicatif::ProgressBar::with_draw_target(None, target);
    let template =
        format!("{{spinner}} {what} {{pos}}/{{len}} [{{bar:40}}] {{percent:>3}}% {{msg}}");
    if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// The bar's message: the rate and the time left, once there is something to measure.
fn rate_message(bar: &indicatif::ProgressBar, done: u64, total: u64) -> String {
    let elapsed = bar.elapsed().as_secs_f64();
    if done == 0 || elapsed <= 0.0 {
        return String::new();
    }
    let rate = done as f64 / elapsed;
    let left = total.saturating_sub(done) as f64 / rate;
    format!("{} /s, {:.0} s left", significant(rate), left)
}

/// `x` with three significant digits (`54.7`, `0.123`, `1230`).
fn significant(x: f64) -> String {
    let digits = if x >= 100.0 {
        0
    } else if x >= 10.0 {
        1
    } else if x >= 1.0 {
        2
    } else {
        3
    };
    format!("{x:.digits$}")
}

/// The exit code of a sweep error: 2 for input, the signal's for an interruption, 1 otherwise.
fn fail(e: SweepError, stop: &Interrupts) -> anyhow::Result<i32> {
    let code = match &e {
        SweepError::Interrupted { .. } | SweepError::Stopped { .. } => stop.exit_code(),
        e if e.is_input() => 2,
        _ => 1,
    };
    eprintln!("error: {}", parallel_npd::scene::printable(&e.to_string()));
    Ok(code)
}

fn plan_for(arg: &str, req: &Request) -> Result<SweepPlan, SweepError> {
    let roots = Roots::new(&req.allow_root, "--allow-root")?;
    let mut plan = SweepPlan::open_in(&Source::resolve(arg, Kind::Sweep)?, &roots)?;
    if let Some(n) = req.samples {
        plan = plan.with_samples(n, "--samples")?;
    }
    if let Some(s) = req.seed {
        plan = plan.with_seed(s);
    }
    if let Some(m) = req.model {
        plan = plan.with_model(m);
    }
    if let Some(a) = req.accuracy {
        plan = plan.with_accuracy(a);
    }
    if let Some(e) = &req.estimate {
        plan = plan.with_estimate(&Source::File(e.clone()))?;
    }
    if let Some(d) = req.duration {
        plan = plan.with_duration(d, "--duration")?;
    }
    Ok(plan.with_lanes(!req.no_lanes))
}

/// `parallel-npd sweep SWEEP.toml ...`
pub(crate) fn sweep(path: &str, req: Request, stop: &Interrupts) -> anyhow::Result<i32> {
    let setup = || -> Result<(SweepPlan, RunOptions), SweepError> {
        let plan = plan_for(path, &req)?;
        let shard = req
            .shard
            .as_deref()
            .map(Shard::parse)
            .transpose()?
            .unwrap_or(Shard::ALL);
        let out = req
            .out
            .clone()
            .unwrap_or_else(|| Path::new("out/sweeps").join(&plan.name));
        let estimate = plan.estimated_output_bytes(shard);
        if estimate > req.max_output {
            return Err(SweepError::Field {
                path: "--max-output".into(),
                reason: format!(
                    "the sweep's files would take about {estimate:.2e} bytes ({} samples x {} laws), \
                     more than --max-output = {:.2e}; raise --max-output or draw fewer samples",
                    plan.total(),
                    plan.laws.len(),
                    req.max_output
                ),
            });
        }
        let opts = RunOptions {
            threads: req.threads,
            out,
            resume: req.resume,
            shard,
            plots: req.plots_format.clone(),
        };
        Ok((plan, opts))
    };
    let (plan, opts) = match setup() {
        Ok(p) => p,
        Err(e) => return fail(e, stop),
    };
    let observer = Bar {
        bar: bar("samples"),
        stop,
    };
    let result = sweep::execute(&plan, &opts, &observer);
    observer.bar.finish_and_clear();
    if let Err(e) = result {
        return fail(e, stop);
    }
    let summary_text = std::fs::read_to_string(opts.out.join("summary.json"))?;
    let summary: serde_json::Value = serde_json::from_str(&summary_text)?;
    report(&summary, &opts.out, req.json)?;
    if stop.requested() {
        eprintln!("interrupted: samples.csv and summary.json are complete, the figures left out");
        return Ok(stop.exit_code());
    }
    if req.record_worst > 0 {
        record_worst(&plan, &opts.out, req.record_worst)?;
    }
    Ok(0)
}

/// The signals, as the library's merge sees them.
struct Signals<'a>(&'a Interrupts);

impl parallel_npd::runner::Observer for Signals<'_> {
    fn stop_requested(&self) -> bool {
        self.0.requested()
    }
}

/// `parallel-npd merge --out DIR SHARD_DIR...`
pub(crate) fn merge(
    out: &Path,
    shards: &[PathBuf],
    plots_format: &str,
    json: bool,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let Some(first) = shards.first() else {
        let e = SweepError::Field {
            path: "merge".into(),
            reason: "no shard directories given".into(),
        };
        return fail(e, stop);
    };
    let watch = Signals(stop);
    let merged = sweep::plan_of(first)
        .and_then(|plan| sweep::merge_observed(&plan, out, shards, plots_format, &watch));
    match merged {
        Ok(summary) => {
            report(&serde_json::to_value(&summary)?, out, json)?;
            if stop.requested() {
                eprintln!(
                    "interrupted: samples.csv and summary.json are complete, the figures left out"
                );
                return Ok(stop.exit_code());
            }
            Ok(0)
        }
        Err(e) => fail(e, stop),
    }
}

fn report(summary: &serde_json::Value, dir: &Path, json: bool) -> anyhow::Result<()> {
    if json {
        out!("{summary:#}");
        return Ok(());
    }
    out!(
        "{} samples, {} model, {} s each; outputs in {}",
        summary["samples"],
        summary["model"].as_str().unwrap_or(""),
        summary["duration_s"],
        dir.display()
    );
    out!(
        "{:<24} {:>6} {:>8} {:>17} {:>9} {:>9} {:>11}  faults",
        "law",
        "runs",
        "settled",
        "rate [95% CI]",
        "p50 s",
        "p90 s",
        "p90 err m"
    );
    let empty = vec![];
    for l in summary["laws"].as_array().unwrap_or(&empty) {
        let f = |v: &serde_json::Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.3}"));
        let e = |v: &serde_json::Value| v.as_f64().map_or("-".to_string(), |x| format!("{x:.2e}"));
        out!(
            "{:<24} {:>6} {:>8} {:>5.1}% [{:>4.1},{:>5.1}] {:>9} {:>9} {:>11}  {}",
            l["law"].as_str().unwrap_or(""),
            l["runs"].as_u64().unwrap_or(0),
            l["settled"].as_u64().unwrap_or(0),
            100.0 * l["success_rate"].as_f64().unwrap_or(f64::NAN),
            100.0 * l["wilson95"][0].as_f64().unwrap_or(f64::NAN),
            100.0 * l["wilson95"][1].as_f64().unwrap_or(f64::NAN),
            f(&l["settle_time_s"]["p50"]),
            f(&l["settle_time_s"]["p90"]),
            e(&l["final_error_m"]["p90"]),
            faults_text(&l["faults"])
        );
    }
    Ok(())
}

/// A law's faults by kind as people read them: `model 1, near_singular 6`, or `none`.
fn faults_text(faults: &serde_json::Value) -> String {
    let counts: Vec<String> = faults
        .as_object()
        .into_iter()
        .flatten()
        .map(|(kind, n)| format!("{kind} {n}"))
        .collect();
    if counts.is_empty() {
        "none".into()
    } else {
        counts.join(", ")
    }
}

/// The worst samples of the first law, run again on both models and saved side by side in
/// `worst.rrd` (one robot view per sample, the engine solid and the analytic model as its
/// ghost; the errors and torques of all in shared plots).
fn record_worst(plan: &SweepPlan, dir: &Path, k: usize) -> anyhow::Result<()> {
    parallel_npd::for_any_scene!(&plan.base, base => record_worst_of(plan, base, dir, k))
}

/// [`record_worst`] for a sweep over robots of kind `R` (the base scene's `base`).
fn record_worst_of<R: SceneRobot<D>, const D: usize>(
    plan: &SweepPlan,
    base: &Prepared<R, D>,
    dir: &Path,
    k: usize,
) -> anyhow::Result<()> {
    let worst = sweep::worst_rows(&dir.join("samples.csv"), plan, k)?;
    let first = plan.laws.first().map_or("", |(n, _)| n.as_str());
    let labels: Vec<String> = worst.iter().map(|o| format!("sample{}", o.id)).collect();
    let file = dir.join("worst.rrd");
    let target = RecordingTarget::File(file.clone());
    let mut stream = RerunStream::<R, D>::open_samples(&target, &labels, base.robot())?;
    let mut described = Vec::new();
    for (o, label) in worst.iter().zip(&labels) {
        let draw = plan.draw(o.id)?;
        let scene: Prepared<R, D> = draw.scenes[0].clone().into_kind()?;
        let engine = scene.run(ModelKind::Engine, plan.duration)?.trace;
        let analytic = scene.run(ModelKind::Analytic, plan.duration)?.trace;
        for tr in [&engine, &analytic] {
            stream.begin_labeled(tr.model, tr.samples.len(), label, scene.robot());
            for s in &tr.samples {
                stream.log(s)?;
            }
            stream.flush()?;
        }
        described.push(serde_json::json!({
            "sample": o.id,
            "values": plan.vary.iter().map(|v| v.name.clone()).zip(draw.values.iter().copied()).collect::<Vec<_>>(),
            "settled": o.settled, "final_error_m": o.final_error, "fault": o.fault,
        }));
    }
    stream.describe(&RunInfo {
        scene_file: format!(
            "{}: the {} worst samples of {first}",
            plan.name,
            labels.len()
        ),
        scene_text: toml::to_string(&plan.file).unwrap_or_default(),
        settings_json: serde_json::to_string_pretty(&described)?,
    })?;
    stream.flush()?;
    eprintln!("wrote {}", file.display());
    Ok(())
}
