//! Where each row of a `samples.csv` lies in the file: what lets resume, finalize and merge
//! work in memory flat in the number of samples. One pass reads and checks every row (the
//! header, ids in range, laws known, no (sample, law) twice) and keeps one byte offset per
//! (sample, law); the sorted file is then written by reading the rows at their offsets, in
//! order, never holding the file or its rows.

use super::SweepError;
use super::outcome::Outcome;
use super::plan::SweepPlan;
use super::store::{columns, fingerprint_text, line_of, parse_row, write_beside};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// No row for this (sample, law).
const MISSING: u64 = u64::MAX;

/// The byte offset of every (sample, law) row of one `samples.csv`.
pub(super) struct RowIndex {
    path: PathBuf,
    laws: usize,
    offsets: Vec<u64>,
    /// The sweep's fingerprint: every row must carry it.
    sweep: String,
    /// The number of columns every row has.
    width: usize,
}

impl RowIndex {
    /// Reads every row of `path` (a last line cut short by a kill is left out), checking each
    /// against `plan`; a damaged or foreign file is refused with the line that is wrong.
    pub(super) fn build(path: &Path, plan: &SweepPlan) -> Result<Self, SweepError> {
        let laws = plan.laws.len();
        let cells = usize::try_from(plan.total())
            .ok()
            .and_then(|n| n.checked_mul(laws))
            .ok_or_else(|| SweepError::field("samples", "too many rows to index"))?;
        let mut index = Self {
            path: path.to_path_buf(),
            laws,
            offsets: vec![MISSING; cells],
            sweep: fingerprint_text(plan),
            width: columns(plan).len(),
        };
        let file = std::fs::File::open(path).map_err(SweepError::output(path.display()))?;
        let whole = complete_length(&file).map_err(SweepError::output(path.display()))?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .flexible(true)
            .from_reader(file.take(whole));
        index.check_header(&mut reader, plan)?;
        let mut record = csv::StringRecord::new();
        let mut line = 1u64;
        loop {
            let read = reader.read_record(&mut record);
            line += 1;
            match read {
                Ok(true) => index.add(&record, plan, line)?,
                Ok(false) => break,
                Err(e) if e.is_io_error() => return Err(index.bad(format!("line {line}: {e}"))),
                Err(e) => {
                    let at = path.display().to_string();
                    return Err(SweepError::field(at, format!("line {line}: {e}")));
                }
            }
        }
        Ok(index)
    }

    fn check_header<R: Read>(
        &self,
        reader: &mut csv::Reader<R>,
        plan: &SweepPlan,
    ) -> Result<(), SweepError> {
        let header = reader
            .headers()
            .map_err(|e| self.bad(format!("its header cannot be read: {e}")))?;
        let expected = columns(plan);
        if header.is_empty() {
            return Err(self.bad(format!(
                "it has no header (an empty or cut file); expected: {}",
                expected.join(",")
            )));
        }
        if header.iter().ne(expected.iter().map(String::as_str)) {
            let found: Vec<&str> = header.iter().collect();
            return Err(self.bad(format!(
                "its columns are not this sweep's: {}",
                found.join(",")
            )));
        }
        Ok(())
    }

    fn add(
        &mut self,
        record: &csv::StringRecord,
        plan: &SweepPlan,
        line: u64,
    ) -> Result<(), SweepError> {
        let why = |reason: String| {
            SweepError::field(
                self.path.display().to_string(),
                format!("line {line}: {reason}"),
            )
        };
        // A row no run of a sweep writes (a field too many or too few, a word for a number, a
        // negative id): input this sweep cannot trust, not a failed read.
        if record.len() != self.width {
            return Err(why(format!(
                "{} fields, a row of this sweep has {}",
                record.len(),
                self.width
            )));
        }
        let o = parse_row(record, plan.vary.len(), plan.base.kind().task_dim())
            .ok_or_else(|| why(misread(record, plan)))?;
        let sweep = record.get(2).unwrap_or("");
        if sweep != self.sweep {
            return Err(why(format!(
                "written by another sweep (fingerprint {sweep}, this sweep's {}): its sweep \
                 file or a scene it reads differs",
                self.sweep
            )));
        }
        if o.id >= plan.total() {
            return Err(why(format!(
                "sample {} is out of this sweep's range 0..{}",
                o.id,
                plan.total()
            )));
        }
        let Some(law) = plan.laws.iter().position(|(n, _)| *n == o.law) else {
            return Err(why(format!(
                "the law `{}` is not one of this sweep's",
                o.law
            )));
        };
        let cell = o.id as usize * self.laws + law;
        if self.offsets[cell] != MISSING {
            return Err(why(format!("sample {} of `{}` appears twice", o.id, o.law)));
        }
        self.offsets[cell] = record.position().map_or(0, |p| p.byte());
        Ok(())
    }

    fn bad(&self, reason: String) -> SweepError {
        SweepError::Output {
            what: self.path.display().to_string(),
            reason,
        }
    }

    /// Every law has a row for sample `id`.
    pub(super) fn complete(&self, id: u64) -> bool {
        self.row_offsets(id)
            .is_some_and(|s| s.iter().all(|o| *o != MISSING))
    }

    /// Sample `id` has a row for some law.
    pub(super) fn any(&self, id: u64) -> bool {
        self.row_offsets(id)
            .is_some_and(|s| s.iter().any(|o| *o != MISSING))
    }

    fn row_offsets(&self, id: u64) -> Option<&[u64]> {
        let start = usize::try_from(id).ok()?.checked_mul(self.laws)?;
        self.offsets.get(start..start + self.laws)
    }

    /// The complete samples, in id order.
    pub(super) fn complete_ids(&self) -> impl Iterator<Item = u64> + '_ {
        let samples = (self.offsets.len() / self.laws.max(1)) as u64;
        (0..samples).filter(|id| self.complete(*id))
    }

    /// Writes the complete samples' rows, sorted by id then law (the sweep's order), as a
    /// whole CSV file at `dest` ([`write_beside`]: a crash leaves the old file or the new),
    /// handing each row to `each` on the way. `dest` may be the indexed file.
    pub(super) fn write_sorted(
        &self,
        dest: &Path,
        plan: &SweepPlan,
        mut each: impl FnMut(&Outcome) -> Result<(), SweepError>,
    ) -> Result<(), SweepError> {
        let fail = SweepError::output(dest.display());
        write_beside(dest, |out| {
            out.write_all(line_of(&columns(plan)).as_bytes())
                .map_err(&fail)?;
            self.visit_sorted(plan, |o, record| {
                each(o)?;
                out.write_all(line_of_record(record).as_bytes())
                    .map_err(&fail)
            })
        })
    }

    /// Hands every row of the complete samples to `each`, sorted by id then law, as parsed and
    /// as read.
    pub(super) fn visit_sorted(
        &self,
        plan: &SweepPlan,
        mut each: impl FnMut(&Outcome, &csv::StringRecord) -> Result<(), SweepError>,
    ) -> Result<(), SweepError> {
        let file =
            std::fs::File::open(&self.path).map_err(SweepError::output(self.path.display()))?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(file);
        let mut record = csv::StringRecord::new();
        for id in self.complete_ids() {
            for k in 0..self.laws {
                let o = self.read_at(&mut reader, &mut record, id, k, plan)?;
                each(&o, &record)?;
            }
        }
        Ok(())
    }

    fn read_at(
        &self,
        reader: &mut csv::Reader<std::fs::File>,
        record: &mut csv::StringRecord,
        id: u64,
        law: usize,
        plan: &SweepPlan,
    ) -> Result<Outcome, SweepError> {
        let offset = self.offsets[id as usize * self.laws + law];
        let mut at = csv::Position::new();
        at.set_byte(offset);
        let changed = || self.bad(format!("changed while it was read (sample {id})"));
        reader.seek(at).map_err(|_| changed())?;
        match reader.read_record(record) {
            Ok(true) => {
                parse_row(record, plan.vary.len(), plan.base.kind().task_dim()).ok_or_else(changed)
            }
            _ => Err(changed()),
        }
    }
}

/// Why a row of the right width did not parse: the first cell that is not what its column
/// holds, named.
fn misread(record: &csv::StringRecord, plan: &SweepPlan) -> String {
    for (column, cell) in columns(plan).iter().zip(record.iter()) {
        let fits = match column.as_str() {
            "law" | "sweep" | "fault" => true,
            "id" | "rejected_draws" => cell.parse::<u64>().is_ok(),
            "settled" | "eq21_xd" | "eq21_worst" => cell.is_empty() || cell.parse::<bool>().is_ok(),
            _ => cell.is_empty() || cell.parse::<f64>().is_ok(),
        };
        if !fits {
            return format!("column `{column}` holds `{cell}`, not what this sweep writes there");
        }
    }
    "not a row this sweep writes (a number or a flag out of place)".into()
}

/// The CSV line of a record.
pub(super) fn line_of_record(record: &csv::StringRecord) -> String {
    let fields: Vec<String> = record.iter().map(str::to_string).collect();
    line_of(&fields)
}

/// The length of `file` up to and including its last newline: a row cut short by a kill is
/// not read.
fn complete_length(file: &std::fs::File) -> std::io::Result<u64> {
    let mut f = file;
    let len = f.seek(SeekFrom::End(0))?;
    let mut end = len;
    let mut buf = [0u8; 4096];
    while end > 0 {
        let start = end.saturating_sub(buf.len() as u64);
        let chunk = &mut buf[..(end - start) as usize];
        f.seek(SeekFrom::Start(start))?;
        f.read_exact(chunk)?;
        if let Some(i) = chunk.iter().rposition(|b| *b == b'\n') {
            f.seek(SeekFrom::Start(0))?;
            return Ok(start + i as u64 + 1);
        }
        end = start;
    }
    f.seek(SeekFrom::Start(0))?;
    Ok(0)
}
