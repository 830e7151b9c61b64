//! The calibrate-then-control study: after calibrating with N poses at camera noise sigma, do
//! computed torque and Slotine-Li on the calibrated model beat the neural PD on the
//! uncalibrated one? `cargo run --release --example calibration_study --features sweep,calibrate
//! [-- --seeds 8 --out out/calibration_study]` writes `rows.csv` (one row per sample, law and
//! estimate; a killed study run again finishes it) and `calibration_study.png`, and prints the
//! medians as a Markdown table (docs/findings.md).

use clap::Parser;
use parallel_npd::sweep::{StudyPlan, read_study_rows, run_study};
use std::collections::BTreeMap;
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "Calibrate, then control: the laws on the calibrated and uncalibrated estimate")]
struct Args {
    /// Output directory.
    #[arg(long, default_value = "out/calibration_study")]
    out: PathBuf,
    /// Seeds per combination.
    #[arg(long, default_value_t = 8)]
    seeds: u64,
    /// Camera noise levels, m.
    #[arg(long, value_delimiter = ',', default_values_t = [1e-5, 1e-4, 1e-3])]
    sigmas: Vec<f64>,
    /// Numbers of poses.
    #[arg(long, value_delimiter = ',', default_values_t = [8, 15, 30, 60])]
    poses: Vec<usize>,
    /// Encoder offset sizes, rad.
    #[arg(long, value_delimiter = ',', default_values_t = [0.0, 0.02])]
    offsets: Vec<f64>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let plan = StudyPlan {
        sigmas: a.sigmas,
        poses: a.poses,
        offsets: a.offsets,
        seeds: a.seeds,
        ..StudyPlan::default()
    }
    .checked()?;
    let start = std::time::Instant::now();
    let rows = run_study(&plan, &a.out, a.threads, &|| false)?;
    eprintln!(
        "{} in {:.1} s",
        rows.display(),
        start.elapsed().as_secs_f64()
    );
    print_table(&std::fs::read_to_string(&rows)?);
    Ok(())
}

/// A table cell's key: noise, poses, law, estimate.
type Key = (String, String, String, String);

/// Medians over the seeds at the largest offset: per noise and pose count, each law's final
/// set-point error and circle RMS on both estimates (mm).
pub fn print_table(text: &str) {
    let mut cells: BTreeMap<Key, Vec<(f64, f64, f64)>> = BTreeMap::new();
    let rows = read_study_rows(text);
    let offset = rows
        .iter()
        .map(|r| r.offset)
        .filter(|o| o.is_finite())
        .fold(0.0, f64::max);
    for r in rows.iter().filter(|r| r.offset == offset) {
        let key = (
            format!("{}", r.sigma),
            format!("{:>3}", r.poses),
            r.law.clone(),
            r.estimate.clone(),
        );
        cells
            .entry(key)
            .or_default()
            .push((r.final_error, r.circle_rms, r.kinematic_error));
    }
    let median = |mut v: Vec<f64>| {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    println!("encoder offsets {offset} rad; medians over the seeds; mm");
    println!(
        "| camera m | poses | law | estimate error (uncal. / cal.) | final error (uncal. / cal.) | circle RMS (uncal. / cal.) |"
    );
    println!("|---|---|---|---|---|---|");
    let mut keys: Vec<_> = cells
        .keys()
        .map(|k| (k.0.clone(), k.1.clone(), k.2.clone()))
        .collect();
    keys.dedup();
    for (sigma, poses, law) in keys {
        let get = |est: &str, i: usize| {
            let v = cells.get(&(sigma.clone(), poses.clone(), law.clone(), est.into()));
            median(
                v.map(|v| v.iter().map(|t| [t.0, t.1, t.2][i]).collect())
                    .unwrap_or_default(),
            ) * 1e3
        };
        println!(
            "| {sigma} | {} | {law} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} / {:.3} |",
            poses.trim(),
            get("uncalibrated", 2),
            get("calibrated", 2),
            get("uncalibrated", 0),
            get("calibrated", 0),
            get("uncalibrated", 1),
            get("calibrated", 1),
        );
    }
}
