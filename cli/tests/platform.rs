//! `run` of the platform-robot scenes as a user meets it: by name from any directory, the
//! table or JSON, the CSV and the recording, bad files and unwritable outputs with their exit
//! codes.

mod common;

use std::process::Output;

fn run(args: &[&str]) -> Output {
    common::command_in(None)
        .args(args)
        .output()
        .expect("the binary runs")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_shipped_platform_scene_runs_by_name_and_reports_json() {
    let o = run(&["run", "four_rrr", "--json", "--no-outputs"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).expect("JSON on stdout");
    let models = json["models"].as_array().expect("models");
    assert_eq!(models.len(), 2, "{out}");
    for m in models {
        let settled = m["settled_at_s"].as_f64().expect("settled");
        assert!((5.5..6.7).contains(&settled), "{m}");
    }
    assert!(
        json["agreement"]["max_position_m"].as_f64().is_some(),
        "{out}"
    );
}

#[test]
fn the_csv_and_the_recording_are_written() {
    let dir = common::scratch("platform", "outputs");
    let (csv, rrd) = (dir.join("run.csv"), dir.join("run.rrd"));
    let o = run(&[
        "run",
        "scenes/platform/three_rrr.toml",
        "--no-outputs",
        "--duration",
        "1",
        "--csv",
        csv.to_str().unwrap_or_default(),
        "--rrd",
        rrd.to_str().unwrap_or_default(),
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("open the recording with rerun"), "{out}");
    let rows = std::fs::read_to_string(&csv).unwrap_or_default();
    let header = rows.lines().next().unwrap_or_default();
    assert_eq!(
        header,
        "model,t,x,y,psi,vx,vy,omega,ex,ey,epsi,tau_1,tau_2,tau_3,loop_gap,state_norm"
    );
    // Every 10 ms of 1 s on both models, both ends included.
    assert_eq!(
        rows.lines().count(),
        1 + 2 * 101,
        "{}",
        &rows[..200.min(rows.len())]
    );
    let size = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
    assert!(size > 10_000, "recording of {size} bytes");
}

#[test]
fn bad_files_and_unwritable_outputs_get_their_exit_codes() {
    let dir = common::scratch("platform", "bad");
    let scene = std::fs::read_to_string(common::repo().join("scenes/platform/three_rrr.toml"))
        .unwrap_or_default();
    let bad = dir.join("bad.toml");
    let _ = std::fs::write(&bad, scene.replacen("mass = 0.3 ", "mass = -1.0 ", 1));
    let o = run(&["run", bad.to_str().unwrap_or_default()]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("platform.mass") && err.contains("kg"), "{err}");
    let o = run(&[
        "run",
        "three_rrr",
        "--no-outputs",
        "--csv",
        "/proc/no/such/run.csv",
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(out.is_empty(), "refused before the run: {out}");
    let o = run(&["run", "three_rrr", "--plots", "figs"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o).1);
}

#[test]
fn list_names_the_platform_scenes() {
    let o = run(&["list"]);
    let (out, _) = text(&o);
    assert!(
        out.contains("three_rrr") && out.contains("four_rrr"),
        "{out}"
    );
}

#[test]
fn a_platform_sweep_runs_and_refuses_the_options_it_does_not_take() {
    let dir = common::scratch("platform", "sweep");
    let out = dir.join("out");
    let o = run(&[
        "sweep",
        "sweeps/platform_four_rrr.toml",
        "--out",
        out.to_str().unwrap_or_default(),
        "--json",
    ]);
    let (stdout, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("JSON on stdout");
    assert_eq!(json["done"], 64, "{stdout}");
    assert!(
        json["settled"].as_u64().is_some_and(|n| n >= 60),
        "{stdout}"
    );
    let rows = std::fs::read_to_string(out.join("rows.csv")).unwrap_or_default();
    assert_eq!(rows.lines().count(), 65);
    // Run again on the same directory: refused without --resume, nothing left to do with it.
    let again = run(&[
        "sweep",
        "sweeps/platform_four_rrr.toml",
        "--out",
        out.to_str().unwrap_or_default(),
    ]);
    assert_eq!(again.status.code(), Some(2), "{}", text(&again).1);
    let resumed = run(&[
        "sweep",
        "sweeps/platform_four_rrr.toml",
        "--out",
        out.to_str().unwrap_or_default(),
        "--resume",
    ]);
    assert_eq!(resumed.status.code(), Some(0), "{}", text(&resumed).1);
    let o = run(&["sweep", "sweeps/platform_four_rrr.toml", "--shard", "1/2"]);
    let (_, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--shard"), "{err}");
    let small = dir.join("small");
    let o = run(&[
        "sweep",
        "sweeps/platform_four_rrr.toml",
        "--samples",
        "3",
        "--duration",
        "0.3",
        "--out",
        small.to_str().unwrap_or_default(),
        "--json",
    ]);
    let (stdout, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(stdout.contains("\"done\": 3"), "{stdout}");
}

#[test]
fn compare_check_and_describe_take_platform_scenes() {
    let o = run(&["compare", "four_rrr", "--duration", "1", "--json"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let json: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(json["verdict"], "agree", "{out}");
    let o = run(&["compare", "four_rrr", "--duration", "1", "--max-dx", "1e-6"]);
    assert_eq!(o.status.code(), Some(15), "{}", text(&o).1);
    let o = run(&["check", "three_rrr", "--duration", "0"]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("satisfies (21)"), "{out}");
    let o = run(&["describe", "three_rrr"]);
    let (out, _) = text(&o);
    let json: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(json["q0"].as_array().map(Vec::len), Some(6), "{out}");
}
