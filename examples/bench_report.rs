//! Every speed target measured in one run, as times and ratios (machines here are noisy, the
//! ratios less so): `cargo run --release --example bench_report [-- --seconds S] [--json]`.
//!
//! Each workload of [`parallel_npd::perf`] runs for about `S` seconds (default 2), split in
//! rounds; the median round gives the time per call.

use clap::Parser;
use parallel_npd::perf::{Runner, Workload, median_per_call};
use serde::Serialize;

#[derive(Parser)]
#[command(about = "Times the analytic model, the controller and the engine; prints ratios")]
struct Args {
    /// Seconds per workload.
    #[arg(long, default_value_t = 2.0)]
    seconds: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

/// The report's JSON object.
#[derive(Debug, Serialize)]
struct Report {
    /// The robot alone (eq. 8, held torque): the target's and MuJoCo's measure.
    analytic_rk4_step_us: f64,
    /// The same inside `AnalyticSim` (continuous angles, run-time checks).
    analytic_sim_step_us: f64,
    /// The closed loop: the robot and the neural PD, the weights in the RK4 state.
    analytic_closed_loop_step_us: f64,
    forward_dynamics_us: f64,
    controller_step_us: f64,
    engine_step_us: f64,
    plugin_step_us: f64,
    /// The engine step at 1 and 8 solver iterations (the accuracy-cost curve's ends).
    engine_step_1iter_us: f64,
    engine_step_8iter_us: f64,
    /// The engine step with impulse joints for the open chain (`simulation.joints = "impulse"`).
    engine_step_impulse_us: f64,
    /// Eqs. (18) + (20) with the Euler step of the weights, on the analytic runner's
    /// observation (the angles' sines and cosines carried); `controller_step_us` is the same
    /// on angles alone.
    neural_pd_eval_us: f64,
    /// The same with every sensing and drive model on (camera, encoders, estimators, lag,
    /// rate limit, inner damping).
    controller_step_realistic_us: f64,
    /// Computed torque in task space, one evaluation.
    ctc_eval_us: f64,
    /// Slotine-Li, one evaluation (regressor, torque, parameter rate).
    slotine_li_eval_us: f64,
    /// Weighted minimum-norm redundancy resolution, closed form.
    redundancy_min_norm_us: f64,
    /// Redundancy resolution with torque limits and a one-sided preload.
    redundancy_limited_us: f64,
    plugin_overhead_pct: f64,
    engine_realtime_factor: f64,
    analytic_realtime_factor: f64,
    /// Engine closed-loop step over the analytic closed-loop step.
    engine_over_analytic: f64,
    /// Simulated seconds per wall second of `sweeps/throughput.toml` (neural PD, analytic
    /// model, dt = 1 ms, outputs included) on 1 thread and on 2, four samples per core in SIMD
    /// lanes (the default).
    sweep_sim_s_per_wall_s_1t: f64,
    sweep_sim_s_per_wall_s_2t: f64,
    /// The same sweeps one sample at a time (`sweep --no-lanes`), and the lanes' gain on 1
    /// thread.
    sweep_scalar_sim_s_per_wall_s_1t: f64,
    sweep_scalar_sim_s_per_wall_s_2t: f64,
    sweep_lanes_over_scalar_1t: f64,
    /// Wall time of the whole 1,000-draw sweep on 2 threads, s.
    sweep_1000_draws_2t_s: f64,
    /// The 4-RRR platform robot (`scenes/platform/four_rrr.toml`): one RK4 step of the robot
    /// alone, one neural PD evaluation (diagonal network) and one closed-loop engine step.
    platform_rk4_step_us: f64,
    platform_npd_eval_us: f64,
    platform_engine_step_us: f64,
    /// The platform's engine step over the point robot's.
    platform_engine_over_point: f64,
    /// Simulated seconds per wall second of `sweeps/platform_four_rrr.toml` (the 4-RRR's
    /// neural PD on the analytic model) on 1 thread, in SIMD lanes and one sample at a time,
    /// and the lanes' gain.
    platform_sweep_sim_s_per_wall_s_1t: f64,
    platform_sweep_scalar_sim_s_per_wall_s_1t: f64,
    platform_sweep_lanes_over_scalar_1t: f64,
    /// Kinematic calibration of the paper robot from 50 poses (camera 0.1 mm, encoders
    /// 0.2 mrad, the estimate 10 % off): the median of 15 fits, ms.
    calibrate_50_poses_ms: f64,
    /// Dynamic identification from 10 s of `scenes/excitation.toml` logged at 1 kHz
    /// (derivatives, regressor, base parameters, fit): the median of 5, ms.
    identify_dynamics_10s_ms: f64,
    optimized_build: bool,
}

/// Runs `samples` draws of `sweeps/throughput.toml` on `threads` threads: (simulated seconds
/// per wall second, wall seconds).
fn sweep_rate(samples: u64, threads: usize, lanes: bool) -> anyhow::Result<(f64, f64)> {
    sweep_rate_of("sweeps/throughput.toml", samples, threads, lanes)
}

/// As [`sweep_rate`] for the sweep at `file` (in the repository).
fn sweep_rate_of(
    file: &str,
    samples: u64,
    threads: usize,
    lanes: bool,
) -> anyhow::Result<(f64, f64)> {
    use parallel_npd::sweep::{RunOptions, Shard, SweepPlan, execute};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    let plan = SweepPlan::load(&path)?
        .with_samples(samples, "samples")?
        .with_lanes(lanes);
    let out = std::env::temp_dir().join(format!("bench_sweep_{}_{threads}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opts = RunOptions {
        threads,
        out: out.clone(),
        resume: false,
        shard: Shard::ALL,
        plots: "png".into(),
    };
    let start = std::time::Instant::now();
    execute(&plan, &opts, &())?;
    let wall = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&out);
    Ok((samples as f64 * plan.duration / wall, wall))
}

fn calibration_ms() -> anyhow::Result<f64> {
    use parallel_npd::calibrate::{Rig, calibrate, collect, workspace_poses};
    use parallel_npd::robot::Robot;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/tuned_uncertain.toml");
    let p = parallel_npd::scene::load_as::<Robot, 2>(&path)?;
    let half = nalgebra::Vector2::new(0.04, 0.04);
    let poses = workspace_poses(p.robot(), &p.x0(), &half, (50, 0.05), 1)?;
    let rig = Rig::new(1e-4, 0.0, 2e-4, vec![0.01, -0.02, 0.005])?;
    let data = collect(p.robot(), &poses, &rig, 2)?;
    let mut times: Vec<f64> = (0..15)
        .map(|_| {
            let t = std::time::Instant::now();
            let c = calibrate(p.estimated(), &data, &rig.noise(), None);
            std::hint::black_box(c.is_ok());
            1e3 * t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

fn identification_ms() -> anyhow::Result<f64> {
    use parallel_npd::calibrate::{Log, identify_dynamics};
    use parallel_npd::robot::Robot;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/excitation.toml");
    let p = parallel_npd::scene::load_as::<Robot, 2>(&path)?;
    let trace = p
        .run(parallel_npd::runner::ModelKind::Analytic, 10.0)?
        .trace;
    let log = Log::<2> {
        t: trace.samples.iter().map(|s| s.t).collect(),
        x: trace.samples.iter().map(|s| s.x).collect(),
        tau: trace.samples.iter().map(|s| s.tau.to_vec()).collect(),
    };
    let mut times: Vec<f64> = (0..5)
        .map(|_| {
            let t = std::time::Instant::now();
            let fit = log
                .samples(10, parallel_npd::calibrate::LogTorque::Held)
                .ok()
                .map(|s| identify_dynamics(p.estimated(), &s, None).is_ok());
            std::hint::black_box(fit);
            1e3 * t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

fn time(w: Workload, seconds: f64) -> anyhow::Result<f64> {
    let mut runner = Runner::new(w)?;
    // Calibrate: how many calls fill a tenth of the budget.
    let mut calls = 100u64;
    loop {
        let t = runner.run(calls)?.as_secs_f64();
        if t > 0.05 * seconds || calls > 1 << 28 {
            let per_round = ((0.1 * seconds / t) * calls as f64).max(1.0) as u64;
            return Ok(median_per_call(&mut runner, per_round, 9)?);
        }
        calls *= 4;
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let mut us = std::collections::HashMap::new();
    for w in Workload::ALL {
        us.insert(w.name(), 1e6 * time(w, args.seconds)?);
    }
    let dt_us = 1e3;
    let samples = (100.0 * args.seconds) as u64;
    let one = sweep_rate(samples, 1, true)?.0;
    let scalar_one = sweep_rate(samples, 1, false)?.0;
    let scalar_two = sweep_rate(1000, 2, false)?.0;
    let (two, full) = sweep_rate(1000, 2, true)?;
    let platform_samples = 4 * ((10.0 * args.seconds) as u64).max(2);
    let platform = "sweeps/platform_four_rrr.toml";
    let platform_one = sweep_rate_of(platform, platform_samples, 1, true)?.0;
    let platform_scalar = sweep_rate_of(platform, platform_samples, 1, false)?.0;
    let r = Report {
        analytic_rk4_step_us: us["analytic_rk4_step"],
        analytic_sim_step_us: us["analytic_sim_step"],
        analytic_closed_loop_step_us: us["analytic_closed_loop_step"],
        forward_dynamics_us: us["forward_dynamics"],
        controller_step_us: us["controller_step"],
        engine_step_us: us["engine_step"],
        plugin_step_us: us["plugin_step"],
        engine_step_1iter_us: us["engine_step_1iter"],
        engine_step_8iter_us: us["engine_step_8iter"],
        engine_step_impulse_us: us["engine_step_impulse"],
        neural_pd_eval_us: us["neural_pd_eval"],
        controller_step_realistic_us: us["controller_step_realistic"],
        ctc_eval_us: us["ctc_eval"],
        slotine_li_eval_us: us["slotine_li_eval"],
        redundancy_min_norm_us: us["redundancy_min_norm"],
        redundancy_limited_us: us["redundancy_limited"],
        plugin_overhead_pct: 100.0 * us["plugin_step"] / us["engine_step"],
        engine_realtime_factor: dt_us / us["engine_step"],
        analytic_realtime_factor: dt_us / us["analytic_closed_loop_step"],
        engine_over_analytic: us["engine_step"] / us["analytic_closed_loop_step"],
        sweep_sim_s_per_wall_s_1t: one,
        sweep_sim_s_per_wall_s_2t: two,
        sweep_scalar_sim_s_per_wall_s_1t: scalar_one,
        sweep_scalar_sim_s_per_wall_s_2t: scalar_two,
        sweep_lanes_over_scalar_1t: one / scalar_one,
        sweep_1000_draws_2t_s: full,
        platform_rk4_step_us: us["platform_rk4_step"],
        platform_npd_eval_us: us["platform_npd_eval"],
        platform_engine_step_us: us["platform_engine_step"],
        platform_engine_over_point: us["platform_engine_step"] / us["engine_step"],
        platform_sweep_sim_s_per_wall_s_1t: platform_one,
        platform_sweep_scalar_sim_s_per_wall_s_1t: platform_scalar,
        platform_sweep_lanes_over_scalar_1t: platform_one / platform_scalar,
        calibrate_50_poses_ms: calibration_ms()?,
        identify_dynamics_10s_ms: identification_ms()?,
        optimized_build: !cfg!(debug_assertions),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    print_table(&r);
    Ok(())
}

/// The human-readable report: each value, its target and whether it is met.
fn print_table(r: &Report) {
    let (one, two, full) = (
        r.sweep_sim_s_per_wall_s_1t,
        r.sweep_sim_s_per_wall_s_2t,
        r.sweep_1000_draws_2t_s,
    );
    if !r.optimized_build {
        println!("warning: not an optimized build; run with --release for meaningful numbers");
    }
    let verdict = |v: f64, target: f64| if v <= target { "met" } else { "MISSED" };
    println!(
        "{:<36} {:>10} {:>10} {:>8}",
        "paper scene, dt = 1 ms", "value", "target", ""
    );
    let rows = step_rows(r);
    for (name, v, target) in rows {
        match target {
            Some(t) => println!("{name:<36} {v:>10.3} {t:>10.3} {:>8}", verdict(v, t)),
            None => println!("{name:<36} {v:>10.3} {:>10} {:>8}", "-", ""),
        }
    }
    let at_least = |v: f64, target: f64| if v >= target { "met" } else { "MISSED" };
    let sweep_rows = [
        ("sweep sim s / wall s, 1 thread", one, 250.0),
        ("sweep sim s / wall s, 2 threads", two, 1.8 * one),
        (
            "  one sample at a time, 1 thread",
            r.sweep_scalar_sim_s_per_wall_s_1t,
            250.0,
        ),
        (
            "  one sample at a time, 2 threads",
            r.sweep_scalar_sim_s_per_wall_s_2t,
            1.8 * r.sweep_scalar_sim_s_per_wall_s_1t,
        ),
    ];
    for (name, v, t) in sweep_rows {
        println!(
            "{name:<36} {v:>10.1} {:>10} {:>8}",
            format!(">= {t:.0}"),
            at_least(v, t)
        );
    }
    println!(
        "{:<36} {full:>10.2} {:>10} {:>8}",
        "1,000-draw sweep, 2 threads (s)",
        "<= 15",
        verdict(full, 15.0)
    );
    println!(
        "{:<36} {:>10.2} {:>10} {:>8}",
        "calibration, 50 poses (ms)",
        r.calibrate_50_poses_ms,
        "<= 50",
        verdict(r.calibrate_50_poses_ms, 50.0)
    );
    println!(
        "{:<36} {:>10.1} {:>10} {:>8}",
        "dynamic identification, 10 s (ms)",
        r.identify_dynamics_10s_ms,
        "<= 500",
        verdict(r.identify_dynamics_10s_ms, 500.0)
    );
    println!(
        "{:<36} {:>10.1}",
        "engine real-time factor", r.engine_realtime_factor
    );
    println!(
        "{:<36} {:>10.1}",
        "analytic real-time factor (loop)", r.analytic_realtime_factor
    );
    println!(
        "{:<36} {:>10.2}",
        "engine / analytic closed loop", r.engine_over_analytic
    );
    println!(
        "{:<36} {:>10.1}",
        "4-RRR sweep sim s / wall s, 1 thread", r.platform_sweep_sim_s_per_wall_s_1t
    );
    println!(
        "{:<36} {:>10.1}",
        "  one sample at a time, 1 thread", r.platform_sweep_scalar_sim_s_per_wall_s_1t
    );
}

/// The per-step workloads: name, value and target (none: reported only).
fn step_rows(r: &Report) -> [(&'static str, f64, Option<f64>); 19] {
    [
        (
            "RK4 step of eq. 8, robot (us)",
            r.analytic_rk4_step_us,
            Some(1.0),
        ),
        ("  same, in AnalyticSim (us)", r.analytic_sim_step_us, None),
        (
            "analytic RK4 step, closed loop (us)",
            r.analytic_closed_loop_step_us,
            Some(2.0),
        ),
        ("forward dynamics (us)", r.forward_dynamics_us, None),
        (
            "neural PD, eqs. 18+20 (us)",
            r.neural_pd_eval_us,
            Some(0.25),
        ),
        ("  on angles alone (us)", r.controller_step_us, None),
        (
            "  with sensing and drives on (us)",
            r.controller_step_realistic_us,
            Some(1.0),
        ),
        ("engine closed-loop step (us)", r.engine_step_us, Some(8.0)),
        (
            "  with 1 solver iteration (us)",
            r.engine_step_1iter_us,
            None,
        ),
        (
            "  with 8 solver iterations (us)",
            r.engine_step_8iter_us,
            None,
        ),
        (
            "  with impulse joints (us)",
            r.engine_step_impulse_us,
            Some(8.0),
        ),
        (
            "plugin share of the step (%)",
            r.plugin_overhead_pct,
            Some(5.0),
        ),
        ("computed torque, one eval (us)", r.ctc_eval_us, Some(0.5)),
        ("Slotine-Li, one eval (us)", r.slotine_li_eval_us, Some(1.0)),
        (
            "resolution, minimum norm (us)",
            r.redundancy_min_norm_us,
            Some(0.3),
        ),
        (
            "resolution, limits + preload (us)",
            r.redundancy_limited_us,
            Some(3.0),
        ),
        (
            "4-RRR: RK4 step, robot (us)",
            r.platform_rk4_step_us,
            Some(2.5),
        ),
        (
            "4-RRR: neural PD eval (us)",
            r.platform_npd_eval_us,
            Some(0.4),
        ),
        (
            "4-RRR: engine step / point's",
            r.platform_engine_over_point,
            Some(1.6),
        ),
    ]
}
