//! Every subcommand on every kind of robot, as a user meets it, each check written once and run
//! on a point scene and a platform scene: `run` by name from any directory with the table or
//! JSON, the CSV (its columns per kind) and the recording; bad files and unwritable outputs
//! with their exit codes; `list`, `compare`, `check` and `describe`; a sweep of a platform
//! scene, refused when its output holds another sweep, resumed, and split into shards that
//! merge into the whole.

use crate::common;

use std::path::Path;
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

fn json(o: &Output) -> serde_json::Value {
    let (out, err) = text(o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

#[test]
fn a_shipped_scene_of_each_kind_runs_by_name_and_reports_json() {
    // Measured: the tuned point scene settles at 2.07 s, the 4-RRR 1.08 s after its last jump.
    for (name, settles, angle) in [("tuned", 1.8..2.4, false), ("four_rrr", 5.5..6.7, true)] {
        let report = json(&run(&["run", name, "--json", "--no-outputs"]));
        let runs = report["runs"].as_array().expect("runs");
        assert_eq!(runs.len(), 2, "{name}: {report}");
        for r in runs {
            let settled = r["settle_time_1mm_s"].as_f64().expect("settled");
            assert!(settles.contains(&settled), "{name}: {r}");
            // The orientation's error for a platform, none for a point robot.
            assert_eq!(r["final_angle_error_rad"].is_f64(), angle, "{name}: {r}");
        }
    }
}

#[test]
fn the_csv_and_the_recording_are_written_for_each_kind() {
    let dir = common::scratch("kinds", "outputs");
    let header = |position: &str| {
        format!(
            "model,t,{position},tau_1,tau_2,tau_3,loop_gap,cond_s,weights_norm,lyapunov,internal_force"
        )
    };
    for (scene, columns) in [
        ("scenes/paper.toml", header("x,y,vx,vy,ex,ey")),
        (
            "scenes/platform/three_rrr.toml",
            header("x,y,psi,vx,vy,omega,ex,ey,epsi"),
        ),
    ] {
        let stem = Path::new(scene)
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let (csv, rrd) = (
            dir.join(format!("{stem}.csv")),
            dir.join(format!("{stem}.rrd")),
        );
        let o = run(&[
            "run",
            scene,
            "--no-outputs",
            "--duration",
            "1",
            "--csv",
            csv.to_str().unwrap_or_default(),
            "--rrd",
            rrd.to_str().unwrap_or_default(),
        ]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{scene}: {err}");
        assert!(out.contains("open the recording with rerun"), "{out}");
        let rows = std::fs::read_to_string(&csv).unwrap_or_default();
        assert_eq!(rows.lines().next().unwrap_or_default(), columns, "{scene}");
        // Every 10 ms of 1 s on both models, both ends included.
        assert_eq!(rows.lines().count(), 1 + 2 * 101, "{scene}");
        let size = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0);
        assert!(size > 10_000, "{scene}: recording of {size} bytes");
    }
}

#[test]
fn bad_files_and_unwritable_outputs_get_their_exit_codes() {
    let dir = common::scratch("kinds", "bad");
    for (scene, from, to, says) in [
        (
            "scenes/tuned.toml",
            "preset = \"paper\"",
            "preset = \"paper\"\npayload = { mass = -1.0 }",
            "payload.mass",
        ),
        (
            "scenes/platform/three_rrr.toml",
            "mass = 0.3 ",
            "mass = -1.0 ",
            "platform.mass",
        ),
    ] {
        let text_of = std::fs::read_to_string(common::repo().join(scene)).unwrap_or_default();
        assert!(text_of.contains(from), "{scene} has {from}");
        let bad = dir.join("bad.toml");
        let _ = std::fs::write(&bad, text_of.replacen(from, to, 1));
        let o = run(&["run", bad.to_str().unwrap_or_default()]);
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{scene}: {err}");
        assert!(err.contains(says) && err.contains("kg"), "{scene}: {err}");
        let o = run(&[
            "run",
            scene,
            "--no-outputs",
            "--csv",
            "/proc/no/such/run.csv",
        ]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{scene}: {err}");
        assert!(out.is_empty(), "{scene}: refused before the run: {out}");
    }
}

#[test]
fn list_names_the_scenes_of_both_kinds() {
    let (out, _) = text(&run(&["list"]));
    for (name, kind) in [
        ("paper", "point"),
        ("three_rrr", "platform"),
        ("four_rrr", "platform"),
    ] {
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().take(2).eq([name, kind])),
            "{name} ({kind}): {out}"
        );
    }
}

#[test]
fn compare_check_and_describe_take_scenes_of_both_kinds() {
    for (name, q) in [("tuned", 6), ("three_rrr", 6), ("four_rrr", 8)] {
        let verdict = json(&run(&["compare", name, "--duration", "1", "--json"]));
        assert_eq!(verdict["verdict"], "agree", "{name}: {verdict}");
        let o = run(&["compare", name, "--duration", "1", "--max-dx", "1e-9"]);
        assert_eq!(o.status.code(), Some(15), "{name}: {}", text(&o).1);
        let o = run(&["check", name, "--duration", "0"]);
        let (out, err) = text(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {err}");
        assert!(out.contains("satisfies (21)"), "{name}: {out}");
        let described = json(&run(&["describe", name]));
        assert_eq!(
            described["q0"].as_array().map(Vec::len),
            Some(q),
            "{name}: {described}"
        );
    }
}

/// A platform sweep runs, resumes, splits into shards and gives the same rows in SIMD lanes as
/// one sample at a time.
#[test]
fn a_platform_sweep_runs_resumes_and_splits_into_shards() {
    let dir = common::scratch("kinds", "sweep");
    let sweep = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "sweeps/platform_four_rrr.toml",
            "--samples",
            "6",
            "--duration",
            "1",
            "--out",
            out.to_str().unwrap_or_default(),
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let whole = dir.join("whole");
    let o = sweep(&whole, &["--json"]);
    let summary = json(&o);
    let law = &summary["laws"][0];
    assert_eq!(law["runs"], 6, "{summary}");
    assert!(law["settled"].as_u64().is_some_and(|n| n >= 5), "{summary}");
    let rows = std::fs::read_to_string(whole.join("samples.csv")).unwrap_or_default();
    assert_eq!(rows.lines().count(), 7);
    // Run again on the same directory: refused without --resume, nothing left to do with it.
    let again = sweep(&whole, &[]);
    assert_eq!(again.status.code(), Some(2), "{}", text(&again).1);
    let resumed = sweep(&whole, &["--resume"]);
    assert_eq!(resumed.status.code(), Some(0), "{}", text(&resumed).1);
    // Two shards merged are the whole sweep, row for row (but the wall time).
    let shards: Vec<_> = (1..=2).map(|k| dir.join(format!("shard{k}"))).collect();
    for (k, out) in shards.iter().enumerate() {
        let shard = format!("{}/2", k + 1);
        let o = sweep(out, &["--shard", &shard]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    }
    let merged = dir.join("merged");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap_or_default()];
    args.extend(shards.iter().map(|p| p.to_str().unwrap_or_default()));
    let o = run(&args);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    assert_eq!(
        common::samples_without_wall_time(&merged),
        common::samples_without_wall_time(&whole)
    );
    // Four samples per core in SIMD lanes (the default) or one at a time: the same rows.
    let scalar = dir.join("scalar");
    let o = sweep(&scalar, &["--no-lanes"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o).1);
    assert_eq!(
        common::samples_without_wall_time(&scalar),
        common::samples_without_wall_time(&whole)
    );
}

/// A platform sweep with what a point sweep has: two laws on every draw, normal, log-uniform
/// and grid draws, the figures, and the worst samples recorded for the viewer.
#[test]
fn a_platform_sweep_takes_every_sweep_feature() {
    let dir = common::scratch("kinds", "features");
    let scene = std::fs::read_to_string(common::repo().join("scenes/platform/four_rrr_step.toml"))
        .unwrap_or_default();
    let _ = std::fs::write(dir.join("scene.toml"), scene);
    let plan = r#"
description = "every sweep feature on a platform"
scene = "scene.toml"
samples = 3
seed = 2
duration = 1.0

[[laws]]
name = "neural_pd"

[[laws]]
name = "computed_torque"
controller = { law = "computed_torque", omega = 28.0, zeta = 1.0 }

[[vary]]
param = "platform.mass"
dist = "normal"
mean = 0.3
sd = 0.1
lo = 0.1
hi = 0.6

[[vary]]
param = "platform.inertia"
dist = "log_uniform"
lo = 1e-4
hi = 1e-3

[[vary]]
param = "controller.mu"
dist = "grid"
values = [4.0, 6.0]
"#;
    let _ = std::fs::write(dir.join("sweep.toml"), plan);
    let out = dir.join("out");
    let o = common::command_in(Some(&dir))
        .args([
            "sweep",
            "sweep.toml",
            "--record-worst",
            "2",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .expect("the binary runs");
    let summary = json(&o);
    let laws: Vec<&str> = summary["laws"]
        .as_array()
        .map(|l| l.iter().filter_map(|x| x["law"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(laws, ["neural_pd", "computed_torque"], "{summary}");
    for law in summary["laws"].as_array().into_iter().flatten() {
        assert_eq!(law["runs"], 6, "two grid cells of three draws: {law}");
    }
    let rows = std::fs::read_to_string(out.join("samples.csv")).unwrap_or_default();
    assert_eq!(rows.lines().count(), 1 + 12);
    for file in ["worst.rrd", "settle_ecdf.png", "success_platform_mass.png"] {
        let size = std::fs::metadata(out.join(file))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(size > 5_000, "{file}: {size} bytes");
    }
}

/// `run --plots` writes Figs. 3 and 4 for either kind (a platform's with its orientation).
#[test]
fn run_writes_the_figures_for_either_kind() {
    let dir = common::scratch("kinds", "plots");
    for scene in ["paper", "three_rrr"] {
        let figs = dir.join(scene);
        let o = run(&[
            "run",
            scene,
            "--duration",
            "0.5",
            "--no-outputs",
            "--plots",
            figs.to_str().unwrap_or_default(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{scene}: {}", text(&o).1);
        for fig in ["fig3_error.png", "fig4_path.png"] {
            let path = figs.join(format!("{scene}_{fig}"));
            let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            assert!(size > 5_000, "{}: {size} bytes", path.display());
        }
    }
}
