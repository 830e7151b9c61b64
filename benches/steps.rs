//! Criterion benchmarks of the speed targets (`cargo bench`): one analytic RK4 step, one
//! forward-dynamics evaluation, one neural PD evaluation with its weight update, one
//! closed-loop engine step, and the plugin's own share of it. The workloads are
//! [`parallel_npd::perf`]'s, the same that `examples/bench_report.rs` reports as ratios.

use criterion::{Criterion, criterion_group, criterion_main};
use parallel_npd::perf::{Runner, Workload};

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("paper");
    for w in Workload::ALL {
        let mut runner = Runner::new(w).expect("paper scene");
        group.bench_function(w.name(), |b| {
            b.iter_custom(|iters| runner.run(iters).expect("workload"))
        });
    }
    group.finish();
}

/// One sample of `sweeps/throughput.toml` (a draw of the estimated kinematics, then a 1 s
/// neural PD run on the analytic model, measured as the sweep measures it).
fn sweep_sample(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/throughput.toml");
    let plan = parallel_npd::sweep::SweepPlan::load(&path)
        .and_then(|p| p.with_duration(1.0, "duration"))
        .expect("throughput sweep");
    let mut id = 0;
    c.bench_function("sweep/sample_1s", |b| {
        b.iter(|| {
            id += 1;
            let draw = plan.draw(id % plan.total()).expect("draw");
            plan.run_law(&draw, 0, &|| false).expect("run")
        })
    });
}

criterion_group!(benches, steps, sweep_sample);
criterion_main!(benches);
