//! Platform-robot scenes: the shipped 3-RRR and 4-RRR scenes settle within their tolerances
//! (1 mm and 1 mrad) on both models after every jump of their schedule; their geometry is the
//! presets'; bad input is refused naming the field.

use parallel_npd::robot::{PlatformRobot, RobotKind};
use parallel_npd::runner::ModelKind;
use parallel_npd::scene::{self, ModelChoice, Prepared, Run, RunReport, SceneError};
use parallel_npd::verify::compare_traces;

type TestResult = Result<(), Box<dyn std::error::Error>>;

const SCENES: [(&str, &str); 2] = [
    (
        "three_rrr",
        include_str!("../../scenes/platform/three_rrr.toml"),
    ),
    (
        "four_rrr",
        include_str!("../../scenes/platform/four_rrr.toml"),
    ),
];

type PlatformScene = Prepared<PlatformRobot, 3>;

fn load(name: &str, text: &str) -> Result<PlatformScene, SceneError> {
    parse_platform(text, &format!("scenes/platform/{name}.toml"))
}

fn parse_platform(text: &str, file: &str) -> Result<PlatformScene, SceneError> {
    scene::parse_as::<PlatformRobot, 3>(text, file)
}

/// Whether `text` is a scene of a platform robot.
fn is_platform_scene(text: &str) -> bool {
    scene::parse(text, "t.toml").is_ok_and(|p| p.kind() == RobotKind::Platform)
}

/// The scene's run on `models` (its own choice if `None`), every sample kept.
fn run(p: &PlatformScene, models: Option<ModelChoice>) -> RunReport<3> {
    let run = Run::new(p).keep_all_samples();
    let run = match models {
        Some(m) => run.models(m),
        None => run,
    };
    run.execute(&()).unwrap()
}

#[test]
fn the_shipped_scenes_describe_the_presets() -> TestResult {
    for ((name, text), preset) in SCENES
        .iter()
        .zip([PlatformRobot::three_rrr(), PlatformRobot::four_rrr()])
    {
        assert!(is_platform_scene(text), "{name}");
        let p = load(name, text)?;
        let (a, b) = (p.robot().description(), preset.description());
        assert_eq!(a.platform, b.platform, "{name}");
        for (x, y) in a.branches.iter().zip(&b.branches) {
            let d = (0..2)
                .map(|j| {
                    (x.links.base[j] - y.links.base[j]).abs() + (x.attach[j] - y.attach[j]).abs()
                })
                .sum::<f64>();
            assert!(d < 1e-9, "{name}: written geometry {d} m off the preset");
            assert_eq!(
                (x.links.a, x.links.m1, x.links.i2),
                (y.links.a, y.links.m1, y.links.i2)
            );
        }
    }
    assert!(!is_platform_scene(include_str!("../../scenes/paper.toml")));
    assert!(!is_platform_scene("not toml ["));
    Ok(())
}

#[test]
fn the_shipped_scenes_settle_within_1_mm_and_1_mrad_on_both_models() -> TestResult {
    for (name, text) in SCENES {
        let p = load(name, text)?;
        let report = run(&p, Some(ModelChoice::Both));
        assert!(report.stop.is_finished(), "{name}");
        for m in &report.runs {
            let s = &m.summary;
            eprintln!("{name} {}: {s:?}", s.model.as_str());
            // The last jump is at 5 s; measured: settled 1.07-1.08 s after it, to ~1e-6 m and
            // ~1e-5 rad (engine) and ~1e-7 m, ~1e-6 rad (model) at 7.5 s.
            let settled = s.tube_entry_s.ok_or("never settled")?;
            assert!(
                (5.5..6.7).contains(&settled),
                "{name}: settled at {settled} s"
            );
            assert!(s.final_error_m < 1e-5, "{name}: {s:?}");
            assert!(
                s.final_angle_error_rad.ok_or("an angle")? < 5e-5,
                "{name}: {s:?}"
            );
            if s.model == ModelKind::Engine {
                let gap = s.max_loop_gap_m.ok_or("a gap")?;
                assert!(gap > 0.0 && gap < 1.5e-5, "{s:?}");
            }
        }
        let a = compare_traces(&report.runs[0].trace, &report.runs[1].trace);
        let dpsi = a.max_dpsi_rad.ok_or("an angle")?;
        // Measured 1.8e-4 m and 1.2e-3 to 1.5e-3 rad (the jumps' transients, first order in
        // dt; the weights integrated by RK4 on the model, once per step on the engine).
        assert!((6e-5..5.4e-4).contains(&a.max_dx_m), "{name}: {a:?}");
        assert!((4e-4..4.5e-3).contains(&dpsi), "{name}: {a:?}");
    }
    Ok(())
}

/// The 3-RRR scene with `from` replaced by `to`, and the error it gets.
fn error_of(from: &str, to: &str) -> String {
    let text = SCENES[0].1;
    assert!(text.contains(from), "the scene has {from}");
    match load("three_rrr", &text.replacen(from, to, 1)) {
        Ok(_) => "accepted".into(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_input_is_refused_naming_the_field() {
    for (from, to, says) in [
        (
            "elbow = \"positive\"",
            "elbow = \"positive\"\nmass = 1.0",
            "robot.branches[0].mass: unknown field",
        ),
        (
            "attach = [0.0, 0.04]\n",
            "",
            "`robot.branches[0].attach`: missing",
        ),
        ("mass = 0.3 ", "mass = -0.3 ", "platform.mass"),
        ("inertia = 1.5e-4", "inertia = 0.0", "platform.inertia"),
        (
            "kp = [2000.0, 2000.0, 4.0]",
            "kp = [2000.0, 2000.0]",
            "controller.kp",
        ),
        ("mu = 5.0\n", "", "controller.mu"),
        ("kv = 200.0", "kv = -1.0", "controller.kv"),
        ("x = [0.0, 0.0, 0.0]", "x = [0.3, 0.0, 0.0]", "initial.x"),
        ("{ t = 2.5,", "{ t = 0.0,", "target"),
        ("dt = 0.001", "dt = 0.0", "simulation.dt"),
        (
            "angle_tube = 1e-3",
            "angle_tube = -1.0",
            "metrics.angle_tube",
        ),
        (
            "[robot]\n",
            "[robot]\npreset = \"five_bar\"\n",
            "robot.preset",
        ),
    ] {
        let e = error_of(from, to);
        assert!(e.contains(says), "{from} -> {to}: {e}");
    }
    let pd = SCENES[0]
        .1
        .replace("law = \"neural_pd\"", "law = \"pd_gravity\"");
    let e = load("three_rrr", &pd)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(
        e.contains("controller.kd") || e.contains("controller.kv"),
        "{e}"
    );
}

#[test]
fn pd_with_exact_gravity_runs_from_a_preset_scene() -> TestResult {
    let text = r#"
description = "PD with exact gravity on the 4-RRR preset"
[robot]
preset = "four_rrr"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.005, -0.003, 0.05]
[controller]
law = "pd_gravity"
kp = [400.0, 400.0, 0.8]
kd = 0.2
[simulation]
model = "analytic"
dt = 0.001
duration = 2.0
"#;
    assert!(is_platform_scene(text));
    let p = parse_platform(text, "pd.toml")?;
    let report = run(&p, None);
    let s = &report.runs[0].summary;
    assert_eq!(report.runs.len(), 1);
    assert!(
        s.final_error_m < 1e-6 && s.final_angle_error_rad.ok_or("an angle")? < 1e-5,
        "{s:?}"
    );
    Ok(())
}

#[test]
fn on_a_circle_the_neural_pd_lags_by_the_speed_over_mu() -> TestResult {
    // Eq. (20) drives the weights until X' = mu f(X~): along a path the platform trails its
    // reference by about |X_d'| / mu, here 1 cm x (2 pi / 4 s) / 5 = 3.1 mm and
    // 0.1 rad x (2 pi / 4 s) / 5 = 31 mrad at the end (the heading's rate is largest there).
    let text = include_str!("../../scenes/platform/four_rrr_circle.toml");
    let p = parse_platform(text, "scenes/platform/four_rrr_circle.toml")?;
    let report = run(&p, Some(ModelChoice::Both));
    let w = std::f64::consts::TAU / 4.0;
    let (position, angle) = (0.01 * w / 5.0, 0.1 * w / 5.0);
    assert!(report.stop.is_finished(), "{:?}", report.stop);
    for m in &report.runs {
        let s = &m.summary;
        eprintln!("{}: {s:?}", s.model.as_str());
        let (rp, ra) = (
            s.final_error_m / position,
            s.final_angle_error_rad.ok_or("an angle")? / angle,
        );
        // Measured: 0.955 and 0.907 of the prediction on both models.
        assert!(
            (0.85..1.02).contains(&rp),
            "position lag {rp} of |X_d'| / mu"
        );
        assert!((0.8..1.0).contains(&ra), "angle lag {ra} of |psi_d'| / mu");
    }
    Ok(())
}

#[test]
fn the_joint_pd_baseline_holds_the_platform_off_its_target_by_its_weight() -> TestResult {
    let text = |kq: f64| {
        format!(
            r#"
description = "joint PD on the 3-RRR preset"
[robot]
preset = "three_rrr"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.0, 0.0, 0.0]
[controller]
law = "joint_pd"
kq = {kq}
kd = 0.5
[simulation]
model = "both"
dt = 0.001
duration = 3.0
"#
        )
    };
    let mut sag = Vec::new();
    for kq in [50.0, 200.0] {
        let p = parse_platform(&text(kq), "joint_pd.toml")?;
        let report = run(&p, None);
        assert!(report.stop.is_finished());
        let errors: Vec<f64> = report
            .runs
            .iter()
            .map(|m| m.summary.final_error_m)
            .collect();
        eprintln!("kq = {kq}: final position errors {errors:?}");
        assert!(
            (errors[0] / errors[1] - 1.0).abs() < 0.05,
            "engine and model: {errors:?}"
        );
        sag.push(errors[1]);
    }
    // No gravity compensation: the platform sags by its weight over the joint stiffness,
    // four times less at four times the stiffness.
    assert!((3.6..4.4).contains(&(sag[0] / sag[1])), "{sag:?}");
    let bad = text(50.0).replace("kd = 0.5", "kd = 0.5\nkp = 1.0");
    let e = parse_platform(&bad, "bad.toml")
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("controller.kp"), "{e}");
    Ok(())
}

#[test]
fn the_model_based_laws_run_from_a_scene_and_refuse_misplaced_gains() -> TestResult {
    let text = |controller: &str| {
        format!(
            r#"
description = "a model-based law on the 4-RRR preset"
[robot]
preset = "four_rrr"
[initial]
x = [0.0, 0.0, 0.0]
[target]
x = [0.01, -0.005, 0.05]
[controller]
{controller}
[simulation]
model = "both"
dt = 0.001
duration = 1.0
"#
        )
    };
    for controller in [
        "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0",
        "law = \"augmented_pd\"\nomega = 28.0\nzeta = 1.0",
        "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0\ngamma = 5.0",
    ] {
        let p = parse_platform(&text(controller), "model_based.toml")?;
        let report = run(&p, None);
        assert!(report.stop.is_finished(), "{controller}");
        for m in &report.runs {
            let s = &m.summary;
            let angle = s.final_angle_error_rad.ok_or("an angle")?;
            assert!(
                s.final_error_m < 1e-4 && angle < 1e-3,
                "{controller}: {s:?}"
            );
        }
    }
    for (controller, says) in [
        ("law = \"computed_torque\"", "controller.omega`: missing"),
        (
            "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\nkp = 1.0",
            "`controller.kp`: the `computed_torque` law does not use it",
        ),
        (
            "law = \"slotine_li\"\nomega = 28.0\nzeta = 1.0",
            "controller.gamma",
        ),
        (
            "law = \"augmented_pd\"\nomega = -1.0\nzeta = 1.0",
            "`controller.omega`: must be finite and > 0 rad/s",
        ),
        (
            "law = \"pd_gravity\"\nkp = 400.0",
            "controller.kd`: missing",
        ),
    ] {
        let e = parse_platform(&text(controller), "bad.toml")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{controller}: {e}");
    }
    Ok(())
}

/// What a point robot's scene can say, a platform's can: a start in motion, a minimum-jerk
/// move between two poses, an estimate with its own lengths and bases, a payload and a
/// control period of several steps; computed torque follows the move on both models.
#[test]
fn a_start_in_motion_a_minimum_jerk_move_and_an_estimate_of_every_field() -> TestResult {
    let text = r#"
description = "a minimum-jerk move of the 3-RRR from a moving start"
[robot]
preset = "three_rrr"
payload = { mass = 0.05 }
[estimate]
lengths = [[0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]
bases = [[0.0, 0.15], [-0.1299, -0.075], [0.1299, -0.075]]
attach = [[0.0, 0.04], [-0.0346, -0.02], [0.0346, -0.02]]
[initial]
x = [0.0, 0.0, 0.0]
xdot = [0.01, 0.0, 0.1]
[target]
path = { kind = "min_jerk", from = [0.0, 0.0, 0.0], to = [0.01, 0.005, 0.05], start = 0.2, duration = 1.0 }
[controller]
law = "computed_torque"
omega = 28.0
zeta = 1.0
[simulation]
model = "both"
dt = 0.001
control_period = 0.002
duration = 2.0
"#;
    let p = parse_platform(text, "min_jerk.toml")?;
    assert_eq!(p.control_period(), 0.002);
    assert_eq!(p.xdot0(), nalgebra::Vector3::new(0.01, 0.0, 0.1));
    let report = run(&p, None);
    assert!(report.stop.is_finished(), "{:?}", report.stop);
    for m in &report.runs {
        let last = m.trace.samples.last().ok_or("samples")?;
        // The move has ended on its last pose; the estimate (bases and attachment points
        // rounded to 0.1 mm) and the unknown payload leave computed torque 2 um and 0.16 mrad
        // off (measured on both models).
        assert_eq!(last.x_d, nalgebra::Vector3::new(0.01, 0.005, 0.05));
        let (position, angle) = (last.error_norm(), last.angle_error().ok_or("angle")?);
        let what = format!("{:?}", m.summary.model);
        crate::common::assert_band(&format!("{what}: position (m)"), position, 2.1e-6, 3.0);
        crate::common::assert_band(&format!("{what}: angle (rad)"), angle, 1.6e-4, 3.0);
        // Mid-move the reference moves: X_d' is the minimum-jerk profile's.
        let mid = m
            .trace
            .samples
            .iter()
            .find(|s| (s.t - 0.7).abs() < 1e-9)
            .ok_or("mid")?;
        assert!(mid.x_d[0] > 0.004 && mid.x_d[0] < 0.006, "{}", mid.x_d);
    }
    for (from, to, says) in [
        (
            "to = [0.01, 0.005, 0.05]",
            "to = [0.01, 0.005]",
            "target.path.to",
        ),
        (
            "xdot = [0.01, 0.0, 0.1]",
            "xdot = [0.01, 0.0]",
            "initial.xdot",
        ),
        (
            "[0.1, 0.1], [0.1, 0.1], [0.1, 0.1]]",
            "[0.1, 0.1], [0.1, 0.1]]",
            "estimate.lengths",
        ),
    ] {
        let e = parse_platform(&text.replacen(from, to, 1), "bad.toml")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(says), "{from} -> {to}: {e}");
    }
    Ok(())
}
