//! The engine's error against the analytic model falls at the engine's order (first) as the
//! physics step goes from 1 ms to 0.1 ms. In f32 (the default build) rounding sets a floor of a
//! few micrometres, so the order is asserted with the `f64` feature:
//! `cargo test --features f64 --test engine_convergence` (`.ci/run` does).

use parallel_npd::prelude::*;
use crate::common;

use nalgebra::Vector2;
use parallel_npd::robot::Robot;
use parallel_npd::verify::{ConvergenceStudy, convergence_study};

const DTS: [f64; 4] = [1e-3, 5e-4, 2.5e-4, 1e-4];

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

/// The error at 1 ms within 3x of `at_1ms` (m), and the order one in f64.
fn check(study: &ConvergenceStudy, at_1ms: f64) {
    eprintln!("{}", serde_json::to_string_pretty(study).unwrap());
    common::assert_band(
        "max |dX| at dt = 1 ms (m)",
        study.points[0].max_dx_m,
        at_1ms,
        3.0,
    );
    for p in &study.points {
        // In f32 rounding grows as dt shrinks (about 18 um at 0.1 ms).
        let ceiling = if study.engine_f64 { 1.5 } else { 6.0 } * at_1ms;
        assert!(
            p.max_dx_m <= ceiling,
            "dt = {}: |dX| = {} m",
            p.dt,
            p.max_dx_m
        );
    }
    if study.engine_f64 {
        assert!(
            (0.8..=1.3).contains(&study.observed_order),
            "observed order {}",
            study.observed_order
        );
    }
}

#[test]
fn pd_gravity_converges_at_first_order() {
    let robot = Robot::paper();
    let make = || common::pd_gravity_loop(&Robot::paper());
    let study = convergence_study(&robot, &make, x0(), Vector2::zeros(), &DTS, 4, 1.0).unwrap();
    check(&study, 4.3e-6);
}

#[test]
fn a_swinging_robot_converges_at_first_order() {
    let robot = Robot::paper();
    let make = || common::weak_spring_loop(&robot, x0());
    let study = convergence_study(&robot, &make, x0(), Vector2::zeros(), &DTS, 4, 1.0).unwrap();
    check(&study, 0.34e-3);
}
