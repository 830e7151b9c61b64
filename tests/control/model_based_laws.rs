//! The model-based baselines: the regressor identity `Y theta = M X_r'' + C X_r' + G` that
//! Slotine-Li rests on, and computed torque, augmented PD and Slotine-Li on the analytic model:
//! exact with a perfect model, and what each does with a wrong one.

use parallel_npd::prelude::*;
use crate::common;

use common::{PRESETS, Rng, assert_band, random_states};
use nalgebra::Vector2;
use parallel_npd::control::{
    AugmentedPd, ComputedTorque, ControlLoop, Controller, GainRule, SlotineLi, Target, Trajectory,
};
use parallel_npd::model::{DynamicParameters, Regressor, task_space_at};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{AnalyticSim, ControlSampling, Simulation, Trace};

/// `Y theta` against eq. (8) with arbitrary reference rates, on `robot` at its random states.
fn regressor_error(robot: &Robot, states: &[(Vector2<f64>, Vector2<f64>)], rng: &mut Rng) -> f64 {
    let theta = DynamicParameters::of(robot);
    let mut worst: f64 = 0.0;
    for (x, v) in states {
        let (ts, motions) = task_space_at(robot, x, v).unwrap();
        let xr1 = Vector2::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
        let xr2 = Vector2::new(rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0));
        let y = Regressor::at(robot, &motions, &xr1, &xr2);
        let expected = ts.m * xr2 + ts.c * xr1 + ts.g;
        let scale = 1.0 + expected.norm();
        worst = worst.max((y.times(theta.as_slice()) - expected).norm() / scale);
    }
    worst
}

#[test]
fn the_regressor_times_the_parameters_is_eq_8_on_every_preset_and_random_robots() {
    let mut rng = Rng::new(31);
    for name in PRESETS {
        let base = Robot::preset(name)
            .unwrap()
            .with_payload_mass(0.15)
            .unwrap();
        let states = random_states(name, 40, 6);
        let e = regressor_error(&base, &states, &mut rng);
        assert!(e < 1e-12, "{name}: relative error {e:e}");
        // Random masses, inertias and centres of mass on the same kinematics.
        for _ in 0..10 {
            let robot = common::edited(base.clone(), |d| {
                for b in &mut d.branches {
                    b.m1 = rng.uniform(0.1, 2.0);
                    b.m2 = rng.uniform(0.1, 2.0);
                    b.i1 = rng.uniform(1e-5, 1e-2);
                    b.i2 = rng.uniform(1e-5, 1e-2);
                    b.a_c = rng.uniform(0.0, b.a);
                    b.b_c = rng.uniform(0.0, b.b);
                }
            })
            .unwrap();
            let e = regressor_error(&robot, &states, &mut rng);
            assert!(e < 1e-12, "{name}, random dynamics: relative error {e:e}");
        }
    }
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
    let base = scene::open(&Source::resolve(name, Kind::Scene).unwrap()).unwrap();
    let mut s = base.scene().clone();
    s.controller = toml::from_str(controller).map_err(|e| e.to_string())?;
    parallel_npd::scene::Prepared::new(s).map_err(|e| e.to_string())
}

#[test]
fn the_preload_holds_every_drive_to_its_side_within_the_limits() {
    let p = scene_with(
        "baseline_computed_torque_preload",
        "law = \"computed_torque\"\nomega = 28.0\nzeta = 1.0\ntorque_limit = 3.0\ndrive_preload = 0.3",
    )
    .unwrap();
    let run = p
        .run(parallel_npd::runner::ModelKind::Analytic, 3.0)
        .unwrap();
    assert!(run.stop.is_finished(), "{:?}", run.stop);
    let samples = &run.trace.samples;
    // The approach asks more than 3 N m for a few samples (the loop clips and counts them);
    // after it, every drive stays on its side by at least the preload, under the limit.
    let late: Vec<_> = samples.iter().filter(|s| s.t >= 0.5).collect();
    let last = late.last().unwrap();
    let sides: Vec<f64> = last.tau.iter().map(|t| t.signum()).collect();
    for s in &late {
        for (t, side) in s.tau.iter().zip(&sides) {
            assert!(
                t * side >= 0.3 - 1e-9 && t.abs() <= 3.0 + 1e-9,
                "t = {}: {:?}",
                s.t,
                s.tau
            );
        }
    }
    // The preload is an internal force: the end effector settles as without it.
    assert!(last.error_norm() < 1e-12, "{}", last.error_norm());
    assert!(last.internal_force > 0.3, "{}", last.internal_force);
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
            "`controller.drive_preload`: needs a redundant robot (m > 2 actuators); this one has 2"
        ),
        "{e}"
    );
}
