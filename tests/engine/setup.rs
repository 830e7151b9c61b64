//! Engine set-up checked in isolation, before any closed chain: a single link and a double
//! pendulum, built with the robot builder's own pieces, against their closed-form and analytic
//! motion. A failure here is an engine set-up mistake, not a model mistake.
#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use nalgebra::{Vector2, Vector4};
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{LinkSpec, RobotBuilder};
use parallel_npd::model::{OdeSystem, Rk4, branch_dynamics};
use parallel_npd::prelude::*;
use parallel_npd::robot::{Branch, Robot};
use std::f64::consts::PI;

const G: f64 = -parallel_npd::robot::STANDARD_GRAVITY[1];

/// A test link (not Table I's, whose links are a = 0.1 m, m = 0.5 kg): a = 0.2 m, a_c = 0.1 m,
/// m = 0.1 kg, I = 4e-4 kg m^2, so inertia about the centre dominates less than on the robot.
fn link() -> LinkSpec {
    LinkSpec {
        length: 0.2,
        com: 0.1,
        mass: 0.1,
        inertia: 4e-4,
    }
}

/// A world holding one link hinged at the origin at angle `theta0`, at rest.
struct OneLink {
    world: PhysicsWorld,
    body: RigidBodyHandle,
}

impl OneLink {
    fn new(theta0: f64, dt: f64) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -G as Real);
        world.integration_parameters.dt = dt as Real;
        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let (body, _) = link().insert(
            &mut world.bodies,
            &mut world.colliders,
            Vector2::zeros(),
            theta0,
            0.004,
            InteractionGroups::default(),
        );
        let joint = RevoluteJointBuilder::new()
            .local_anchor1(Vector::ZERO)
            .local_anchor2(Vector::ZERO);
        let h = world
            .multibody_joints
            .insert(ground, body, joint, true)
            .unwrap();
        let mb = world.multibody_joints.get_mut(h).unwrap().0;
        // Refresh the root's type (it reports free dofs until then), then write the hinge angle:
        // a multibody places its links from the joint coordinates, not from the body poses.
        mb.forward_kinematics(&world.bodies, true);
        assert_eq!(mb.ndofs(), 1);
        mb.apply_displacements(&[theta0 as Real]);
        mb.damping_mut().fill(0.0);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        Self { world, body }
    }
    fn angle(&self) -> f64 {
        self.world.bodies[self.body].rotation().angle() as f64
    }
    fn step(&mut self) {
        self.world.step();
    }
}

/// `theta'' = -m g c cos(theta) / (I + m c^2)`: the link about its hinge.
struct Pendulum;
impl OdeSystem for Pendulum {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
        let l = link();
        dy[0] = y[1];
        dy[1] = -l.mass * G * l.com * y[0].cos() / (l.inertia + l.mass * l.com * l.com);
        Ok(())
    }
}

#[test]
fn a_single_link_swings_with_the_closed_form_small_amplitude_period() {
    let l = link();
    let period = 2.0 * PI * ((l.inertia + l.mass * l.com * l.com) / (l.mass * G * l.com)).sqrt();
    let dt = 1e-4;
    let mut sim = OneLink::new(-PI / 2.0 + 0.01, dt);
    // Upward zero crossings of theta + pi/2, interpolated linearly.
    let mut crossings = vec![];
    let mut prev = sim.angle() + PI / 2.0;
    for k in 1..=(3.5 * period / dt) as usize {
        sim.step();
        let now = sim.angle() + PI / 2.0;
        if prev < 0.0 && now >= 0.0 {
            crossings.push(dt * (k as f64 - now / (now - prev)));
        }
        prev = now;
    }
    assert!(crossings.len() >= 3, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let rel = (measured - period).abs() / period;
    // A 0.01 rad amplitude lengthens the period by 6e-6 (amplitude correction theta0^2 / 16).
    assert!(rel < 1e-3, "period {measured} s against {period} s");
}

#[test]
fn a_single_link_released_near_horizontal_follows_the_pendulum_equation() {
    let dt = 1e-3;
    let theta0 = -0.3;
    let mut sim = OneLink::new(theta0, dt);
    let mut rk = Rk4::new(2);
    let mut y = [theta0, 0.0];
    let mut worst = 0.0f64;
    let mut lowest = 0.0f64;
    for k in 0..1000 {
        sim.step();
        // Ten RK4 substeps per engine step: the reference is exact to ~1e-12 rad.
        for j in 0..10 {
            rk.step(
                &mut Pendulum,
                (k * 10 + j) as f64 * dt / 10.0,
                &mut y,
                dt / 10.0,
            )
            .unwrap();
        }
        worst = worst.max((sim.angle() - y[0]).abs());
        lowest = lowest.min(y[0]);
    }
    // It really swung (down past the vertical) and symplectic Euler stays within 1 mrad.
    assert!(lowest < -2.5, "lowest angle {lowest}");
    assert!(
        worst < 1e-2 * 0.2,
        "engine and pendulum equation differ by {worst} rad"
    );
}

/// A branch's joint-space dynamics (eq. 1 with tau = 0): the analytic double pendulum.
struct DoublePendulum<'a> {
    branch: &'a Branch,
    gravity: Vector2<f64>,
}
impl OdeSystem for DoublePendulum<'_> {
    type Error = ();
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), ()> {
        let d = branch_dynamics(self.branch, y[0], y[1], y[2], y[3], &self.gravity);
        let qd = Vector2::new(y[2], y[3]);
        let qdd = d.m.cholesky().unwrap().solve(&(-d.c * qd - d.g));
        dy.copy_from_slice(Vector4::new(y[2], y[3], qdd[0], qdd[1]).as_slice());
        Ok(())
    }
}

/// Largest joint-angle difference between the engine's open branches and eq. 1 over
/// `duration` s at physics step `dt`, and the largest travel of a base joint.
fn double_pendulums(dt: f64, duration: f64) -> (f64, f64) {
    let robot = Robot::paper();
    let x0 = Vector2::new(0.147, 0.218);
    let q0 = robot.ik(&x0).unwrap();
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -G as Real);
    world.integration_parameters.dt = dt as Real;
    let handles = RobotBuilder::new(robot.clone(), x0)
        .open_chain(true)
        .build(&mut world)
        .unwrap();
    assert!(handles.closures().is_empty());
    let mut y: Vec<[f64; 4]> = (0..robot.n())
        .map(|i| [q0.theta(i), q0.phi(i), 0.0, 0.0])
        .collect();
    let mut rk = Rk4::new(4);
    let mut last = None;
    let (mut worst, mut travel) = (0.0f64, 0.0f64);
    let h = 1e-4;
    let per_step = (dt / h).round() as usize;
    for k in 0..(duration / dt).round() as usize {
        world.step();
        let reading = handles.read_sensors(&world.bodies, last.as_ref()).unwrap();
        let q = reading.q;
        last = Some(reading);
        for (i, yi) in y.iter_mut().enumerate() {
            let mut sys = DoublePendulum {
                branch: &robot.branches()[i],
                gravity: robot.gravity_vec(),
            };
            for j in 0..per_step {
                rk.step(&mut sys, (k * per_step + j) as f64 * h, yi, h)
                    .unwrap();
            }
            worst = worst
                .max((q.theta(i) - yi[0]).abs())
                .max((q.phi(i) - yi[1]).abs());
            travel = travel.max((yi[0] - q0.theta(i)).abs());
        }
    }
    (worst, travel)
}

#[test]
fn open_branches_are_double_pendulums_matching_eq_1() {
    // Three free double pendulums falling from the paper's X(t0) for 0.2 s: large motion (they
    // whirl chaotically later, which amplifies any step error, so the window stops before).
    let (coarse, travel) = double_pendulums(1e-3, 0.2);
    let (fine, _) = double_pendulums(1e-4, 0.2);
    eprintln!(
        "open branches: {coarse:.3e} rad at 1 ms, {fine:.3e} rad at 0.1 ms, travel {travel:.2} rad"
    );
    assert!(travel > 1.0, "the branches barely moved ({travel} rad)");
    assert!(
        coarse < 0.02,
        "engine and eq. 1 differ by {coarse} rad at 1 ms"
    );
    // The engine's first-order error: ten times smaller steps, several times smaller error.
    assert!(
        fine < coarse / 5.0,
        "{fine} rad at 0.1 ms against {coarse} rad at 1 ms"
    );
}

#[test]
fn the_platform_builder_places_the_platform_and_closes_every_branch() {
    use nalgebra::Vector3;
    use parallel_npd::engine::{JointModel, PlatformBuilder};
    use parallel_npd::robot::PlatformRobot;
    for robot in [PlatformRobot::three_rrr(), PlatformRobot::four_rrr()] {
        let n = robot.n();
        let mut world = parallel_npd::engine::rapier::prelude::PhysicsWorld::new();
        let x0 = Vector3::new(0.01, -0.005, 0.1);
        let impulse = PlatformBuilder::new(robot.clone(), x0)
            .joints(JointModel::Impulse)
            .build(&mut world)
            .unwrap();
        assert_eq!(impulse.closures().len(), n);
        impulse.remove(&mut world);
        assert_eq!(world.bodies.len(), 0, "n = {n}: everything removed");
        let h = PlatformBuilder::new(robot.clone(), x0)
            .build(&mut world)
            .unwrap();
        let r = h.read_sensors(&world.bodies, None).unwrap();
        assert!((r.x - x0).amax() < 1e-6, "n = {n}: {:?}", r.x);
        assert!(r.loop_gap < 1e-6, "n = {n}: gap {}", r.loop_gap);
        // Branch 1 carries the platform in its multibody; the others close on it.
        assert_eq!(h.closures().len(), n - 1);
        let q = robot.ik(&x0).unwrap();
        for i in 0..n {
            assert!((r.q.theta(i) - q.theta(i)).abs() < 1e-6, "n = {n}");
        }
        // One multibody per branch, each on its own fixed root: a ground, n - 1 more roots,
        // 2n links and the platform; in one tree the extra roots go.
        assert_eq!(world.bodies.len(), 1 + (n - 1) + 2 * n + 1);
        h.remove(&mut world);
        let tree = PlatformBuilder::new(robot.clone(), x0)
            .split_branches(false)
            .build(&mut world)
            .unwrap();
        assert_eq!(world.bodies.len(), 1 + 2 * n + 1);
        let r = tree.read_sensors(&world.bodies, None).unwrap();
        assert!(
            (r.x - x0).amax() < 1e-6 && r.loop_gap < 1e-6,
            "n = {n}: {r:?}"
        );
        tree.remove(&mut world);
        assert_eq!(world.bodies.len(), 0);
    }
}
