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

criterion_group!(benches, steps);
criterion_main!(benches);
