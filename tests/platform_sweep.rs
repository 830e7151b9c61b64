//! Platform sweeps: draws reproducible for any thread count, a killed sweep resumed to the same
//! rows, the summary counting what settled, bad files refused naming the field.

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
    ] {
        let e = open(&sweep_file(&dir, vary))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{vary}: {e}");
    }
}
