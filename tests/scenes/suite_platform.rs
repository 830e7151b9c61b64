//! Platform robots in the task suite: the shipped suite has rows for both platform robots on
//! every task (the turning paths on them only) under every law, with the orientation's errors;
//! a suite of one's own mixes point and platform robots, a law for one kind runs on that kind
//! only; a heading on a point robot, a task naming an unknown robot, a point-only path or
//! estimate on a platform robot are refused naming the field.
#![cfg(feature = "sweep")]

use crate::common;

use common::assert_band;
use parallel_npd::robot::RobotKind;
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{Kind, Source};
use parallel_npd::suite::{Row, Suite};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn text(name: &str, body: &str) -> Source {
    Source::Text {
        name: name.into(),
        text: body.into(),
    }
}

const MIXED: &str = r#"
description = "a point robot and a platform robot"
robots = ["scenes/tuned.toml", "scenes/platform/three_rrr_step.toml"]
duration = 2.0
window = 1.0

[[laws]]
name = "own"

[[laws]]
name = "computed_torque"
platform = { law = "computed_torque", omega = 28.0, zeta = 1.0 }

[[tasks]]
name = "set_point"

[[tasks]]
name = "circle_turning"
path = { kind = "circle", radius = 0.01, period = 2.0 }
heading = { amplitude = 0.1 }
robots = ["three_rrr_step"]
"#;

fn row<'a>(rows: &'a [Row], robot: &str, task: &str, law: &str) -> Option<&'a Row> {
    rows.iter()
        .find(|r| r.robot == robot && r.task == task && r.law == law)
}

#[test]
fn a_suite_mixes_point_and_platform_robots() -> TestResult {
    let suite = Suite::open(&text("mixed.toml", MIXED))?;
    let names: Vec<(&str, &str, &str)> = suite
        .cases
        .iter()
        .map(|c| (c.robot.as_str(), c.task.as_str(), c.law.as_str()))
        .collect();
    assert_eq!(
        names,
        [
            ("tuned", "set_point", "own"),
            ("three_rrr_step", "set_point", "own"),
            ("three_rrr_step", "set_point", "computed_torque"),
            ("three_rrr_step", "circle_turning", "own"),
            ("three_rrr_step", "circle_turning", "computed_torque"),
        ]
    );
    assert_eq!(suite.cases[1].scene.kind(), RobotKind::Platform);
    let done = suite.run(&[ModelKind::Engine], 2, &())?;
    assert!(!done.interrupted);
    assert_eq!(done.rows.len(), 5);
    let point = row(&done.rows, "tuned", "set_point", "own").ok_or("no point row")?;
    assert!(point.rms_angle_error_rad.is_none() && point.rms_error_m.is_some());
    let ct = row(
        &done.rows,
        "three_rrr_step",
        "circle_turning",
        "computed_torque",
    )
    .ok_or("no platform row")?;
    let npd = row(&done.rows, "three_rrr_step", "circle_turning", "own").ok_or("no row")?;
    // Computed torque with the exact model tracks the turning circle to micrometres and tens
    // of microradians (measured 2.4 um, 49 urad RMS); the neural PD trails it by about
    // |X_d'| / mu (6.3 mm and 44 mrad RMS predicted at mu = 5; measured 5.3 mm, 38 mrad).
    let value = |v: Option<f64>| v.unwrap_or(f64::NAN);
    assert_band("computed torque, m", value(ct.rms_error_m), 2.4e-6, 3.0);
    assert_band(
        "computed torque, rad",
        value(ct.rms_angle_error_rad),
        4.9e-5,
        3.0,
    );
    assert_band("neural PD, m", value(npd.rms_error_m), 5.3e-3, 2.0);
    assert_band(
        "neural PD, rad",
        value(npd.rms_angle_error_rad),
        3.8e-2,
        2.0,
    );
    Ok(())
}

#[test]
fn the_shipped_suite_has_rows_for_both_platform_robots_on_every_task() -> TestResult {
    let suite = Suite::open(&Source::resolve("suite", Kind::Suite)?)?;
    let tasks: Vec<&str> = suite.file.tasks.iter().map(|t| t.name.as_str()).collect();
    let laws: Vec<&str> = suite.file.laws.iter().map(|l| l.name.as_str()).collect();
    for robot in ["three_rrr_step", "four_rrr_step"] {
        for task in &tasks {
            for law in &laws {
                let case = suite
                    .cases
                    .iter()
                    .find(|c| c.robot == robot && c.task == *task && c.law == *law);
                assert!(
                    case.is_some_and(|c| c.scene.kind() == RobotKind::Platform),
                    "{robot} / {task} / {law}"
                );
            }
        }
    }
    let turning = suite.cases.iter().filter(|c| c.task.ends_with("_turning"));
    assert!(turning.clone().count() == 2 * 2 * laws.len());
    assert!(turning.into_iter().all(|c| c.robot.ends_with("rrr_step")));
    Ok(())
}

fn refusal(body: &str) -> String {
    match Suite::open(&text("bad.toml", body)) {
        Ok(_) => "accepted".into(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_tasks_for_either_kind_are_refused_naming_the_field() {
    for (from, to, says) in [
        (
            "robots = [\"three_rrr_step\"]\n",
            "",
            "tasks.circle_turning.heading",
        ),
        (
            "robots = [\"three_rrr_step\"]",
            "robots = [\"three_rrr\"]",
            "tasks.circle_turning.robots",
        ),
        (
            "path = { kind = \"circle\", radius = 0.01, period = 2.0 }",
            "path = { kind = \"min_jerk\", from = [0.0, 0.0], to = [0.0, 0.2], duration = 1.0 }",
            "target.path.from",
        ),
        (
            "name = \"set_point\"",
            "name = \"set_point\"\nestimate = { lengths = [[0.1, 0.1], [0.1, 0.1]] }",
            "estimate.lengths",
        ),
        (
            "platform = { law = \"computed_torque\", omega = 28.0, zeta = 1.0 }",
            "platform = { law = \"computed_torque\", zeta = 1.0 }",
            "controller.omega",
        ),
    ] {
        assert!(MIXED.contains(from), "{from}");
        let e = refusal(&MIXED.replacen(from, to, 1));
        assert!(e.contains(says), "{from} -> {to}: {e}");
    }
}
