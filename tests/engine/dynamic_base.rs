//! A robot of either kind on a dynamic base the caller owns: the multibody is rooted at it, the
//! active torques' reactions act on it, so with no external load the total angular momentum
//! stays zero, and the sensors read the end effector (the platform) in the base's frame.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use crate::common::{self, TestKind};
use nalgebra::Vector2;
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{BuiltRobot, ControllerPlugin, RobotBuilder};
use parallel_npd::robot::{PlatformRobot, Robot};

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
    floating_base(&Robot::paper());
    floating_base(&PlatformRobot::three_rrr());
    floating_base(&PlatformRobot::four_rrr());
}

/// `robot` on a 3 kg, 0.05 kg m^2 body floating without gravity (its centre of mass at the
/// centroid of the base points), PD + gravity taking it 1 cm (and a platform 0.05 rad) away.
fn floating_base<R: TestKind<D>, const D: usize>(robot: &R) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    world.integration_parameters.dt = 1e-3;
    let n = robot.n() as f64;
    let centroid = robot
        .branches()
        .iter()
        .fold(Vector2::zeros(), |c, b| c + Vector2::from(b.base) / n);
    let com = Vector::new(centroid.x as Real, centroid.y as Real);
    let base = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.3, 0.2))
            .additional_mass_properties(MassProperties::new(com, 3.0, 0.05))
            .can_sleep(false),
    );
    let (x0, target) = robot.start_and_goal();
    let handles = RobotBuilder::new(robot.clone(), x0)
        .ground(base)
        .build(&mut world)
        .unwrap();
    let control = common::pd_gravity_towards(handles.robot(), target);
    let mut plugin = ControllerPlugin::new(handles, control, 1, &world.bodies).unwrap();
    let (mut worst_l, mut peak_tau, mut worst_gap) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..1500 {
        plugin.step(&mut world).unwrap();
        worst_l = worst_l.max(angular_momentum(&world.bodies).abs());
        let tau = plugin
            .control()
            .tau()
            .iter()
            .fold(0.0, |a, t| a.max(t.abs()));
        peak_tau = peak_tau.max(tau);
        worst_gap = worst_gap.max(plugin.sensors().loop_gap);
    }
    let s = *plugin.sensors();
    let turned = world.bodies[base].rotation().angle() as f64;
    let error = robot.task_norm(&(s.x - target));
    eprintln!(
        "{}: |L| <= {worst_l:.2e} N m s, peak torque {peak_tau:.3} N m, base turned \
         {turned:.2e} rad, error {error:.2e} m, gap {worst_gap:.1e} m",
        R::KIND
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
    // The robot reaches the target in the base's frame, the loops stay closed.
    assert!(error < 1e-4, "X = {:?}", s.x);
    assert!(worst_gap < 1.5e-6, "loop gap {worst_gap} m");
}
