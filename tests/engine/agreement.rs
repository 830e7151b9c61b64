//! The engine against the analytic model, under the same controller from the same state.
//! Every agreement is asserted within a band of about 3x around the value the README reports,
//! so a regression (or a run that stopped exercising the engine) fails.

use parallel_npd::prelude::*;
use crate::common;

use common::{assert_band, pd_gravity_loop, weak_spring_loop};
use nalgebra::Vector2;
use parallel_npd::control::ControlLoop;
use parallel_npd::engine::BasePose;
use parallel_npd::robot::Robot;
use parallel_npd::runner::{EngineConfig, EngineSim, Simulation, Trace};
use parallel_npd::verify::{compare_traces, run_both_models};

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn config(dt: f64, iters: usize, substeps: usize) -> EngineConfig {
    EngineConfig {
        dt,
        solver_iterations: iters,
        control_substeps: substeps,
        ..Default::default()
    }
}

fn run_robot(
    robot: &Robot,
    make: &dyn Fn() -> ControlLoop,
    config: EngineConfig,
    duration: f64,
    base: BasePose,
) -> (Trace, Trace) {
    run_both_models(robot, &make, x0(), Vector2::zeros(), base, config, duration)
        .unwrap_or_else(|e| panic!("run failed: {e}"))
}

fn pd_gravity() -> ControlLoop {
    pd_gravity_loop(&Robot::paper())
}

fn weak_spring() -> ControlLoop {
    weak_spring_loop(&Robot::paper(), x0())
}

#[test]
fn pd_gravity_engine_matches_analytic_at_1ms() {
    let (te, ta) = run_robot(
        &Robot::paper(),
        &pd_gravity,
        config(1e-3, 4, 1),
        2.0,
        BasePose::default(),
    );
    let a = compare_traces(&te, &ta);
    assert_eq!(a.samples, 201, "both runs compared over their whole length");
    assert_band("dt = 1 ms: max |dX| (m)", a.max_dx_m, 4.3e-6, 3.0);
    assert_band("dt = 1 ms: loop gap (m)", a.max_loop_gap_m, 1.5e-6, 3.0);
    // The run converges: Kd = 0.5 at the joint level is heavy task-space damping (S^T Kd S ~
    // 150 N s/m against Kp = 15 N/m), so the error decays slowly but steadily.
    let e = ta.samples.last().unwrap().error_norm();
    assert!(
        e < 0.8 * ta.samples[0].error_norm(),
        "PD + exact gravity error {e} m"
    );
}

#[test]
fn pd_gravity_engine_matches_analytic_at_0_1ms() {
    let (te, ta) = run_robot(
        &Robot::paper(),
        &pd_gravity,
        config(1e-4, 4, 1),
        2.0,
        BasePose::default(),
    );
    let a = compare_traces(&te, &ta);
    // In f32 the engine's rounding dominates at this step; in f64 its first-order error does.
    let reference = if cfg!(feature = "f64") {
        0.39e-6
    } else {
        18e-6
    };
    assert_band("dt = 0.1 ms: max |dX| (m)", a.max_dx_m, reference, 3.0);
}

#[test]
fn oscillating_case_matches_at_1ms() {
    let (te, ta) = run_robot(
        &Robot::paper(),
        &weak_spring,
        config(1e-3, 4, 1),
        1.0,
        BasePose::default(),
    );
    let a = compare_traces(&te, &ta);
    let amp = ta
        .samples
        .iter()
        .map(|s| (Vector2::from(s.x) - x0()).norm())
        .fold(0.0, f64::max);
    assert!(amp >= 0.01, "swing amplitude {amp} m");
    // Still swinging after 0.5 s: the speed has not died out.
    let late_speed = ta
        .samples
        .iter()
        .filter(|s| s.t > 0.5)
        .map(|s| Vector2::from(s.xdot).norm())
        .fold(0.0, f64::max);
    assert!(late_speed > 0.05, "late speed {late_speed} m/s");
    assert_band("swing: max |dX| (m)", a.max_dx_m, 0.34e-3, 3.0);
    assert_band("swing: loop gap (m)", a.max_loop_gap_m, 2.4e-6, 3.0);
}

#[test]
fn a_control_period_of_several_steps_matches_too() {
    // The law sampled every 5 ms and held over five physics steps on both models.
    let (te, ta) = run_robot(
        &Robot::paper(),
        &pd_gravity,
        config(1e-3, 4, 5),
        2.0,
        BasePose::default(),
    );
    let a = compare_traces(&te, &ta);
    assert_band(
        "control every 5 steps: max |dX| (m)",
        a.max_dx_m,
        CONTROL_PERIOD_DX,
        3.0,
    );
    // Holding the torque changes the motion by more than the engine's error.
    let (every_step, _) = run_robot(
        &Robot::paper(),
        &pd_gravity,
        config(1e-3, 4, 1),
        2.0,
        BasePose::default(),
    );
    let d = compare_traces(&every_step, &te);
    assert!(
        d.max_dx_m > 2.0 * a.max_dx_m,
        "a 5 ms period changed X by {} m",
        d.max_dx_m
    );
}
const CONTROL_PERIOD_DX: f64 = 4.3e-6;

#[test]
fn a_rotated_and_translated_base_matches_the_analytic_model() {
    // Gravity is turned into the robot frame, so the robot hangs differently, and the engine
    // must still agree with the model of the same robot under the turned gravity.
    let base = BasePose::new([0.4, 0.1], 0.5).unwrap();
    let g = Vector2::new(0.0, -9.8);
    let (s, c) = (-0.5f64).sin_cos();
    let turned = Robot::paper()
        .with_gravity([c * g[0] - s * g[1], s * g[0] + c * g[1]])
        .unwrap();
    let make = || pd_gravity_loop(&turned);
    // The engine's world gravity is the robot's turned back by the base angle: straight down.
    let (te, ta) = run_robot(&turned, &make, config(1e-3, 4, 1), 2.0, base);
    let a = compare_traces(&te, &ta);
    assert_band("rotated base: max |dX| (m)", a.max_dx_m, ROTATED_DX, 3.0);
}
const ROTATED_DX: f64 = 4.3e-6;

#[test]
fn a_translated_base_gives_the_same_relative_trajectory() {
    let robot = Robot::paper();
    let run = |base: BasePose| {
        let mut e = EngineSim::new(
            robot.clone(),
            pd_gravity(),
            x0(),
            Vector2::zeros(),
            base,
            EngineConfig::default(),
        )
        .unwrap();
        e.run(0.5, 10).unwrap().trace
    };
    let a = run(BasePose::default());
    let b = run(BasePose::new([0.5, -0.25], 0.0).unwrap());
    let d = compare_traces(&a, &b);
    assert_eq!(d.samples, 51);
    // Only f32 rounding of the larger world coordinates separates them.
    assert!(
        d.max_dx_m < 1e-6,
        "relative trajectories differ by {} m",
        d.max_dx_m
    );
}

#[test]
fn joint_friction_from_the_description_matches_in_the_engine() {
    // The description's damping replaces rapier's default on every multibody dof; the analytic
    // model applies the same viscous torques. A swing, so the friction really works.
    let robot = common::edited(Robot::paper(), |d| {
        d.damping = parallel_npd::robot::JointDamping {
            active: 0.005,
            passive: 0.01,
        }
    })
    .unwrap();
    let spring = || weak_spring_loop(&robot, x0());
    let (te, ta) = run_robot(
        &robot,
        &spring,
        config(1e-3, 4, 1),
        1.0,
        BasePose::default(),
    );
    let a = compare_traces(&te, &ta);
    assert_band(
        "swing with friction: max |dX| (m)",
        a.max_dx_m,
        0.08e-3,
        3.0,
    );
    // And the friction changes the motion by much more than that.
    let (free, _) = run_robot(
        &Robot::paper(),
        &weak_spring,
        config(1e-3, 4, 1),
        1.0,
        BasePose::default(),
    );
    let d = compare_traces(&free, &te);
    assert!(
        d.max_dx_m > 5.0 * a.max_dx_m,
        "friction changed X by only {} m",
        d.max_dx_m
    );
}

#[test]
fn the_recording_hook_sees_every_step_and_the_whole_world() {
    let mut engine = EngineSim::new(
        Robot::paper(),
        pd_gravity(),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let mut seen = Vec::new();
    let run = engine
        .run_with_hook(0.2, 50, &mut |sim: &EngineSim| {
            seen.push((sim.time(), sim.world.bodies.len(), sim.sensors().loop_gap));
        })
        .unwrap();
    assert!(run.stop.is_finished());
    let trace = run.trace;
    assert_eq!(seen.len(), 200, "one call per step");
    assert!((seen[199].0 - 0.2).abs() < 1e-12);
    // Ground, the fixed roots of branches 2 and 3, six links: all visible to the hook.
    assert!(seen.iter().all(|(_, n, gap)| *n == 9 && *gap < 5e-6));
    assert_eq!(trace.samples.len(), 5, "t = 0 and every 50 steps");
}
