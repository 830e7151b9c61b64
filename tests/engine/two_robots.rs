//! Two robots, each under its own law, in one world the user steps with their own
//! `PhysicsPipeline::step` call, physics hooks and event handler, beside other bodies: each
//! plugin goes around that call with `before_step` / `after_step`, and each robot follows its
//! own analytic run within the published agreement bands; a point robot and a platform robot
//! share a world the same way.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use crate::common;

use common::{assert_band, pd_gravity_loop};
use nalgebra::Vector2;
use parallel_npd::control::ControlLoop;
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::engine::{BasePose, ControllerPlugin, RobotBuilder, Sets};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{AnalyticSim, Simulation};
use parallel_npd::scene;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::channel;

const DT: f64 = 1e-3;
const STEPS: usize = 2000;

/// Everything a rapier user owns, stepped by their own pipeline call.
struct UserWorld {
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
}

impl UserWorld {
    fn new() -> Self {
        let params = IntegrationParameters {
            dt: DT as Real,
            num_solver_iterations: 4,
            ..Default::default()
        };
        Self {
            gravity: Vector::new(0.0, -9.8),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        }
    }

    fn sets(&mut self) -> Sets<'_> {
        Sets {
            bodies: &mut self.bodies,
            colliders: &mut self.colliders,
            impulse_joints: &mut self.impulse_joints,
            multibody_joints: &mut self.multibody_joints,
        }
    }

    fn step(&mut self, hooks: &dyn PhysicsHooks, events: &dyn EventHandler) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            hooks,
            events,
        );
    }

    /// A floor far below the robots and boxes falling onto it; the last box is marked to fall
    /// through the floor by the user's contact filter.
    fn add_other_bodies(&mut self) -> ColliderHandle {
        let floor = self
            .bodies
            .insert(RigidBodyBuilder::fixed().translation(Vector::new(2.0, -1.0)));
        self.colliders.insert_with_parent(
            ColliderBuilder::cuboid(1.0, 0.05),
            floor,
            &mut self.bodies,
        );
        let mut ghost = None;
        for k in 0..3 {
            let b =
                RigidBodyBuilder::dynamic().translation(Vector::new(1.6 + 0.4 * k as Real, -0.5));
            let body = self.bodies.insert(b);
            let collider = ColliderBuilder::cuboid(0.05, 0.05)
                .active_events(ActiveEvents::COLLISION_EVENTS)
                .active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
            ghost = Some(
                self.colliders
                    .insert_with_parent(collider, body, &mut self.bodies),
            );
        }
        ghost.unwrap_or_else(ColliderHandle::invalid)
    }
}

/// The user's own hooks: the marked box never touches anything; every call is counted.
struct FallThrough {
    ghost: ColliderHandle,
    calls: AtomicUsize,
}

impl PhysicsHooks for FallThrough {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        self.calls.fetch_add(1, Ordering::Relaxed);
        let ghost = context.collider1 == self.ghost || context.collider2 == self.ghost;
        (!ghost).then_some(SolverFlags::COMPUTE_RIGID_IMPULSES)
    }
}

/// A robot built into the user's sets at `base`, under `control`, and what it needs for its
/// own analytic run: the description as built (gravity in its frame) and its start.
struct Placed {
    plugin: ControllerPlugin,
    robot: Robot,
    x0: Vector2<f64>,
    path: Vec<Vector2<f64>>,
}

fn place(
    world: &mut UserWorld,
    x0: Vector2<f64>,
    base: BasePose,
    law: fn(&Robot) -> ControlLoop,
) -> Placed {
    let gravity = Vector2::new(world.gravity.x as f64, world.gravity.y as f64);
    let handles = RobotBuilder::new(Robot::paper(), x0)
        .base_pose(base)
        .build_in(world.sets(), gravity)
        .unwrap();
    // The law is built from the description as built: the world's gravity in the robot frame.
    let robot = handles.robot().clone();
    let plugin = ControllerPlugin::new(handles, law(&robot), 1, &world.bodies).unwrap();
    Placed {
        path: vec![plugin.sensors().x],
        plugin,
        robot,
        x0,
    }
}

/// `X` after every step of the analytic model under `control` from `x0`.
fn analytic_path(robot: &Robot, control: ControlLoop, x0: Vector2<f64>) -> Vec<Vector2<f64>> {
    let mut sim = AnalyticSim::new(robot.clone(), control, x0, Vector2::zeros(), DT, 1).unwrap();
    let mut path = vec![sim.x()];
    for _ in 0..STEPS {
        sim.step().unwrap();
        path.push(sim.x());
    }
    path
}

fn max_distance(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// The tuned neural PD of `scenes/tuned.toml` (its gains, network and target) for `robot`: the
/// scene with the gravity of the robot as built (the f32 world's, in its frame).
fn neural_pd(robot: &Robot) -> ControlLoop {
    let mut s = tuned().scene().clone();
    s.robot.gravity = Some(robot.gravity());
    let p = scene::Prepared::new(s).unwrap();
    assert_eq!(robot, p.robot());
    p.controller().unwrap()
}

fn tuned() -> scene::Prepared {
    scene::load_as::<Robot, 2>(std::path::Path::new("scenes/tuned.toml")).unwrap()
}

#[test]
fn two_robots_in_one_user_world_each_follow_their_own_analytic_run() {
    let mut world = UserWorld::new();
    let ghost = world.add_other_bodies();
    let mut robots = [
        place(&mut world, tuned().x0(), BasePose::default(), neural_pd),
        // The second stands turned by 0.3 rad: its law compensates gravity in its own frame.
        place(
            &mut world,
            Vector2::new(0.147, 0.218),
            BasePose::new([0.6, 0.0], 0.3).unwrap(),
            pd_gravity_loop,
        ),
    ];
    let hooks = FallThrough {
        ghost,
        calls: AtomicUsize::new(0),
    };
    let (collisions, collision_events) = channel();
    let (forces, _) = channel();
    let (tears, _) = channel();
    let events = ChannelEventCollector::new(collisions, forces, tears);
    for _ in 0..STEPS {
        for r in &mut robots {
            r.plugin.before_step(&mut world.bodies, DT).unwrap();
        }
        world.step(&hooks, &events);
        for r in &mut robots {
            let x = r.plugin.after_step(&mut world.bodies).unwrap().x;
            r.path.push(x);
        }
    }
    // The user's hooks and event handler ran: boxes met the floor, the marked one fell through.
    assert!(
        hooks.calls.load(Ordering::Relaxed) > 0,
        "the contact filter never ran"
    );
    assert!(
        collision_events.try_iter().count() >= 2,
        "no collision events"
    );
    let ghost_y = world.colliders[ghost].position().translation.y;
    assert!(ghost_y < -1.5, "the filtered box stopped at y = {ghost_y}");
    let reference = analytic_path(&robots[0].robot, neural_pd(&robots[0].robot), robots[0].x0);
    let dx = max_distance(&robots[0].path, &reference);
    // The tuned neural PD's 5 cm approach, 2 s (the 10 s schedule of tests/engine/agreement.rs
    // is 0.17 mm).
    assert_band("neural PD robot: max |dX| (m)", dx, 1.4e-4, 3.0);
    let reference = analytic_path(
        &robots[1].robot,
        pd_gravity_loop(&robots[1].robot),
        robots[1].x0,
    );
    let dx = max_distance(&robots[1].path, &reference);
    // The README's PD + exact gravity row, 2 s at dt = 1 ms.
    assert_band("PD + gravity robot: max |dX| (m)", dx, 4.3e-6, 3.0);
}

/// A point robot and a platform robot in the same user world, each built into the user's sets
/// by its own builder and run by its own plugin around the user's one pipeline step: each
/// follows its own analytic run as closely as it does alone (tests/engine/agreement.rs).
#[test]
fn a_point_robot_and_a_platform_robot_share_one_user_world() {
    use nalgebra::Vector3;
    use parallel_npd::engine::PlatformBuilder;
    use parallel_npd::robot::PlatformRobot;
    let mut world = UserWorld::new();
    let gravity = Vector2::new(world.gravity.x as f64, world.gravity.y as f64);
    let mut point = place(
        &mut world,
        Vector2::new(0.147, 0.218),
        BasePose::default(),
        pd_gravity_loop,
    );
    let x0 = Vector3::zeros();
    let handles = PlatformBuilder::new(PlatformRobot::four_rrr(), x0)
        .base_pose(BasePose::new([0.8, 0.2], 0.0).unwrap())
        .build_in(world.sets(), gravity)
        .unwrap();
    let platform_robot = handles.robot().clone();
    let goal = Vector3::new(0.005, -0.003, 0.05);
    let law = || common::pd_gravity_towards(&platform_robot, goal);
    let mut platform = ControllerPlugin::new(handles, law(), 1, &world.bodies).unwrap();
    let mut platform_path = vec![platform.sensors().x];
    let hooks = ();
    let events = ();
    for _ in 0..STEPS {
        point.plugin.before_step(&mut world.bodies, DT).unwrap();
        platform.before_step(&mut world.bodies, DT).unwrap();
        world.step(&hooks, &events);
        point
            .path
            .push(point.plugin.after_step(&mut world.bodies).unwrap().x);
        platform_path.push(platform.after_step(&mut world.bodies).unwrap().x);
    }
    let reference = analytic_path(&point.robot, pd_gravity_loop(&point.robot), point.x0);
    let dx = max_distance(&point.path, &reference);
    assert_band("point robot: max |dX| (m)", dx, 4.3e-6, 3.0);
    let mut sim =
        AnalyticSim::new(platform_robot.clone(), law(), x0, Vector3::zeros(), DT, 1).unwrap();
    let mut worst: f64 = 0.0;
    for (k, engine) in platform_path.iter().enumerate() {
        if k > 0 {
            sim.step().unwrap();
        }
        let x = sim.x();
        worst = worst.max((engine[0] - x[0]).hypot(engine[1] - x[1]));
    }
    // Measured 6.2e-6 m over 2 s at 1 ms: the 4-RRR alone under PD + gravity agrees as well
    // (9.0e-6 m with its softer damping in tests/engine/agreement.rs).
    assert_band("platform robot: max |dX| (m)", worst, 6.2e-6, 3.0);
}
