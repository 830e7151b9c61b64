//! The engine against the analytic model, under the same controller from the same state.

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::engine::{BasePose, EngineConfig, EngineSim};
use parallel_npd::robot::Robot;
use parallel_npd::sim::{Simulation, Trace, compare_traces, run_both_models};

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn pd_gravity() -> Box<dyn Controller> {
    let robot = Robot::paper();
    Box::new(PdGravity {
        model: robot,
        kp: Matrix2::identity() * 15.0,
        kd: DMatrix::identity(3, 3) * 0.5,
        target: Target::fixed(Vector2::new(0.1, 0.24)),
    })
}

fn run_both(
    make: &dyn Fn() -> Box<dyn Controller>,
    dt: f64,
    iters: usize,
    duration: f64,
    base: BasePose,
) -> (Trace, Trace) {
    run_robot(Robot::paper(), make, dt, iters, duration, base)
}

fn run_robot(
    robot: Robot,
    make: &dyn Fn() -> Box<dyn Controller>,
    dt: f64,
    iters: usize,
    duration: f64,
    base: BasePose,
) -> (Trace, Trace) {
    let config = EngineConfig {
        dt,
        solver_iterations: iters,
        control_substeps: 1,
    };
    let make = || ControlLoop::new(make(), None);
    run_both_models(
        &robot,
        &make,
        x0(),
        Vector2::zeros(),
        base,
        config,
        duration,
    )
    .unwrap_or_else(|e| panic!("run failed: {e}"))
}

#[test]
fn pd_gravity_engine_matches_analytic_at_1ms() {
    let (te, ta) = run_both(&pd_gravity, 1e-3, 4, 2.0, BasePose::default());
    let a = compare_traces(&te, &ta);
    eprintln!("dt = 1 ms: {}", serde_json::to_string(&a).unwrap());
    assert!(a.max_dx_m <= 0.5e-3, "max |dX| = {} m", a.max_dx_m);
    assert!(a.max_loop_gap_m <= 5e-6, "loop gap {} m", a.max_loop_gap_m);
    // The run converges: PD + exact gravity reaches X_d.
    let e = ta.samples.last().unwrap().error_norm();
    // Kd = 0.5 at the joint level is heavy task-space damping (S^T Kd S ~ 150 N s/m against
    // Kp = 15 N/m): the error decays slowly but steadily.
    assert!(
        e < 0.8 * ta.samples[0].error_norm(),
        "PD + exact gravity error {e} m"
    );
}

#[test]
fn pd_gravity_engine_matches_analytic_at_0_1ms() {
    let (te, ta) = run_both(&pd_gravity, 1e-4, 4, 2.0, BasePose::default());
    let a = compare_traces(&te, &ta);
    eprintln!("dt = 0.1 ms: {}", serde_json::to_string(&a).unwrap());
    assert!(a.max_dx_m <= 0.05e-3, "max |dX| = {} m", a.max_dx_m);
}

fn weak_spring() -> Box<dyn Controller> {
    // A weak joint-space spring about X(t0) with light damping: the robot sags and swings.
    Box::new(JointPd::spring(&Robot::paper(), x0(), 3.0, 0.01).unwrap())
}

#[test]
fn oscillating_case_matches_at_1ms() {
    let (te, ta) = run_both(&weak_spring, 1e-3, 4, 1.0, BasePose::default());
    let a = compare_traces(&te, &ta);
    eprintln!("swing, dt = 1 ms: {}", serde_json::to_string(&a).unwrap());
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
    assert!(a.max_dx_m <= 0.5e-3, "max |dX| = {} m", a.max_dx_m);
    assert!(a.max_loop_gap_m <= 5e-6, "loop gap {} m", a.max_loop_gap_m);
}

#[test]
fn a_translated_base_gives_the_same_relative_trajectory() {
    let robot = Robot::paper();
    let run = |base: BasePose| {
        let mut e = EngineSim::new(
            robot.clone(),
            ControlLoop::new(pd_gravity(), None),
            x0(),
            Vector2::zeros(),
            base,
            EngineConfig::default(),
        )
        .unwrap();
        e.run(0.5, 10).0
    };
    let a = run(BasePose::default());
    let b = run(BasePose {
        translation: [0.5, -0.25],
        angle: 0.0,
    });
    let d = compare_traces(&a, &b);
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
    let mut robot = Robot::paper();
    robot.damping = parallel_npd::robot::JointDamping {
        active: 0.005,
        passive: 0.01,
    };
    let (te, ta) = run_robot(robot, &weak_spring, 1e-3, 4, 1.0, BasePose::default());
    let a = compare_traces(&te, &ta);
    eprintln!(
        "swing with friction: {}",
        serde_json::to_string(&a).unwrap()
    );
    assert!(a.max_dx_m <= 0.5e-3, "max |dX| = {} m", a.max_dx_m);
    // And the friction changes the motion by much more than that.
    let (free, _) = run_both(&weak_spring, 1e-3, 4, 1.0, BasePose::default());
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
        ControlLoop::new(pd_gravity(), None),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        EngineConfig::default(),
    )
    .unwrap();
    let mut seen = Vec::new();
    let (trace, err) = engine.run_with_hook(0.2, 50, &mut |sim: &EngineSim| {
        seen.push((sim.time(), sim.world.bodies.len(), sim.sensors().loop_gap));
    });
    assert!(err.is_none());
    assert_eq!(seen.len(), 200, "one call per step");
    assert!((seen[199].0 - 0.2).abs() < 1e-12);
    // Ground plus six links, all visible to the hook.
    assert!(seen.iter().all(|(_, n, gap)| *n == 7 && *gap < 5e-6));
    assert_eq!(trace.samples.len(), 5, "t = 0 and every 50 steps");
}
