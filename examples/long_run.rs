//! A long engine run: 1,000,000 steps (1,000 s at dt = 1 ms) of a scene holding its target
//! (the tuned point scene by default; any scene, point or platform, by the same code). Checks,
//! every step, that the loop gap stays below 10 um; that the position error does not drift
//! (the last 100 s against the 100 s after settling); and that memory stays flat (the resident
//! set at the end against after 100 s). Prints a JSON summary and exits with 1 when a check
//! fails. `.ci/run` runs it in release mode:
//!
//! `cargo run --release --no-default-features --features record --example long_run [-- STEPS [SCENE]]`
//!
//! With the `record` feature every sample of the scene's decimation (one per 10 ms: 100,000
//! rows) is streamed to `target/long_run.csv` as the CLI streams its outputs, and a
//! [`DecimatedTrace`] keeps the figures' samples, so memory is measured with outputs on.

use parallel_npd::runner::{DecimatedTrace, ModelKind, Simulation};
use parallel_npd::scene::{Prepared, SceneRobot};
use std::path::Path;

/// Resident set size in bytes (Linux; `None` elsewhere).
fn rss_bytes() -> Option<u64> {
    let statm = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = statm.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4096)
}

fn main() -> anyhow::Result<()> {
    let steps: u64 = std::env::args()
        .nth(1)
        .map_or(Ok(1_000_000), |s| s.parse())?;
    let file = std::env::args()
        .nth(2)
        .unwrap_or_else(|| "scenes/tuned.toml".into());
    let scene = parallel_npd::scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file))?;
    parallel_npd::for_any_scene!(&scene, p => long_run(p, steps))
}

/// `steps` engine steps of `p`, checked and summarised.
fn long_run<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    steps: u64,
) -> anyhow::Result<()> {
    let mut sim = p.engine()?;
    let dt = sim.dt();
    let per_second = (1.0 / dt).round() as u64;
    let settle = 10 * per_second;
    let window = (100 * per_second)
        .min(steps.saturating_sub(settle) / 2)
        .max(1);
    let start = std::time::Instant::now();
    let (mut max_gap, mut max_error_settled) = (0.0f64, 0.0f64);
    let (mut early_sum, mut late_sum) = (0.0f64, 0.0f64);
    let mut kept = DecimatedTrace::new(ModelKind::Engine, 20_000);
    let every = p.record_every() as u64;
    #[cfg(feature = "record")]
    let mut csv = parallel_npd::record::CsvStream::create(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("target/long_run.csv"),
        parallel_npd::robot::Mechanism::n(p.robot()),
        D,
    )?;
    let mut rss_early = None;
    for k in 1..=steps {
        sim.step().map_err(|e| anyhow::anyhow!("step {k}: {e}"))?;
        let s = sim.sensors();
        let x_d = p.target().at(k as f64 * dt);
        let error = (x_d[0] - s.x[0]).hypot(x_d[1] - s.x[1]);
        max_gap = max_gap.max(s.loop_gap);
        if k > settle {
            max_error_settled = max_error_settled.max(error);
            if k <= settle + window {
                early_sum += error;
            }
            if k > steps - window {
                late_sum += error;
            }
        }
        if k % every == 0 {
            let sample = sim.sample();
            #[cfg(feature = "record")]
            csv.write(ModelKind::Engine, &sample)?;
            kept.push(&sample);
        }
        if k == settle + window {
            rss_early = rss_bytes();
        }
    }
    let wall = start.elapsed().as_secs_f64();
    let (early, late) = (early_sum / window as f64, late_sum / window as f64);
    let rss_end = rss_bytes();
    let growth = match (rss_early, rss_end) {
        (Some(a), Some(b)) => Some(b as i64 - a as i64),
        _ => None,
    };
    let checks = [
        ("loop gap below 10 um", max_gap < 10e-6),
        ("error below 1 mm after settling", max_error_settled < 1e-3),
        (
            "no drift: mean error of the last window <= 2x the first + 1 um",
            late <= 2.0 * early + 1e-6,
        ),
        (
            "memory flat: resident set grew by less than 16 MB",
            growth.is_none_or(|g| g < 16 << 20),
        ),
    ];
    let summary = serde_json::json!({
        "steps": steps,
        "simulated_s": steps as f64 * dt,
        "wall_s": wall,
        "realtime_factor": steps as f64 * dt / wall,
        "max_loop_gap_m": max_gap,
        "max_error_after_settling_m": max_error_settled,
        "mean_error_first_window_m": early,
        "mean_error_last_window_m": late,
        "window_s": window as f64 * dt,
        "rss_after_first_window_bytes": rss_early,
        "rss_end_bytes": rss_end,
        "recorded_samples": kept.seen(),
        "streamed_to_csv": cfg!(feature = "record"),
        "checks": checks.iter().map(|(n, ok)| serde_json::json!({"check": n, "passed": ok})).collect::<Vec<_>>(),
    });
    println!("{}", serde_json::to_string_pretty(&summary)?);
    if checks.iter().all(|(_, ok)| *ok) {
        Ok(())
    } else {
        eprintln!("long run: a check failed");
        std::process::exit(1)
    }
}
