//! The model-based baselines: the regressor identity `Y theta = M X_r'' + C X_r' + G` that
//! Slotine-Li rests on, and computed torque, augmented PD and Slotine-Li on the analytic model:
//! exact with a perfect model, and what each does with a wrong one.

mod common;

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
