//! `parallel-npd`: run, compare and check scenes. With no arguments it runs the paper's scene and
//! writes `out/paper.rrd` and the figures under `out/`.

use anyhow::Context;
use clap::{Parser, Subcommand};
use parallel_npd::record::{RecordingTarget, plot_error, plot_path, record_rerun, write_csv};
use parallel_npd::scene::{self, ModelChoice, Prepared};
use parallel_npd::sim::{Trace, compare_traces};
use std::path::{Path, PathBuf};
use std::time::Instant;

const DEFAULT_SCENE: &str = "scenes/paper.toml";

#[derive(Parser)]
#[command(
    name = "parallel-npd",
    version,
    about = "Neural PD control of redundantly actuated parallel robots on rapier, checked by an analytic model"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(clap::Args, Default)]
struct Outputs {
    /// Save a rerun recording to this file.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Start the rerun viewer (must be installed; see the README).
    #[arg(long)]
    spawn: bool,
    /// Stream to a running viewer at this gRPC address.
    #[arg(long)]
    connect: Option<String>,
    /// Write the trace as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the PNG figures (Figs. 3 and 4) into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Print a machine-readable summary instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene.
    Run {
        /// Scene file.
        scene: PathBuf,
        /// Override the scene's model.
        #[arg(long, value_enum)]
        model: Option<ModelChoice>,
        /// Override the scene's duration, s.
        #[arg(long)]
        duration: Option<f64>,
        /// Record every N steps (default: the scene's, or every 10 ms).
        #[arg(long)]
        record_every: Option<usize>,
        #[command(flatten)]
        out: Outputs,
    },
    /// Run engine and analytic model and report their agreement.
    Compare {
        /// Scene file.
        scene: PathBuf,
        /// Override the duration, s.
        #[arg(long)]
        duration: Option<f64>,
        /// JSON output.
        #[arg(long)]
        json: bool,
    },
    /// Validate a scene and print the Theorem 4 report, at X_d and worst along a run of the
    /// analytic model.
    Check {
        /// Scene file.
        scene: PathBuf,
        /// Length of the analytic run for the worst case, s (default: the scene's; 0 skips it).
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Print what a scene resolves to, as JSON: the true and estimated robots, X(t0), the
    /// joint angles there, the time step (for external tools such as `peers/mujoco`).
    Describe {
        /// Scene file.
        scene: PathBuf,
    },
    /// List the shipped scenes.
    List,
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        None => {
            let out = Outputs {
                rrd: Some("out/paper.rrd".into()),
                plots: Some("out".into()),
                ..Default::default()
            };
            run(Path::new(DEFAULT_SCENE), None, None, None, out)
        }
        Some(Command::Run {
            scene,
            model,
            duration,
            record_every,
            out,
        }) => run(&scene, model, duration, record_every, out),
        Some(Command::Compare {
            scene,
            duration,
            json,
        }) => compare(&scene, duration, json),
        Some(Command::Check { scene, duration }) => check(&scene, duration),
        Some(Command::Describe { scene }) => describe(&scene),
        Some(Command::List) => list(),
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(2);
        }
    }
}

fn load(path: &Path) -> anyhow::Result<Prepared> {
    let p = scene::load(path)?;
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    Ok(p)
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

fn run(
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
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--duration must be positive, got {duration}"
    );
    // Find output problems before the run.
    for f in [&out.rrd, &out.csv].into_iter().flatten() {
        prepare_output(f)?;
    }
    if let Some(d) = &out.plots {
        std::fs::create_dir_all(d)
            .with_context(|| format!("cannot create plot directory {}", d.display()))?;
    }
    if let Some(addr) = &out.connect {
        parallel_npd::record::probe_viewer_address(addr).map_err(anyhow::Error::msg)?;
    }
    let start = Instant::now();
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
    let wall = start.elapsed().as_secs_f64();
    write_outputs(&p, path, &traces, &out)?;
    let summaries: Vec<_> = traces.iter().map(Trace::summary).collect();
    let simulated = summaries.iter().map(|s| s.duration_s).fold(0.0, f64::max);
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
            "realtime_factor": simulated * traces.len() as f64 / wall,
            "failure": failure.as_ref().map(|e| e.to_string()),
        });
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!("{}: {}", path.display(), p.scene.description);
        println!(
            "{:<9} {:>12} {:>14} {:>28} {:>12}",
            "model", "final |X~|", "settle 1 mm", "peak torque per actuator", "loop gap"
        );
        for s in &summaries {
            let peaks: Vec<String> = s.peak_torque_nm.iter().map(|v| format!("{v:.3}")).collect();
            println!(
                "{:<9} {:>10.3e} m {:>14} {:>26} Nm {:>12}",
                s.model,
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
        println!(
            "wall time {wall:.2} s, real-time factor {:.1}",
            simulated * traces.len() as f64 / wall
        );
        if let Some(r) = &out.rrd {
            println!("open the recording with: rerun {}", r.display());
        }
    }
    if let Some(e) = failure {
        eprintln!("run stopped: {e} (outputs written up to that point)");
        return Ok(e.exit_code());
    }
    Ok(0)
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

fn compare(path: &Path, duration: Option<f64>, json: bool) -> anyhow::Result<i32> {
    let p = load(path)?;
    let duration = duration.unwrap_or(p.scene.simulation.duration);
    let (te, ee) = p.run_engine(duration)?;
    let (ta, ea) = p.run_analytic(duration)?;
    let a = compare_traces(&te, &ta);
    if json {
        println!("{}", serde_json::to_string_pretty(&a)?);
    } else {
        println!(
            "{}: engine vs analytic over {duration} s ({} samples)",
            path.display(),
            a.samples
        );
        println!(
            "max |dX| {:.3e} m, rms |dX| {:.3e} m, max |dq| {:.3e} rad, max |dtau| {:.3e} N m, max loop gap {:.3e} m",
            a.max_dx_m, a.rms_dx_m, a.max_dq_rad, a.max_dtau_nm, a.max_loop_gap_m
        );
    }
    if let Some(e) = ee.or(ea) {
        eprintln!("run stopped: {e}");
        return Ok(e.exit_code());
    }
    Ok(0)
}

fn check(path: &Path, duration: Option<f64>) -> anyhow::Result<i32> {
    let p = load(path)?;
    println!("{}: ok ({})", path.display(), p.scene.description);
    let Some(r) = p.theorem4()? else {
        return Ok(0);
    };
    print_theorem4("Theorem 4 at X_d:", &r);
    let duration = duration.unwrap_or(p.scene.simulation.duration);
    if duration > 0.0 {
        let (trace, err) = p.run_analytic(duration)?;
        let end = trace.samples.last().map_or(0.0, |s| s.t);
        if let Some(w) = p.theorem4_along(&trace)? {
            print_theorem4(
                &format!(
                    "Theorem 4, worst along the analytic run ({} samples over {end:.2} s):",
                    trace.samples.len()
                ),
                &w,
            );
        }
        if let Some(e) = err {
            println!("  (the run stopped: {e})");
        }
    }
    Ok(0)
}

fn print_theorem4(title: &str, r: &parallel_npd::control::Theorem4Report) {
    println!("{title}");
    println!(
        "  lambda_m{{Kp}} = {:.4}, lambda_M{{M}} = {:.4}, lambda_m{{S^T Kd S}} = {:.4}, lambda_M{{S^T Kd S}}(estimated) = {:.4}",
        r.lambda_min_kp, r.lambda_max_m, r.lambda_min_st_kd_s, r.lambda_max_shat_kd_shat
    );
    println!(
        "  bound (21) with c = {}: min({:.4}, {:.4}, {:.4}) = {:.4}; mu = {} {}",
        r.c,
        r.mu_bounds[0],
        r.mu_bounds[1],
        r.mu_bounds[2],
        r.mu_bound,
        r.mu,
        if r.mu_satisfies_21 {
            "satisfies (21)"
        } else {
            "VIOLATES (21)"
        }
    );
    println!(
        "  gamma_p = {:.4}, gamma_d = {:.4}, k_Delta = {:.4}, cond(S) = {:.3}",
        r.gamma_p, r.gamma_d, r.k_delta, r.cond_s
    );
}

fn describe(path: &Path) -> anyhow::Result<i32> {
    let p = load(path)?;
    let sim = &p.scene.simulation;
    let json = serde_json::json!({
        "scene": path.display().to_string(),
        "description": p.scene.description,
        "robot": p.robot,
        "estimated": p.estimated,
        "base_pose": p.scene.robot.base_pose,
        "x0": [p.x0[0], p.x0[1]],
        "xdot0": [p.xdot0[0], p.xdot0[1]],
        "q0": p.robot.ik(&p.x0)?.as_slice(),
        // Joint angles of every set point in the controller's kinematics (joint PD's q_a,d).
        "targets": p.target.points().iter().map(|(t, x)| {
            let q = p.estimated.ik(x).map(|q| q.as_slice().to_vec()).ok();
            serde_json::json!({"t": t, "x": [x[0], x[1]], "q_estimated": q})
        }).collect::<Vec<_>>(),
        "dt": sim.dt,
        "solver_iterations": sim.solver_iterations,
        "control_period": sim.control_period,
        "duration": sim.duration,
    });
    println!("{}", serde_json::to_string_pretty(&json)?);
    Ok(0)
}

/// A progress bar over `runs` runs, shown on a terminal once a run has lasted a second.
struct Progress {
    bar: indicatif::ProgressBar,
    start: Instant,
    runs: u64,
}

impl Progress {
    fn new(runs: u64) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(1000 * runs),
            indicatif::ProgressDrawTarget::hidden(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent:>3}% eta {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        Self {
            bar,
            start: Instant::now(),
            runs,
        }
    }
    /// Run `run` (of model `name`) has done `done` of its `total` steps.
    fn update(&self, run: u64, name: &str, done: u64, total: u64) {
        if self.bar.is_hidden()
            && self.start.elapsed().as_secs_f64() > 1.0
            && std::io::IsTerminal::is_terminal(&std::io::stderr())
        {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar
            .set_message(format!("{name} ({}/{})", run + 1, self.runs));
        self.bar
            .set_position(1000 * run + 1000 * done / total.max(1));
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

fn list() -> anyhow::Result<i32> {
    let mut entries: Vec<_> = std::fs::read_dir("scenes")
        .context("no scenes/ directory here")?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    entries.sort();
    for e in entries {
        match scene::load(&e) {
            Ok(p) => println!("{:<36} {}", e.display(), p.scene.description),
            Err(err) => println!("{:<36} INVALID: {err}", e.display()),
        }
    }
    Ok(0)
}
