//! An ordinary rapier scene (ground, a few boxes, a ball that falls onto the robot) into which
//! the paper's robot and the tuned neural PD are inserted at an offset base pose.
//!
//! `cargo run --release --example drop_into_scene`

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, NeuralPd, NeuralPdGains, RbfNetwork, Target};
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{BasePose, ControllerPlugin, RobotBuilder};
use parallel_npd::robot::Robot;

fn main() -> anyhow::Result<()> {
    // The user's world: gravity, ground, boxes and a ball.
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.8);
    world.integration_parameters.dt = 1e-3;
    world.integration_parameters.num_solver_iterations = 4;
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(2.0, 0.5).translation(Vector::new(0.0, -0.5)),
        ground,
        &mut world.bodies,
    );
    for k in 0..3 {
        let b = world.bodies.insert(
            RigidBodyBuilder::dynamic().translation(Vector::new(-0.6 + 0.15 * k as Real, 0.05)),
        );
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.05, 0.05).density(500.0),
            b,
            &mut world.bodies,
        );
    }
    let base = BasePose {
        translation: [0.4, 0.1],
        angle: 0.0,
    };
    // A 40 g ball dropped from above the end effector.
    let x0 = Vector2::new(0.147, 0.218);
    let above = base.to_world(&Vector2::new(0.1, 0.45));
    let ball = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(above[0] as Real, above[1] as Real))
            .ccd_enabled(true),
    );
    world.colliders.insert_with_parent(
        ColliderBuilder::ball(0.015).mass(0.04),
        ball,
        &mut world.bodies,
    );

    // The robot and its controller, dropped in.
    let robot = Robot::paper();
    let handles = RobotBuilder::new(robot.clone(), x0).base_pose(base).build(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.impulse_joints,
        &mut world.multibody_joints,
    )?;
    let gains = NeuralPdGains {
        kp: Matrix2::identity() * 400.0,
        kd: DMatrix::identity(3, 3) * 0.5,
        kv: DMatrix::identity(9, 9) * 20.0,
        kappa1: 0.1,
        kappa2: 0.3,
        mu: 2.0,
    };
    let target = Target::fixed(Vector2::new(0.1, 0.24));
    let law = NeuralPd::new(
        gains,
        RbfNetwork::diagonal(6, 8, 10.0, 5.0, 3)?,
        robot,
        target,
    );
    let mut plugin = ControllerPlugin::new(handles, ControlLoop::new(Box::new(law), None), 1);

    let mut worst_gap = 0.0f64;
    let mut min_ball_height = f64::INFINITY;
    for step in 0..4000 {
        let t = step as f64 * 1e-3;
        plugin.before_step(&mut world.bodies, t, 1e-3)?;
        world.step();
        let s = plugin.sense(&world.bodies);
        worst_gap = worst_gap.max(s.loop_gap);
        min_ball_height = min_ball_height.min(world.bodies[ball].translation().y as f64);
        if step % 500 == 0 {
            println!(
                "t = {t:4.1} s  X = ({:.4}, {:.4}) m  |X~| = {:.2e} m  ball y = {:.3} m",
                s.x[0],
                s.x[1],
                (Vector2::new(0.1, 0.24) - s.x).norm(),
                world.bodies[ball].translation().y
            );
        }
    }
    let s = plugin.sense(&world.bodies);
    println!(
        "final |X~| = {:.2e} m, worst loop gap = {worst_gap:.2e} m, lowest ball height = {min_ball_height:.3} m",
        (Vector2::new(0.1, 0.24) - s.x).norm()
    );
    println!(
        "saturation events: {}",
        plugin.control().stats().saturated_samples
    );
    Ok(())
}
