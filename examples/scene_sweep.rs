//! Runs the analytic model of a scene (point or platform, by the same code) and prints the
//! error over time, the summary and Theorem 4's report: the study behind the tuned scenes.
//!
//! `cargo run --release --example scene_sweep -- scenes/paper.toml [duration]`

use parallel_npd::scene::{Prepared, SceneRobot};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map_or("scenes/paper.toml", |s| s.as_str());
    let scene = parallel_npd::scene::load(std::path::Path::new(path))?;
    let duration: f64 = args
        .get(2)
        .map_or(Ok(scene.scene().simulation.duration), |d| d.parse())?;
    parallel_npd::for_any_scene!(&scene, p => print_run(p, duration))
}

/// `duration` s of `p` on the analytic model, printed.
fn print_run<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    duration: f64,
) -> anyhow::Result<()> {
    let run = p.run(parallel_npd::runner::ModelKind::Analytic, duration)?;
    let trace = &run.trace;
    for s in trace
        .samples
        .iter()
        .step_by((trace.samples.len() / 20).max(1))
    {
        let angle = s
            .angle_error()
            .map(|a| format!("  |psi~| = {a:.3e} rad"))
            .unwrap_or_default();
        println!(
            "t = {:7.3} s  |X~| = {:.3e} m{angle}  tau = {:?}  |V| = {:.3}",
            s.t,
            s.error_norm(),
            s.tau
                .iter()
                .map(|t| (t * 1e3).round() / 1e3)
                .collect::<Vec<_>>(),
            s.weights_norm()
        );
    }
    println!("{}", serde_json::to_string_pretty(&run.summary())?);
    if let Some(e) = run.fault() {
        println!("stopped: {e}");
    }
    println!("{}", serde_json::to_string(&p.theorem4()?)?);
    for w in p.warnings() {
        println!("warning: {w}");
    }
    Ok(())
}
