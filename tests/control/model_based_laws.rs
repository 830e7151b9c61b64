//! The model-based baselines (computed torque, augmented PD, Slotine-Li), each check written
//! once and run on every kind of robot (the paper robot; the 3-RRR and 4-RRR platforms in
//! `X = (x, y, psi)`): with a perfect model computed torque's error follows
//! `e'' + 2 zeta omega e' + omega^2 e = 0`; every law settles on both models; wrong kinematics
//! leave an offset that Slotine-Li's adaptation shrinks; an unknown payload leaves the augmented
//! PD an offset that the adaptation removes. On the paper robot along a circle: exact tracking
//! with a perfect model, and what each law does with a wrong one; the scene fields. Every value in a two-sided band about the measured one.

use crate::common::{self, TestKind, assert_band, final_errors, run_law, run_law_with};
use nalgebra::{SVector, Vector2};
use parallel_npd::control::{
    AugmentedPd, ComputedTorque, ControlLoop, Controller, GainRule, SlotineLi, Target, Trajectory,
};
use parallel_npd::prelude::*;
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::runner::{
    AnalyticSim, ControlSampling, Disturbance, DisturbanceKind, Disturbances, ModelKind, Trace,
};

/// The set-point gains of the checks on every kind: omega = 28 rad/s, zeta = 1.
fn stiff() -> GainRule {
    GainRule::new(28.0, 1.0).unwrap()
}

/// The three laws for `estimated` towards `goal`.
fn laws<R: TestKind<D>, const D: usize>(
    estimated: &R,
    goal: &SVector<f64, D>,
) -> Vec<(&'static str, Controller<D>)> {
    vec![
        (
            "computed_torque",
            Controller::fixed(ComputedTorque::new(estimated.clone(), stiff()).unwrap()),
        ),
        (
            "augmented_pd",
            Controller::fixed(AugmentedPd::new(estimated.clone(), stiff(), goal).unwrap()),
        ),
        (
            "slotine_li",
            Controller::adaptive(SlotineLi::new(estimated.clone(), stiff(), goal, 5.0).unwrap()),
        ),
    ]
}

fn towards<const D: usize>(law: Controller<D>, goal: SVector<f64, D>) -> ControlLoop<D> {
    ControlLoop::new(law, Target::fixed(goal).unwrap(), None).unwrap()
}

/// The largest deviation of computed torque's error from `e0 (1 + omega t) exp(-omega t)`
/// (zeta = 1, from rest), relative to `|e0|`, on the analytic model with the torque held over
/// steps of `dt`.
fn deviation_from_ideal<R: TestKind<D>, const D: usize>(robot: &R, dt: f64) -> f64 {
    let (x0, goal) = robot.start_and_goal();
    let law = Controller::fixed(ComputedTorque::new(robot.clone(), stiff()).unwrap());
    let mut sim = AnalyticSim::new(
        robot.clone(),
        towards(law, goal),
        x0,
        SVector::zeros(),
        dt,
        1,
    )
    .unwrap();
    let run = sim.run(0.3, 1).unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    let (e0, w) = (goal - x0, 28.0);
    run.trace.samples.iter().fold(0.0f64, |worst, s| {
        let want = e0 * ((1.0 + w * s.t) * (-w * s.t).exp());
        worst.max(((s.x_d - s.x) - want).amax() / e0.amax())
    })
}

fn perfect_model_deviation<R: TestKind<D>, const D: usize>(measured: f64) {
    for (name, robot) in R::presets() {
        let coarse = deviation_from_ideal(&robot, 1e-3);
        let fine = deviation_from_ideal(&robot, 5e-4);
        // The zero-order hold of the torques over a step of omega dt = 0.028 rad: a fraction
        // of a percent of the step, halving with dt (first order).
        assert_band(&format!("{name} deviation at 1 ms"), coarse, measured, 2.0);
        assert_band(
            &format!("{name} ratio 1 ms / 0.5 ms"),
            coarse / fine,
            2.0,
            1.2,
        );
    }
}

#[test]
fn computed_torque_with_a_perfect_model_follows_the_second_order_error() {
    // Measured 5.4e-3 (paper), 6.8e-3 and 6.7e-3 (3-RRR, 4-RRR).
    perfect_model_deviation::<Robot, 2>(5.4e-3);
    perfect_model_deviation::<PlatformRobot, 3>(6.8e-3);
}

fn every_law_settles<R: TestKind<D>, const D: usize>() {
    for (name, robot) in R::presets() {
        let (x0, goal) = robot.start_and_goal();
        for model in [ModelKind::Analytic, ModelKind::Engine] {
            for (law_name, law) in laws(&robot, &goal) {
                let trace = run_law(&robot, towards(law, goal), x0, model, 1.0);
                let (position, angle) = final_errors(&trace);
                let what = format!("{name} {law_name} {model:?}");
                eprintln!("{what}: {position:.3e} m {angle:.3e} rad");
                // Within the suite's 1 mm / 1 mrad a second after the jump.
                assert!(position < 1e-3 && angle < 1e-3, "{what}");
                if law_name != "slotine_li" && model == ModelKind::Analytic {
                    // The exact model: only round-off and the last of the transient.
                    assert!(position < 1e-11 && angle < 1e-11, "{what}");
                }
            }
        }
    }
}

#[test]
fn every_law_settles_on_both_models() {
    every_law_settles::<Robot, 2>();
    every_law_settles::<PlatformRobot, 3>();
}

/// The final position offsets (m) of every law on the engine, named `preset law`, with the
/// estimate's lengths off by `estimate_error` and `payload` kg landing at 0.5 s.
fn final_offsets<R: TestKind<D>, const D: usize>(
    estimate_error: f64,
    payload: f64,
    duration: f64,
) -> Vec<(String, f64)> {
    let disturbances = || {
        let payload = Disturbance {
            kind: DisturbanceKind::Payload,
            start: 0.5,
            duration: None,
            force: None,
            mass: Some(payload),
        };
        let list = if payload.mass > Some(0.0) {
            vec![payload]
        } else {
            vec![]
        };
        Disturbances::new(&list).unwrap()
    };
    let mut out = Vec::new();
    for (name, robot) in R::presets() {
        let (x0, goal) = robot.start_and_goal();
        let estimated = robot.lengths_scaled(estimate_error);
        for (law_name, law) in laws(&estimated, &goal) {
            let model = (ModelKind::Engine, disturbances());
            let trace = run_law_with(&robot, towards(law, goal), x0, model, duration);
            out.push((format!("{name} {law_name}"), final_errors(&trace).0));
        }
    }
    out
}

fn check_offsets(offsets: &[(String, f64)], measured: &[(&str, f64)]) {
    assert_eq!(offsets.len(), measured.len());
    for ((what, offset), (m_what, want)) in offsets.iter().zip(measured) {
        assert_eq!(what, m_what);
        assert_band(&format!("{what} offset, m"), *offset, *want, 2.0);
    }
}

#[test]
fn wrong_kinematics_leave_an_offset_the_adaptation_shrinks() {
    // Measured on the engine 1.5 s after the jump, 5 % long links and attachment radii.
    let mut offsets = final_offsets::<Robot, 2>(0.05, 0.0, 1.5);
    offsets.extend(final_offsets::<PlatformRobot, 3>(0.05, 0.0, 1.5));
    check_offsets(
        &offsets,
        &[
            ("paper computed_torque", 8.15e-4),
            ("paper augmented_pd", 8.12e-4),
            ("paper slotine_li", 3.21e-5),
            ("three_rrr computed_torque", 2.44e-4),
            ("three_rrr augmented_pd", 2.44e-4),
            ("three_rrr slotine_li", 2.84e-5),
            ("four_rrr computed_torque", 4.19e-4),
            ("four_rrr augmented_pd", 4.19e-4),
            ("four_rrr slotine_li", 3.78e-5),
        ],
    );
}

#[test]
fn adaptation_removes_the_offset_of_an_unknown_payload() {
    // Measured on the engine 3.5 s after a 0.2 kg payload lands on the end effector.
    let mut offsets = final_offsets::<Robot, 2>(0.0, 0.2, 4.0);
    offsets.extend(final_offsets::<PlatformRobot, 3>(0.0, 0.2, 4.0));
    check_offsets(
        &offsets,
        &[
            ("paper computed_torque", 2.12e-3),
            ("paper augmented_pd", 2.13e-3),
            ("paper slotine_li", 1.92e-6),
            ("three_rrr computed_torque", 1.60e-3),
            ("three_rrr augmented_pd", 1.60e-3),
            ("three_rrr slotine_li", 1.12e-5),
            ("four_rrr computed_torque", 1.27e-3),
            ("four_rrr augmented_pd", 1.27e-3),
            ("four_rrr slotine_li", 2.22e-5),
        ],
    );
}

fn rule() -> GainRule {
    GainRule::new(16.0, 1.0).unwrap()
}

fn circle() -> Target {
    Target::path(Trajectory::circle(Vector2::new(0.125, 0.23), 0.02, 4.0, 0.0).unwrap())
}

/// `law` on the paper robot (the truth) along the circle from its start, 4 s.
fn run(law: Controller) -> Trace {
    let robot = Robot::paper();
    let target = circle();
    let x0 = target.reference(0.0).x;
    let control = ControlLoop::new(law, target, None).unwrap();
    let mut sim = AnalyticSim::new(robot, control, x0, Vector2::new(0.0, 0.0314), 1e-3, 1)
        .unwrap()
        .with_sampling(ControlSampling::Continuous)
        .unwrap();
    let run = sim.run(4.0, 10).unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    run.trace
}

/// RMS `|X - X_d|` over the second half of a trace, m.
fn rms_late(trace: &Trace) -> f64 {
    let late: Vec<f64> = trace
        .samples
        .iter()
        .filter(|s| s.t >= 2.0)
        .map(|s| s.error_norm().powi(2))
        .collect();
    (late.iter().sum::<f64>() / late.len() as f64).sqrt()
}

/// The paper robot with every estimated mass 30 % heavy and link lengths 5 % long.
fn wrong_model() -> Robot {
    common::edited(Robot::paper(), |d| {
        for b in &mut d.branches {
            b.m1 *= 1.3;
            b.m2 *= 1.3;
            b.a *= 1.05;
            b.b *= 1.05;
            b.a_c *= 1.05;
            b.b_c *= 1.05;
        }
    })
    .unwrap()
}

#[test]
fn with_a_perfect_model_computed_torque_and_augmented_pd_track_a_circle_exactly() {
    let x_d = circle().reference(0.0).x;
    let ctc = run(Controller::fixed(
        ComputedTorque::new(Robot::paper(), rule()).unwrap(),
    ));
    let apd = run(Controller::fixed(
        AugmentedPd::new(Robot::paper(), rule(), &x_d).unwrap(),
    ));
    // Started on the path with its velocity: the error stays at RK4's truncation and
    // round-off (measured 1.4e-13 m for both); a model error of 1e-6 would show as 1e-5 m.
    assert_band(
        "computed torque, exact model: rms |X~| (m)",
        rms_late(&ctc),
        1.4e-13,
        10.0,
    );
    assert_band(
        "augmented PD, exact model: rms |X~| (m)",
        rms_late(&apd),
        1.4e-13,
        10.0,
    );
}

#[test]
fn with_a_wrong_model_slotine_li_adapts_where_computed_torque_keeps_its_error() {
    let x_d = circle().reference(0.0).x;
    let est = wrong_model();
    let ctc = rms_late(&run(Controller::fixed(
        ComputedTorque::new(est.clone(), rule()).unwrap(),
    )));
    let apd = rms_late(&run(Controller::fixed(
        AugmentedPd::new(est.clone(), rule(), &x_d).unwrap(),
    )));
    let sl = rms_late(&run(Controller::adaptive(
        SlotineLi::new(est, rule(), &x_d, 5.0).unwrap(),
    )));
    eprintln!(
        "wrong model, rms |X~| after 2 s: CTC {ctc:.3e}, APD {apd:.3e}, Slotine-Li {sl:.3e} m"
    );
    // The gravity mismatch over omega^2: 0.3 g / 16^2 is about 1.1e-2 m.
    assert_band(
        "computed torque, wrong model: rms |X~| (m)",
        ctc,
        1.3e-2,
        3.0,
    );
    assert_band("augmented PD, wrong model: rms |X~| (m)", apd, 1.43e-2, 3.0);
    assert_band("Slotine-Li, wrong model: rms |X~| (m)", sl, 4.7e-4, 3.0);
    assert!(
        sl < 0.5 * ctc,
        "Slotine-Li {sl} m did not improve on computed torque {ctc} m"
    );
}

/// A shipped scene with its `[controller]` replaced by the inline table `controller`.
fn scene_with(name: &str, controller: &str) -> Result<parallel_npd::scene::Prepared, String> {
    use parallel_npd::scene::{self, Kind, Source};
    let base = scene::open_as::<Robot, 2>(&Source::resolve(name, Kind::Scene).unwrap()).unwrap();
    let mut s = base.scene().clone();
    s.controller = toml::from_str(controller).map_err(|e| e.to_string())?;
    parallel_npd::scene::Prepared::new(s).map_err(|e| e.to_string())
}

#[test]
fn model_based_fields_are_checked_with_their_paths() {
    let cases = [
        (
            "law = \"computed_torque\"\nzeta = 1.0",
            "`controller.omega`: missing: the `computed_torque` law needs it",
        ),
        (
            "law = \"computed_torque\"\nomega = -2.0\nzeta = 1.0",
            "`controller.omega`: must be finite and > 0 rad/s, got -2",
        ),
        (
            "law = \"augmented_pd\"\nomega = 20.0\nzeta = 1.0\ngamma = 1.0",
            "`controller.gamma`: the `augmented_pd` law does not use it",
        ),
        (
            "law = \"slotine_li\"\nomega = 20.0\nzeta = 1.0",
            "`controller.gamma`: missing: the `slotine_li` law needs it",
        ),
        (
            "law = \"slotine_li\"\nomega = 20.0\nzeta = 1.0\ngamma = 0.0",
            "`controller.gamma`: must be finite and > 0, got 0",
        ),
        (
            "law = \"neural_pd\"\nomega = 20.0",
            "`controller.omega`: the `neural_pd` law does not use it",
        ),
        (
            "law = \"computed_torque\"\nomega = 20.0\nzeta = 1.0\ntorque_limit = 0.2\ndrive_preload = 0.3",
            "`controller.drive_preload`: a preload of 0.3 N m leaves no room under a torque limit of 0.2 N m",
        ),
    ];
    for (controller, expected) in cases {
        let e = scene_with("baseline_computed_torque", controller).unwrap_err();
        assert!(e.starts_with(expected), "{controller}:\n{e}");
    }
    let e = scene_with(
        "five_bar",
        "law = \"computed_torque\"\nomega = 20.0\nzeta = 1.0\ndrive_preload = 0.3",
    )
    .unwrap_err();
    assert!(
        e.starts_with(
            "`controller.drive_preload`: needs a redundant robot (more than 2 actuators); this one has 2"
        ),
        "{e}"
    );
}
