//! Platform sweeps: draws reproducible for any thread count, a killed sweep resumed to the same
//! rows, the summary counting what settled, the start, target and gains drawn, bad files refused
//! naming the field.

use parallel_npd::prelude::*;
use parallel_npd::scene::{Roots, Source};
use parallel_npd::sweep::platform::PlatformSweep;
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

const VARY: &str = "[[vary]]\nparam = \"platform.mass\"\nlo = 0.1\nhi = 1.0\n\n[[vary]]\nparam = \"estimate.attach\"\nlo = 0.0\nhi = 0.002\n";

fn rows(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("rows.csv")).unwrap_or_default();
    let mut lines: Vec<String> = text.lines().skip(1).map(String::from).collect();
    lines.sort_by_key(|l| l.split(',').next().and_then(|s| s.parse::<u64>().ok()));
    lines
}

fn open(path: &Path) -> Result<PlatformSweep, Box<dyn std::error::Error>> {
    Ok(PlatformSweep::open(
        &Source::File(path.to_path_buf()),
        &Roots::none(),
    )?)
}

#[test]
fn rows_do_not_depend_on_the_thread_count_and_a_killed_sweep_resumes() -> TestResult {
    let dir = scratch("threads");
    let sweep = open(&sweep_file(&dir, VARY))?;
    let (one, two) = (dir.join("one"), dir.join("two"));
    let s1 = sweep.execute(&one, 1, &())?;
    sweep.execute(&two, 2, &())?;
    assert_eq!(rows(&one), rows(&two));
    assert_eq!((s1.samples, s1.done), (8, 8));
    eprintln!("{s1:?}");
    // Every sample reaches the first pose within 1 mm and 1 mrad in 2.4 s.
    assert_eq!(s1.settled, 8, "{s1:?}");
    assert!(s1.worst_final_position_error_m < 1e-3, "{s1:?}");
    // A kill: the last rows gone and half a row left behind.
    let text = std::fs::read_to_string(one.join("rows.csv"))?;
    let lines: Vec<&str> = text.lines().collect();
    let kept = lines[..lines.len() - 3].join("\n") + "\n3,0.5";
    std::fs::write(one.join("rows.csv"), kept)?;
    let resumed = sweep.execute(&one, 2, &())?;
    assert_eq!(resumed.done, 8);
    assert_eq!(rows(&one), rows(&two));
    let summary = std::fs::read_to_string(one.join("summary.json"))?;
    assert!(summary.contains("\"settled\": 8"), "{summary}");
    // Resuming with other settings is refused rather than mixing rows.
    let other = sweep.clone().with_seed(6);
    let e = other
        .execute(&one, 1, &())
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("other settings"), "{e}");
    Ok(())
}

#[test]
fn the_draws_change_the_robot_and_the_estimate() -> TestResult {
    let dir = scratch("draws");
    let sweep = open(&sweep_file(&dir, VARY))?;
    let (a, va) = sweep.sample_scene(0)?;
    let (b, vb) = sweep.sample_scene(1)?;
    let (again, vagain) = sweep.sample_scene(0)?;
    assert_eq!(va, vagain);
    assert_ne!(va, vb);
    assert!((0.1..=1.0).contains(&va[0]));
    assert_eq!(a.robot().platform().mass, va[0]);
    assert_eq!(b.robot().platform().mass, vb[0]);
    assert_eq!(a.estimated(), again.estimated());
    let moved = a.robot().branches()[0].attach;
    let est = a.estimated().branches()[0].attach;
    let d = ((moved[0] - est[0]).powi(2) + (moved[1] - est[1]).powi(2)).sqrt();
    assert!(d > 0.0 && d <= 0.002 + 1e-12, "attachment moved by {d} m");
    Ok(())
}

const POSES_AND_GAINS: &str = "[[vary]]\nparam = \"initial.offset\"\nlo = 0.005\nhi = 0.01\n\n\
    [[vary]]\nparam = \"initial.psi\"\nlo = -0.1\nhi = 0.1\n\n\
    [[vary]]\nparam = \"target.offset\"\nlo = 0.002\nhi = 0.004\n\n\
    [[vary]]\nparam = \"target.psi\"\nlo = 0.05\nhi = 0.1\n\n\
    [[vary]]\nparam = \"controller.kp_scale\"\nlo = 0.5\nhi = 2.0\n\n\
    [[vary]]\nparam = \"controller.mu\"\nlo = 2.0\nhi = 10.0\n";

#[test]
fn the_draws_move_the_start_and_the_target_and_change_the_gains() -> TestResult {
    let dir = scratch("poses");
    let sweep = open(&sweep_file(&dir, POSES_AND_GAINS))?;
    let base = open(&sweep_file(&dir, VARY))?.sample_scene(0)?.0;
    for id in 0..4 {
        let (p, v) = sweep.sample_scene(id)?;
        let (x0, b0) = (p.x0(), base.x0());
        let moved = ((x0[0] - b0[0]).powi(2) + (x0[1] - b0[1]).powi(2)).sqrt();
        assert!(
            (moved - v[0]).abs() < 1e-12,
            "X(t0) moved {moved} m, drawn {}",
            v[0]
        );
        assert!((x0[2] - b0[2] - v[1]).abs() < 1e-12);
        // Every pose of the schedule moved alike.
        for (a, b) in p.target().poses().iter().zip(base.target().poses()) {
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
    let summary = sweep.execute(&dir.join("out"), 2, &())?;
    eprintln!("{summary:?}");
    assert_eq!(summary.done, 8);
    assert_eq!(summary.faults, 0, "{summary:?}");
    Ok(())
}

#[test]
fn the_draws_set_the_camera_and_the_drives() -> TestResult {
    let dir = scratch("camera");
    let vary = "[[vary]]\nparam = \"sensing.camera.noise\"\nlo = 0.0\nhi = 1e-4\n\n\
        [[vary]]\nparam = \"sensing.camera.latency\"\nlo = 0.0\nhi = 3.0\n\n\
        [[vary]]\nparam = \"actuation.lag\"\nlo = 0.001\nhi = 0.01\n";
    let sweep = open(&sweep_file(&dir, vary))?;
    for id in 0..4 {
        let (p, v) = sweep.sample_scene(id)?;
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
        assert!(p.settings(None).sensing.is_some() && p.settings(None).drives.is_some());
    }
    let summary = sweep
        .clone()
        .with_samples(4, "samples")?
        .execute(&dir.join("out"), 2, &())?;
    assert_eq!(summary.done, 4);
    Ok(())
}

#[test]
fn bad_sweep_files_are_refused_naming_the_field() {
    let dir = scratch("bad");
    for (vary, says) in [
        (
            "[[vary]]\nparam = \"platform.mass\"\nlo = -1.0\nhi = 1.0\n",
            "vary[0].lo",
        ),
        (
            "[[vary]]\nparam = \"platform.size\"\nlo = 0.0\nhi = 1.0\n",
            "unknown variant",
        ),
        (
            "[[vary]]\nparam = \"platform.inertia\"\nlo = 1.0\nhi = 0.5\n",
            "vary[0].hi",
        ),
        ("", "vary"),
        (
            "[[vary]]\nparam = \"controller.omega\"\nlo = 10.0\nhi = 30.0\n",
            "vary[0].param`: controller.omega: the scene's law (neural_pd) has no such gain",
        ),
        (
            "[[vary]]\nparam = \"target.offset\"\nlo = -0.01\nhi = 0.01\n",
            "vary[0].lo",
        ),
        (
            "[[vary]]\nparam = \"sensing.camera.noise\"\nlo = -1e-4\nhi = 1e-4\n",
            "vary[0].lo",
        ),
    ] {
        let e = open(&sweep_file(&dir, vary))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{vary}: {e}");
    }
}
