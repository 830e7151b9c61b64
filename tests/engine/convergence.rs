//! The engine's error against the analytic model falls at the engine's order (first) as the
//! physics step goes from 1 ms to 0.1 ms, on every kind of robot from one body (PD + gravity
//! to a set point and a swing on a weak spring; the paper robot and both platforms). In f32
//! (the default build) rounding sets a floor of a few micrometres, so the order is asserted
//! with the `f64` feature: `cargo test --release --features f64 --test engine` (`.ci/run`
//! does).

use crate::common::{self, TestKind};
use nalgebra::{DMatrix, SVector};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::robot::{PlatformRobot, Robot};
use parallel_npd::verify::{ConvergenceStudy, convergence_study};

const DTS: [f64; 4] = [1e-3, 5e-4, 2.5e-4, 1e-4];

/// The error at 1 ms within 3x of `at_1ms` (m), and the order one in f64.
fn check(what: &str, study: &ConvergenceStudy, at_1ms: f64) {
    eprintln!("{what}: {}", serde_json::to_string(study).unwrap());
    common::assert_band(
        &format!("{what}: max |dX| at dt = 1 ms (m)"),
        study.points[0].max_dx_m,
        at_1ms,
        3.0,
    );
    for p in &study.points {
        // In f32 rounding grows as dt shrinks (about 18 um at 0.1 ms on the paper robot).
        let ceiling = if study.engine_f64 { 1.5 } else { 6.0 } * at_1ms;
        assert!(
            p.max_dx_m <= ceiling,
            "{what}: dt = {}: |dX| = {} m",
            p.dt,
            p.max_dx_m
        );
    }
    if study.engine_f64 {
        assert!(
            (0.8..=1.3).contains(&study.observed_order),
            "{what}: observed order {}",
            study.observed_order
        );
    }
}

/// PD + gravity towards the goal: `Kp = kp T^2` in the task metric `T = diag(task_scale)`
/// (`kp` N/m on every coordinate in metres), joint damping `kd`.
fn pd_gravity<R: TestKind<D>, const D: usize>(robot: &R, kp: f64, kd: f64) -> ControlLoop<D> {
    let goal = robot.start_and_goal().1;
    let scale = robot.task_scale();
    let kp = nalgebra::SMatrix::<f64, D, D>::from_diagonal(&scale.component_mul(&scale)) * kp;
    let law = PdGravity::new(
        robot.clone(),
        kp,
        DMatrix::identity(robot.n(), robot.n()) * kd,
    )
    .unwrap();
    ControlLoop::new(Controller::fixed(law), Target::fixed(goal).unwrap(), None).unwrap()
}

/// A joint spring of stiffness `k` holding the start's angles.
fn spring<R: TestKind<D>, const D: usize>(robot: &R, k: f64, d: f64) -> ControlLoop<D> {
    let law = JointPd::spring(robot.clone(), k, d).unwrap();
    let target = Target::fixed(robot.start_and_goal().0).unwrap();
    ControlLoop::new(Controller::fixed(law), target, None).unwrap()
}

fn study<R: TestKind<D>, const D: usize>(
    robot: &R,
    make: &dyn Fn() -> ControlLoop<D>,
) -> ConvergenceStudy {
    let x0 = robot.start_and_goal().0;
    convergence_study(robot, make, (x0, SVector::zeros()), &DTS, 4, 1.0).unwrap()
}

#[test]
fn pd_gravity_converges_at_first_order() {
    let paper = Robot::paper();
    check(
        "paper",
        &study(&paper, &|| common::pd_gravity_loop(&paper)),
        4.3e-6,
    );
    for (name, robot, at_1ms) in [
        ("three_rrr", PlatformRobot::three_rrr(), 1.86e-5),
        ("four_rrr", PlatformRobot::four_rrr(), 1.73e-5),
    ] {
        check(
            name,
            &study(&robot, &|| pd_gravity(&robot, 400.0, 0.2)),
            at_1ms,
        );
    }
}

#[test]
fn a_swinging_robot_converges_at_first_order() {
    let paper = Robot::paper();
    check(
        "paper",
        &study(&paper, &|| spring(&paper, 3.0, 0.01)),
        0.34e-3,
    );
    for (name, robot, at_1ms) in [
        ("three_rrr", PlatformRobot::three_rrr(), 1.0e-4),
        ("four_rrr", PlatformRobot::four_rrr(), 1.26e-4),
    ] {
        check(name, &study(&robot, &|| spring(&robot, 20.0, 0.05)), at_1ms);
    }
}
