//! `samples.csv` and the sweep's manifest (`sweep.json`): writing rows as they finish, reading
//! them back for `--resume`, `merge` and the summary.

use super::SweepError;
use super::outcome::Outcome;
use super::plan::SweepPlan;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// The columns before the swept parameters.
const HEAD: [&str; 3] = ["id", "law", "rejected_draws"];
/// The columns after them.
const TAIL: [&str; 18] = [
    "x0_x",
    "x0_y",
    "xd_x",
    "xd_y",
    "settled",
    "settle_time_s",
    "final_error_m",
    "max_error_m",
    "peak_torque_nm",
    "saturated_share",
    "fault",
    "fault_time_s",
    "mu_bound_xd",
    "mu_bound_worst",
    "eq21_xd",
    "eq21_worst",
    "wall_s",
    "",
];

/// The header of a plan's `samples.csv`: id, law, rejected draws, one column per swept
/// parameter, then the outcome.
pub fn columns(plan: &SweepPlan) -> Vec<String> {
    HEAD.iter()
        .map(|s| s.to_string())
        .chain(plan.vary.iter().map(|v| v.name.clone()))
        .chain(TAIL.iter().filter(|s| !s.is_empty()).map(|s| s.to_string()))
        .collect()
}

fn num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        v.to_string()
    }
}

fn opt<T: ToString>(v: &Option<T>) -> String {
    v.as_ref().map_or(String::new(), T::to_string)
}

/// One row in the column order of [`columns`].
pub(super) fn row(o: &Outcome) -> Vec<String> {
    let mut r = vec![
        o.id.to_string(),
        o.law.clone(),
        o.rejected_draws.to_string(),
    ];
    r.extend(o.values.iter().map(|v| num(*v)));
    r.extend([num(o.x0[0]), num(o.x0[1]), num(o.x_d[0]), num(o.x_d[1])]);
    r.push(o.settled.to_string());
    r.push(opt(&o.settle_time));
    r.extend([
        num(o.final_error),
        num(o.max_error),
        num(o.peak_torque),
        num(o.saturated_share),
    ]);
    r.extend([opt(&o.fault), opt(&o.fault_time)]);
    r.extend([opt(&o.mu_bound_xd), opt(&o.mu_bound_worst)]);
    r.extend([opt(&o.eq21_xd), opt(&o.eq21_worst)]);
    r.push(o.wall_s.to_string());
    r
}

fn parse_row(r: &csv::StringRecord, params: usize) -> Option<Outcome> {
    let f = |i: usize| -> Option<f64> {
        let s = r.get(i)?;
        if s.is_empty() {
            Some(f64::NAN)
        } else {
            s.parse().ok()
        }
    };
    let o = |i: usize| f(i).filter(|v| !v.is_nan());
    let b = |i: usize| r.get(i).and_then(|s| s.parse::<bool>().ok());
    let s = |i: usize| r.get(i).filter(|s| !s.is_empty()).map(str::to_string);
    let k = 3 + params;
    Some(Outcome {
        id: r.get(0)?.parse().ok()?,
        law: r.get(1)?.to_string(),
        rejected_draws: r.get(2)?.parse().ok()?,
        values: (3..k).map(f).collect::<Option<_>>()?,
        x0: [f(k)?, f(k + 1)?],
        x_d: [f(k + 2)?, f(k + 3)?],
        settled: b(k + 4)?,
        settle_time: o(k + 5),
        final_error: f(k + 6)?,
        max_error: f(k + 7)?,
        peak_torque: f(k + 8)?,
        saturated_share: f(k + 9)?,
        fault: s(k + 10),
        fault_time: o(k + 11),
        mu_bound_xd: o(k + 12),
        mu_bound_worst: o(k + 13),
        eq21_xd: b(k + 14),
        eq21_worst: b(k + 15),
        wall_s: f(k + 16)?,
    })
}

/// Reads the rows of a `samples.csv` written for `plan` (checking its header). A last line
/// cut short by a kill is dropped.
pub fn read_rows(path: &Path, plan: &SweepPlan) -> Result<Vec<Outcome>, SweepError> {
    let text = std::fs::read_to_string(path).map_err(SweepError::output(path.display()))?;
    let complete = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(complete.as_bytes());
    let bad = |reason: String| SweepError::Output {
        what: path.display().to_string(),
        reason,
    };
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| bad(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    if header != columns(plan) {
        return Err(bad(format!(
            "its columns are not this sweep's: {}",
            header.join(",")
        )));
    }
    let mut rows = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (line, r) in reader.records().enumerate() {
        let r = r.map_err(|e| bad(e.to_string()))?;
        let o = parse_row(&r, plan.vary.len())
            .ok_or_else(|| bad(format!("line {} cannot be read", line + 2)))?;
        if let Some(why) = foreign(&o, plan, &mut seen) {
            let at = path.display().to_string();
            return Err(SweepError::field(at, format!("line {}: {why}", line + 2)));
        }
        rows.push(o);
    }
    Ok(rows)
}

/// Why a row cannot be this sweep's: an id out of range, a law it does not run, a
/// (sample, law) seen twice.
fn foreign(
    o: &Outcome,
    plan: &SweepPlan,
    seen: &mut std::collections::HashSet<(u64, String)>,
) -> Option<String> {
    if o.id >= plan.total() {
        return Some(format!(
            "sample {} is out of this sweep's range 0..{}",
            o.id,
            plan.total()
        ));
    }
    if !plan.laws.iter().any(|(name, _)| *name == o.law) {
        return Some(format!("the law `{}` is not one of this sweep's", o.law));
    }
    if !seen.insert((o.id, o.law.clone())) {
        return Some(format!("sample {} of `{}` appears twice", o.id, o.law));
    }
    None
}

/// Writes `rows` as a whole CSV file (atomically: a temporary file, then a rename).
pub(super) fn write_rows(
    path: &Path,
    plan: &SweepPlan,
    rows: &[Outcome],
) -> Result<(), SweepError> {
    let tmp = path.with_extension("csv.tmp");
    let mut w = csv::Writer::from_path(&tmp).map_err(|e| SweepError::Output {
        what: tmp.display().to_string(),
        reason: e.to_string(),
    })?;
    let fail = |e: csv::Error| SweepError::Output {
        what: tmp.display().to_string(),
        reason: e.to_string(),
    };
    w.write_record(columns(plan)).map_err(fail)?;
    for o in rows {
        w.write_record(row(o)).map_err(fail)?;
    }
    w.flush().map_err(SweepError::output(tmp.display()))?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(SweepError::output(path.display()))
}

/// Appends finished samples to the partial file, each flushed before the next.
pub(super) struct Appender {
    file: std::fs::File,
    path: String,
}

impl Appender {
    /// Opens (or creates with its header) the partial file.
    pub(super) fn open(path: &Path, plan: &SweepPlan) -> Result<Self, SweepError> {
        let exists = path.exists();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(SweepError::output(path.display()))?;
        if !exists {
            file.write_all(line(&columns(plan)).as_bytes())
                .map_err(SweepError::output(path.display()))?;
        }
        Ok(Self {
            file,
            path: path.display().to_string(),
        })
    }

    /// Writes one sample's rows in one write, then flushes.
    pub(super) fn append(&mut self, rows: &[Outcome]) -> Result<(), SweepError> {
        let text: String = rows.iter().map(|o| line(&row(o))).collect();
        self.file
            .write_all(text.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(SweepError::output(&self.path))
    }
}

/// A CSV line (fields quoted only when they need it).
fn line(fields: &[String]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(fields);
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// What identifies a sweep's directory: `--resume` and `merge` refuse another sweep's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Manifest {
    pub sweep: String,
    pub sweep_path: String,
    pub fingerprint: String,
    pub seed: u64,
    pub samples: u64,
    pub model: String,
    pub duration_s: f64,
    pub shard: [u64; 2],
    pub crate_version: String,
}

impl Manifest {
    pub(super) fn of(plan: &SweepPlan, shard: [u64; 2]) -> Self {
        Self {
            sweep: plan.name.clone(),
            sweep_path: plan.path.clone(),
            fingerprint: format!("{:016x}", plan.fingerprint),
            seed: plan.seed,
            samples: plan.total(),
            model: plan.model.as_str().into(),
            duration_s: plan.duration,
            shard,
            crate_version: env!("CARGO_PKG_VERSION").into(),
        }
    }

    pub(super) fn read(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(SweepError::output(path.display()))?;
        serde_json::from_str(&text).map_err(|e| SweepError::Output {
            what: path.display().to_string(),
            reason: e.to_string(),
        })
    }

    pub(super) fn write(&self, path: &Path) -> Result<(), SweepError> {
        let text = serde_json::to_string_pretty(self).unwrap_or_default();
        std::fs::write(path, text + "\n").map_err(SweepError::output(path.display()))
    }

    /// The first field in which `other` differs from `self` (shards compared only when
    /// `with_shard`), as (name, ours, theirs).
    pub(super) fn difference(
        &self,
        other: &Self,
        with_shard: bool,
    ) -> Option<(&'static str, String, String)> {
        let fields: [(&'static str, String, String); 6] = [
            ("sweep", self.sweep.clone(), other.sweep.clone()),
            (
                "sweep file or scenes (fingerprint)",
                self.fingerprint.clone(),
                other.fingerprint.clone(),
            ),
            ("seed", self.seed.to_string(), other.seed.to_string()),
            (
                "samples",
                self.samples.to_string(),
                other.samples.to_string(),
            ),
            ("model", self.model.clone(), other.model.clone()),
            (
                "duration",
                self.duration_s.to_string(),
                other.duration_s.to_string(),
            ),
        ];
        let shard = (
            "shard",
            format!("{}/{}", self.shard[0], self.shard[1]),
            format!("{}/{}", other.shard[0], other.shard[1]),
        );
        fields
            .into_iter()
            .chain(with_shard.then_some(shard))
            .find(|(_, a, b)| a != b)
    }
}
