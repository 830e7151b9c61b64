//! The engine's error against the analytic model falls at the engine's order (first) as the
//! physics step goes from 1 ms to 0.1 ms. In f32 (the default build) rounding sets a floor of a
//! few micrometres, so the order is asserted with the `f64` feature:
//! `cargo test --features f64 --test engine_convergence` (`.ci/run` does).

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, JointPd, PdGravity, Target};
use parallel_npd::robot::Robot;
use parallel_npd::sim::{ConvergenceStudy, convergence_study};

const DTS: [f64; 4] = [1e-3, 5e-4, 2.5e-4, 1e-4];

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn check(study: &ConvergenceStudy) {
    eprintln!("{}", serde_json::to_string_pretty(study).unwrap());
    for p in &study.points {
        assert!(
            p.max_dx_m <= 0.5e-3,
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
    let make = || {
        ControlLoop::new(
            Box::new(PdGravity {
                model: Robot::paper(),
                kp: Matrix2::identity() * 15.0,
                kd: DMatrix::identity(3, 3) * 0.5,
                target: Target::fixed(Vector2::new(0.1, 0.24)),
            }),
            None,
        )
    };
    let study = convergence_study(&robot, &make, x0(), Vector2::zeros(), &DTS, 4, 1.0).unwrap();
    check(&study);
}

#[test]
fn a_swinging_robot_converges_at_first_order() {
    let robot = Robot::paper();
    let make = || {
        ControlLoop::new(
            Box::new(JointPd::spring(&robot, x0(), 3.0, 0.01).unwrap()),
            None,
        )
    };
    let study = convergence_study(&robot, &make, x0(), Vector2::zeros(), &DTS, 4, 1.0).unwrap();
    check(&study);
}
