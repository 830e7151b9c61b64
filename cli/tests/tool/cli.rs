//! The binary as a user meets it: output problems found before the run, faults that stop a run
//! with a distinct exit code and keep what was recorded, bad scene files, determinism.

use crate::common;

use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_parallel-npd"));
    c.current_dir(common::repo());
    c
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("parallel_npd_cli_{}_{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn an_output_that_cannot_be_written_is_reported_before_the_run() {
    let o = bin()
        .args([
            "run",
            "scenes/tuned.toml",
            "--csv",
            "/proc/no/such/dir/run.csv",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot create output directory /proc/no/such/dir"),
        "{}",
        stderr(&o)
    );
    // Before the run: nothing was simulated, so no summary table on stdout.
    assert!(o.stdout.is_empty());
}

#[test]
fn connect_to_an_address_where_nothing_listens_fails_before_the_run() {
    // Port 9 (discard) on loopback: nothing listens there on a test machine.
    let o = bin()
        .args([
            "run",
            "scenes/tuned.toml",
            "--connect",
            "rerun+http://127.0.0.1:9/proxy",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("nothing is listening at rerun+http://127.0.0.1:9/proxy"),
        "{}",
        stderr(&o)
    );
    assert!(o.stdout.is_empty());
}

#[test]
fn spawn_without_a_viewer_says_so_and_still_saves_the_recording() {
    let d = tmp("spawn");
    let rrd = d.join("run.rrd");
    let o = bin()
        .env("PATH", "/nonexistent")
        .args([
            "run",
            "scenes/tuned.toml",
            "--duration",
            "0.05",
            "--spawn",
            "--rrd",
        ])
        .arg(&rrd)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the rerun viewer is not installed"),
        "{}",
        stderr(&o)
    );
    assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
}

#[test]
fn a_run_that_reaches_a_singularity_stops_with_its_code_and_keeps_its_outputs() {
    let d = tmp("fault");
    let csv = d.join("run.csv");
    let o = bin()
        .args([
            "run",
            "scenes/baseline_zero_torque.toml",
            "--model",
            "engine",
            "--csv",
        ])
        .arg(&csv)
        .args(["--plots"])
        .arg(&d)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(13), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("run stopped: t = 0.1") && err.contains("near a singularity"),
        "{err}"
    );
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count();
    assert!(rows > 10, "the CSV up to the fault has {rows} lines");
    assert!(d.join("baseline_zero_torque_fig3_error.png").is_file());
}

#[test]
fn a_bad_scene_file_names_file_line_and_column() {
    let d = tmp("bad");
    let f = d.join("bad.toml");
    std::fs::write(&f, "description = \"x\"\n[robot]\npreset = 3\n").unwrap();
    let o = bin().arg("check").arg(&f).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("bad.toml:3:"), "{err}");
}

#[test]
fn the_same_scene_run_twice_gives_identical_csv() {
    let d = tmp("determinism");
    let run = |name: &str| {
        let f = d.join(name);
        let o = bin()
            .args([
                "run",
                "scenes/tuned_uncertain.toml",
                "--duration",
                "1",
                "--csv",
            ])
            .arg(&f)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read(&f).unwrap()
    };
    let (a, b) = (run("a.csv"), run("b.csv"));
    assert!(a.len() > 1000);
    assert!(
        a == b,
        "two runs of the same scene wrote different CSV files"
    );
}

#[test]
fn describe_gives_the_robot_and_the_initial_angles() {
    let o = bin()
        .args(["describe", "scenes/paper.toml"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["robot"]["branches"].as_array().unwrap().len(), 3);
    assert_eq!(v["q0"].as_array().unwrap().len(), 6);
    assert_eq!(v["dt"], 0.001);
}

#[test]
fn torque_saturation_is_counted_and_reported() {
    let o = bin()
        .args(["run", "scenes/saturated.toml", "--duration", "1", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let n = v["saturated_samples"].as_u64().unwrap();
    assert!(n > 0, "no saturation reported: {v}");
    for run in v["runs"].as_array().unwrap() {
        let peaks = run["peak_torque_nm"].as_array().unwrap();
        assert!(
            peaks.iter().all(|p| p.as_f64().unwrap() <= 1.0 + 1e-12),
            "{peaks:?}"
        );
        assert!(
            run["saturation_per_actuator"]
                .as_array()
                .unwrap()
                .iter()
                .any(|c| c.as_u64().unwrap() > 0)
        );
    }
    let table = bin()
        .args(["run", "scenes/saturated.toml", "--duration", "1"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&table.stdout).contains("torque limits hit in"));
}

/// The tool run from an empty directory outside the repository.
fn bin_in_empty_dir(name: &str) -> (Command, PathBuf) {
    let dir = common::scratch("anywhere", name);
    let mut c = Command::new(env!("CARGO_BIN_EXE_parallel-npd"));
    c.current_dir(&dir);
    (c, dir)
}

#[test]
fn the_tool_works_from_an_empty_directory_with_the_shipped_scenes() {
    let (mut c, dir) = bin_in_empty_dir("run");
    let o = c
        .args(["run", "paper", "--duration", "0.2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // The scene's own outputs, written here.
    for f in [
        "out/paper.rrd",
        "out/paper_fig3_error.png",
        "out/paper_fig4_path.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.starts_with("scenes/paper.toml: The paper's Section IV"),
        "{stdout}"
    );
    // The repository path of a shipped scene works too.
    let (mut c, _) = bin_in_empty_dir("by_path");
    let o = c
        .args(["check", "scenes/tuned.toml", "--duration", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn list_names_every_shipped_scene_sweep_and_the_suite() {
    let (mut c, _) = bin_in_empty_dir("list");
    let o = c.arg("list").output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for s in parallel_npd::scene::Shipped::all() {
        let line = format!("  {:<28} ", s.name());
        let listed = text
            .lines()
            .any(|l| l.starts_with(&line) && l.ends_with(s.description()));
        assert!(listed, "{line:?} missing from\n{text}");
    }
    assert!(text.contains("sweeps (parallel-npd sweep NAME"), "{text}");
}

#[test]
fn show_prints_a_shipped_file_to_start_from_and_refuses_an_ambiguous_name() {
    let (mut c, dir) = bin_in_empty_dir("show");
    let o = c.args(["show", "paper"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let paper = std::fs::read_to_string(common::repo().join("scenes/paper.toml")).unwrap();
    assert_eq!(String::from_utf8_lossy(&o.stdout), paper);
    // What `show` printed is a scene the tool runs.
    std::fs::write(dir.join("my.toml"), &o.stdout).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
        .current_dir(&dir)
        .args(["check", "my.toml", "--duration", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (mut c, _) = bin_in_empty_dir("show_ambiguous");
    let o = c.args(["show", "camera"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`camera` is shipped as `scenes/camera` and `sweeps/camera`"),
        "{}",
        stderr(&o)
    );
    let (mut c, _) = bin_in_empty_dir("show_sweep");
    let o = c.args(["show", "sweeps/camera"]).output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("scene = \"../scenes/camera.toml\""));
}

#[test]
fn a_shipped_sweep_runs_from_an_empty_directory_and_merge_finds_it_again() {
    let (mut c, dir) = bin_in_empty_dir("sweep");
    let args = ["sweep", "payload", "--samples", "2", "--duration", "0.2"];
    for k in ["1/2", "2/2"] {
        let out = format!("shard{}", &k[..1]);
        let o = Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
            .current_dir(&dir)
            .args(args)
            .args(["--shard", k, "--out", &out])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let o = c
        .args(["merge", "--out", "merged", "shard1", "shard2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.join("merged/samples.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--accuracy` puts the scene's engine on a preset: on the joint PD set point, `precise` brings
/// the engine within 1.3e-5 m of the analytic model where the scene's own settings (multibody,
/// 4 iterations) give 2.4e-4 m; `run` takes it too; an unknown preset is a usage error.
#[test]
fn accuracy_presets_from_the_command_line() {
    let max_dx = |extra: &[&str]| -> f64 {
        let mut args = vec!["compare", "baseline_joint_pd", "--duration", "2", "--json"];
        args.extend_from_slice(extra);
        let o = bin().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        json["max_dx_m"]
            .as_f64()
            .unwrap_or_else(|| panic!("{json}"))
    };
    let (own, precise) = (max_dx(&[]), max_dx(&["--accuracy", "precise"]));
    eprintln!("engine against analytic: the scene's {own:e} m, precise {precise:e} m");
    assert!((1.0e-4..6.0e-4).contains(&own), "{own:e}");
    assert!((5.0e-6..3.0e-5).contains(&precise), "{precise:e}");
    let o = bin()
        .args([
            "run",
            "tuned",
            "--accuracy",
            "fast",
            "--no-outputs",
            "--duration",
            "0.2",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bin()
        .args(["run", "tuned", "--accuracy", "exact", "--no-outputs"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("expected `fast`, `balanced` or `precise`"),
        "{}",
        stderr(&o)
    );
}
