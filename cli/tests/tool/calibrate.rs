//! `collect` -> `identify kinematics` -> `run --estimate` on a point and a platform robot, and
//! the refusals of bad measurement files.

use super::common::{scratch, tool};

/// The fitted value of `name` in a JSON report.
fn fitted(report: &serde_json::Value, name: &str) -> f64 {
    report["estimates"]
        .as_array()
        .and_then(|a| a.iter().find(|e| e["name"] == name))
        .and_then(|e| e["value"].as_f64())
        .unwrap_or_else(|| panic!("no {name} in {report}"))
}

/// Every `(parameter, truth)` within three of its standard errors of the fit in a JSON report.
fn within_three_sigma(report: &serde_json::Value, truth: &[(&str, f64)]) {
    for (name, value) in truth {
        let e = report["estimates"]
            .as_array()
            .and_then(|a| a.iter().find(|e| e["name"] == *name))
            .unwrap_or_else(|| panic!("no {name}"));
        let (v, s) = (
            e["value"].as_f64().unwrap(),
            e["std_error"].as_f64().unwrap(),
        );
        assert!(
            (v - value).abs() < 3.0 * s,
            "{name}: {v} +- {s}, truth {value}"
        );
    }
}

/// The scene with its encoders' zero offsets set, measured, calibrated, and run with the
/// calibrated estimate: every check `(parameter, truth)` comes back from exact sensors.
fn round_trip(scene: &str, offsets: &str, checks: &[(&str, f64)]) {
    let d = scratch("calibrate", scene.replace('/', "_").as_str());
    let text = std::fs::read_to_string(super::common::repo().join(scene)).unwrap();
    let text = text.replacen(
        "[robot]\n",
        &format!("[robot]\nencoder_offsets = [{offsets}]\n"),
        1,
    );
    std::fs::write(d.join("scene.toml"), text).unwrap();
    let scene_arg = "scene.toml";
    let (code, _, err) = tool(
        &d,
        &["collect", scene_arg, "--poses", "40", "--out", "rig.csv"],
    );
    assert_eq!(code, 0, "{err}");
    let (code, report, err) = tool(
        &d,
        &[
            "identify",
            "kinematics",
            "rig.csv",
            "--scene",
            scene_arg,
            "--write",
            "cal.toml",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(report.contains("held-out poses"), "{report}");
    let (_, json, _) = tool(
        &d,
        &[
            "identify",
            "kinematics",
            "rig.csv",
            "--scene",
            scene_arg,
            "--json",
        ],
    );
    let json: serde_json::Value = serde_json::from_str(&json).unwrap();
    // Exact sensors: the scene's true robot and the rig's offsets come back.
    for (name, truth) in checks {
        let v = fitted(&json, name);
        assert!(
            (v - truth).abs() < 1e-9,
            "{name}: {v} against {truth}\n{report}"
        );
    }
    let (code, out, err) = tool(
        &d,
        &[
            "run",
            scene_arg,
            "--estimate",
            "cal.toml",
            "--model",
            "analytic",
            "--duration",
            "0.5",
            "--no-outputs",
            "--json",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("final_error_m"), "{out}");
}

#[test]
fn collect_identify_run_on_a_point_robot() {
    // tuned_uncertain believes every link 10 % long; its true links are Table I's 0.1 m.
    round_trip(
        "scenes/tuned_uncertain.toml",
        "0.01,-0.02,0.005",
        &[
            ("branches[0].a", 0.1),
            ("branches[2].b", 0.1),
            ("branches[1].encoder_offset", -0.02),
        ],
    );
}

#[test]
fn collect_identify_run_on_a_platform_robot() {
    round_trip(
        "scenes/platform/four_rrr.toml",
        "0.01,-0.02,0.005,0",
        &[("branches[0].encoder_offset", 0.01), ("branches[3].b", 0.1)],
    );
}

#[test]
fn bad_measurement_files_are_refused_by_row_and_column() {
    let d = scratch("calibrate", "bad");
    let header = "pose,theta_1,theta_2,theta_3,x,y\n";
    let cases = [
        (
            "nan.csv",
            format!("{header}0,1,nan,1,0.1,0.2\n"),
            "row 1, theta_2",
        ),
        (
            "short.csv",
            format!("{header}0,1,2,3,0.1\n"),
            "row 1, row: 5 cells",
        ),
        (
            "other.csv",
            "pose,theta_1,x,y\n0,1,0.1,0.2\n".to_string(),
            "header",
        ),
    ];
    for (file, text, expected) in cases {
        std::fs::write(d.join(file), text).unwrap();
        let (code, _, err) = tool(&d, &["identify", "kinematics", file, "--scene", "tuned"]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(file) && err.contains(expected), "{err}");
    }
    let (code, _, err) = tool(
        &d,
        &["identify", "kinematics", "missing.csv", "--scene", "tuned"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("missing.csv"), "{err}");
    let (code, _, err) = tool(&d, &["collect", "tuned", "--poses", "5", "--region", "0.1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`region`"), "{err}");
    let (code, _, err) = tool(
        &d,
        &["collect", "tuned", "--poses", "5", "--camera-noise", "-1"],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("camera_noise"), "{err}");
}

/// `sweep --estimate FILE` runs the sweep on the calibrated estimate: other results than the
/// base scene's, a resume without the file refused (its fingerprint), shards that merge into
/// the same samples.
#[test]
fn a_sweep_runs_on_a_calibrated_estimate_resumes_and_merges_with_it() {
    let d = scratch("calibrate", "sweep");
    let run = |args: &[&str]| tool(&d, args);
    assert_eq!(
        run(&[
            "collect",
            "tuned_uncertain",
            "--poses",
            "30",
            "--out",
            "rig.csv"
        ])
        .0,
        0
    );
    let (code, _, err) = run(&[
        "identify",
        "kinematics",
        "rig.csv",
        "--scene",
        "tuned_uncertain",
        "--write",
        "cal.toml",
    ]);
    assert_eq!(code, 0, "{err}");
    let sweep = |out: &str, extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "gains",
            "--samples",
            "1",
            "--duration",
            "1",
            "--out",
            out,
        ];
        a.extend_from_slice(extra);
        run(&a)
    };
    let (code, _, err) = sweep("cal", &["--estimate", "cal.toml"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(sweep("base", &[]).0, 0);
    let rows = |dir: &str| {
        let mut r: Vec<String> = std::fs::read_to_string(d.join(dir).join("samples.csv"))
            .unwrap()
            .lines()
            .map(|l| l.split(',').take(8).collect::<Vec<_>>().join(","))
            .collect();
        r.sort();
        r
    };
    assert_ne!(rows("cal"), rows("base"), "the estimate changed nothing");
    let (code, _, err) = sweep("cal", &["--resume"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("fingerprint"), "{err}");
    for k in ["1/2", "2/2"] {
        let out = format!("s{}", &k[..1]);
        assert_eq!(sweep(&out, &["--estimate", "cal.toml", "--shard", k]).0, 0);
    }
    let (code, _, err) = run(&["merge", "--out", "merged", "s1", "s2"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(rows("merged"), rows("cal"));
}

/// `collect --settle` measures on the engine, where the scene's law brings the multibody to
/// rest at each pose: the calibration from it is as good as from the exact kinematics (the
/// weighted residual scale about 1: the engine adds nothing the noise does not cover; measured
/// 1.040 against 1.028), every encoder offset and link length within three standard errors of
/// the truth.
#[test]
fn collect_on_the_engine_calibrates_as_well_as_exact_kinematics() {
    let d = scratch("calibrate", "engine");
    let (code, _, err) = tool(
        &d,
        &[
            "collect",
            "uncalibrated",
            "--poses",
            "30",
            "--settle",
            "1.5",
            "--out",
            "rig.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("on the engine"), "{err}");
    let (code, out, err) = tool(
        &d,
        &[
            "identify",
            "kinematics",
            "rig.csv",
            "--scene",
            "uncalibrated",
            "--json",
        ],
    );
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let scale = report["residual_scale"].as_f64().unwrap();
    assert!((0.5..2.0).contains(&scale), "{scale}");
    let truth = [
        ("branches[0].encoder_offset", 0.02),
        ("branches[1].encoder_offset", -0.015),
        ("branches[2].encoder_offset", 0.01),
        ("branches[0].b", 0.1),
        ("branches[1].a", 0.1),
    ];
    within_three_sigma(&report, &truth);
    let (code, _, err) = tool(
        &d,
        &[
            "collect",
            "uncalibrated",
            "--poses",
            "3",
            "--settle",
            "1e-9",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("settle"), "{err}");
}

/// The elbows read too, on the engine at rest: the elbows' zero offsets come back with the
/// rest, within their intervals, and the weighted residuals are at the noise given.
#[test]
fn the_elbows_read_on_the_engine_calibrate_with_their_offsets() {
    let d = scratch("calibrate", "elbows");
    let (code, _, err) = tool(
        &d,
        &[
            "collect",
            "uncalibrated",
            "--poses",
            "20",
            "--settle",
            "1.5",
            "--elbows",
            "--elbow-noise",
            "5e-4",
            "--elbow-offsets",
            "0.03,0,-0.02",
            "--out",
            "rig.csv",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("elbows 0.0005 rad"), "{err}");
    let csv = std::fs::read_to_string(d.join("rig.csv")).unwrap();
    assert!(csv.starts_with("pose,theta_1,theta_2,theta_3,phi_1,phi_2,phi_3,x,y\n"));
    let args = [
        "identify",
        "kinematics",
        "rig.csv",
        "--scene",
        "uncalibrated",
        "--elbow-noise",
        "5e-4",
    ];
    let (code, out, err) = tool(&d, &[&args[..], &["--json"]].concat());
    assert_eq!(code, 0, "{err}");
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let scale = report["residual_scale"].as_f64().unwrap();
    eprintln!("weighted scale {scale}");
    assert!((0.5..2.0).contains(&scale), "{scale}");
    let truth = [
        ("branches[0].elbow_offset", 0.03),
        ("branches[1].elbow_offset", 0.0),
        ("branches[2].elbow_offset", -0.02),
        ("branches[1].encoder_offset", -0.015),
        ("branches[2].a", 0.1),
    ];
    within_three_sigma(&report, &truth);
    // Written: the estimate the laws read, without the elbows' offsets.
    let (code, out, err) = tool(&d, &[&args[..], &["--write", "cal.toml"]].concat());
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("reported, not written"), "{out}");
    let written = std::fs::read_to_string(d.join("cal.toml")).unwrap();
    assert!(!written.contains("elbow"), "{written}");
    // Elbow settings without reading the elbows are a usage error.
    let (code, _, err) = tool(
        &d,
        &[
            "collect",
            "uncalibrated",
            "--poses",
            "3",
            "--elbow-noise",
            "1e-3",
        ],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--elbows"), "{err}");
}
