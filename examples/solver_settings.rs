//! The engine's accuracy-cost over rapier's solver settings beyond the iteration count:
//! internal PGS iterations, stabilization iterations and warm-started joints, on the two
//! verification cases (PD + exact gravity 2 s, the weak-spring swing 1 s; dt = 1 ms).
//!
//! `cargo run --release --example solver_settings`

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::engine::BasePose;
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
    iterations: usize,
    pgs: usize,
    stabilization: usize,
    warmstart_joints: bool,
}

fn engine(make: &dyn Fn() -> ControlLoop, s: Settings) -> EngineSim {
    let config = EngineConfig {
        dt: 1e-3,
        solver_iterations: s.iterations,
        control_substeps: 1,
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
    p.num_internal_stabilization_iterations = s.stabilization;
    p.warmstart_joints = s.warmstart_joints;
    sim
}

fn analytic(make: &dyn Fn() -> ControlLoop, duration: f64) -> Trace {
    let mut sim = AnalyticSim::new(Robot::paper(), make(), x0(), Vector2::zeros(), 1e-3, 1)
        .expect("valid setup");
    sim.run(duration, 10).0
}

fn main() {
    let reference = [analytic(&pd_gravity, 2.0), analytic(&swing, 1.0)];
    println!(
        "| iterations | PGS | stabilization | warm-started joints | us per step | PD + gravity max \\|dX\\| | swing max \\|dX\\| | swing loop gap |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for iterations in [1usize, 2, 4] {
        for pgs in [1usize, 2] {
            for stabilization in [0usize, 1] {
                for warmstart_joints in [false, true] {
                    let s = Settings {
                        iterations,
                        pgs,
                        stabilization,
                        warmstart_joints,
                    };
                    let a = compare_traces(&engine(&pd_gravity, s).run(2.0, 10).0, &reference[0]);
                    let b = compare_traces(&engine(&swing, s).run(1.0, 10).0, &reference[1]);
                    let mut best = f64::INFINITY;
                    for _ in 0..3 {
                        let mut sim = engine(&pd_gravity, s);
                        let t0 = Instant::now();
                        for _ in 0..2000 {
                            let _ = sim.step();
                        }
                        best = best.min(t0.elapsed().as_secs_f64() / 2000.0);
                    }
                    println!(
                        "| {iterations} | {pgs} | {stabilization} | {warmstart_joints} | {:.1} | {:.2} um | {:.3} mm | {:.1} um |",
                        best * 1e6,
                        a.max_dx_m * 1e6,
                        b.max_dx_m * 1e3,
                        b.max_loop_gap_m * 1e6
                    );
                }
            }
        }
    }
}
