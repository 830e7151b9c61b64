//! The binary as a user meets it: output problems found before the run, faults that stop a run
//! with a distinct exit code and keep what was recorded, bad scene files, determinism.

mod common;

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
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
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
    assert_eq!(o.status.code(), Some(2));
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
