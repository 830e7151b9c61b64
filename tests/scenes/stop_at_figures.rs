//! A stop asked for after the simulation but before the figures: a run keeps its complete CSV
//! and reports the stop, the figures left out; a merge stopped before it writes writes nothing.
#![cfg(all(feature = "record", feature = "sweep"))]

use parallel_npd::robot::Robot;
use parallel_npd::runner::Observer;
use parallel_npd::scene::{self, Kind, Run, Source};
use std::sync::atomic::{AtomicBool, Ordering};

/// Asks to stop once the last model's progress reports it done.
struct StopWhenDone(AtomicBool);

impl Observer for StopWhenDone {
    fn progress(&self, done: u64, total: u64) {
        if done == total {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    fn stop_requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "parallel_npd_stopfig_{}_{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_stop_before_the_figures_keeps_the_csv_and_leaves_the_figures_out() {
    let dir = scratch("run");
    let p = scene::open_as::<Robot, 2>(&Source::resolve("tuned", Kind::Scene).unwrap()).unwrap();
    let run = Run::new(&p)
        .models(scene::ModelChoice::Analytic)
        .duration(0.3)
        .unwrap()
        .csv(dir.join("run.csv"))
        .plots(dir.join("figs"), parallel_npd::record::PlotFormat::Png);
    let report = run.execute(&StopWhenDone(AtomicBool::new(false))).unwrap();
    assert!(report.stop.is_interrupted(), "{:?}", report.stop);
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains("figures not drawn"))
    );
    let csv = std::fs::read_to_string(dir.join("run.csv")).unwrap();
    assert_eq!(
        csv.lines().count(),
        1 + 31,
        "header and 31 samples over 0.3 s"
    );
    let figures = std::fs::read_dir(dir.join("figs")).map_or(0, |d| d.count());
    assert_eq!(figures, 0);
    // Without the stop, both figures.
    let report = run.execute(&()).unwrap();
    assert!(report.stop.is_finished());
    assert_eq!(std::fs::read_dir(dir.join("figs")).unwrap().count(), 2);
}

struct Always;

impl Observer for Always {
    fn stop_requested(&self) -> bool {
        true
    }
}

#[test]
fn a_merge_stopped_before_it_writes_writes_nothing() {
    use parallel_npd::sweep::{self, RunOptions, Shard, SweepError, SweepPlan};
    let dir = scratch("merge");
    let plan = SweepPlan::open(&Source::resolve("payload", Kind::Sweep).unwrap())
        .unwrap()
        .with_samples(4, "samples")
        .unwrap()
        .with_duration(0.2, "duration")
        .unwrap();
    let shards: Vec<_> = (1..=2).map(|k| dir.join(format!("s{k}"))).collect();
    for (k, out) in shards.iter().enumerate() {
        let opts = RunOptions {
            threads: 1,
            out: out.clone(),
            resume: false,
            shard: Shard::new(k as u64 + 1, 2).unwrap(),
            plots: "png".into(),
        };
        sweep::execute(&plan, &opts, &()).unwrap();
    }
    let out = dir.join("merged");
    let e = sweep::merge_observed(&plan, &out, &shards, "png", &Always).unwrap_err();
    assert!(matches!(e, SweepError::Stopped { .. }), "{e}");
    assert!(!out.exists());
    sweep::merge(&plan, &out, &shards, "png").unwrap();
    assert!(out.join("samples.csv").is_file() && out.join("summary.json").is_file());
}
