//! Values across the boundary: JSON values to Python objects (through Python's `json`, so a
//! summary is a plain dict), traces to dicts of numpy arrays.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use parallel_npd::runner::Trace;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A JSON value as the Python object `json.loads` makes of it.
pub(crate) fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    let text = serde_json::to_string(v).map_err(crate::errors::internal)?;
    Ok(py.import("json")?.call_method1("loads", (text,))?.unbind())
}

/// A Python object as JSON (through Python's `json`).
pub(crate) fn py_to_json(obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let py = obj.py();
    let text: String = py
        .import("json")?
        .call_method1("dumps", (obj,))?
        .extract()?;
    serde_json::from_str(&text).map_err(crate::errors::internal)
}

/// An `n x k` array from rows of `k` values.
pub(crate) fn matrix<'py>(
    py: Python<'py>,
    rows: Vec<Vec<f64>>,
    k: usize,
) -> Bound<'py, PyArray2<f64>> {
    let n = rows.len();
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    // `flat` has exactly n * k entries: every row was built with k of them.
    PyArray1::from_vec(py, flat)
        .reshape([n, k])
        .unwrap_or_else(|_| PyArray2::zeros(py, [n, k], false))
}

/// A vector as a numpy array.
pub(crate) fn vector<'py, const D: usize>(
    py: Python<'py>,
    v: &nalgebra::SVector<f64, D>,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// `D` finite values from a sequence or array argument named `name` (unit `unit`), checked.
pub(crate) fn task_vector<const D: usize>(
    v: &[f64],
    name: &str,
    unit: &str,
) -> PyResult<nalgebra::SVector<f64, D>> {
    if v.len() != D {
        return Err(crate::errors::argument(
            name,
            format!("needs {D} values ({unit}), got {}", v.len()),
        ));
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(crate::errors::argument(name, "must be finite"));
    }
    Ok(nalgebra::SVector::from_column_slice(v))
}

/// A trace as a dict of arrays: `t` (n), `x`, `xdot`, `x_d` (n x D: `(x, y)`, a platform's
/// `(x, y, psi)`), `tau` (n x m), `q` (n x 2N), `loop_gap` (n; NaN for the analytic model),
/// `cond_s`, `internal_force` (n), `weights_norm` (n; 0 for laws without weights),
/// `saturated` (n x m, bool as 0/1).
pub(crate) fn trace_to_py<'py, const D: usize>(
    py: Python<'py>,
    trace: &Trace<D>,
) -> PyResult<Bound<'py, PyDict>> {
    type Sample<const D: usize> = parallel_npd::runner::Sample<D>;
    let s = &trace.samples;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&Sample<D>) -> f64| -> Vec<f64> { s.iter().map(f).collect() };
    let width = |f: &dyn Fn(&Sample<D>) -> usize| s.first().map_or(0, f);
    d.set_item("model", trace.model.to_string())?;
    d.set_item("t", PyArray1::from_vec(py, col(&|x| x.t)))?;
    let rows = |f: &dyn Fn(&Sample<D>) -> nalgebra::SVector<f64, D>| {
        matrix(py, s.iter().map(|x| f(x).as_slice().to_vec()).collect(), D)
    };
    d.set_item("x", rows(&|x| x.x))?;
    d.set_item("xdot", rows(&|x| x.xdot))?;
    d.set_item("x_d", rows(&|x| x.x_d))?;
    let m = width(&|x| x.tau.len());
    d.set_item(
        "tau",
        matrix(py, s.iter().map(|x| x.tau.clone()).collect(), m),
    )?;
    let nq = width(&|x| x.q.len());
    d.set_item("q", matrix(py, s.iter().map(|x| x.q.clone()).collect(), nq))?;
    d.set_item(
        "loop_gap",
        PyArray1::from_vec(py, col(&|x| x.loop_gap.unwrap_or(f64::NAN))),
    )?;
    d.set_item("cond_s", PyArray1::from_vec(py, col(&|x| x.cond_s)))?;
    d.set_item(
        "internal_force",
        PyArray1::from_vec(py, col(&|x| x.internal_force)),
    )?;
    let norm = |w: &[f64]| w.iter().map(|v| v * v).sum::<f64>().sqrt();
    d.set_item(
        "weights_norm",
        PyArray1::from_vec(py, col(&|x| norm(&x.weights))),
    )?;
    let sat = s
        .iter()
        .map(|x| {
            x.saturated
                .iter()
                .map(|b| f64::from(u8::from(*b)))
                .collect()
        })
        .collect();
    d.set_item("saturated", matrix(py, sat, m))?;
    Ok(d)
}
