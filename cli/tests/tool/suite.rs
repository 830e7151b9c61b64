//! The task suite from the command line: one row per robot, task, law and model with the keys
//! the README lists, and a bad suite is a clear error (exit 2).

use crate::common;

use std::process::Command;

fn bin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_parallel-npd"))
        .current_dir(common::repo())
        .args(args)
        .output()
        .unwrap()
}

fn small_suite(extra: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("parallel_npd_suite_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scenes = common::repo().join("scenes").display().to_string();
    let text = format!(
        r#"description = "t"
robots = ["{scenes}/tuned.toml", "{scenes}/five_bar.toml"]
duration = 1.0
window = 0.5
[[laws]]
name = "neural_pd"
[[laws]]
name = "pd_exact_gravity"
controller = {{ law = "pd_gravity", kp = 400.0, kd = 0.5 }}
[[tasks]]
name = "set_point"
[[tasks]]
name = "circle"
path = {{ kind = "circle", radius = 0.01, period = 2.0 }}
{extra}"#
    );
    let path = dir.join(format!("suite{}.toml", extra.len()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_suite_gives_one_row_per_run_with_the_documented_keys() {
    let path = small_suite("");
    let o = bin(&["suite", path.to_str().unwrap(), "--json", "--model", "both"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["interrupted"], false);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * 2 * 2 * 2);
    let keys = [
        "robot",
        "task",
        "law",
        "model",
        "rms_error_m",
        "max_error_m",
        "settle_time_1mm_s",
        "peak_torque_nm",
        "internal_force_nm",
        "fault",
    ];
    for r in rows {
        for k in keys {
            assert!(r.get(k).is_some(), "{k} missing in {r}");
        }
    }
    // The five-bar has no redundancy: no internal force (to round-off); the three-branch
    // robot under the neural PD has some.
    let internal = |robot: &str, law: &str| {
        rows.iter()
            .filter(|r| r["robot"] == robot && r["law"] == law)
            .map(|r| r["internal_force_nm"].as_f64().unwrap())
            .fold(0.0, f64::max)
    };
    assert!(internal("five_bar", "neural_pd") < 1e-12);
    assert!(internal("tuned", "neural_pd") > 1e-3);
    let text = bin(&["suite", path.to_str().unwrap(), "--model", "analytic"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("tuned, analytic model"));
}

#[test]
fn a_bad_suite_is_a_clear_error() {
    let path = small_suite(
        "[[tasks]]\nname = \"far\"\npath = { kind = \"circle\", radius = 0.2, period = 2.0 }\n",
    );
    let o = bin(&["suite", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("tuned / far / neural_pd") && err.contains("unreachable"),
        "{err}"
    );
}

#[test]
fn the_plain_table_shows_each_robots_tasks_against_the_laws_the_best_marked() {
    let scenes = common::repo().join("scenes").display().to_string();
    let dir = common::scratch("suite", "plain");
    let text = format!(
        r#"description = "t"
robots = ["{scenes}/tuned.toml", "{scenes}/platform/three_rrr_step.toml"]
duration = 1.0
window = 0.5
[[laws]]
name = "neural_pd"
[[laws]]
name = "computed_torque"
controller = {{ law = "computed_torque", omega = 28.0, zeta = 1.0 }}
platform = {{ law = "computed_torque", omega = 28.0, zeta = 1.0 }}
[[tasks]]
name = "set_point"
[[tasks]]
name = "circle"
path = {{ kind = "circle", radius = 0.01, period = 2.0 }}
"#
    );
    std::fs::write(dir.join("s.toml"), text).unwrap();
    let o = bin(&[
        "suite",
        dir.join("s.toml").to_str().unwrap(),
        "--model",
        "analytic",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    for robot in ["tuned", "three_rrr_step"] {
        let block: Vec<&str> = out
            .lines()
            .skip_while(|l| *l != format!("{robot}, analytic model"))
            .take(4)
            .collect();
        assert_eq!(block.len(), 4, "{robot}:\n{out}");
        assert!(
            block[1].contains("neural_pd") && block[1].contains("computed_torque"),
            "{out}"
        );
        // A set point in seconds, a path as an RMS length; one law marked best on each.
        assert!(
            block[2].starts_with("set_point") && block[2].contains(" s"),
            "{out}"
        );
        assert!(
            block[3].starts_with("circle") && block[3].contains("m"),
            "{out}"
        );
        assert!(!block[3].contains(" s "), "a path's settle time: {out}");
        for line in &block[2..] {
            assert_eq!(line.matches('*').count(), 1, "{line}");
        }
    }
    assert!(
        out.contains("three_rrr_step") && out.contains("mrad"),
        "{out}"
    );
    assert!(out.contains("largest peak torque Nm"), "{out}");
}
