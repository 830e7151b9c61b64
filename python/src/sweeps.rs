//! Sweeps (run, shard, resume, merge), the task suite, and a sweep's `samples.csv` as arrays:
//! the command-line tool's `sweep`, `merge` and `suite`, from Python.

use crate::convert::json_to_py;
use crate::errors;
use crate::scene::PySignals;
use numpy::PyArray1;
use parallel_npd::scene::{Kind, ModelChoice, Roots, Source};
use parallel_npd::suite::Suite;
use parallel_npd::sweep::{self as sw, RunOptions, Shard, SweepPlan};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// A finished sweep's `summary.json` (its directory or the file) as a dict.
#[pyfunction]
pub fn read_summary(py: Python<'_>, path: PathBuf) -> PyResult<Py<PyAny>> {
    let dir = if path.is_dir() {
        path
    } else {
        path.parent().map(Path::to_path_buf).unwrap_or_default()
    };
    summary_of(py, &dir)
}

/// Reads a directory's `summary.json`.
fn summary_of(py: Python<'_>, dir: &Path) -> PyResult<Py<PyAny>> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| errors::output(format!("{}: {e}", path.display())))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| errors::output(format!("{}: {e}", path.display())))?;
    json_to_py(py, &v)
}

/// Runs the sweep `source` (a file or shipped name; of a point-robot or a platform-robot scene)
/// into `out`, as `parallel-npd sweep`:
/// `samples`, `duration` (s), `seed` and `model` override the file's; `shard = (k, n)` runs the
/// k-th of n parts (1-based) for a later `merge`; `resume` finishes a sweep already in `out`;
/// `allow_roots` are directories besides the sweep file's own its scenes may come from.
/// Returns the `summary.json` dict. The GIL is released; Ctrl-C stops it with every finished
/// sample kept (resume later) and raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (source, out, samples = None, duration = None, seed = None, model = None, threads = 0, shard = None, resume = false, allow_roots = Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn sweep(
    py: Python<'_>,
    source: PathBuf,
    out: PathBuf,
    samples: Option<u64>,
    duration: Option<f64>,
    seed: Option<u64>,
    model: Option<&str>,
    threads: usize,
    shard: Option<(u64, u64)>,
    resume: bool,
    allow_roots: Vec<PathBuf>,
) -> PyResult<Py<PyAny>> {
    let src = Source::resolve(&source.to_string_lossy(), Kind::Sweep).map_err(errors::scene)?;
    let roots = Roots::new(&allow_roots, "allow_roots").map_err(errors::scene)?;
    let mut plan = SweepPlan::open_in(&src, &roots).map_err(errors::sweep)?;
    if let Some(n) = samples {
        plan = plan.with_samples(n, "samples").map_err(errors::sweep)?;
    }
    if let Some(d) = duration {
        plan = plan.with_duration(d, "duration").map_err(errors::sweep)?;
    }
    if let Some(s) = seed {
        plan = plan.with_seed(s);
    }
    if let Some(m) = model {
        plan = plan.with_model(crate::scene::model_kind(m)?);
    }
    let shard = match shard {
        Some((k, n)) => Shard::new(k, n).map_err(errors::sweep)?,
        None => Shard::ALL,
    };
    let opts = RunOptions {
        threads,
        out: out.clone(),
        resume,
        shard,
        plots: "png".into(),
    };
    let signals = PySignals::new();
    py.detach(|| sw::execute(&plan, &opts, &signals))
        .map_err(errors::sweep)?;
    signals.raise_if_interrupted()?;
    summary_of(py, &out)
}

/// Joins finished shards of one sweep into `out`, as `parallel-npd merge`: the same
/// `samples.csv` and `summary.json` as one run. Returns the summary dict.
#[pyfunction]
pub fn merge(py: Python<'_>, out: PathBuf, shards: Vec<PathBuf>) -> PyResult<Py<PyAny>> {
    let first = shards
        .first()
        .ok_or_else(|| errors::argument("shards", "needs at least one shard directory"))?;
    let plan = sw::plan_of(first).map_err(errors::sweep)?;
    py.detach(|| sw::merge(&plan, &out, &shards, "png"))
        .map_err(errors::sweep)?;
    summary_of(py, &out)
}

/// Runs the task suite `source` (a file or the shipped `"suite"`) on `model` ("engine",
/// "analytic" or "both") and returns its rows as a list of dicts (`robot`, `task`, `law`,
/// `model`, `rms_error_m`, `max_error_m`, `rms_angle_error_rad`, `max_angle_error_rad` (platform
/// robots; `None` for point robots), `settle_time_1mm_s`, `peak_torque_nm`, `internal_force_nm`,
/// `fault`); `allow_roots` are directories besides the suite file's own its scenes may come
/// from.
#[pyfunction]
#[pyo3(signature = (source = PathBuf::from("suite"), model = "both", threads = 0, allow_roots = Vec::new()))]
pub fn suite(
    py: Python<'_>,
    source: PathBuf,
    model: &str,
    threads: usize,
    allow_roots: Vec<PathBuf>,
) -> PyResult<Py<PyAny>> {
    let src = Source::resolve(&source.to_string_lossy(), Kind::Suite).map_err(errors::scene)?;
    let roots = Roots::new(&allow_roots, "allow_roots").map_err(errors::scene)?;
    let suite = Suite::open_in(&src, &roots).map_err(errors::sweep)?;
    let models = model
        .parse::<ModelChoice>()
        .map_err(|e| errors::argument("model", e))?
        .models();
    let signals = PySignals::new();
    let rows = py
        .detach(|| suite.run(&models, threads, &signals))
        .map_err(errors::sweep)?;
    signals.raise_if_interrupted()?;
    let v = serde_json::to_value(&rows.rows).map_err(errors::internal)?;
    json_to_py(py, &v)
}

/// One CSV column as numbers (empty cells NaN), booleans, or text.
fn column<'py>(py: Python<'py>, cells: &[&str], text: bool) -> PyResult<Bound<'py, PyAny>> {
    let numbers: Option<Vec<f64>> = (!text)
        .then(|| {
            cells
                .iter()
                .map(|c| match *c {
                    "" => Some(f64::NAN),
                    c => c.parse::<f64>().ok(),
                })
                .collect()
        })
        .flatten();
    if let Some(v) = numbers {
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    let flags: Option<Vec<bool>> = cells.iter().map(|c| c.parse::<bool>().ok()).collect();
    if let Some(v) = flags {
        return Ok(PyArray1::from_vec(py, v).into_any());
    }
    let text: Vec<Option<&str>> = cells
        .iter()
        .map(|c| (!c.is_empty()).then_some(*c))
        .collect();
    Ok(text.into_pyobject(py)?.into_any())
}

/// A sweep's `samples.csv` (a directory or the file) as a dict of columns: numbers as float
/// arrays (empty cells NaN), `settled` and the like as bool arrays, text (`law`, `sweep` the
/// fingerprint, `fault`) as lists (None for empty). pandas: `pandas.DataFrame(read_samples(dir))`.
#[pyfunction]
pub fn read_samples<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let file = if path.is_dir() {
        path.join("samples.csv")
    } else {
        path
    };
    let fail = |e: &dyn std::fmt::Display| errors::output(format!("{}: {e}", file.display()));
    let mut reader = csv::Reader::from_path(&file).map_err(|e| fail(&e))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(|e| fail(&e))?
        .iter()
        .map(str::to_string)
        .collect();
    let records: Vec<csv::StringRecord> = reader
        .records()
        .collect::<Result<_, _>>()
        .map_err(|e| fail(&e))?;
    let rows: Vec<Vec<&str>> = records.iter().map(|r| r.iter().collect()).collect();
    let d = PyDict::new(py);
    for (j, name) in header.iter().enumerate() {
        let cells: Vec<&str> = rows.iter().map(|r| r[j]).collect();
        // The identifying columns are text even when a value looks like a number (a
        // fingerprint of decimal digits only).
        let text = matches!(name.as_str(), "law" | "sweep" | "fault");
        d.set_item(name, column(py, &cells, text)?)?;
    }
    Ok(d)
}
