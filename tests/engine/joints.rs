//! The impulse joint model (`JointModel::Impulse`): the same agreement with the analytic model
//! as the multibody at dt = 1 ms (bands of 3x around the measured values, as in
//! tests/engine/agreement.rs), joint friction through the joints' velocity motors, a start in
//! motion, a base body of the caller's, and the scene setting.

use crate::common;

use common::{assert_band, pd_gravity_loop, weak_spring_loop};
use nalgebra::Vector2;
use parallel_npd::control::ControlLoop;
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{BasePose, JointModel, RobotBuilder, RobotJoint};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{EngineConfig, EngineSim, Simulation};
use parallel_npd::verify::{compare_traces, run_both_models};

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn impulse() -> EngineConfig {
    EngineConfig {
        joints: JointModel::Impulse,
        ..Default::default()
    }
}

fn agreement(robot: &Robot, make: &dyn Fn() -> ControlLoop, duration: f64) -> (f64, f64) {
    let (te, ta) = run_both_models(
        robot,
        &make,
        (x0(), Vector2::zeros()),
        BasePose::default(),
        impulse(),
        duration,
    )
    .unwrap();
    let a = compare_traces(&te, &ta);
    assert_eq!(a.samples as f64, 100.0 * duration + 1.0);
    (a.max_dx_m, a.max_loop_gap_m)
}

#[test]
fn impulse_joints_agree_with_the_analytic_model_like_the_multibody() {
    let robot = Robot::paper();
    let (dx, gap) = agreement(&robot, &|| pd_gravity_loop(&robot), 2.0);
    assert_band("PD + gravity 2 s: max |dX| (m)", dx, 2.9e-6, 3.0);
    assert_band("PD + gravity 2 s: loop gap (m)", gap, 1.3e-6, 3.0);
    let (dx, gap) = agreement(&robot, &|| weak_spring_loop(&robot, x0()), 1.0);
    assert_band("swing 1 s: max |dX| (m)", dx, 3.6e-4, 3.0);
    assert_band("swing 1 s: loop gap (m)", gap, 3.1e-6, 3.0);
}

#[test]
fn joint_friction_acts_through_the_joint_motors() {
    let robot = common::edited(Robot::paper(), |d| {
        d.damping.active = 0.02;
        d.damping.passive = 0.01;
    })
    .unwrap();
    let (dx, _) = agreement(&robot, &|| weak_spring_loop(&robot, x0()), 1.0);
    assert_band("swing with friction 1 s: max |dX| (m)", dx, 6.1e-5, 3.0);
    // The friction itself moves the swing by far more than that.
    let analytic = |robot: &Robot| {
        let law = weak_spring_loop(robot, x0());
        let mut sim = parallel_npd::runner::AnalyticSim::new(
            robot.clone(),
            law,
            x0(),
            Vector2::zeros(),
            1e-3,
            1,
        )
        .unwrap();
        sim.run(1.0, 10).unwrap().trace
    };
    let effect = compare_traces(&analytic(&robot), &analytic(&Robot::paper())).max_dx_m;
    assert!(
        effect > 20.0 * dx,
        "friction moves X by {effect} m, the engine is {dx} m off"
    );
}

#[test]
fn a_start_in_motion_is_read_back_by_the_sensors() {
    let xdot0 = Vector2::new(0.05, -0.03);
    let robot = Robot::paper();
    let sim = EngineSim::new(
        robot.clone(),
        pd_gravity_loop(&robot),
        x0(),
        xdot0,
        BasePose::new([0.2, -0.1], 0.4).unwrap(),
        impulse(),
    )
    .unwrap();
    let s = sim.sensors();
    assert!((s.x - x0()).norm() < 1e-6, "X = {:?}", s.x);
    assert!((s.xdot - xdot0).norm() < 1e-5, "X' = {:?}", s.xdot);
}

#[test]
fn the_builder_makes_impulse_joints_on_a_body_of_yours() {
    let mut world = PhysicsWorld::new();
    let base = world
        .bodies
        .insert(RigidBodyBuilder::dynamic().additional_mass(5.0));
    let handles = RobotBuilder::new(Robot::paper(), x0())
        .ground(base)
        .joints(JointModel::Impulse)
        .build(&mut world)
        .unwrap();
    assert_eq!(handles.joint_model(), JointModel::Impulse);
    assert!(
        handles
            .base_joints()
            .iter()
            .chain(handles.elbow_joints())
            .all(|j| matches!(j, RobotJoint::Impulse(_)))
    );
    // Six branch joints and two loop closures; no multibody.
    assert_eq!(world.impulse_joints.len(), 8);
    assert_eq!(world.multibody_joints.multibodies().count(), 0);
    for _ in 0..100 {
        world.step();
    }
    let p = world.bodies[handles.links()[0].1].translation();
    assert!(p.x.is_finite() && p.y.is_finite());
}

#[test]
fn scenes_choose_the_joint_model() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper.toml"));
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace("[simulation]", "[simulation]\njoints = \"impulse\"");
    let p = parallel_npd::scene::parse(&text, "impulse.toml").unwrap();
    let mut sim = p
        .into_kind::<parallel_npd::robot::Robot, 2>()
        .unwrap()
        .engine()
        .unwrap();
    assert_eq!(sim.config().joints, JointModel::Impulse);
    sim.step().unwrap();
    let bad = text.replace("joints = \"impulse\"", "joints = \"springs\"");
    let err = parallel_npd::scene::parse(&bad, "bad.toml").unwrap_err();
    assert!(err.to_string().contains("simulation.joints"), "{err}");
}

/// What rapier's stabilization pass does with impulse joints, as the docs say: in f32, without
/// it the rounding at dt = 0.1 ms falls (71 -> 13 um; in f64 there is no such rounding: 0.24 um)
/// but the joint motors' friction is far off.
#[test]
fn without_the_stabilization_pass_rounding_falls_and_friction_breaks() {
    // (with the pass at 0.1 ms, without it at 0.1 ms, friction swing without it), m.
    #[cfg(not(feature = "f64"))]
    const MEASURED: [f64; 3] = [7.1e-5, 1.3e-5, 5.7e-4];
    #[cfg(feature = "f64")]
    const MEASURED: [f64; 3] = [2.4e-7, 1.4e-7, 5.7e-4];
    let robot = Robot::paper();
    let no_pass = EngineConfig {
        stabilization_iterations: 0,
        ..impulse()
    };
    let fine = |config: EngineConfig| {
        let config = EngineConfig { dt: 1e-4, ..config };
        let (te, ta) = run_both_models(
            &robot,
            &|| pd_gravity_loop(&robot),
            (x0(), Vector2::zeros()),
            BasePose::default(),
            config,
            2.0,
        )
        .unwrap();
        compare_traces(&te, &ta).max_dx_m
    };
    let (with_pass, without) = (fine(impulse()), fine(no_pass));
    let rough = common::edited(robot.clone(), |d| {
        d.damping.active = 0.02;
        d.damping.passive = 0.01;
    })
    .unwrap();
    let (te, ta) = run_both_models(
        &rough,
        &|| weak_spring_loop(&rough, x0()),
        (x0(), Vector2::zeros()),
        BasePose::default(),
        no_pass,
        1.0,
    )
    .unwrap();
    let friction = compare_traces(&te, &ta).max_dx_m;
    eprintln!("0.1 ms with the pass {with_pass:e}, without {without:e}; friction {friction:e}");
    assert_band(
        "impulse, dt = 0.1 ms: max |dX| (m)",
        with_pass,
        MEASURED[0],
        3.0,
    );
    assert_band(
        "impulse without the pass, dt = 0.1 ms (m)",
        without,
        MEASURED[1],
        3.0,
    );
    assert_band(
        "swing with friction without the pass (m)",
        friction,
        MEASURED[2],
        3.0,
    );
}

#[test]
fn bad_stabilization_iterations_are_named() {
    let robot = Robot::paper();
    let config = EngineConfig {
        stabilization_iterations: 100_000_000,
        ..Default::default()
    };
    let err = EngineSim::new(
        robot.clone(),
        pd_gravity_loop(&robot),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        config,
    )
    .err()
    .unwrap();
    assert!(
        err.to_string().contains("stabilization_iterations"),
        "{err}"
    );
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper.toml"));
    let text = std::fs::read_to_string(path).unwrap().replace(
        "[simulation]",
        "[simulation]\nstabilization_iterations = 100000000",
    );
    let err = parallel_npd::scene::parse(&text, "bad.toml").unwrap_err();
    assert!(
        err.to_string()
            .contains("simulation.stabilization_iterations"),
        "{err}"
    );
}
