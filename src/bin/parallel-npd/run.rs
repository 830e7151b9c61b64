//! `run`: a scene on one or both models, its outputs checked before and written after.

use super::progress::Progress;
use super::{Outputs, load};
use anyhow::Context;
use parallel_npd::record::{RecordingTarget, plot_error, plot_path, record_rerun, write_csv};
use parallel_npd::runner::{SimError, Summary, Trace};
use parallel_npd::scene::{ModelChoice, Prepared};
use std::path::Path;
use std::time::Instant;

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

pub(crate) fn run(
    path: &Path,
    model: Option<ModelChoice>,
    duration: Option<f64>,
    record_every: Option<usize>,
    out: Outputs,
) -> anyhow::Result<i32> {
    let mut p = load(path)?;
    if let Some(n) = record_every {
        anyhow::ensure!(n >= 1, "--record-every must be at least 1, got {n}");
        p.scene.simulation.record_every = Some(n);
    }
    let model = model.unwrap_or(p.scene.simulation.model);
    let duration = duration.unwrap_or(p.scene.simulation.duration);
    p.check_duration(duration)?;
    check_outputs(&out)?;
    let start = Instant::now();
    let (traces, failure) = run_models(&p, model, duration)?;
    let wall = start.elapsed().as_secs_f64();
    write_outputs(&p, path, &traces, &out)?;
    let summaries: Vec<_> = traces.iter().map(Trace::summary).collect();
    let simulated = summaries.iter().map(|s| s.duration_s).fold(0.0, f64::max);
    let realtime = simulated * traces.len() as f64 / wall;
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
            "failure": failure.as_ref().map(|e| e.to_string()),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!("{}: {}", path.display(), p.scene.description);
        print_table(&summaries);
        println!("wall time {wall:.2} s, real-time factor {realtime:.1}");
        if let Some(r) = &out.rrd {
            println!("open the recording with: rerun {}", r.display());
        }
    }
    if let Some(e) = failure {
        eprintln!("run stopped: {e} (outputs written up to that point)");
        return Ok(super::exit_code(&e));
    }
    Ok(0)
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

/// Runs the chosen models in turn under one progress bar; the first fault is kept.
fn run_models(
    p: &Prepared,
    model: ModelChoice,
    duration: f64,
) -> anyhow::Result<(Vec<Trace>, Option<SimError>)> {
    let mut traces = Vec::new();
    let mut failure = None;
    let runs = [ModelChoice::Engine, ModelChoice::Analytic]
        .into_iter()
        .filter(|m| model == ModelChoice::Both || model == *m)
        .collect::<Vec<_>>();
    let bar = Progress::new(runs.len() as u64);
    for (i, m) in runs.iter().enumerate() {
        let name = if *m == ModelChoice::Engine {
            "engine"
        } else {
            "analytic"
        };
        let mut report = |done: u64, total: u64| bar.update(i as u64, name, done, total);
        let (t, e) = match m {
            ModelChoice::Engine => p.run_engine_with_progress(duration, &mut report)?,
            _ => p.run_analytic_with_progress(duration, &mut report)?,
        };
        traces.push(t);
        failure = failure.or(e);
    }
    bar.finish();
    Ok((traces, failure))
}

fn print_table(summaries: &[Summary]) {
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

fn write_outputs(p: &Prepared, path: &Path, traces: &[Trace], out: &Outputs) -> anyhow::Result<()> {
    if let Some(f) = &out.csv {
        write_csv(f, traces)?;
    }
    if let Some(d) = &out.plots {
        let stem = path
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().to_string());
        plot_error(
            &d.join(format!("{stem}_fig3_error.png")),
            &format!("{stem}: end-effector position error (Fig. 3)"),
            traces,
        )?;
        plot_path(
            &d.join(format!("{stem}_fig4_path.png")),
            &format!("{stem}: end-effector path (Fig. 4)"),
            traces,
        )?;
    }
    if let Some(f) = &out.rrd {
        record_rerun(&RecordingTarget::File(f.clone()), &p.robot, traces)?;
    }
    if out.spawn {
        if which_rerun() {
            record_rerun(&RecordingTarget::Spawn, &p.robot, traces)?;
        } else {
            eprintln!(
                "--spawn: the rerun viewer is not installed (pip install rerun-sdk==0.36.3); recording not shown"
            );
        }
    }
    if let Some(addr) = &out.connect {
        record_rerun(&RecordingTarget::Connect(addr.clone()), &p.robot, traces)
            .with_context(|| format!("cannot stream to a viewer at {addr}"))?;
    }
    Ok(())
}

fn which_rerun() -> bool {
    std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join("rerun").is_file()))
}
