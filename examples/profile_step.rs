//! Runs one workload of [`parallel_npd::perf`] in a loop, for a profiler:
//! `cargo build --release --example profile_step && perf record target/release/examples/profile_step analytic_rk4_step`.

use parallel_npd::perf::{Runner, Workload};

fn main() -> anyhow::Result<()> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or("analytic_rk4_step".into());
    let calls: u64 = std::env::args()
        .nth(2)
        .map_or(Ok(1_000_000), |s| s.parse())?;
    let w = Workload::ALL
        .into_iter()
        .find(|w| w.name() == name)
        .ok_or_else(|| anyhow::anyhow!("unknown workload {name}"))?;
    let t = Runner::new(w)?.run(calls)?;
    println!(
        "{name}: {:.3} us per call",
        1e6 * t.as_secs_f64() / calls as f64
    );
    Ok(())
}
