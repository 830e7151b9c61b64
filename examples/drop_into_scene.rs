//! An ordinary rapier scene (ground, a few boxes, a ball that falls onto the robot) into which
//! the robot and its controller of a scene file are inserted at the scene's base pose: the
//! point robot of `scenes/drop_in.toml` by default, or any scene's, point or platform, written
//! once for both. The world is the user's: the crate only adds bodies to it and applies
//! torques each step.
//!
//! `cargo run --release --example drop_into_scene [SCENE]` (the test suite runs it on a point
//! and a platform scene; it needs no optional feature: `cargo run --release
//! --no-default-features --example drop_into_scene`). With the `rerun` feature it records the
//! whole world, every collider, into `out/drop_in.rrd` every 20 steps: `rerun out/drop_in.rrd`.

#![cfg_attr(feature = "f64", allow(clippy::unnecessary_cast))]

use nalgebra::Vector2;
use parallel_npd::engine::BuiltRobot;
use parallel_npd::engine::rapier::prelude::*;
use parallel_npd::scene::{Prepared, SceneRobot};
use std::path::Path;

/// What happened in the scene.
#[derive(Debug)]
pub struct Outcome {
    /// The position error `|(x_d - x, y_d - y)|` at the end, m.
    pub final_error_m: f64,
    /// Largest loop-closure gap, m.
    pub worst_loop_gap_m: f64,
    /// `|X_d - X|` when the ball was released, m.
    pub error_at_drop_m: f64,
    /// Largest `|X_d - X|` from the release on, m (how hard the ball hit).
    pub worst_error_after_drop_m: f64,
    /// When the ball first touched a robot link, s.
    pub impact_time_s: Option<f64>,
}

/// Builds the world around the scene `file` (relative to the package), runs it for the
/// scene's duration and reports.
pub fn run(file: &str, verbose: bool) -> Result<Outcome, Box<dyn std::error::Error>> {
    let scene = parallel_npd::scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file))?;
    parallel_npd::for_any_scene!(&scene, p => run_scene(p, verbose))
}

/// The user's world with the robot and controller of `prepared` dropped in: the same code for
/// every kind of robot.
fn run_scene<R: SceneRobot<D>, const D: usize>(
    prepared: &Prepared<R, D>,
    verbose: bool,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let sim = &prepared.scene().simulation;
    let dt = sim.dt;
    // The user's world: gravity, ground, boxes and a ball.
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.8);
    world.integration_parameters.dt = dt as Real;
    world.integration_parameters.num_solver_iterations = sim.solver_iterations;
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
    let base = prepared.scene().robot.base_pose;
    // A 100 g ball, dropped 25 cm above branch 2's distal link (7 cm beside the end effector)
    // once the robot has settled at the target.
    let target = prepared.target().at(0.0);
    let x_d = |t: f64| prepared.target().at(t);
    let above = base.to_world(&Vector2::new(target[0] + 0.07, target[1] + 0.25));
    let drop_time = 2.5;
    let mut ball = None;

    // The robot and its controller, dropped in.
    let mut plugin = prepared.insert_into(&mut world)?;
    let links = plugin.handles().colliders().to_vec();

    let mut out = Outcome {
        final_error_m: f64::NAN,
        worst_loop_gap_m: 0.0,
        error_at_drop_m: f64::NAN,
        worst_error_after_drop_m: 0.0,
        impact_time_s: None,
    };
    let steps = (sim.duration / dt).round() as usize;
    #[cfg(feature = "rerun")]
    let recorder = {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("out");
        std::fs::create_dir_all(&dir)?;
        parallel_npd::record::WorldRecorder::save(&dir.join("drop_in.rrd"))?
    };
    for _ in 0..steps {
        let t = plugin.time();
        if ball.is_none() && t >= drop_time {
            let b = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(above[0] as Real, above[1] as Real))
                    .ccd_enabled(true),
            );
            let c = world.colliders.insert_with_parent(
                ColliderBuilder::ball(0.015).mass(0.1),
                b,
                &mut world.bodies,
            );
            ball = Some((b, c));
        }
        let s = *plugin.step_at(&mut world, dt)?;
        #[cfg(feature = "rerun")]
        if plugin.steps() % 20 == 0 {
            recorder.log(&world, plugin.time())?;
        }
        let error = (x_d(t)[0] - s.x[0]).hypot(x_d(t)[1] - s.x[1]);
        out.worst_loop_gap_m = out.worst_loop_gap_m.max(s.loop_gap);
        if let Some((_, c)) = ball
            && out.impact_time_s.is_none()
            && links.iter().any(|&l| {
                world
                    .narrow_phase
                    .contact_pair(l, c)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        {
            out.impact_time_s = Some(t);
        }
        if ball.is_some() {
            if out.error_at_drop_m.is_nan() {
                out.error_at_drop_m = error;
            }
            out.worst_error_after_drop_m = out.worst_error_after_drop_m.max(error);
        }
        out.final_error_m = error;
        if verbose && plugin.steps() % 500 == 1 {
            println!(
                "t = {t:4.1} s  X = ({:.4}, {:.4}) m  |X~| = {error:.2e} m  ball: {}",
                s.x[0],
                s.x[1],
                ball.map_or("not yet dropped".into(), |(b, _)| format!(
                    "y = {:.3} m",
                    world.bodies[b].translation().y
                ))
            );
        }
    }
    #[cfg(feature = "rerun")]
    recorder.flush()?;
    if verbose {
        println!("{out:#?}");
        println!(
            "saturation events: {}",
            plugin.control().stats().saturated_samples
        );
    }
    Ok(out)
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/drop_in.toml".into());
    run(&file, true)?;
    Ok(())
}
