//! Sweeps: identical results for any thread count, any shard split and with or without SIMD
//! lanes, a killed sweep resumed
//! equals an uninterrupted one, the Wilson interval, and every bad input a clear error (exit 2).

use parallel_npd::prelude::*;
use parallel_npd::runner::Observer;
use parallel_npd::sweep::{self, RunOptions, Shard, SweepError, SweepPlan};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::common;
use common as cli;

fn tmp(name: &str) -> PathBuf {
    cli::scratch("sweep", name)
}

fn scenes() -> String {
    cli::repo().join("scenes").display().to_string()
}

/// A small sweep: two laws, a random estimate error, a random target coordinate and a
/// two-value gain grid (so grids, draws and redraws all take part), 1 s runs.
fn small_sweep(dir: &Path, extra: &str) -> PathBuf {
    let text = format!(
        r#"
description = "test"
scene = "tuned.toml"
samples = 4
seed = 7
duration = 1.0

[[laws]]
name = "neural_pd"

[[laws]]
name = "pd_estimated_gravity"
controller = {{ law = "pd_gravity", kp = 400.0, kd = 0.5, gravity_model = "estimated" }}

[[vary]]
param = "estimate.lengths"
dist = "uniform"
lo = 0.0
hi = 0.3

[[vary]]
param = "target.x0"
dist = "normal"
mean = 0.1
sd = 0.02
lo = 0.05
hi = 0.15

[[vary]]
param = "controller.kp"
dist = "grid"
values = [300.0, 400.0]
{extra}
"#
    );
    // The base scene beside the sweep: a sweep reads its scenes from its own directory.
    std::fs::copy(format!("{}/tuned.toml", scenes()), dir.join("tuned.toml")).unwrap();
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn options(out: &Path, threads: usize, shard: Shard) -> RunOptions {
    RunOptions {
        threads,
        out: out.to_path_buf(),
        resume: false,
        shard,
        plots: "png".into(),
    }
}

/// `samples.csv` without its last column (`wall_s`, the only one that differs between runs).
fn results(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    text.lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string() + "\n")
        .collect()
}

#[test]
fn results_do_not_depend_on_threads_or_shards() {
    let dir = tmp("threads");
    let plan = SweepPlan::load(&small_sweep(&dir, "")).unwrap();
    assert_eq!(plan.total(), 8);
    let one = dir.join("one");
    let two = dir.join("two");
    sweep::execute(&plan, &options(&one, 1, Shard::ALL), &()).unwrap();
    sweep::execute(&plan, &options(&two, 2, Shard::ALL), &()).unwrap();
    let reference = results(&one);
    assert_eq!(reference.lines().count(), 1 + 8 * 2);
    assert_eq!(reference, results(&two));
    // Four samples per core in SIMD lanes or one at a time: the same rows, bit for bit.
    let scalar = dir.join("scalar");
    let one_by_one = plan.clone().with_lanes(false);
    sweep::execute(&one_by_one, &options(&scalar, 2, Shard::ALL), &()).unwrap();
    assert_eq!(reference, results(&scalar));
    let shards: Vec<PathBuf> = (1..=3)
        .map(|k| {
            let d = dir.join(format!("shard{k}"));
            sweep::execute(&plan, &options(&d, 2, Shard::new(k, 3).unwrap()), &()).unwrap();
            d
        })
        .collect();
    let merged = dir.join("merged");
    let plan_again = sweep::plan_of(&shards[0]).unwrap();
    sweep::merge(&plan_again, &merged, &shards, "png").unwrap();
    assert_eq!(reference, results(&merged));
    let summary = |d: &Path| std::fs::read_to_string(d.join("summary.json")).unwrap();
    assert_eq!(summary(&one), summary(&merged));
    for f in [
        "settle_ecdf.png",
        "success_estimate_lengths.png",
        "success_controller_kp.png",
    ] {
        assert!(one.join(f).exists(), "{f}");
    }
}

/// Slotine-Li beside the neural PD, in SIMD lanes or one sample at a time: the same rows, bit
/// for bit (six draws: a group of four and one of two).
#[test]
fn slotine_li_sweeps_the_same_in_lanes() {
    let dir = tmp("slotine");
    let text = r#"
description = "Slotine-Li in lanes"
scene = "tuned.toml"
samples = 6
seed = 3
duration = 1.0

[[laws]]
name = "neural_pd"

[[laws]]
name = "slotine_li"
controller = { law = "slotine_li", omega = 28.0, zeta = 1.0, gamma = 5.0 }

[[vary]]
param = "estimate.lengths"
dist = "uniform"
lo = 0.0
hi = 0.3
"#;
    std::fs::copy(format!("{}/tuned.toml", scenes()), dir.join("tuned.toml")).unwrap();
    let path = dir.join("slotine.toml");
    std::fs::write(&path, text).unwrap();
    let plan = SweepPlan::load(&path).unwrap();
    let lanes = dir.join("lanes");
    let scalar = dir.join("scalar");
    sweep::execute(&plan, &options(&lanes, 1, Shard::ALL), &()).unwrap();
    let one_by_one = plan.clone().with_lanes(false);
    sweep::execute(&one_by_one, &options(&scalar, 1, Shard::ALL), &()).unwrap();
    let rows = results(&lanes);
    assert_eq!(rows.lines().count(), 1 + 6 * 2);
    assert!(rows.contains("slotine_li"), "{rows}");
    assert_eq!(rows, results(&scalar));
}

/// Stops after `after` samples, like a SIGINT.
struct StopAfter {
    after: u64,
    seen: AtomicU64,
}

impl Observer for StopAfter {
    fn progress(&self, done: u64, _total: u64) {
        self.seen.store(done, Ordering::Relaxed);
    }
    fn stop_requested(&self) -> bool {
        self.seen.load(Ordering::Relaxed) >= self.after
    }
}

#[test]
fn a_killed_sweep_resumed_equals_an_uninterrupted_one() {
    let dir = tmp("resume");
    let plan = SweepPlan::load(&small_sweep(&dir, "")).unwrap();
    let whole = dir.join("whole");
    sweep::execute(&plan, &options(&whole, 2, Shard::ALL), &()).unwrap();
    let cut = dir.join("cut");
    let stop = StopAfter {
        after: 3,
        seen: AtomicU64::new(0),
    };
    let err = sweep::execute(&plan, &options(&cut, 1, Shard::ALL), &stop).unwrap_err();
    let SweepError::Interrupted { done, total } = err else {
        panic!("{err}")
    };
    // The analytic model runs four samples per core: a request seen after the third lands
    // after its group of four, whose finished rows are all kept.
    assert_eq!((done, total), (4, 8));
    // A kill in the middle of a write leaves half a line behind.
    let partial = cut.join("samples.partial.csv");
    let kept = std::fs::read_to_string(&partial).unwrap();
    assert_eq!(kept.lines().count(), 1 + 4 * 2, "{kept}");
    std::fs::write(&partial, kept + "5,neural_pd,0,0.1").unwrap();
    let mut again = options(&cut, 2, Shard::ALL);
    // Without --resume the directory is refused, not overwritten.
    let refused = sweep::execute(&plan, &again, &()).unwrap_err();
    assert!(refused.to_string().contains("--resume"), "{refused}");
    again.resume = true;
    sweep::execute(&plan, &again, &()).unwrap();
    assert_eq!(results(&whole), results(&cut));
    assert!(!partial.exists());
}

#[test]
fn wilson_interval_matches_published_values() {
    // Newcombe (1998), Table I: 0/10, 1/10 and 81/263 ... and 5/10 by the closed form.
    let cases = [
        (0, 10, 0.0, 0.2775),
        (1, 10, 0.0179, 0.4042),
        (5, 10, 0.2366, 0.7634),
        (81, 263, 0.2553, 0.3662),
        (10, 10, 0.7225, 1.0),
    ];
    for (k, n, lo, hi) in cases {
        let (l, h) = sweep::wilson_interval(k, n);
        assert!(
            (l - lo).abs() < 1e-4 && (h - hi).abs() < 1e-4,
            "{k}/{n}: {l} {h}"
        );
    }
    assert_eq!(sweep::wilson_interval(0, 0), (0.0, 1.0));
}

/// The binary, run from the repository root.
fn command() -> Command {
    cli::command_in(None)
}

fn bin<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    command().args(args).output().unwrap()
}

/// Runs the small sweep with `extra` appended and `args`, expecting exit 2 and `needle`.
fn refused(name: &str, extra: &str, args: &[&str], needle: &str) {
    let dir = tmp(name);
    let file = small_sweep(&dir, extra);
    let out = dir.join("out");
    let mut all = vec![
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    all.extend(args);
    let o = bin(&all);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(
        err.contains(needle),
        "{name}: expected `{needle}` in: {err}"
    );
}

#[test]
fn bad_sweeps_are_clear_errors() {
    refused("unknown", "colour = 3", &[], "unknown field `colour`");
    let range = "[[vary]]\nparam = \"robot.payload\"\ndist = \"uniform\"\n";
    refused(
        "empty",
        &format!("{range}lo = 0.2\nhi = 0.2"),
        &[],
        "`vary[3].hi`: the range is empty or reversed",
    );
    refused(
        "reversed",
        &format!("{range}lo = 0.5\nhi = 0.2"),
        &[],
        "`vary[3].hi`: the range is empty or reversed",
    );
    let normal = "[[vary]]\nparam = \"robot.payload\"\ndist = \"normal\"\nmean = 0.1\nsd = -0.1";
    refused("sd", normal, &[], "`vary[3].sd`: must be > 0, got -0.1");
    refused("zero", "", &["--samples", "0"], "`--samples`: 0 draws");
    refused(
        "many",
        "",
        &["--samples", "20000000"],
        "must be 1..=10000000",
    );
    refused(
        "shard",
        "",
        &["--shard", "3/2"],
        "`--shard`: `3/2`: expected K/N with 1 <= K <= N",
    );
    let param = "[[vary]]\nparam = \"robot.colour\"\ndist = \"uniform\"\nlo = 0\nhi = 1";
    refused(
        "param",
        param,
        &[],
        "`vary[3].param`: unknown parameter `robot.colour`",
    );
}

#[test]
fn resume_refuses_another_sweeps_directory() {
    let dir = tmp("other");
    let file = small_sweep(&dir, "");
    let out = dir.join("out");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    let first = bin(&["sweep", f, "--out", o, "--samples", "1"]);
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let second = bin(&[
        "sweep",
        f,
        "--out",
        o,
        "--samples",
        "1",
        "--seed",
        "8",
        "--resume",
    ]);
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`--resume`") && err.contains("its seed is `7`, this one's `8`"),
        "{err}"
    );
}

#[test]
fn a_parameter_that_rejects_most_draws_is_named() {
    // Targets far outside the workspace: almost every draw is unreachable.
    let extra = "[[vary]]\nparam = \"target.x1\"\ndist = \"uniform\"\nlo = 0.5\nhi = 0.9";
    refused(
        "rejected",
        extra,
        &["--samples", "2"],
        "mostly because of `target.x1`",
    );
}

#[test]
fn sigint_keeps_finished_samples_and_resume_finishes_the_sweep() {
    let dir = tmp("sigint");
    let file = small_sweep(&dir, "");
    let (cut, whole) = (dir.join("cut"), dir.join("whole"));
    let f = file.to_str().unwrap();
    // 400 samples (200 per grid cell) of 1 s with two laws: seconds of work on one thread.
    let args = |out: &Path| {
        vec![
            "sweep".to_string(),
            f.into(),
            "--samples".into(),
            "200".into(),
            "--threads".into(),
            "1".into(),
            "--out".into(),
            out.to_str().unwrap().into(),
        ]
    };
    let child = command()
        .args(args(&cut))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let partial = cut.join("samples.partial.csv");
    let lines = || std::fs::read_to_string(&partial).map_or(0, |t| t.lines().count());
    let start = std::time::Instant::now();
    while lines() < 1 + 2 * 3 && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    cli::send_signal(&child, "INT");
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("samples done; `--resume` finishes the sweep"),
        "{err}"
    );
    let kept = lines();
    assert!((7..1 + 2 * 400).contains(&kept), "{kept} lines kept");
    let mut resume = args(&cut);
    resume.push("--resume".into());
    let o = bin(&resume);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = bin(&args(&whole));
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(results(&whole), results(&cut));
}

/// Runs the small sweep into `tmp(name)/out` with `args`, expecting success: the output
/// directory and what the binary printed.
fn run_small(name: &str, args: &[&str]) -> (PathBuf, Output) {
    let dir = tmp(name);
    let file = small_sweep(&dir, "");
    let out = dir.join("out");
    let mut all = vec!["sweep", file.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let o = bin(&all);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    (out, o)
}

#[test]
fn the_worst_samples_are_recorded_for_the_viewer() {
    let out = run_small("worst", &["--samples", "2", "--record-worst", "2"]).0;
    // One recording, both samples side by side.
    let size = std::fs::metadata(out.join("worst.rrd")).unwrap().len();
    assert!(size > 20_000, "{size}");
}

/// A one-cell grid sweep over `vary` (TOML of `[[vary]]` tables) of the tuned scene.
fn one_draw(vary: &str) -> sweep::Draw {
    let text = format!(
        "description = \"t\"\nscene = \"{}/tuned.toml\"\nduration = 1.0\n{vary}",
        scenes()
    );
    let source = parallel_npd::scene::Source::Text {
        name: "t.toml".into(),
        text,
    };
    let roots = parallel_npd::scene::Roots::new(&[scenes()], "roots").unwrap();
    let plan = SweepPlan::open_in(&source, &roots).unwrap();
    plan.draw(0).unwrap()
}

/// The draw's point-robot scene.
fn point(d: &parallel_npd::sweep::Draw) -> &parallel_npd::scene::Prepared {
    match &d.scenes[0] {
        parallel_npd::scene::AnyScene::Point(p) => p,
        other => panic!("a point scene expected, got a {} one", other.kind()),
    }
}

fn grid(param: &str, value: f64, per: &str) -> String {
    format!("[[vary]]\nparam = \"{param}\"\ndist = \"grid\"\nvalues = [{value}]\nper = \"{per}\"\n")
}

#[test]
fn each_parameter_changes_what_it_names() {
    let d = one_draw(&grid("estimate.lengths", 0.1, "common"));
    let (truth, est) = (&point(&d).robot(), &point(&d).estimated());
    assert!(
        est.branches()
            .iter()
            .all(|b| (b.a - 0.11).abs() < 1e-12 && (b.b_c - 0.055).abs() < 1e-12)
    );
    assert!(truth.branches().iter().all(|b| b.a == 0.1));
    let d = one_draw(&grid("estimate.lengths_abs", 0.02, "link"));
    let est = &point(&d).estimated();
    assert!(
        est.branches()
            .iter()
            .all(|b| [0.08, 0.12].iter().any(|l| (b.a - l).abs() < 1e-12))
    );
    let d = one_draw(&grid("estimate.bases", 0.01, "link"));
    for (e, t) in point(&d)
        .estimated()
        .branches()
        .iter()
        .zip(point(&d).robot().branches())
    {
        let moved = (e.base[0] - t.base[0]).hypot(e.base[1] - t.base[1]);
        assert!((moved - 0.01).abs() < 1e-12, "{moved}");
    }
    let d = one_draw(&grid("robot.base_side", 0.27, "common"));
    let b = &point(&d).robot().branches();
    let side =
        |i: usize, j: usize| (b[i].base[0] - b[j].base[0]).hypot(b[i].base[1] - b[j].base[1]);
    assert!(
        [side(0, 1), side(1, 2), side(2, 0)]
            .iter()
            .all(|s| (s - 0.27).abs() < 1e-12)
    );
    // The estimate follows the true geometry (exact kinematics in the base scene).
    assert_eq!(point(&d).estimated().branches()[2].base, b[2].base);
    let d = one_draw(&grid("robot.payload", 0.4, "common"));
    assert_eq!(
        point(&d).robot().payload().as_ref().map(|p| p.mass),
        Some(0.4)
    );
    assert!(
        point(&d).estimated().payload().is_none(),
        "the estimate is not told"
    );
    let d = one_draw(&grid("robot.masses", 1.5, "common"));
    assert!(
        point(&d)
            .robot()
            .branches()
            .iter()
            .all(|b| (b.m1 - 0.75).abs() < 1e-12)
    );
    assert!(point(&d).estimated().branches().iter().all(|b| b.m1 == 0.5));
    let d = one_draw(&grid("simulation.control_period", 0.0023, "common"));
    assert_eq!(point(&d).substeps(), 2);
    let d = one_draw(&grid("controller.mu", 3.5, "common"));
    assert_eq!(point(&d).scene().controller.mu, Some(3.5));
    let d = one_draw(&grid("target.x1", 0.25, "common"));
    assert_eq!(point(&d).target().points()[0].1.y, 0.25);
}

#[test]
fn a_sweep_runs_on_the_engine_too() {
    let (out, o) = run_small(
        "engine",
        &[
            "--samples",
            "1",
            "--duration",
            "0.3",
            "--model",
            "engine",
            "--json",
        ],
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["model"], "engine");
    assert_eq!(summary["samples"], 2);
    let manifest = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    assert!(manifest.contains("\"model\": \"engine\""), "{manifest}");
}

/// `sweep --accuracy` runs every sample on the engine preset; the preset enters the
/// fingerprint, so a resume without it is refused and one with it finds the sweep done.
#[test]
fn a_sweep_on_an_accuracy_preset_resumes_only_with_it() {
    let d = tmp("accuracy");
    let sweep = |out: &str, extra: &[&str]| -> (i32, String, String) {
        let mut a = vec![
            "sweep",
            "payload",
            "--samples",
            "2",
            "--duration",
            "0.2",
            "--model",
            "engine",
            "--threads",
            "1",
            "--out",
            out,
        ];
        a.extend_from_slice(extra);
        cli::tool(&d, &a)
    };
    let (code, _, err) = sweep("out", &["--accuracy", "fast"]);
    assert_eq!(code, 0, "{err}");
    let rows = std::fs::read_to_string(d.join("out/samples.csv")).unwrap();
    let (code, _, err) = sweep("out", &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("holds another sweep"), "{err}");
    let (code, _, err) = sweep("out", &["--accuracy", "fast", "--resume"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        std::fs::read_to_string(d.join("out/samples.csv")).unwrap(),
        rows
    );
    // On another preset the same draws give other rows.
    let (code, _, err) = sweep("other", &["--accuracy", "precise"]);
    assert_eq!(code, 0, "{err}");
    let final_errors = |text: &str| -> Vec<String> {
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let c = header.iter().position(|h| *h == "final_error_m").unwrap();
        lines
            .map(|l| l.split(',').nth(c).unwrap().to_string())
            .collect()
    };
    let precise = std::fs::read_to_string(d.join("other/samples.csv")).unwrap();
    assert_ne!(final_errors(&precise), final_errors(&rows));
}
