//! CSV: `model,t,x,y,vx,vy,ex,ey,tau_1..tau_m,loop_gap,cond_s,weights_norm,lyapunov`, one row per
//! sample, every model's trace in the same file (`loop_gap` empty for the analytic model,
//! `lyapunov`, the sum of the terms of eq. 22, empty for laws without weights).

use super::{RecordError, failed};
use crate::runner::Trace;
use std::path::Path;

/// Writes the traces to `path`.
pub fn write_csv(path: &Path, traces: &[Trace]) -> Result<(), RecordError> {
    let name = path.display().to_string();
    let err = failed(&name);
    let mut w = csv::Writer::from_path(path).map_err(&err)?;
    let m = traces
        .iter()
        .find_map(|t| t.samples.first())
        .map_or(0, |s| s.tau.len());
    let mut header = vec![
        "model".to_string(),
        "t".into(),
        "x".into(),
        "y".into(),
        "vx".into(),
        "vy".into(),
        "ex".into(),
        "ey".into(),
    ];
    header.extend((1..=m).map(|i| format!("tau_{i}")));
    header.extend([
        "loop_gap".to_string(),
        "cond_s".into(),
        "weights_norm".into(),
        "lyapunov".into(),
    ]);
    w.write_record(&header).map_err(&err)?;
    for trace in traces {
        for s in &trace.samples {
            let mut row = vec![trace.model.to_string()];
            let nums = [
                s.t,
                s.x[0],
                s.x[1],
                s.xdot[0],
                s.xdot[1],
                s.x_d[0] - s.x[0],
                s.x_d[1] - s.x[1],
            ];
            row.extend(nums.iter().map(|v| format!("{v:.9e}")));
            row.extend(s.tau.iter().map(|v| format!("{v:.9e}")));
            row.push(s.loop_gap.map_or(String::new(), |v| format!("{v:.9e}")));
            row.extend(
                [s.cond_s, s.weights_norm()]
                    .iter()
                    .map(|v| format!("{v:.9e}")),
            );
            row.push(
                s.lyapunov
                    .map_or(String::new(), |v| format!("{:.9e}", v.total())),
            );
            w.write_record(&row).map_err(&err)?;
        }
    }
    w.flush().map_err(failed(&name))?;
    Ok(())
}
