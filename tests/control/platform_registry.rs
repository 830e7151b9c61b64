//! Laws of one's own on platform robots, by name: a law registered with
//! `Registry::with_platform_law` runs from a platform scene and a suite law's `platform` table
//! exactly as the built-in law it wraps; its parameters are read by its own type and a bad one
//! is named under `controller.params`; a name registered for one kind of robot only is refused
//! on the other, and `zero_torque` lets the platform fall.

use parallel_npd::prelude::*;
use parallel_npd::control::{Controller, PlatformJointPd, ZeroTorque};
use parallel_npd::scene::platform::parse_platform;
use parallel_npd::scene::{Kind, Registry, Source};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The joint PD's gains, as the user's law reads them.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SpringParams {
    kq: f64,
    kd: f64,
}

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NoParams {}

fn install() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let r = Registry::new()
            .with_platform_law("my_platform_spring", |p: &SpringParams, at| {
                let k = at.actuators();
                let law =
                    PlatformJointPd::new(vec![p.kq; k], vec![p.kd; k], at.estimated().clone())?;
                Ok(Box::new(law) as Box<dyn parallel_npd::control::PlatformLaw>)
            })
            .and_then(|r| {
                r.with_law("my_point_idle", |_: &NoParams, at| {
                    Ok(Controller::fixed(ZeroTorque::new(at.actuators())))
                })
            })
            .and_then(Registry::install);
        if let Err(e) = r {
            panic!("install: {e}");
        }
    });
}

fn scene(controller: &str) -> String {
    format!(
        r#"
description = "a law of one's own on the 3-RRR"
[robot]
preset = "three_rrr"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.005, 0.0, 0.02]
[controller]
{controller}
[simulation]
model = "both"
dt = 0.001
duration = 1.0
"#
    )
}

#[test]
fn a_registered_platform_law_runs_as_the_built_in_law_it_wraps() -> TestResult {
    install();
    let mine = parse_platform(
        &scene("law = \"my_platform_spring\"\nparams = { kq = 50.0, kd = 0.5 }"),
        "mine.toml",
    )?
    .run(None, None, &())?;
    let built_in = parse_platform(
        &scene("law = \"joint_pd\"\nkq = 50.0\nkd = 0.5"),
        "jpd.toml",
    )?
    .run(None, None, &())?;
    for (a, b) in mine.models.iter().zip(&built_in.models) {
        assert_eq!(a.run, b.run, "bit for bit");
    }
    Ok(())
}

#[test]
fn bad_parameters_and_the_wrong_kind_of_robot_are_refused_naming_the_field() {
    install();
    for (controller, says) in [
        (
            "law = \"my_platform_spring\"\nparams = { kq = 50.0 }",
            "controller.params",
        ),
        (
            "law = \"my_platform_spring\"\nparams = { kq = 50.0, kd = 0.5, ki = 1.0 }",
            "unknown field `ki`",
        ),
        (
            "law = \"my_platform_spring\"\nparams = { kq = -50.0, kd = 0.5 }",
            "controller.params.kq",
        ),
        (
            "law = \"my_point_idle\"",
            "`my_point_idle` is registered for point robots only",
        ),
        (
            "law = \"nobody_s_law\"",
            "`nobody_s_law` is no built-in law and no law registered for platform robots",
        ),
        (
            "law = \"joint_pd\"\nkq = 50.0\nkd = 0.5\nparams = { kq = 1.0 }",
            "controller.params`: not used by joint_pd",
        ),
    ] {
        let e = parse_platform(&scene(controller), "bad.toml")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{controller}: {e}");
    }
    let point = parallel_npd::scene::open(&Source::resolve("paper", Kind::Scene).unwrap()).unwrap();
    let mut s = point.scene().clone();
    s.controller = parallel_npd::scene::ControllerSpec::of(parallel_npd::scene::Law::from_name(
        "my_platform_spring",
    ));
    let e = parallel_npd::scene::Prepared::new(s)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("registered for platform robots only"), "{e}");
}

#[test]
fn zero_torque_lets_the_platform_fall() -> TestResult {
    let report =
        parse_platform(&scene("law = \"zero_torque\""), "fall.toml")?.run(None, Some(0.1), &())?;
    for m in &report.models {
        let last = m.run.samples.last().ok_or("no samples")?;
        assert!(last.tau.iter().all(|t| *t == 0.0));
        // Falling under gravity: it has dropped (y decreasing) within 0.1 s.
        assert!(last.x[1] < -1e-3, "{:?}", last.x);
    }
    Ok(())
}
