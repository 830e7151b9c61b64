//! The engine's accuracy-cost over the joint model (multibody or impulse joints for the open
//! chain) and rapier's solver settings: iterations (substeps), internal PGS iterations,
//! stabilization iterations and warm-started joints, on the two verification cases (PD + exact
//! gravity 2 s, the weak-spring swing 1 s; dt = 1 ms), and the PD + gravity case at dt = 0.1 ms
//! (where f32 rounding shows).
//!
//! `cargo run --release --example solver_settings`

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::engine::{BasePose, JointModel};
use parallel_npd::robot::Robot;
use parallel_npd::runner::{AnalyticSim, EngineConfig, EngineSim, Simulation, Trace};
use parallel_npd::verify::compare_traces;
use std::time::Instant;

fn x0() -> Vector2<f64> {
    Vector2::new(0.147, 0.218)
}

fn pd_gravity() -> ControlLoop {
    let law = PdGravity::new(
        Robot::paper(),
        Matrix2::identity() * 15.0,
        DMatrix::identity(3, 3) * 0.5,
    )
    .expect("valid gains");
    let target = Target::fixed(Vector2::new(0.1, 0.24)).expect("finite");
    ControlLoop::new(Controller::fixed(law), target, None).expect("three actuators")
}

fn swing() -> ControlLoop {
    let law = JointPd::spring(Robot::paper(), 3.0, 0.01).expect("valid gains");
    let target = Target::fixed(x0()).expect("finite");
    ControlLoop::new(Controller::fixed(law), target, None).expect("three actuators")
}

/// rapier's settings tried.
#[derive(Debug, Clone, Copy)]
struct Settings {
    joints: JointModel,
    iterations: usize,
    pgs: usize,
    stabilization: usize,
    warmstart_joints: bool,
}

fn engine(make: &dyn Fn() -> ControlLoop, s: Settings, dt: f64) -> EngineSim {
    let config = EngineConfig {
        dt,
        solver_iterations: s.iterations,
        control_substeps: 1,
        joints: s.joints,
        stabilization_iterations: s.stabilization,
    };
    let mut sim = EngineSim::new(
        Robot::paper(),
        make(),
        x0(),
        Vector2::zeros(),
        BasePose::default(),
        config,
    )
    .expect("valid setup");
    let p = &mut sim.world.integration_parameters;
    p.num_internal_pgs_iterations = s.pgs;
    p.warmstart_joints = s.warmstart_joints;
    sim
}

fn analytic(make: &dyn Fn() -> ControlLoop, duration: f64, dt: f64) -> Trace {
    let mut sim = AnalyticSim::new(Robot::paper(), make(), x0(), Vector2::zeros(), dt, 1)
        .expect("valid setup");
    sim.run(duration, (1e-2 / dt).round() as usize)
        .unwrap()
        .trace
}

/// The settings tried: both joint models over the iterations and PGS iterations at rapier's
/// defaults otherwise (one stabilization pass, joints not warm-started), then, at 4
/// iterations, without the stabilization pass and with warm-started joints.
fn settings() -> Vec<Settings> {
    let mut out = Vec::new();
    let base = |joints, iterations, pgs| Settings {
        joints,
        iterations,
        pgs,
        stabilization: 1,
        warmstart_joints: false,
    };
    for joints in [JointModel::Multibody, JointModel::Impulse] {
        for iterations in [1usize, 2, 4, 8] {
            for pgs in [1usize, 2] {
                out.push(base(joints, iterations, pgs));
            }
        }
        out.push(Settings {
            stabilization: 0,
            ..base(joints, 4, 1)
        });
        out.push(Settings {
            warmstart_joints: true,
            ..base(joints, 4, 1)
        });
    }
    out
}

/// Best of three 2000-step runs of the PD + gravity case, s per step.
fn time_per_step(s: Settings) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let mut sim = engine(&pd_gravity, s, 1e-3);
        let t0 = Instant::now();
        for _ in 0..2000 {
            let _ = sim.step();
        }
        best = best.min(t0.elapsed().as_secs_f64() / 2000.0);
    }
    best
}

fn main() {
    let reference = [
        analytic(&pd_gravity, 2.0, 1e-3),
        analytic(&swing, 1.0, 1e-3),
        analytic(&pd_gravity, 2.0, 1e-4),
    ];
    println!(
        "| joints | iterations | PGS | stabilization | warm-started joints | us per step | PD + gravity max \\|dX\\| | swing max \\|dX\\| | swing loop gap | PD + gravity at 0.1 ms |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for s in settings() {
        let a = compare_traces(
            &engine(&pd_gravity, s, 1e-3).run(2.0, 10).unwrap().trace,
            &reference[0],
        );
        let b = compare_traces(
            &engine(&swing, s, 1e-3).run(1.0, 10).unwrap().trace,
            &reference[1],
        );
        let c = compare_traces(
            &engine(&pd_gravity, s, 1e-4).run(2.0, 100).unwrap().trace,
            &reference[2],
        );
        let joints = format!("{:?}", s.joints).to_lowercase();
        println!(
            "| {joints} | {} | {} | {} | {} | {:.1} | {:.2} um | {:.3} mm | {:.1} um | {:.1} um |",
            s.iterations,
            s.pgs,
            s.stabilization,
            s.warmstart_joints,
            time_per_step(s) * 1e6,
            a.max_dx_m * 1e6,
            b.max_dx_m * 1e3,
            b.max_loop_gap_m * 1e6,
            c.max_dx_m * 1e6
        );
    }
}
