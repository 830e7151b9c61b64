//! `suite`: the task suite as one table (or JSON rows).

use crate::signals::Interrupts;
use parallel_npd::scene::{Kind, ModelChoice, Source};
use parallel_npd::suite::{Row, Suite};
use parallel_npd::sweep::SweepError;

/// `parallel-npd suite [SUITE] [--model ...] [--threads T] [--json]`.
pub(crate) fn suite(
    path: &str,
    model: ModelChoice,
    threads: usize,
    json: bool,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let _ = stop;
    let source = Source::resolve(path, Kind::Suite).map_err(SweepError::from);
    let suite = match source.and_then(|s| Suite::open(&s)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(2);
        }
    };
    let models = model.models();
    let rows = match suite.run(&models, threads) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(if e.is_input() { 2 } else { 1 });
        }
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        print_table(&rows, suite.file.window);
    }
    Ok(0)
}

fn print_table(rows: &[Row], window: f64) {
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{:.3}", 1e3 * x));
    println!(
        "{:<13} {:<13} {:<21} {:<8} {:>9} {:>9} {:>8} {:>8} {:>9}  fault",
        "robot", "task", "law", "model", "rms mm", "max mm", "settle s", "peak Nm", "int. Nm"
    );
    for r in rows {
        println!(
            "{:<13} {:<13} {:<21} {:<8} {:>9} {:>9} {:>8} {:>8.3} {:>9.4}  {}",
            r.robot,
            r.task,
            r.law,
            r.model,
            mm(r.rms_error_m),
            mm(r.max_error_m),
            r.settle_time_1mm_s
                .map_or("-".into(), |t| format!("{t:.2}")),
            r.peak_torque_nm,
            r.internal_force_nm,
            r.fault.as_deref().unwrap_or("")
        );
    }
    println!(
        "rms and max |X~| after {window} s; settle: entered and stayed within 1 mm; int.: RMS internal-force torque"
    );
}
