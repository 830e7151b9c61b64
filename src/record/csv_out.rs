//! CSV: `model,t,x,y,vx,vy,ex,ey,tau_1..tau_m,loop_gap,cond_s,weights_norm,lyapunov,internal_force`,
//! one row per sample, every model's trace in the same file (`loop_gap` empty for the analytic
//! model, `lyapunov`, the sum of the terms of eq. 22, empty for laws without weights). A
//! platform's orientation adds its columns beside the position's: `x,y,psi,vx,vy,omega,ex,ey,
//! epsi` (rad, rad/s); every other column is the same. Written as the run goes
//! ([`CsvStream`]) and flushed at least once a second, so a killed run keeps its rows.

use super::{OutputKind, RecordError, io_failed};
use crate::runner::{ModelKind, Sample, Trace};

/// The names of the pose, rate and error columns of `d` task coordinates.
fn task_columns(d: usize) -> Vec<&'static str> {
    match d {
        2 => vec!["x", "y", "vx", "vy", "ex", "ey"],
        _ => vec!["x", "y", "psi", "vx", "vy", "omega", "ex", "ey", "epsi"],
    }
}
use std::fs::File;
use std::path::Path;
use std::time::{Duration, Instant};

/// Bytes of CSV for `samples` rows of a run with `m` actuators and `d` task coordinates: about
/// 17 bytes per value (measured on the shipped scenes), `12 + m` values per row for a point
/// robot, 3 more per further coordinate.
pub(crate) fn estimated_csv_bytes(samples: f64, m: usize, d: usize) -> f64 {
    samples * 17.0 * (12.0 + m as f64 + 3.0 * d.saturating_sub(2) as f64)
}

/// Rows waiting to be written: they go to the file whole, at least once a second and whenever
/// this many bytes are waiting.
const PENDING_BYTES: usize = 64 * 1024;

/// A CSV file written one sample at a time. Rows reach the file whole (each write holds only
/// complete lines), so a reader of a killed run's file sees complete rows, but for a kill that
/// lands inside a write: Linux ends a killed process's write at a page boundary, which may cut
/// the last line (a reader drops a line without its newline). Numbers are the
/// shortest text that reads back as the same `f64`; a value that is not finite (the last sample
/// of a run stopped on a non-finite state) is an empty cell. The file is locked while it is
/// written: a second writer of the same path is refused.
pub struct CsvStream {
    file: File,
    pending: String,
    name: String,
    last_flush: Instant,
    /// Bytes on disk, all whole rows: a write that fails part-way (a full disk) is cut back
    /// to here.
    written: u64,
}

impl CsvStream {
    /// Creates `path` and writes the header for `m` actuators and `d` task coordinates (2 for
    /// a point robot, 3 for a platform).
    pub fn create(path: &Path, m: usize, d: usize) -> Result<Self, RecordError> {
        let name = path.display().to_string();
        let file = open_locked(path, &name)?;
        let mut header: Vec<String> = ["model", "t"]
            .into_iter()
            .chain(task_columns(d))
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
        let mut stream = Self {
            file,
            pending: header.join(",") + "\n",
            name,
            last_flush: Instant::now(),
            written: 0,
        };
        stream.flush()?;
        Ok(stream)
    }

    /// One row; written to the file when a second has passed since the last write.
    pub fn write<const D: usize>(
        &mut self,
        model: ModelKind,
        s: &Sample<D>,
    ) -> Result<(), RecordError> {
        use std::fmt::Write as _;
        let p = &mut self.pending;
        let _ = write!(p, "{model}");
        let mut num = |v: Option<f64>| match v {
            Some(v) if v.is_finite() => {
                let _ = write!(p, ",{v:e}");
            }
            _ => p.push(','),
        };
        num(Some(s.t));
        s.x.iter().chain(s.xdot.iter()).for_each(|v| num(Some(*v)));
        (s.x_d - s.x).iter().for_each(|v| num(Some(*v)));
        s.tau.iter().for_each(|v| num(Some(*v)));
        num(s.loop_gap);
        num(Some(s.cond_s));
        num(Some(s.weights_norm()));
        num(s.lyapunov.map(|l| l.total()));
        num(Some(s.internal_force));
        p.push('\n');
        if self.pending.len() >= PENDING_BYTES
            || self.last_flush.elapsed() >= Duration::from_secs(1)
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Every row written so far, on disk.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        use std::io::Write as _;
        self.last_flush = Instant::now();
        if self.pending.is_empty() {
            return Ok(());
        }
        if let Err(e) = self.file.write_all(self.pending.as_bytes()) {
            // Keep the file whole: drop what part of the rows reached it.
            let _ = self.file.set_len(self.written);
            let _ = std::io::Seek::seek(&mut self.file, std::io::SeekFrom::Start(self.written));
            self.pending.clear();
            return Err(io_failed(&self.name)(e));
        }
        self.written += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

/// `path` created (emptied) for writing, locked against a second writer: an error naming the
/// file when another process (or stream) writes it.
fn open_locked(path: &Path, name: &str) -> Result<File, RecordError> {
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(io_failed(name))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(RecordError::new(
                OutputKind::File(std::io::ErrorKind::ResourceBusy),
                name,
                "another run is writing this file (it is locked); give this run another path"
                    .to_string(),
            ));
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io_failed(name)(e)),
    }
    file.set_len(0).map_err(io_failed(name))?;
    Ok(file)
}

/// Writes the traces to `path`.
pub fn write_csv<const D: usize>(path: &Path, traces: &[Trace<D>]) -> Result<(), RecordError> {
    let m = traces
        .iter()
        .find_map(|t| t.samples.first())
        .map_or(0, |s| s.tau.len());
    let mut w = CsvStream::create(path, m, D)?;
    for trace in traces {
        for s in &trace.samples {
            w.write(trace.model, s)?;
        }
    }
    w.flush()
}
