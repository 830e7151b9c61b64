//! Monte-Carlo sweeps of a platform-robot scene over the platform's geometry and inertia, the
//! controller's estimate, the start and the target, and the gains: its mass, inertia and centre
//! of mass, the attachment points, the estimate's kinematic error, `X(t0)` and `X_d` moved and
//! turned, `Kp` scaled, `mu`, `omega`. Each sample's draws come from `(seed, sample id)` alone (ChaCha8
//! with the id as its stream), so the rows do not depend on the thread count; rows are appended
//! and flushed one at a time (`rows.csv`), an interrupted sweep keeps them and `resume` skips
//! them (`manifest.json` keeps the settings, so a resume of other settings is refused);
//! `summary.json` says how many runs settled within the scene's tolerances.

use super::{SweepError, wilson_interval};
use crate::runner::{ModelKind, Observer};
use crate::scene::platform::{PlatformPrepared, PlatformScene, PlatformSummary};
use crate::scene::{SceneError, Source};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

use std::sync::Mutex;

mod draw;

pub use draw::{PlatformParam, PlatformVary};
use draw::{apply, check_vary, write_out_robot};

/// A platform sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformSweepFile {
    /// One line saying what it asks.
    pub description: String,
    /// The platform scene, relative to the sweep file (or a shipped one's name).
    pub scene: String,
    /// Samples (1 to [`super::MAX_SAMPLES`]).
    pub samples: u64,
    /// The seed.
    pub seed: u64,
    /// Each run's length, s (the scene's when absent).
    #[serde(default)]
    pub duration: Option<f64>,
    /// `analytic` (default) or `engine`.
    #[serde(default)]
    pub model: Option<String>,
    /// The swept parameters, each drawn uniformly in `[lo, hi]`.
    pub vary: Vec<PlatformVary>,
}

/// Whether the sweep file `source` is a platform sweep: its `scene` is a platform scene.
pub fn is_platform_sweep(source: &Source) -> bool {
    let Ok(text) = source.read() else {
        return false;
    };
    let Ok(t) = text.parse::<toml::Table>() else {
        return false;
    };
    let Some(scene) = t.get("scene").and_then(|s| s.as_str()) else {
        return false;
    };
    source
        .beside(scene)
        .and_then(|s| s.read().map(|t| t.into_owned()))
        .is_ok_and(|text| crate::scene::platform::is_platform_scene(&text))
}

/// A checked platform sweep.
#[derive(Debug, Clone)]
pub struct PlatformSweep {
    file: PlatformSweepFile,
    base: PlatformPrepared,
    model: ModelKind,
}

impl PlatformSweep {
    /// Reads and checks the sweep file `source`; its scene must lie beside it, under the
    /// working directory or under `roots` (as a point-robot sweep's).
    pub fn open(source: &Source, roots: &crate::scene::Roots) -> Result<Self, SweepError> {
        let name = source.display_name();
        let file: PlatformSweepFile = crate::scene::parse_toml(&source.read()?, &name)?;
        let scene_source = source.beside_in(&file.scene, roots)?;
        let scene = scene_source.read()?;
        let base = crate::scene::platform::parse_platform(&scene, &scene_source.display_name())?;
        if !(1..=super::MAX_SAMPLES).contains(&file.samples) {
            return Err(SweepError::field(
                "samples",
                format!("must be 1 to {}", super::MAX_SAMPLES),
            ));
        }
        let model = match file.model.as_deref() {
            None | Some("analytic") => ModelKind::Analytic,
            Some("engine") => ModelKind::Engine,
            Some(m) => {
                return Err(SweepError::field(
                    "model",
                    format!("`{m}`: expected `analytic` or `engine`"),
                ));
            }
        };
        check_vary(&file.vary, &base)?;
        if let Some(d) = file.duration
            && !(d.is_finite() && d > 0.0)
        {
            return Err(SweepError::field("duration", "must be finite and > 0 s"));
        }
        Ok(Self { file, base, model })
    }

    /// `samples` samples instead of the file's (1 to [`super::MAX_SAMPLES`]); `field` names
    /// the option in the error.
    pub fn with_samples(mut self, samples: u64, field: &str) -> Result<Self, SweepError> {
        if !(1..=super::MAX_SAMPLES).contains(&samples) {
            return Err(SweepError::field(
                field,
                format!("must be 1 to {}", super::MAX_SAMPLES),
            ));
        }
        self.file.samples = samples;
        Ok(self)
    }

    /// Draws from `seed` instead of the file's.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.file.seed = seed;
        self
    }

    /// Runs of `duration` s instead of the file's (finite, > 0); `field` names the option.
    pub fn with_duration(mut self, duration: f64, field: &str) -> Result<Self, SweepError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(SweepError::field(field, "must be finite and > 0 s"));
        }
        self.file.duration = Some(duration);
        Ok(self)
    }

    /// Runs on `model` instead of the file's.
    pub fn with_model(mut self, model: ModelKind) -> Self {
        self.model = model;
        self
    }

    /// The file as parsed (with the overrides applied).
    pub fn file(&self) -> &PlatformSweepFile {
        &self.file
    }

    /// The scene of sample `id`: the base scene with that sample's draws, and the values drawn
    /// (in `vary` order).
    pub fn sample_scene(&self, id: u64) -> Result<(PlatformPrepared, Vec<f64>), SceneError> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.file.seed);
        rng.set_stream(id);
        let mut scene: PlatformScene = self.base.scene().clone();
        write_out_robot(&mut scene, &self.base);
        let mut values = Vec::with_capacity(self.file.vary.len());
        for v in &self.file.vary {
            let value = v.lo + (v.hi - v.lo) * rng.random::<f64>();
            apply(&mut scene, v.param, value, &mut rng);
            values.push(value);
        }
        let p = PlatformPrepared::new(scene, self.base.name())?;
        Ok((p, values))
    }

    /// Runs every sample not yet in `out/rows.csv` on `threads` threads (0: all cores) and
    /// writes `out/summary.json`; stops between samples when `observer` asks (the finished rows
    /// kept, an `Interrupted` error returned).
    pub fn execute(
        &self,
        out: &Path,
        threads: usize,
        observer: &dyn Observer,
    ) -> Result<PlatformSweepSummary, SweepError> {
        std::fs::create_dir_all(out).map_err(SweepError::output(out.display()))?;
        let rows = out.join("rows.csv");
        self.check_manifest(out, rows.exists())?;
        let done = self.done_samples(&rows)?;
        let file = self.open_rows(&rows, done.is_empty())?;
        let writer = Mutex::new(file);
        let todo: Vec<u64> = (0..self.file.samples)
            .filter(|i| !done.contains(i))
            .collect();
        let finished = std::sync::atomic::AtomicU64::new(done.len() as u64);
        let pool = super::thread_pool(threads)?;
        pool.install(|| {
            todo.par_iter().try_for_each(|&id| {
                if observer.stop_requested() {
                    return Err(SweepError::Stopped {
                        what: "samples left".into(),
                    });
                }
                let line = self.run_sample(id)?;
                let mut w = writer
                    .lock()
                    .map_err(|_| SweepError::field("rows", "lock poisoned"))?;
                w.write_all(line.as_bytes())
                    .and_then(|()| w.flush())
                    .map_err(SweepError::output(rows.display()))?;
                let n = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                observer.progress(n, self.file.samples);
                Ok(())
            })
        })
        .map_err(|e| match e {
            SweepError::Stopped { .. } => SweepError::Interrupted {
                done: finished.load(std::sync::atomic::Ordering::Relaxed),
                total: self.file.samples,
            },
            e => e,
        })?;
        let summary = summarize(&rows, self.file.samples)?;
        let json = serde_json::to_string_pretty(&summary).unwrap_or_default();
        std::fs::write(out.join("summary.json"), json + "\n")
            .map_err(SweepError::output(out.join("summary.json").display()))?;
        Ok(summary)
    }

    /// The settings the rows in `out` were drawn with (`manifest.json`): written when the
    /// sweep starts, compared when it resumes, so rows of other settings are never mixed in.
    fn check_manifest(&self, out: &Path, resuming: bool) -> Result<(), SweepError> {
        let path = out.join("manifest.json");
        let mine = serde_json::json!({"file": self.file, "model": self.model});
        let text = serde_json::to_string_pretty(&mine).unwrap_or_default() + "\n";
        if resuming {
            let theirs = std::fs::read_to_string(&path).unwrap_or_default();
            if theirs != text {
                return Err(SweepError::field(
                    "out",
                    format!(
                        "{} holds a sweep of other settings (its manifest.json differs)",
                        out.display()
                    ),
                ));
            }
            return Ok(());
        }
        std::fs::write(&path, text).map_err(SweepError::output(path.display()))
    }

    fn header(&self) -> String {
        let mut cols = vec!["sample".to_string()];
        cols.extend(self.file.vary.iter().map(|v| v.param.name().to_string()));
        cols.extend(
            [
                "settled_at_s",
                "final_position_error_m",
                "final_angle_error_rad",
                "max_torque_nm",
                "fault",
            ]
            .map(String::from),
        );
        cols.join(",") + "\n"
    }

    /// The samples already in `rows` (a file of this sweep's header), none when it is absent.
    fn done_samples(&self, rows: &Path) -> Result<std::collections::HashSet<u64>, SweepError> {
        let Ok(text) = std::fs::read_to_string(rows) else {
            return Ok(Default::default());
        };
        if !text.starts_with(&self.header()) {
            return Err(SweepError::field(
                "out",
                format!("{} holds another sweep's rows", rows.display()),
            ));
        }
        // Only whole lines count: a row cut by a kill is run again.
        let whole = text.rfind('\n').map_or("", |end| &text[..end]);
        Ok(whole
            .lines()
            .skip(1)
            .filter_map(|l| l.split(',').next()?.parse().ok())
            .collect())
    }

    fn open_rows(&self, rows: &Path, fresh: bool) -> Result<std::fs::File, SweepError> {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(rows)
            .map_err(SweepError::output(rows.display()))?;
        if fresh {
            f.set_len(0).map_err(SweepError::output(rows.display()))?;
            f.write_all(self.header().as_bytes())
                .map_err(SweepError::output(rows.display()))?;
        } else {
            // Cut a half-written last row (a killed sweep) back to whole lines.
            let text = std::fs::read_to_string(rows).map_err(SweepError::output(rows.display()))?;
            let keep = text.rfind('\n').map_or(0, |i| i + 1);
            f.set_len(keep as u64)
                .map_err(SweepError::output(rows.display()))?;
        }
        Ok(f)
    }

    /// One sample's CSV row: its draws and how its run ended.
    fn run_sample(&self, id: u64) -> Result<String, SweepError> {
        let (p, values) = self.sample_scene(id)?;
        let choice = match self.model {
            ModelKind::Engine => crate::scene::ModelChoice::Engine,
            _ => crate::scene::ModelChoice::Analytic,
        };
        let report = p.run(Some(choice), self.file.duration, &())?;
        let s: &PlatformSummary = &report.models[0].summary;
        let mut cells = vec![id.to_string()];
        cells.extend(values.iter().map(|v| v.to_string()));
        cells.push(s.settled_at_s.map_or(String::new(), |t| t.to_string()));
        cells.extend(
            [
                s.final_position_error_m,
                s.final_angle_error_rad,
                s.max_torque_nm,
            ]
            .map(|v| {
                if v.is_finite() {
                    v.to_string()
                } else {
                    String::new()
                }
            }),
        );
        let fault = report.models[0].run.fault.as_ref().map_or("", |f| f.kind());
        cells.push(fault.to_string());
        Ok(cells.join(",") + "\n")
    }
}

/// What a platform sweep found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformSweepSummary {
    /// Samples asked for.
    pub samples: u64,
    /// Rows written.
    pub done: u64,
    /// Runs that settled within the scene's tolerances.
    pub settled: u64,
    /// Its fraction with a 95 % Wilson interval.
    pub settled_fraction: f64,
    /// The interval.
    pub settled_interval: (f64, f64),
    /// Runs stopped by a fault.
    pub faults: u64,
    /// The median settling time of the runs that settled, s.
    pub median_settled_at_s: Option<f64>,
    /// The largest final position error among the runs that did not stop on a fault, m.
    pub worst_final_position_error_m: f64,
    /// The largest final angle error among them, rad.
    pub worst_final_angle_error_rad: f64,
}

/// The summary of the rows in `rows`.
pub fn summarize(rows: &Path, samples: u64) -> Result<PlatformSweepSummary, SweepError> {
    let text = std::fs::read_to_string(rows).map_err(SweepError::output(rows.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(ts), Some(pe), Some(ae), Some(fa)) = (
        col("settled_at_s"),
        col("final_position_error_m"),
        col("final_angle_error_rad"),
        col("fault"),
    ) else {
        return Err(SweepError::field("rows", "not a platform sweep's rows"));
    };
    let (mut done, mut faults) = (0u64, 0u64);
    let mut settle = Vec::new();
    let (mut worst_p, mut worst_a) = (0.0f64, 0.0f64);
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        if c.len() != header.len() {
            continue;
        }
        done += 1;
        if !c[fa].is_empty() {
            faults += 1;
            continue;
        }
        if let Ok(t) = c[ts].parse::<f64>() {
            settle.push(t);
        }
        worst_p = worst_p.max(c[pe].parse().unwrap_or(0.0));
        worst_a = worst_a.max(c[ae].parse().unwrap_or(0.0));
    }
    settle.sort_by(f64::total_cmp);
    let settled = settle.len() as u64;
    Ok(PlatformSweepSummary {
        samples,
        done,
        settled,
        settled_fraction: if done > 0 {
            settled as f64 / done as f64
        } else {
            0.0
        },
        settled_interval: wilson_interval(settled, done),
        faults,
        median_settled_at_s: settle.get(settle.len() / 2).copied(),
        worst_final_position_error_m: worst_p,
        worst_final_angle_error_rad: worst_a,
    })
}

/// Where a platform sweep writes by default: `out/sweeps/NAME`.
pub fn default_out(path: &Path) -> PathBuf {
    let name = path
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from("out/sweeps").join(name)
}
