//! `suite`: the task suite as one table (or JSON rows).

use crate::exit;
use crate::signals::Interrupts;
use parallel_npd::scene::{Kind, ModelChoice, Source};
use parallel_npd::suite::{Row, Suite};
use parallel_npd::sweep::SweepError;

/// The suite's progress bar and the signals.
struct Watch<'a> {
    bar: indicatif::ProgressBar,
    stop: &'a Interrupts,
}

impl parallel_npd::runner::Observer for Watch<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(done);
    }
    fn stop_requested(&self) -> bool {
        self.stop.requested()
    }
}

/// `parallel-npd suite [SUITE] [--model ...] [--threads T] [--json]`.
pub(crate) fn suite(
    path: &str,
    model: ModelChoice,
    threads: usize,
    json: bool,
    stop: &Interrupts,
) -> anyhow::Result<i32> {
    let source = Source::resolve(path, Kind::Suite).map_err(SweepError::from);
    let suite = match source.and_then(|s| Suite::open(&s)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(exit::INPUT);
        }
    };
    let watch = Watch {
        bar: crate::sweep::bar("runs"),
        stop,
    };
    let result = suite.run(&model.models(), threads, &watch);
    watch.bar.finish_and_clear();
    let done = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(if e.is_input() {
                exit::INPUT
            } else {
                exit::OUTPUT
            });
        }
    };
    if json {
        let v = serde_json::json!({ "rows": done.rows, "interrupted": done.interrupted });
        out!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print_table(&done.rows, suite.file.window)?;
    }
    if done.interrupted {
        eprintln!(
            "interrupted: {} runs finished, their rows are above",
            done.rows.len()
        );
        return Ok(stop.exit_code());
    }
    Ok(exit::OK)
}

fn print_table(rows: &[Row], window: f64) -> anyhow::Result<()> {
    let mm = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{:.3}", 1e3 * x));
    out!(
        "{:<13} {:<13} {:<21} {:<8} {:>9} {:>9} {:>8} {:>8} {:>9}  fault",
        "robot",
        "task",
        "law",
        "model",
        "rms mm",
        "max mm",
        "settle s",
        "peak Nm",
        "int. Nm"
    );
    for r in rows {
        out!(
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
    out!(
        "rms and max |X~| after {window} s; settle: entered and stayed within 1 mm; int.: RMS internal-force torque"
    );
    Ok(())
}
