//! Sweeps of platform scenes, through the same sweep layer as point scenes: draws reproducible
//! for any thread count, a killed sweep resumed to the same rows, the summary counting what
//! settled (within the angle tolerance too), the platform's parameters, the start, target,
//! gains, camera and drives drawn, bad files refused naming the field.

use parallel_npd::robot::PlatformRobot;
use parallel_npd::runner::Observer;
use parallel_npd::scene::{Prepared, Roots, Source};
use parallel_npd::sweep::{self, RunOptions, Shard, SweepPlan, SweepSummary};
use std::path::{Path, PathBuf};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("parallel_npd_psweep_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::create_dir_all(&d);
    d
}

/// A small sweep of the shipped 4-RRR scene in `dir`.
fn sweep_file(dir: &Path, vary: &str) -> PathBuf {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/platform/four_rrr.toml");
    let text = format!(
        "description = \"test\"\nscene = \"{}\"\nsamples = 8\nseed = 5\nduration = 2.4\n{vary}",
        scene.display()
    );
    let path = dir.join("sweep.toml");
    let _ = std::fs::write(&path, text);
    path
}

const VARY: &str = "[[vary]]\nparam = \"platform.mass\"\ndist = \"uniform\"\nlo = 0.1\nhi = 1.0\n\n\
    [[vary]]\nparam = \"estimate.attach\"\ndist = \"uniform\"\nlo = 0.0\nhi = 0.002\n";

/// `samples.csv` without its last column (`wall_s`, the only one that differs between runs).
fn rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap_or_default();
    text.lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect()
}

fn open(path: &Path) -> Result<SweepPlan, Box<dyn std::error::Error>> {
    Ok(SweepPlan::open_in(
        &Source::File(path.to_path_buf()),
        &Roots::none(),
    )?)
}

fn run(
    plan: &SweepPlan,
    out: &Path,
    threads: usize,
    resume: bool,
) -> Result<SweepSummary, Box<dyn std::error::Error>> {
    run_observed(plan, out, threads, resume, &())
}

fn run_observed(
    plan: &SweepPlan,
    out: &Path,
    threads: usize,
    resume: bool,
    observer: &dyn Observer,
) -> Result<SweepSummary, Box<dyn std::error::Error>> {
    let opts = RunOptions {
        threads,
        out: out.to_path_buf(),
        resume,
        shard: Shard::ALL,
        plots: "png".into(),
    };
    sweep::execute(plan, &opts, observer)?;
    Ok(sweep::finalize(plan, out, "png")?)
}

/// Sample `id`'s platform scene and its drawn values.
fn sample(
    plan: &SweepPlan,
    id: u64,
) -> Result<(Prepared<PlatformRobot, 3>, Vec<f64>), Box<dyn std::error::Error>> {
    let draw = plan.draw(id)?;
    let scene = draw
        .scenes
        .into_iter()
        .next()
        .ok_or("a scene")?
        .into_kind::<parallel_npd::robot::PlatformRobot, 3>()?;
    Ok((scene, draw.values))
}

/// Stops the sweep after `after` finished samples.
struct StopAfter(std::sync::atomic::AtomicU64, u64);

impl Observer for StopAfter {
    fn progress(&self, done: u64, _total: u64) {
        self.0.fetch_max(done, std::sync::atomic::Ordering::SeqCst);
    }
    fn stop_requested(&self) -> bool {
        self.0.load(std::sync::atomic::Ordering::SeqCst) >= self.1
    }
}

#[test]
fn rows_do_not_depend_on_the_thread_count_and_a_killed_sweep_resumes() -> TestResult {
    let dir = scratch("threads");
    let plan = open(&sweep_file(&dir, VARY))?;
    let (one, two, cut) = (dir.join("one"), dir.join("two"), dir.join("cut"));
    let s1 = run(&plan, &one, 1, false)?;
    run(&plan, &two, 2, false)?;
    assert_eq!(rows(&one), rows(&two));
    let rate = &s1.laws[0].rate;
    eprintln!("{rate:?}");
    assert_eq!(s1.samples, 8);
    // Every sample reaches the first pose within 1 mm and 1 mrad in 2.4 s.
    assert_eq!((rate.runs, rate.settled), (8, 8), "{rate:?}");
    // A kill after three samples, then a resume: the same rows.
    let stopped = run_observed(&plan, &cut, 1, false, &StopAfter(Default::default(), 3));
    assert!(stopped.is_err(), "the stop is reported");
    run(&plan, &cut, 2, true)?;
    assert_eq!(rows(&cut), rows(&two));
    // Resuming with other settings is refused rather than mixing rows.
    let e = run(&plan.clone().with_seed(6), &one, 1, true)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.contains("holds another sweep: its seed is `5`, this one's `6`"),
        "{e}"
    );
    Ok(())
}

#[test]
fn the_draws_change_the_robot_and_the_estimate() -> TestResult {
    let dir = scratch("draws");
    let plan = open(&sweep_file(&dir, VARY))?;
    let (a, va) = sample(&plan, 0)?;
    let (b, vb) = sample(&plan, 1)?;
    let (again, vagain) = sample(&plan, 0)?;
    assert_eq!(va, vagain);
    assert_ne!(va, vb);
    assert!((0.1..=1.0).contains(&va[0]));
    assert_eq!(a.robot().platform().mass, va[0]);
    assert_eq!(b.robot().platform().mass, vb[0]);
    assert_eq!(a.estimated(), again.estimated());
    let moved = a.robot().platform_branches()[0].attach;
    let est = a.estimated().platform_branches()[0].attach;
    let d = ((moved[0] - est[0]).powi(2) + (moved[1] - est[1]).powi(2)).sqrt();
    assert!(d > 0.0 && d <= 0.002 + 1e-12, "attachment moved by {d} m");
    Ok(())
}

const POSES_AND_GAINS: &str = "[[vary]]\nparam = \"initial.offset\"\ndist = \"uniform\"\nlo = 0.005\nhi = 0.01\n\n\
    [[vary]]\nparam = \"initial.psi\"\ndist = \"uniform\"\nlo = -0.1\nhi = 0.1\n\n\
    [[vary]]\nparam = \"target.offset\"\ndist = \"uniform\"\nlo = 0.002\nhi = 0.004\n\n\
    [[vary]]\nparam = \"target.psi\"\ndist = \"uniform\"\nlo = 0.05\nhi = 0.1\n\n\
    [[vary]]\nparam = \"controller.kp_scale\"\ndist = \"uniform\"\nlo = 0.5\nhi = 2.0\n\n\
    [[vary]]\nparam = \"controller.mu\"\ndist = \"uniform\"\nlo = 2.0\nhi = 10.0\n";

#[test]
fn the_draws_move_the_start_and_the_target_and_change_the_gains() -> TestResult {
    let dir = scratch("poses");
    let plan = open(&sweep_file(&dir, POSES_AND_GAINS))?;
    let base = sample(&open(&sweep_file(&dir, VARY))?, 0)?.0;
    for id in 0..4 {
        let (p, v) = sample(&plan, id)?;
        let (x0, b0) = (p.x0(), base.x0());
        let moved = ((x0[0] - b0[0]).powi(2) + (x0[1] - b0[1]).powi(2)).sqrt();
        assert!(
            (moved - v[0]).abs() < 1e-12,
            "X(t0) moved {moved} m, drawn {}",
            v[0]
        );
        assert!((x0[2] - b0[2] - v[1]).abs() < 1e-12);
        // Every pose of the schedule moved alike.
        for ((_, a), (_, b)) in p.target().points().iter().zip(base.target().points()) {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!((d - v[2]).abs() < 1e-12 && (a[2] - b[2] - v[3]).abs() < 1e-12);
        }
        let c = &p.scene().controller;
        let kp = match &c.kp {
            Some(parallel_npd::scene::Diagonal::Entries(e)) => e.clone(),
            other => return Err(format!("kp {other:?}").into()),
        };
        assert!((kp[0] / 2000.0 - v[4]).abs() < 1e-12 && (kp[2] / 4.0 - v[4]).abs() < 1e-12);
        assert_eq!(c.mu, Some(v[5]));
    }
    let summary = run(&plan, &dir.join("out"), 2, false)?;
    let law = &summary.laws[0];
    eprintln!("{law:?}");
    assert_eq!(law.rate.runs, 8);
    assert!(law.faults.is_empty(), "{law:?}");
    Ok(())
}

#[test]
fn the_draws_set_the_camera_and_the_drives() -> TestResult {
    let dir = scratch("camera");
    let vary = "[[vary]]\nparam = \"sensing.camera.noise\"\ndist = \"uniform\"\nlo = 0.0\nhi = 1e-4\n\n\
        [[vary]]\nparam = \"sensing.camera.latency\"\ndist = \"uniform\"\nlo = 0.0\nhi = 3.0\n\n\
        [[vary]]\nparam = \"actuation.lag\"\ndist = \"uniform\"\nlo = 0.001\nhi = 0.01\n";
    let plan = open(&sweep_file(&dir, vary))?;
    for id in 0..4 {
        let (p, v) = sample(&plan, id)?;
        let camera = p
            .scene()
            .sensing
            .as_ref()
            .and_then(|s| s.camera.clone())
            .ok_or("no camera")?;
        assert_eq!(camera.noise, v[0]);
        assert_eq!(f64::from(camera.latency), v[1].round());
        let lag = p.scene().actuation.as_ref().and_then(|a| a.lag);
        assert_eq!(lag, Some(v[2]));
        assert!(p.controller().is_ok());
    }
    let summary = run(
        &plan.clone().with_samples(4, "samples")?,
        &dir.join("out"),
        2,
        false,
    )?;
    assert_eq!(summary.laws[0].rate.runs, 4);
    Ok(())
}

#[test]
fn bad_sweep_files_are_refused_naming_the_field() {
    let dir = scratch("bad");
    for (vary, says) in [
        (
            "[[vary]]\nparam = \"platform.mass\"\ndist = \"uniform\"\nlo = -1.0\nhi = 1.0\n",
            "vary[0].lo",
        ),
        (
            "[[vary]]\nparam = \"platform.size\"\ndist = \"uniform\"\nlo = 0.0\nhi = 1.0\n",
            "unknown parameter `platform.size`",
        ),
        (
            "[[vary]]\nparam = \"platform.inertia\"\ndist = \"uniform\"\nlo = 1.0\nhi = 0.5\n",
            "vary[0].hi",
        ),
        (
            "[[vary]]\nparam = \"controller.omega\"\ndist = \"uniform\"\nlo = 10.0\nhi = 30.0\n",
            "`vary[0].param`: `controller.omega`: no law of this sweep sets it (the laws: neural_pd)",
        ),
        (
            "[[vary]]\nparam = \"target.offset\"\ndist = \"uniform\"\nlo = -0.01\nhi = 0.01\n",
            "vary[0].lo",
        ),
        (
            "[[vary]]\nparam = \"sensing.camera.noise\"\ndist = \"uniform\"\nlo = -1e-4\nhi = 1e-4\n",
            "`vary[0].lo`: `sensing.camera.noise` cannot be negative (m), got -0.0001",
        ),
        (
            "[[vary]]\nparam = \"controller.kp\"\ndist = \"uniform\"\nlo = 0.0\nhi = 1e4\n",
            "`vary[0].lo`: `controller.kp` must stay positive (N/m), got 0",
        ),
    ] {
        let e = open(&sweep_file(&dir, vary))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{vary}: {e}");
    }
}

#[test]
fn every_parameter_has_one_row_with_its_unit_and_its_section() {
    let names: std::collections::BTreeSet<&str> = sweep::PARAMS.iter().map(|r| r.name).collect();
    assert_eq!(names.len(), sweep::PARAMS.len(), "a name twice");
    for row in &sweep::PARAMS {
        assert_eq!(row.param.info().name, row.name, "a parameter twice");
        assert!(!row.unit.is_empty(), "{}", row.name);
        let first = row.name.split('.').next().unwrap_or_default();
        let section = if first == "platform" { "robot" } else { first };
        assert_eq!(row.param.section(), section, "{}", row.name);
    }
    let payload = sweep::Param::RobotPayload;
    assert_eq!((payload.unit(), payload.platform_only()), ("kg", false));
    assert!(sweep::Param::TargetPsi.platform_only());
}
