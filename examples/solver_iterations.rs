//! The engine's accuracy-cost curve over rapier's solver iterations: for 1, 2, 4 and 8
//! iterations, the time per closed-loop step and the agreement with the analytic model on the
//! two verification cases (PD + exact gravity 2 s, the weak-spring swing 1 s; dt = 1 ms).
//!
//! `cargo run --release --example solver_iterations`

use nalgebra::{DMatrix, Matrix2, Vector2};
use parallel_npd::control::{ControlLoop, Controller, JointPd, PdGravity, Target};
use parallel_npd::engine::BasePose;
use parallel_npd::robot::Robot;
use parallel_npd::runner::{EngineConfig, EngineSim, Simulation};
use parallel_npd::verify::{compare_traces, run_both_models};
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

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "| solver iterations | us per step | PD + gravity max \\|dX\\| | its loop gap | swing max \\|dX\\| | its loop gap |"
    );
    println!("|---|---|---|---|---|---|");
    for iters in [1usize, 2, 4, 8] {
        let config = EngineConfig {
            dt: 1e-3,
            solver_iterations: iters,
            control_substeps: 1,
            ..Default::default()
        };
        let base = BasePose::default();
        let (te, ta) = run_both_models(
            &Robot::paper(),
            &pd_gravity,
            x0(),
            Vector2::zeros(),
            base,
            config,
            2.0,
        )?;
        let a = compare_traces(&te, &ta);
        let (te, ta) = run_both_models(
            &Robot::paper(),
            &swing,
            x0(),
            Vector2::zeros(),
            base,
            config,
            1.0,
        )?;
        let b = compare_traces(&te, &ta);
        // Time: the best of five 2 s runs of the engine alone.
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let mut sim = EngineSim::new(
                Robot::paper(),
                pd_gravity(),
                x0(),
                Vector2::zeros(),
                base,
                config,
            )?;
            let t0 = Instant::now();
            for _ in 0..2000 {
                sim.step()?;
            }
            best = best.min(t0.elapsed().as_secs_f64() / 2000.0);
        }
        println!(
            "| {iters} | {:.1} | {:.2} um | {:.2} um | {:.3} mm | {:.2} um |",
            best * 1e6,
            a.max_dx_m * 1e6,
            a.max_loop_gap_m * 1e6,
            b.max_dx_m * 1e3,
            b.max_loop_gap_m * 1e6
        );
    }
    Ok(())
}
