//! A sweep's or suite's scene paths stay under the naming file's directory or the working
//! directory, links followed, unless a root is allowed.
#![cfg(feature = "sweep")]

use parallel_npd::scene::{Roots, SceneError, Source};
use parallel_npd::suite::Suite;
use parallel_npd::sweep::{SweepError, SweepPlan};
use std::path::{Path, PathBuf};

/// Under the system's temporary directory, outside the working directory (the package root).
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("roots-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("mine")).unwrap();
    std::fs::create_dir_all(d.join("elsewhere")).unwrap();
    std::fs::copy("scenes/tuned.toml", d.join("elsewhere/tuned.toml")).unwrap();
    d
}

fn sweep_naming(dir: &Path, scene: &str) -> PathBuf {
    let p = dir.join("mine/sweep.toml");
    let text = format!(
        "description = \"d\"\nscene = \"{scene}\"\nsamples = 2\nduration = 0.1\n\
         [[vary]]\nparam = \"robot.payload\"\ndist = \"uniform\"\nlo = 0.0\nhi = 1.0\n"
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn refusal(e: SweepError) -> String {
    match e {
        SweepError::Scene(SceneError::Io { file, reason }) => format!("{file}: {reason}"),
        other => panic!("expected a refused path, got {other}"),
    }
}

#[test]
fn a_scene_outside_the_sweeps_directory_is_refused_unless_its_root_is_allowed() {
    let d = scratch("outside");
    let scene = d.join("elsewhere/tuned.toml");
    let sweep = sweep_naming(&d, &scene.display().to_string());
    let e = refusal(SweepPlan::load(&sweep).unwrap_err());
    assert!(e.contains("outside") && e.contains("--allow-root"), "{e}");
    let roots = Roots::new(&[d.join("elsewhere")], "--allow-root").unwrap();
    let plan = SweepPlan::open_in(&Source::File(sweep), &roots).unwrap();
    assert!(
        plan.roots
            .dirs()
            .contains(&d.join("elsewhere").canonicalize().unwrap())
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn climbing_out_and_system_files_are_refused_with_where_they_lead() {
    let d = scratch("climb");
    for written in [
        "../elsewhere/tuned.toml",
        "/etc/passwd",
        "../../../../../etc/hostname",
    ] {
        let sweep = sweep_naming(&d, written);
        let e = refusal(SweepPlan::load(&sweep).unwrap_err());
        assert!(e.starts_with(written) && e.contains("outside"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_link_under_the_sweeps_directory_that_leads_out_is_refused() {
    let d = scratch("link");
    std::os::unix::fs::symlink(d.join("elsewhere"), d.join("mine/scenes")).unwrap();
    let sweep = sweep_naming(&d, "scenes/tuned.toml");
    let e = refusal(SweepPlan::load(&sweep).unwrap_err());
    assert!(e.contains("elsewhere"), "{e}");
    // A link inside the directory is fine.
    std::fs::copy("scenes/tuned.toml", d.join("mine/real.toml")).unwrap();
    std::os::unix::fs::symlink(d.join("mine/real.toml"), d.join("mine/alias.toml")).unwrap();
    assert!(SweepPlan::load(&sweep_naming(&d, "alias.toml")).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_suites_robots_and_law_scenes_obey_the_same_rule() {
    let d = scratch("suite");
    let suite = d.join("mine/suite.toml");
    let robot = d.join("elsewhere/tuned.toml");
    std::fs::write(
        &suite,
        format!(
            "description = \"d\"\nrobots = [\"{}\"]\nduration = 0.1\nwindow = 0.05\n\
             [[tasks]]\nname = \"set_point\"\n",
            robot.display()
        ),
    )
    .unwrap();
    let e = refusal(Suite::load(&suite).err().unwrap());
    assert!(e.contains("--allow-root"), "{e}");
    let roots = Roots::new(&[d.join("elsewhere")], "--allow-root").unwrap();
    assert!(Suite::open_in(&Source::File(suite), &roots).is_ok());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_allowed_root_must_be_an_existing_directory() {
    let e = Roots::new(&["/no/such/dir"], "--allow-root").unwrap_err();
    assert!(e.to_string().contains("--allow-root /no/such/dir"), "{e}");
    let e = Roots::new(&["Cargo.toml"], "--allow-root").unwrap_err();
    assert!(e.to_string().contains("not a directory"), "{e}");
}

#[test]
fn the_shipped_sweeps_on_disk_read_their_scenes_from_the_working_directory() {
    // `sweeps/payload.toml` names `../scenes/tuned.toml`: outside `sweeps/`, under the
    // working directory.
    assert!(SweepPlan::load(Path::new("sweeps/payload.toml")).is_ok());
}
