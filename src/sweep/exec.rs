//! Running a sweep: rayon over the samples of a shard, each finished sample appended and
//! flushed, `--resume` skipping what is done; then the final CSV, summary and figures.

use super::SweepError;
use super::digest::Digest;
use super::index::RowIndex;
use super::plan::SweepPlan;
use super::store::{Appender, Manifest, write_rows};
use super::summary::SweepSummary;
use crate::runner::Observer;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Part `index` (1-based) of `count` equal parts of a sweep: the samples with
/// `id % count == index - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    index: u64,
    count: u64,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Shard `index` of `count`: `1 <= index <= count`.
    pub fn new(index: u64, count: u64) -> Result<Self, SweepError> {
        if count == 0 || index == 0 || index > count {
            return Err(SweepError::field(
                "--shard",
                format!("`{index}/{count}`: expected K/N with 1 <= K <= N"),
            ));
        }
        Ok(Self { index, count })
    }

    /// Parses `K/N`.
    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::field("--shard", format!("`{text}`: expected K/N, e.g. 2/8"));
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        Self::new(
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        )
    }

    /// Whether sample `id` belongs to this shard.
    pub fn contains(self, id: u64) -> bool {
        id % self.count == self.index - 1
    }

    /// `[index, count]`: shard `index` of `count`.
    pub fn pair(self) -> [u64; 2] {
        [self.index, self.count]
    }
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (0: one per core).
    pub threads: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Finish the sweep already in `out`.
    pub resume: bool,
    /// Which part.
    pub shard: Shard,
    /// Format of the figures: `png` or `svg`.
    pub plots: String,
}

pub(super) const PARTIAL: &str = "samples.partial.csv";
pub(super) const FINAL: &str = "samples.csv";
pub(super) const MANIFEST: &str = "sweep.json";

/// Samples drawn before a run to find a parameter that rejects most draws.
const PREFLIGHT: u64 = 100;

/// Runs (or resumes) `plan` into `opts.out`, then writes the final outputs. Returns the number
/// of samples of this shard.
pub fn execute(
    plan: &SweepPlan,
    opts: &RunOptions,
    observer: &dyn Observer,
) -> Result<u64, SweepError> {
    let dir = &opts.out;
    let _held = DirLock::acquire(dir)?;
    remove_stale_temporaries(dir)?;
    prepare_dir(plan, opts)?;
    preflight(plan)?;
    let partial = dir.join(PARTIAL);
    let index = finished_index(plan, dir)?;
    let done = |id: u64| index.as_ref().is_some_and(|i| i.complete(id));
    let ids = (0..plan.total()).filter(|id| opts.shard.contains(*id));
    let total = ids.clone().count() as u64;
    let pending: Vec<u64> = ids.filter(|id| !done(*id)).collect();
    // New rows are appended to the partial file: it starts as every finished sample, whether
    // they were in a partial file or in a finished samples.csv (a resume that found a sample
    // missing there must not lose the others).
    if !dir.join(FINAL).exists() || partial.exists() || !pending.is_empty() {
        match &index {
            Some(i) => i.write_sorted(&partial, plan, |_| Ok(()))?,
            None => write_rows(&partial, plan, &[])?,
        }
    }
    drop(index);
    if !pending.is_empty() {
        run_pending(
            plan,
            opts,
            &partial,
            &pending,
            total - pending.len() as u64,
            total,
            observer,
        )?;
    }
    finalize_observed(plan, dir, &opts.plots, observer)?;
    Ok(total)
}

/// Removes the temporary files (`*.tmp`) a killed process left (a file being written beside
/// the one it replaces): nothing in them is finished work.
fn remove_stale_temporaries(dir: &Path) -> Result<(), SweepError> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for tmp in entries.flatten().map(|e| e.path()) {
        if tmp.extension().is_some_and(|e| e == "tmp") && tmp.is_file() {
            std::fs::remove_file(&tmp).map_err(SweepError::output(tmp.display()))?;
        }
    }
    Ok(())
}

/// Where the rows already written in `dir` lie (the partial file if there is one, else the
/// final one), checked against `plan`; None when there are none.
fn finished_index(plan: &SweepPlan, dir: &Path) -> Result<Option<RowIndex>, SweepError> {
    [dir.join(PARTIAL), dir.join(FINAL)]
        .into_iter()
        .find(|p| p.exists())
        .map(|file| RowIndex::build(&file, plan))
        .transpose()
}

/// The lock file of a sweep directory.
const LOCK: &str = ".lock";

/// A sweep directory held for one process: an advisory lock on `DIR/.lock` (the OS releases it
/// when the process ends, however it ends), with the holder's process id written in it.
pub struct DirLock {
    file: std::fs::File,
}

/// The process id is cleared when the holder lets go (the file stays: removing it while
/// another process has it open would let two processes hold two files of one name).
impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
    }
}

impl DirLock {
    /// Takes `dir` (created if it does not exist), or names the process that holds it.
    pub fn acquire(dir: &Path) -> Result<Self, SweepError> {
        use std::io::{Seek as _, Write as _};
        std::fs::create_dir_all(dir).map_err(SweepError::output(dir.display()))?;
        let path = dir.join(LOCK);
        let mut file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(SweepError::output(path.display()))?;
        let holder = lock_or_holder(&mut file).map_err(SweepError::output(path.display()))?;
        if let Some(holder) = holder {
            // A holder that has not written its id yet is named by none.
            let by = holder.map_or(String::new(), |pid| format!(" (process {pid})"));
            return Err(SweepError::field(
                "--out",
                format!(
                    "{} is in use by another sweep, resume or merge{by}: wait for it to end, \
                     or choose another directory",
                    dir.display()
                ),
            ));
        }
        let pid = std::process::id().to_string();
        let written = file
            .set_len(0)
            .and_then(|_| file.rewind())
            .and_then(|_| file.write_all(pid.as_bytes()));
        written.map_err(SweepError::output(path.display()))?;
        Ok(Self { file })
    }
}

/// Takes the lock on `file`, or says who holds it (`None`: taken; `Some(None)`: held by a
/// process that has not written its id yet). A child process forked by
/// another thread of this process holds a copy of the descriptor until it executes its
/// program, even after this process let go and cleared its id: when the holder named is this
/// process or none, the lock is tried again for a moment.
fn lock_or_holder(file: &mut std::fs::File) -> std::io::Result<Option<Option<String>>> {
    use std::io::{Read as _, Seek as _};
    let ours = std::process::id().to_string();
    for attempt in 0..100 {
        match file.try_lock() {
            Ok(()) => return Ok(None),
            Err(std::fs::TryLockError::WouldBlock) => {}
            Err(std::fs::TryLockError::Error(e)) => return Err(e),
        }
        let mut holder = String::new();
        file.rewind()?;
        let _ = file.read_to_string(&mut holder);
        let holder = holder.trim();
        if !(holder.is_empty() || holder == ours) || attempt == 99 {
            return Ok(Some((!holder.is_empty()).then(|| holder.to_string())));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Ok(Some(Some(ours)))
}

fn prepare_dir(plan: &SweepPlan, opts: &RunOptions) -> Result<(), SweepError> {
    let manifest_path = opts.out.join(MANIFEST);
    let ours = Manifest::of(plan, opts.shard.pair());
    if manifest_path.exists() {
        if !opts.resume {
            return Err(SweepError::field(
                "--out",
                format!(
                    "{} holds a sweep already: pass --resume to finish it, or choose another directory",
                    opts.out.display()
                ),
            ));
        }
        let theirs = Manifest::read(&manifest_path)?;
        if let Some((name, here, there)) = ours.difference(&theirs, true) {
            return Err(SweepError::field(
                "--resume",
                format!(
                    "{} holds another sweep: its {name} is `{there}`, this one's `{here}`",
                    opts.out.display()
                ),
            ));
        }
        return Ok(());
    }
    std::fs::create_dir_all(&opts.out).map_err(SweepError::output(opts.out.display()))?;
    ours.write(&manifest_path)
}

/// Draws the first [`PREFLIGHT`] samples of the sweep (the same for every shard and every
/// `--samples`) and stops when more than half of the draws are rejected, naming the parameter
/// blamed most.
fn preflight(plan: &SweepPlan) -> Result<(), SweepError> {
    let (mut draws, mut rejected) = (0u64, 0u64);
    let mut blamed: BTreeMap<String, (u64, String)> = BTreeMap::new();
    let note = |blamed: &mut BTreeMap<String, (u64, String)>, param: &str, reason: &str, n| {
        blamed
            .entry(param.to_string())
            .or_insert((0, reason.to_string()))
            .0 += n;
    };
    // Always the first PREFLIGHT ids of the sweep's streams, however many samples are asked:
    // a short sweep judges its parameters on as many draws as a long one.
    for id in 0..PREFLIGHT {
        match plan.draw(id) {
            Ok(d) => {
                draws += 1 + u64::from(d.rejected);
                rejected += u64::from(d.rejected);
                for r in &d.rejections {
                    note(&mut blamed, &r.param, &r.reason, 1);
                }
            }
            Err(SweepError::Rejected {
                rejected: r,
                param,
                reason,
                ..
            }) => {
                draws += r;
                rejected += r;
                note(&mut blamed, &param, &reason, r);
            }
            Err(e) => return Err(e),
        }
    }
    if 2 * rejected > draws {
        let (param, (_, reason)) = blamed
            .into_iter()
            .max_by_key(|(_, (n, _))| *n)
            .unwrap_or_else(|| ("the base scene".into(), (0, String::new())));
        return Err(SweepError::Rejected {
            rejected,
            draws,
            param,
            reason,
        });
    }
    Ok(())
}

fn run_pending(
    plan: &SweepPlan,
    opts: &RunOptions,
    partial: &Path,
    pending: &[u64],
    already: u64,
    total: u64,
    observer: &dyn Observer,
) -> Result<(), SweepError> {
    let appender = Mutex::new(Appender::open(partial, plan)?);
    let failure: Mutex<Option<SweepError>> = Mutex::new(None);
    let halt = AtomicBool::new(false);
    let done = AtomicU64::new(already);
    let stop = || halt.load(Ordering::Relaxed) || observer.stop_requested();
    let pool = thread_pool(opts.threads)?;
    observer.progress(already, total);
    pool.install(|| {
        pending.par_chunks(plan.group_size()).for_each(|ids| {
            if stop() {
                return;
            }
            for rows in plan.group_rows(ids, &stop).into_iter().flatten() {
                let written = appender
                    .lock()
                    .map_err(|_| poisoned())
                    .and_then(|mut a| a.append(&rows));
                match written {
                    Ok(()) => observer.progress(done.fetch_add(1, Ordering::Relaxed) + 1, total),
                    Err(e) => {
                        halt.store(true, Ordering::Relaxed);
                        if let Ok(mut f) = failure.lock() {
                            f.get_or_insert(e);
                        }
                    }
                }
            }
        })
    });
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let finished = done.load(Ordering::Relaxed);
    if finished < total {
        return Err(SweepError::Interrupted {
            done: finished,
            total,
        });
    }
    Ok(())
}

fn poisoned() -> SweepError {
    SweepError::Output {
        what: PARTIAL.into(),
        reason: "a worker panicked while writing".into(),
    }
}

/// Sorts the finished rows into `samples.csv` (by id, then law) and writes `summary.json` and
/// the figures; the partial file is removed afterwards.
pub fn finalize(plan: &SweepPlan, dir: &Path, plots: &str) -> Result<SweepSummary, SweepError> {
    finalize_observed(plan, dir, plots, &())
}

/// [`finalize`], the figures left out when `observer` asks to stop before they are drawn
/// (`samples.csv` and `summary.json` are written whatever happens).
pub fn finalize_observed(
    plan: &SweepPlan,
    dir: &Path,
    plots: &str,
    observer: &dyn Observer,
) -> Result<SweepSummary, SweepError> {
    let mut digest = Digest::new(plan, super::plots::wants_targets(plan));
    match finished_index(plan, dir)? {
        Some(index) => index.write_sorted(&dir.join(FINAL), plan, |o| {
            digest.add(o);
            Ok(())
        })?,
        None => write_rows(&dir.join(FINAL), plan, &[])?,
    }
    let (summary, points) = digest.finish();
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    super::store::write_whole(&dir.join("summary.json"), (text + "\n").as_bytes())?;
    if !observer.stop_requested() {
        super::plots::write_all(plan, &summary, points, dir, plots, observer)?;
    }
    let partial = dir.join(PARTIAL);
    if partial.exists() {
        std::fs::remove_file(&partial).map_err(SweepError::output(partial.display()))?;
    }
    Ok(summary)
}

/// The most worker threads a sweep or the suite starts: more than the work can use on any
/// machine this is meant for, and far below what exhausts one.
pub const MAX_THREADS: usize = 256;

/// A pool of `threads` workers (0: one per core), at most [`MAX_THREADS`].
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, SweepError> {
    if threads > MAX_THREADS {
        return Err(SweepError::field(
            "--threads",
            format!("at most {MAX_THREADS}, got {threads} (0 for one per core)"),
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| SweepError::field("--threads", e.to_string()))
}
