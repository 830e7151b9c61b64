//! The engine's convergence over the physics step for any scene (point or platform, by the same
//! code): engine and analytic model from
//! the scene's start under its controller at dt = 1, 0.5, 0.25 and 0.1 ms, and the fitted order.
//! In f32 (the default) rounding sets a floor of a few micrometres; build with the `f64` feature
//! to see the first order:
//!
//! `cargo run --release --features f64 --example dt_convergence -- [SCENE] [DURATION]`

use parallel_npd::scene::{Prepared, SceneRobot};
use parallel_npd::verify::convergence_study;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .map_or("scenes/baseline_pd_gravity.toml", String::as_str);
    let duration: f64 = args.get(1).map_or(Ok(1.0), |d| d.parse())?;
    let scene = parallel_npd::scene::load(Path::new(path))?;
    parallel_npd::for_any_scene!(&scene, p => study(p, path, duration))
}

/// The study of `p` over `duration` s, printed.
fn study<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    path: &str,
    duration: f64,
) -> anyhow::Result<()> {
    let make = || p.controller().expect("the scene's controller builds");
    let dts = [1e-3, 5e-4, 2.5e-4, 1e-4];
    let iterations = p.scene().simulation.solver_iterations;
    let state = (p.x0(), p.xdot0());
    let study = convergence_study(p.robot(), &make, state, &dts, iterations, duration)?;
    println!(
        "{path}, {duration} s, {} engine, {iterations} solver iterations",
        if study.engine_f64 { "f64" } else { "f32" }
    );
    println!(
        "{:>10} {:>14} {:>14}",
        "dt (s)", "max |dX| (m)", "loop gap (m)"
    );
    for pt in &study.points {
        println!(
            "{:>10.1e} {:>14.3e} {:>14.3e}",
            pt.dt, pt.max_dx_m, pt.max_loop_gap_m
        );
    }
    println!("fitted order: {:.2}", study.observed_order);
    Ok(())
}
