//! The drop-in API in a user's world: gravity taken from the world and turned into the robot
//! frame, torques that survive a user's `reset_torques` and leave the user's own torques alone,
//! the plugin's own clock, the robot taken out again, and conflicting options refused.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use crate::common;

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, PdGravity, Target};
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{BasePose, ControllerPlugin, EngineError, RobotBuilder};
use parallel_npd::robot::Robot;

const TARGET: [f64; 2] = [0.1, 0.24];

fn world() -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.8);
    world.integration_parameters.dt = 1e-3;
    world
}

/// The README's robot and law (PD + gravity, Kp = 400) at `base`, in `world`.
fn plugin(world: &mut PhysicsWorld, base: BasePose) -> ControllerPlugin {
    let handles = RobotBuilder::new(Robot::paper(), Vector2::new(0.147, 0.218))
        .base_pose(base)
        .build(world)
        .unwrap();
    let law = PdGravity::new(
        handles.robot().clone(),
        Matrix2::identity() * 400.0,
        DMatrix::identity(3, 3) * 0.5,
    )
    .unwrap();
    let target = Target::fixed(Vector2::from(TARGET)).unwrap();
    let control = ControlLoop::new(Controller::fixed(law), target, None).unwrap();
    ControllerPlugin::new(handles, control, 1, &world.bodies).unwrap()
}

/// `|X - X_d|` after 2 s, calling `between` before every step.
fn final_error(base: BasePose, between: &mut dyn FnMut(&mut PhysicsWorld)) -> f64 {
    let mut world = world();
    let mut plugin = plugin(&mut world, base);
    for _ in 0..2000 {
        between(&mut world);
        plugin.step(&mut world).unwrap();
    }
    (plugin.sensors().x - Vector2::from(TARGET)).norm()
}

/// The reference: an unturned base, nobody else touching the bodies (16 um after 2 s).
const UNTURNED_ERROR: f64 = 1.6e-5;

#[test]
fn an_unturned_base_settles_as_the_readme_says() {
    let e = final_error(BasePose::default(), &mut |_| {});
    common::assert_band("unturned: |X~| after 2 s (m)", e, UNTURNED_ERROR, 3.0);
}

#[test]
fn a_turned_base_gets_gravity_in_its_own_frame() {
    // Before the builder turned the world's gravity into the robot frame this ended 18 mm off.
    let base = BasePose::new([0.4, 0.1], 0.5).unwrap();
    let e = final_error(base, &mut |_| {});
    common::assert_band(
        "turned by 0.5 rad: |X~| after 2 s (m)",
        e,
        UNTURNED_ERROR,
        3.0,
    );
    let mut world = world();
    let p = plugin(&mut world, base);
    let g = p.handles().robot().gravity();
    let (s, c) = 0.5f64.sin_cos();
    // World gravity (0, -9.8) seen from a frame turned by +0.5 rad.
    let expect = [-9.8 * s, -9.8 * c];
    assert!(
        (g[0] - expect[0]).abs() < 1e-5 && (g[1] - expect[1]).abs() < 1e-5,
        "{g:?}"
    );
}

#[test]
fn a_user_resetting_every_torque_before_each_step_changes_nothing() {
    // Before torques were applied only for the plugin's own step this ended 66 mm off.
    let reference = final_error(BasePose::default(), &mut |_| {});
    let e = final_error(BasePose::default(), &mut |w| {
        for (_, b) in w.bodies.iter_mut() {
            b.reset_torques(true);
        }
    });
    assert_eq!(e, reference, "reset_torques between steps must not matter");
}

#[test]
fn a_users_own_torque_on_a_link_is_kept_and_acts() {
    let mut world = world();
    let mut p = plugin(&mut world, BasePose::default());
    let link = p.handles().links()[1].0;
    world.bodies[link].add_torque(0.05, true);
    for _ in 0..500 {
        p.step(&mut world).unwrap();
    }
    // The user's torque is left on the body between steps exactly as it was: the plugin puts
    // back what it found rather than subtracting its own ~1 N m in f32.
    let left = world.bodies[link].user_torque();
    assert_eq!(left, 0.05, "user torque now {left}");
    // And it acted: the end effector is pushed off where the law alone would hold it.
    let pushed = (p.sensors().x - Vector2::from(TARGET)).norm();
    let alone = final_error(BasePose::default(), &mut |_| {});
    assert!(pushed > 10.0 * alone, "pushed {pushed} m vs {alone} m");
}

#[test]
fn the_plugin_keeps_its_own_clock_from_the_worlds_dt() {
    let mut world = world();
    world.integration_parameters.dt = 2e-3;
    let mut p = plugin(&mut world, BasePose::default());
    for _ in 0..250 {
        p.step_at(&mut world, 2e-3).unwrap();
    }
    assert_eq!(p.steps(), 250);
    assert!((p.time() - 0.5).abs() < 1e-12, "t = {}", p.time());
    // The f32 world stores a rounded dt; `step` uses what the world holds.
    p.step(&mut world).unwrap();
    assert!((p.time() - 0.5 - world.integration_parameters.dt as f64).abs() < 1e-12);
}

#[test]
fn remove_takes_the_robot_out_and_keeps_the_users_bodies() {
    let mut world = world();
    let mine = world.bodies.insert(RigidBodyBuilder::dynamic());
    let mut p = plugin(&mut world, BasePose::default());
    p.step(&mut world).unwrap();
    // Yours, the ground, a fixed root for branches 2 and 3 (one multibody each), six links.
    assert_eq!(world.bodies.len(), 10);
    assert_eq!(world.impulse_joints.len(), 2);
    let control = p.remove(&mut world);
    assert_eq!(control.stats().samples, 1);
    assert_eq!(world.bodies.len(), 1);
    assert!(world.bodies.get(mine).is_some());
    assert_eq!(world.colliders.len(), 0);
    assert_eq!(world.impulse_joints.len(), 0);
    world.step();
}

#[test]
fn ground_and_base_pose_together_are_refused() {
    let mut world = world();
    let body = world.bodies.insert(RigidBodyBuilder::fixed());
    let e = RobotBuilder::new(Robot::paper(), Vector2::new(0.147, 0.218))
        .base_pose(BasePose::new([0.4, 0.1], 0.0).unwrap())
        .ground(body)
        .build(&mut world)
        .unwrap_err();
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "base_pose",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(world.bodies.len(), 1, "nothing inserted");
}

#[test]
fn bad_builder_and_plugin_settings_are_typed_errors() {
    let mut world = world();
    let build = |b: RobotBuilder, w: &mut PhysicsWorld| b.build(w).unwrap_err();
    let x0 = Vector2::new(0.147, 0.218);
    let e = build(
        RobotBuilder::new(Robot::paper(), x0).link_radius(-1.0),
        &mut world,
    );
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "link_radius",
                ..
            }
        ),
        "{e}"
    );
    let e = build(
        RobotBuilder::new(Robot::paper(), Vector2::new(5.0, 5.0)),
        &mut world,
    );
    assert!(matches!(e, EngineError::Model(_)), "{e}");
    let e = build(
        RobotBuilder::new(Robot::paper(), x0).ground(RigidBodyHandle::from_raw_parts(99, 0)),
        &mut world,
    );
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "ground",
                ..
            }
        ),
        "{e}"
    );
    assert!(BasePose::new([f64::NAN, 0.0], 0.0).is_err());
    // A plugin with no control period, or a law for another robot.
    let handles = RobotBuilder::new(Robot::paper(), x0)
        .build(&mut world)
        .unwrap();
    let five_bar = parallel_npd::control::ZeroTorque::new(2);
    let target = Target::fixed(x0).unwrap();
    let control = ControlLoop::new(Controller::fixed(five_bar), target.clone(), None).unwrap();
    let e = ControllerPlugin::new(handles.clone(), control, 1, &world.bodies)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "control",
                ..
            }
        ),
        "{e}"
    );
    let three = parallel_npd::control::ZeroTorque::new(3);
    let control = ControlLoop::new(Controller::fixed(three), target, None).unwrap();
    let e = ControllerPlugin::new(handles, control, 0, &world.bodies)
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "period_steps",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn the_plugins_halves_out_of_order_are_errors() {
    let mut world = world();
    let mut p = plugin(&mut world, BasePose::default());
    let e = p.after_step(&mut world.bodies).unwrap_err();
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "after_step",
                ..
            }
        ),
        "{e}"
    );
    p.before_step(&mut world.bodies, 1e-3).unwrap();
    let e = p.before_step(&mut world.bodies, 1e-3).unwrap_err();
    assert!(
        matches!(
            e,
            EngineError::Setting {
                field: "before_step",
                ..
            }
        ),
        "{e}"
    );
    // The first call still stands: its step completes and the torque comes off again.
    world.step();
    p.after_step(&mut world.bodies).unwrap();
    let link = p.handles().links()[0].0;
    assert_eq!(world.bodies[link].user_torque(), 0.0);
    assert_eq!(p.steps(), 1);
}
