//! `examples/custom_law`: a user's `main` that registers `pid_gravity` and hands it to
//! `main_with` runs the task suite and a sweep with it, and its parameters are checked with
//! their field paths, as the built-in laws' are.

use crate::common;

use common::{repo, scratch};
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

/// The example's binary, brought up to date with the same profile as this test (a no-op after
/// `cargo test`, which builds the examples; needed when this test is run alone).
fn example() -> Command {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    let path = BUILT.get_or_init(|| {
        let bin = PathBuf::from(env!("CARGO_BIN_EXE_parallel-npd"));
        let release = bin.parent().is_some_and(|d| d.ends_with("release"));
        let mut cargo = Command::new(env!("CARGO"));
        cargo.args([
            "build",
            "-q",
            "-p",
            "parallel_npd_cli",
            "--example",
            "custom_law",
        ]);
        if release {
            cargo.arg("--release");
        }
        // The same library as this test's: no second build of it.
        if parallel_npd::build_info().engine_precision == "f64" {
            cargo.args(["--features", "parallel_npd/f64"]);
        }
        // What cargo set for this test (the package's manifest directory, ...) is not the
        // caller's environment: build scripts that watch it would rebuild.
        let set_for_this_test = |k: &str| {
            [
                "CARGO_MANIFEST_",
                "CARGO_PKG_",
                "CARGO_BIN_",
                "CARGO_CRATE_",
            ]
            .iter()
            .any(|p| k.starts_with(p))
                || ["CARGO_PRIMARY_PACKAGE", "CARGO_TARGET_TMPDIR"].contains(&k)
        };
        for (k, _) in std::env::vars_os() {
            if k.to_str().is_some_and(set_for_this_test) {
                cargo.env_remove(k);
            }
        }
        let built = cargo.current_dir(repo()).status().unwrap();
        assert!(built.success(), "building the example");
        bin.with_file_name("examples").join("custom_law")
    });
    let mut c = Command::new(path);
    c.current_dir(repo());
    c
}

fn json_rows(stdout: &[u8]) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_slice(stdout).unwrap();
    v["rows"].as_array().unwrap().clone()
}

fn rms(rows: &[serde_json::Value], robot: &str, task: &str, law: &str) -> f64 {
    let row = rows
        .iter()
        .find(|r| r["robot"] == robot && r["task"] == task && r["law"] == law)
        .unwrap_or_else(|| panic!("no row {robot} / {task} / {law}"));
    row["rms_error_m"].as_f64().unwrap()
}

#[test]
fn the_user_law_runs_the_task_suite_beside_the_built_in_ones() {
    let out = example()
        .args(["suite", "examples/custom_law/suite.toml", "--json"])
        .args(["--model", "analytic"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rows = json_rows(&out.stdout);
    assert_eq!(rows.len(), 4 * 3 * 3, "robots x tasks x laws");
    // An unknown 0.2 kg payload: the integral removes most of what PD + gravity (eq. 14)
    // leaves (measured 1.05 mm against 4.2 mm RMS after 3 s).
    let pid = rms(&rows, "tuned", "payload", "pid_gravity");
    let pd = rms(&rows, "tuned", "payload", "pd_estimated_gravity");
    assert!(
        pid > 1.05e-3 / 2.0 && pid < 1.05e-3 * 2.0,
        "pid_gravity {pid} m"
    );
    assert!(pd > 2.5 * pid, "pd {pd} m against pid {pid} m");
    // The same law, written once, on the 3-RRR platform: on the circle the integral takes
    // most of PD + gravity's lag away (measured 1.00 mm against 5.06 mm RMS).
    let pid = rms(&rows, "three_rrr_step", "circle", "pid_gravity");
    let pd = rms(&rows, "three_rrr_step", "circle", "pd_estimated_gravity");
    assert!(
        pid > 1.0e-3 / 2.0 && pid < 1.0e-3 * 2.0,
        "3-RRR pid_gravity {pid} m"
    );
    assert!(pd > 2.5 * pid, "3-RRR pd {pd} m against pid {pid} m");
}

#[test]
fn the_user_law_runs_a_sweep_and_its_rows_carry_its_name() {
    let dir = scratch("custom_law", "sweep");
    let out = example()
        .args([
            "sweep",
            "examples/custom_law/payload.toml",
            "--samples",
            "6",
        ])
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let pid_rows = csv.lines().filter(|l| l.contains(",pid_gravity,")).count();
    assert_eq!(pid_rows, 6, "{csv}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(summary.to_string().contains("pid_gravity"), "{summary}");
}

/// A scene with the paper's setup and `[controller]` replaced by `controller`.
fn scene_with(name: &str, controller: &str) -> PathBuf {
    let dir = scratch("custom_law", name);
    let text = std::fs::read_to_string(repo().join("scenes/baseline_pd_gravity_tuned.toml"))
        .unwrap()
        .replace("law = \"pd_gravity\"\nkp = 400.0                 # as in the tuned neural PD scene\nkd = 0.5\n", controller);
    assert!(text.contains(controller), "the base scene changed");
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn check(scene: &PathBuf, tool: Command) -> (i32, String) {
    let mut tool = tool;
    let out = tool
        .arg("check")
        .arg(scene)
        .args(["--duration", "0.05"])
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_user_law_s_parameters_are_checked_with_their_field_paths() {
    let cases = [
        (
            "type",
            "law = \"pid_gravity\"\nparams = { kp = \"x\", ki = 1.0, kd = 1.0 }\n",
            "`controller.params.kp`: expected a number, found the string \"x\"",
        ),
        (
            "missing",
            "law = \"pid_gravity\"\nparams = { kp = 400.0, kd = 1.0 }\n",
            "`controller.params`: missing field `ki`",
        ),
        (
            "stray",
            "law = \"pid_gravity\"\nparams = { kp = 400.0, ki = 1.0, kd = 1.0, kv = 2.0 }\n",
            "unknown field `kv`",
        ),
        (
            "range",
            "law = \"pid_gravity\"\nparams = { kp = 400.0, ki = -1.0, kd = 1.0 }\n",
            "`controller.params.ki`: must be finite and >= 0, got -1",
        ),
        (
            "builtin_field",
            "law = \"pid_gravity\"\nkp = 400.0\nparams = { kp = 400.0, ki = 1.0, kd = 1.0 }\n",
            "`controller.kp`: the `pid_gravity` law does not use it",
        ),
    ];
    for (name, controller, expected) in cases {
        let scene = scene_with(name, controller);
        let (code, err) = check(&scene, example());
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
    }
    // Well formed, it runs.
    let scene = scene_with(
        "good",
        "law = \"pid_gravity\"\nparams = { kp = 400.0, ki = 1000.0, kd = 30.0 }\n",
    );
    let (code, err) = check(&scene, example());
    assert_eq!(code, 0, "{err}");
    let compare = example()
        .arg("compare")
        .arg(&scene)
        .args(["--duration", "0.2", "--json"])
        .output()
        .unwrap();
    assert!(
        compare.status.success(),
        "{}",
        String::from_utf8_lossy(&compare.stderr)
    );
    // The shipped tool has no such law, and says which laws there are.
    let (code, err) = check(&scene, common::command_in(None));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("`controller.law`: `pid_gravity` is not a law")
            && err.contains("slotine_li")
            && err.contains("none registered"),
        "{err}"
    );
}

#[test]
fn list_names_the_registered_law() {
    let out = example().arg("list").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(
        text.contains("pid_gravity") && text.contains("computed_torque"),
        "{text}"
    );
}

#[test]
fn the_recording_names_the_user_law_and_its_parameters() {
    use rerun::external::arrow::array::{Array, ListArray, StringArray};
    use rerun::external::re_log_encoding::DecoderApp;
    use rerun::log::LogMsg;

    let scene = scene_with(
        "recorded",
        "law = \"pid_gravity\"\nparams = { kp = 400.0, ki = 1000.0, kd = 30.0, windup = 0.0125 }\n",
    );
    let rrd = scene.with_file_name("run.rrd");
    let out = example()
        .arg("run")
        .arg(&scene)
        .args(["--duration", "0.05", "--no-outputs", "--rrd"])
        .arg(&rrd)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reader = std::io::BufReader::new(std::fs::File::open(&rrd).unwrap());
    let mut settings = String::new();
    for msg in DecoderApp::decode_lazy(reader) {
        let LogMsg::ArrowMsg(_, arrow) = msg.unwrap() else {
            continue;
        };
        // The property's text documents, read from their Arrow column.
        let schema = arrow.batch.schema();
        for (field, column) in schema.fields().iter().zip(arrow.batch.columns()) {
            let Some(list) = column.as_any().downcast_ref::<ListArray>() else {
                continue;
            };
            if let Some(text) = list.values().as_any().downcast_ref::<StringArray>()
                && field.name().contains("TextDocument:text")
            {
                text.iter().flatten().for_each(|t| settings.push_str(t));
            }
        }
    }
    assert!(
        settings.contains("\"law\": \"pid_gravity\"") && settings.contains("\"windup\": 0.0125"),
        "{settings}"
    );
}
