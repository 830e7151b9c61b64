//! The robot on a dynamic base the caller owns: the multibody is rooted at it, the active
//! torques' reactions act on it, so with no external load the total angular momentum stays
//! zero, and the sensors read the end effector in the base's frame.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, PdGravity, Target};
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{ControllerPlugin, RobotBuilder};
use parallel_npd::robot::Robot;

/// Total angular momentum about the world origin, `sum m r x v + I w`.
fn angular_momentum(bodies: &RigidBodySet) -> f64 {
    bodies
        .iter()
        .filter(|(_, b)| b.is_dynamic())
        .map(|(_, b)| {
            let (r, v) = (b.center_of_mass(), b.linvel());
            let inertia = b.mass_properties().local_mprops.principal_inertia() as f64;
            b.mass() as f64 * (r.x as f64 * v.y as f64 - r.y as f64 * v.x as f64)
                + inertia * b.angvel() as f64
        })
        .sum()
}

#[test]
fn a_floating_base_takes_the_reaction_torques() {
    let robot = Robot::paper();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = 1e-3;
    // A 3 kg platform, 0.05 kg m^2, floating (no gravity, nothing else in the world).
    let base = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.3, 0.2))
            .additional_mass_properties(MassProperties::new(Vector::new(0.125, 0.2), 3.0, 0.05))
            .can_sleep(false),
    );
    let handles = RobotBuilder::new(robot.clone(), Vector2::new(0.147, 0.218))
        .ground(base)
        .build(&mut world)
        .unwrap();
    let target = Vector2::new(0.1, 0.24);
    let law = PdGravity::new(
        handles.robot().clone(),
        Matrix2::identity() * 100.0,
        DMatrix::identity(3, 3) * 0.2,
    )
    .unwrap();
    let control =
        ControlLoop::new(Controller::fixed(law), Target::fixed(target).unwrap(), None).unwrap();
    let mut plugin = ControllerPlugin::new(handles, control, 1, &world.bodies).unwrap();
    let (mut worst_l, mut peak_tau, mut worst_gap) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..1500 {
        plugin.step(&mut world).unwrap();
        worst_l = worst_l.max(angular_momentum(&world.bodies).abs());
        peak_tau = peak_tau.max(
            plugin
                .control()
                .tau()
                .iter()
                .fold(0.0, |a, t| a.max(t.abs())),
        );
        worst_gap = worst_gap.max(plugin.sensors().loop_gap);
    }
    let s = *plugin.sensors();
    let turned = world.bodies[base].rotation().angle() as f64;
    eprintln!(
        "|L| <= {worst_l:.2e} N m s, peak torque {peak_tau:.3} N m, base turned {turned:.2e} rad, X = {:?}",
        s.x
    );
    // The torques were real and the base moved in reaction...
    assert!(peak_tau > 0.1);
    assert!(turned.abs() > 1e-4, "the base did not turn ({turned} rad)");
    // ... while the total angular momentum stayed zero (an impulse of peak_tau over 1 s would be
    // that large: the reactions cancel it).
    assert!(
        worst_l < 1e-3 * peak_tau,
        "angular momentum reached {worst_l} N m s"
    );
    // The end effector reaches the target in the base's frame, the loops stay closed.
    assert!((s.x - target).norm() < 1e-3, "X = {:?}", s.x);
    assert!(worst_gap < 1e-5, "loop gap {worst_gap} m");
}
