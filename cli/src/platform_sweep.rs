//! `sweep` of a platform sweep file (its `scene` a platform scene): the library's
//! `sweep::platform` runs it; here the options it takes, the bar, the table and the exit code.

use crate::signals::Interrupts;
use crate::sweep::{Request, SweepBar, bar};
use parallel_npd::scene::{Roots, Source};
use parallel_npd::sweep::SweepError;
use parallel_npd::sweep::platform::{PlatformSweep, default_out};

/// Runs the platform sweep `source` with the command line's overrides (`--samples`, `--seed`,
/// `--duration`, `--model`); `--shard` and `--record-worst` are refused.
pub(crate) fn sweep(source: &Source, req: &Request, stop: &Interrupts) -> Result<i32, SweepError> {
    for (flag, given) in [
        ("--shard", req.shard.is_some()),
        ("--record-worst", req.record_worst > 0),
    ] {
        if given {
            return Err(SweepError::Field {
                path: flag.into(),
                reason: "not taken by a platform sweep".into(),
            });
        }
    }
    let roots = Roots::new(&req.allow_root, "--allow-root")?;
    let mut plan = PlatformSweep::open(source, &roots)?;
    if let Some(n) = req.samples {
        plan = plan.with_samples(n, "--samples")?;
    }
    if let Some(s) = req.seed {
        plan = plan.with_seed(s);
    }
    if let Some(d) = req.duration {
        plan = plan.with_duration(d, "--duration")?;
    }
    if let Some(m) = req.model {
        plan = plan.with_model(m);
    }
    let out = req
        .out
        .clone()
        .unwrap_or_else(|| default_out(std::path::Path::new(&source.display_name())));
    if !req.resume && out.join("rows.csv").exists() {
        return Err(SweepError::Field {
            path: "--out".into(),
            reason: format!(
                "{} already holds a sweep: --resume finishes it, or choose another --out",
                out.display()
            ),
        });
    }
    let watch = SweepBar {
        bar: bar("samples"),
        stop,
    };
    let summary = plan.execute(&out, req.threads, &watch)?;
    watch.bar.finish_and_clear();
    let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
    let print = |line: String| {
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), "{line}");
    };
    if req.json {
        print(json);
    } else {
        let (lo, hi) = summary.settled_interval;
        print(format!(
            "{}: {}",
            source.display_name(),
            plan.file().description
        ));
        print(format!(
            "settled within the scene's tolerances: {} of {} ({:.1} %, 95 % interval {:.1}-{:.1} %), \
             {} stopped on a fault",
            summary.settled,
            summary.done,
            100.0 * summary.settled_fraction,
            100.0 * lo,
            100.0 * hi,
            summary.faults
        ));
        print(format!(
            "median settling time {}; worst final errors {:.2e} m, {:.2e} rad",
            summary
                .median_settled_at_s
                .map_or("-".into(), |t| format!("{t:.2} s")),
            summary.worst_final_position_error_m,
            summary.worst_final_angle_error_rad
        ));
        print(format!("rows and summary in {}", out.display()));
    }
    Ok(0)
}
