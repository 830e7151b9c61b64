//! The drop-in API in a user's world, on every kind of robot from one body (the paper robot and
//! the 3-RRR platform): gravity taken from the world and turned into the robot frame, torques
//! that survive a user's `reset_torques` and leave the user's own torques alone, the plugin's
//! own clock, the robot taken out again; and conflicting options refused.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use crate::common::{self, TestKind, pd_gravity_towards};
use nalgebra::{SVector, Vector2};
use parallel_npd::control::{ControlLoop, Controller, Target};
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{
    BasePose, BuiltRobot, ControllerPlugin, EngineError, JointModel, RobotBuilder,
};
use parallel_npd::robot::{PlatformRobot, Robot};

fn world() -> PhysicsWorld {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.8);
    world.integration_parameters.dt = 1e-3;
    world
}

/// The kind's first preset at its start, built at `base` into `world` under PD + gravity
/// towards its goal (the law built from the robot as built: the world's gravity in its frame).
fn plugin<R: TestKind<D>, const D: usize>(
    world: &mut PhysicsWorld,
    base: BasePose,
) -> ControllerPlugin<R::Handles, D> {
    let (_, robot) = R::presets().remove(0);
    let (x0, goal) = robot.start_and_goal();
    let handles = robot
        .build_in_world((&x0, &SVector::zeros()), base, JointModel::default(), world)
        .unwrap();
    let control = pd_gravity_towards(handles.robot(), goal);
    ControllerPlugin::new(handles, control, 1, &world.bodies).unwrap()
}

/// The position error `|(x~, y~)|` after 2 s, calling `between` before every step.
fn final_error<R: TestKind<D>, const D: usize>(
    base: BasePose,
    between: &mut dyn FnMut(&mut PhysicsWorld),
) -> f64 {
    let mut world = world();
    let mut plugin = plugin::<R, D>(&mut world, base);
    for _ in 0..2000 {
        between(&mut world);
        plugin.step(&mut world).unwrap();
    }
    let goal = R::presets()[0].1.start_and_goal().1;
    let x = plugin.sensors().x;
    (goal[0] - x[0]).hypot(goal[1] - x[1])
}

/// The reference: an unturned base, nobody else touching the bodies (measured 4.6e-6 m on the
/// paper robot, 4.3e-6 m on the 3-RRR after 2 s; 3.4e-7 and 1.8e-6 m with the `f64` engine).
fn unturned_error<R: TestKind<D>, const D: usize>() -> f64 {
    final_error::<R, D>(BasePose::default(), &mut |_| {})
}

#[test]
fn an_unturned_base_settles() {
    let [point, platform] = if cfg!(feature = "f64") {
        [3.4e-7, 1.8e-6]
    } else {
        [4.6e-6, 4.3e-6]
    };
    common::assert_band(
        "paper: |X~| after 2 s (m)",
        unturned_error::<Robot, 2>(),
        point,
        3.0,
    );
    let e = unturned_error::<PlatformRobot, 3>();
    common::assert_band("3-RRR: |X~| after 2 s (m)", e, platform, 3.0);
}

/// `measured`: the error after 2 s on the turned base, m.
fn turned_base_gets_gravity_in_its_frame<R: TestKind<D>, const D: usize>(measured: f64) {
    // Before the builder turned the world's gravity into the robot frame the paper robot ended
    // 18 mm off.
    let base = BasePose::new([0.4, 0.3], 0.5).unwrap();
    let turned = final_error::<R, D>(base, &mut |_| {});
    common::assert_band(
        "turned by 0.5 rad: |X~| after 2 s (m)",
        turned,
        measured,
        3.0,
    );
    let mut world = world();
    let p = plugin::<R, D>(&mut world, base);
    let g = p.handles().robot().gravity_vec();
    let (s, c) = 0.5f64.sin_cos();
    // World gravity (0, -9.8) seen from a frame turned by +0.5 rad.
    let expect = [-9.8 * s, -9.8 * c];
    assert!(
        (g[0] - expect[0]).abs() < 1e-5 && (g[1] - expect[1]).abs() < 1e-5,
        "{g:?}"
    );
}

#[test]
fn a_turned_base_gets_gravity_in_its_own_frame() {
    // Measured 1.4e-6 m (paper) and 2.2e-6 m (3-RRR): the f32 rounding of a turned frame; with
    // the `f64` engine the unturned figures, 3.4e-7 and 1.8e-6 m.
    let [point, platform] = if cfg!(feature = "f64") {
        [3.4e-7, 1.8e-6]
    } else {
        [1.4e-6, 2.2e-6]
    };
    turned_base_gets_gravity_in_its_frame::<Robot, 2>(point);
    turned_base_gets_gravity_in_its_frame::<PlatformRobot, 3>(platform);
}

fn resetting_torques_changes_nothing<R: TestKind<D>, const D: usize>() {
    // Before torques were applied only for the plugin's own step this ended 66 mm off.
    let reference = unturned_error::<R, D>();
    let e = final_error::<R, D>(BasePose::default(), &mut |w| {
        for (_, b) in w.bodies.iter_mut() {
            b.reset_torques(true);
        }
    });
    assert_eq!(e, reference, "reset_torques between steps must not matter");
}

#[test]
fn a_user_resetting_every_torque_before_each_step_changes_nothing() {
    resetting_torques_changes_nothing::<Robot, 2>();
    resetting_torques_changes_nothing::<PlatformRobot, 3>();
}

fn users_torque_is_kept<R: TestKind<D>, const D: usize>() {
    let mut world = world();
    let mut p = plugin::<R, D>(&mut world, BasePose::default());
    let link = R::base_link(p.handles(), 1);
    world.bodies[link].add_torque(0.05, true);
    for _ in 0..500 {
        p.step(&mut world).unwrap();
    }
    // The user's torque is left on the body between steps exactly as it was: the plugin puts
    // back what it found rather than subtracting its own ~1 N m in f32.
    let left = world.bodies[link].user_torque();
    assert_eq!(left, 0.05, "user torque now {left}");
    // And it acted: the end effector is pushed off where the law alone would hold it.
    let goal = R::presets()[0].1.start_and_goal().1;
    let x = p.sensors().x;
    let pushed = (goal[0] - x[0]).hypot(goal[1] - x[1]);
    let alone = unturned_error::<R, D>();
    assert!(pushed > 10.0 * alone, "pushed {pushed} m vs {alone} m");
}

#[test]
fn a_users_own_torque_on_a_link_is_kept_and_acts() {
    users_torque_is_kept::<Robot, 2>();
    users_torque_is_kept::<PlatformRobot, 3>();
}

fn own_clock<R: TestKind<D>, const D: usize>() {
    let mut world = world();
    world.integration_parameters.dt = 2e-3;
    let mut p = plugin::<R, D>(&mut world, BasePose::default());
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
fn the_plugin_keeps_its_own_clock_from_the_worlds_dt() {
    own_clock::<Robot, 2>();
    own_clock::<PlatformRobot, 3>();
}

/// The robot in a world with a body of the user's, stepped once and removed: the bodies and
/// impulse joints it had, then only the user's body left.
fn removed<R: TestKind<D>, const D: usize>() -> (usize, usize) {
    let mut world = world();
    let mine = world.bodies.insert(RigidBodyBuilder::dynamic());
    let mut p = plugin::<R, D>(&mut world, BasePose::default());
    p.step(&mut world).unwrap();
    let had = (world.bodies.len(), world.impulse_joints.len());
    let control = p.remove(&mut world);
    assert_eq!(control.stats().samples, 1);
    assert_eq!(world.bodies.len(), 1);
    assert!(world.bodies.get(mine).is_some());
    assert_eq!(world.colliders.len(), 0);
    assert_eq!(world.impulse_joints.len(), 0);
    world.step();
    had
}

#[test]
fn remove_takes_the_robot_out_and_keeps_the_users_bodies() {
    // Yours, the ground, a fixed root for branches 2 and 3 (one multibody each), six links;
    // the platform robot's platform besides. Two impulse joints close branches 2 and 3.
    assert_eq!(removed::<Robot, 2>(), (10, 2));
    assert_eq!(removed::<PlatformRobot, 3>(), (11, 2));
}

fn halves_out_of_order<R: TestKind<D>, const D: usize>() {
    let mut world = world();
    let mut p = plugin::<R, D>(&mut world, BasePose::default());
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
    let link = R::base_link(p.handles(), 0);
    assert_eq!(world.bodies[link].user_torque(), 0.0);
    assert_eq!(p.steps(), 1);
}

#[test]
fn the_plugins_halves_out_of_order_are_errors() {
    halves_out_of_order::<Robot, 2>();
    halves_out_of_order::<PlatformRobot, 3>();
}

#[test]
fn ground_and_base_pose_together_are_refused() {
    refused_together::<Robot, 2>();
    refused_together::<PlatformRobot, 3>();
}

fn refused_together<R: TestKind<D>, const D: usize>() {
    let mut world = world();
    let body = world.bodies.insert(RigidBodyBuilder::fixed());
    let (_, robot) = R::presets().remove(0);
    let e = RobotBuilder::new(robot, robot_start::<R, D>())
        .base_pose(BasePose::new([0.4, 0.1], 0.0).unwrap())
        .ground(body)
        .build(&mut world)
        .err()
        .unwrap();
    assert_setting(&e, "base_pose");
    assert_eq!(world.bodies.len(), 1, "nothing inserted");
}

/// The kind's first preset's start.
fn robot_start<R: TestKind<D>, const D: usize>() -> SVector<f64, D> {
    R::presets().remove(0).1.start_and_goal().0
}

fn assert_setting(e: &EngineError, name: &str) {
    assert!(
        matches!(e, EngineError::Setting { field, .. } if *field == name),
        "{e}"
    );
}

#[test]
fn bad_builder_and_plugin_settings_are_typed_errors() {
    bad_builder_settings::<Robot, 2>();
    bad_builder_settings::<PlatformRobot, 3>();
    bad_plugin_settings();
}

/// A bad link radius, a start out of reach or not finite, a ground not in the set: typed
/// errors naming the setting, nothing built.
fn bad_builder_settings<R: TestKind<D>, const D: usize>() {
    let mut world = world();
    let (_, robot) = R::presets().remove(0);
    let x0 = robot_start::<R, D>();
    let build = |b: RobotBuilder<R, D>, w: &mut PhysicsWorld| b.build(w).err().unwrap();
    let e = build(
        RobotBuilder::new(robot.clone(), x0).link_radius(-1.0),
        &mut world,
    );
    assert_setting(&e, "link_radius");
    let far = x0.map(|v| v + 5.0);
    let e = build(RobotBuilder::new(robot.clone(), far), &mut world);
    assert!(matches!(e, EngineError::Model(_)), "{e}");
    let e = build(
        RobotBuilder::new(robot.clone(), x0.map(|_| f64::NAN)),
        &mut world,
    );
    assert_setting(&e, "x0");
    let nowhere = RigidBodyHandle::from_raw_parts(99, 0);
    let e = build(RobotBuilder::new(robot, x0).ground(nowhere), &mut world);
    assert_setting(&e, "ground");
    assert_eq!(world.bodies.len(), 0, "nothing inserted");
}

/// A plugin with a law for another robot, or no control period.
fn bad_plugin_settings() {
    let mut world = world();
    let x0 = Vector2::new(0.147, 0.218);
    assert!(BasePose::new([f64::NAN, 0.0], 0.0).is_err());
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
