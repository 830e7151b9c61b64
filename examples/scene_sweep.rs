//! Runs the analytic model of a scene with gains overridden from the command line and prints
//! the error over time: the study behind the tuned scenes.
//!
//! `cargo run --release --example scene_sweep -- scenes/paper.toml [duration]`

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).map_or("scenes/paper.toml", |s| s.as_str());
    let p = parallel_npd::scene::load(std::path::Path::new(path))?;
    let duration: f64 = args
        .get(2)
        .map_or(Ok(p.scene().simulation.duration), |d| d.parse())?;
    let run = p.run(parallel_npd::runner::ModelKind::Analytic, duration)?;
    let trace = &run.trace;
    for s in trace
        .samples
        .iter()
        .step_by((trace.samples.len() / 20).max(1))
    {
        println!(
            "t = {:7.3} s  |X~| = {:.3e} m  tau = {:?}  |V| = {:.3}",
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
