//! CSV: `model,t,x,y,vx,vy,ex,ey,tau_1..tau_m,loop_gap,cond_s,weights_norm,lyapunov,internal_force`, one row per
//! sample, every model's trace in the same file (`loop_gap` empty for the analytic model,
//! `lyapunov`, the sum of the terms of eq. 22, empty for laws without weights). Written as the
//! run goes ([`CsvStream`]) and flushed at least once a second, so a killed run keeps its rows.

use super::{OutputKind, RecordError, io_failed};
use crate::runner::{ModelKind, Sample, Trace};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::time::{Duration, Instant};

/// Bytes of CSV for `samples` rows of a run with `m` actuators: about 17 bytes per value
/// (measured on the shipped scenes), `12 + m` values per row.
pub(crate) fn estimated_csv_bytes(samples: f64, m: usize) -> f64 {
    samples * 17.0 * (12.0 + m as f64)
}

/// A CSV writer's error: a file error (with its kind) when the file failed underneath.
fn csv_failed(what: &str) -> impl Fn(csv::Error) -> RecordError + '_ {
    move |e| {
        let kind = match e.kind() {
            csv::ErrorKind::Io(io) => OutputKind::File(io.kind()),
            _ => OutputKind::Csv,
        };
        RecordError::new(kind, what, e.to_string())
    }
}

/// A CSV file written one sample at a time.
pub struct CsvStream {
    writer: csv::Writer<BufWriter<File>>,
    name: String,
    last_flush: Instant,
}

impl CsvStream {
    /// Creates `path` and writes the header for `m` actuators.
    pub fn create(path: &Path, m: usize) -> Result<Self, RecordError> {
        let name = path.display().to_string();
        let file = File::create(path).map_err(io_failed(&name))?;
        let mut writer = csv::Writer::from_writer(BufWriter::new(file));
        let mut header: Vec<String> = ["model", "t", "x", "y", "vx", "vy", "ex", "ey"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend((1..=m).map(|i| format!("tau_{i}")));
        header.extend(
            [
                "loop_gap",
                "cond_s",
                "weights_norm",
                "lyapunov",
                "internal_force",
            ]
            .map(String::from),
        );
        writer.write_record(&header).map_err(csv_failed(&name))?;
        Ok(Self {
            writer,
            name,
            last_flush: Instant::now(),
        })
    }

    /// One row; flushed to the file when a second has passed since the last flush.
    pub fn write(&mut self, model: ModelKind, s: &Sample) -> Result<(), RecordError> {
        let mut row = vec![model.to_string()];
        let nums = [
            s.t,
            s.x[0],
            s.x[1],
            s.xdot[0],
            s.xdot[1],
            s.x_d[0] - s.x[0],
            s.x_d[1] - s.x[1],
        ];
        let num = |v: &f64| format!("{v:.9e}");
        row.extend(nums.iter().map(num));
        row.extend(s.tau.iter().map(num));
        row.push(s.loop_gap.as_ref().map_or(String::new(), num));
        row.extend([s.cond_s, s.weights_norm()].iter().map(num));
        row.push(s.lyapunov.map_or(String::new(), |v| num(&v.total())));
        row.push(num(&s.internal_force));
        self.writer
            .write_record(&row)
            .map_err(csv_failed(&self.name))?;
        if self.last_flush.elapsed() >= Duration::from_secs(1) {
            self.flush()?;
        }
        Ok(())
    }

    /// Everything written so far, on disk.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.last_flush = Instant::now();
        self.writer.flush().map_err(io_failed(&self.name))
    }
}

/// Writes the traces to `path`.
pub fn write_csv(path: &Path, traces: &[Trace]) -> Result<(), RecordError> {
    let m = traces
        .iter()
        .find_map(|t| t.samples.first())
        .map_or(0, |s| s.tau.len());
    let mut w = CsvStream::create(path, m)?;
    for trace in traces {
        for s in &trace.samples {
            w.write(trace.model, s)?;
        }
    }
    w.flush()
}
