//! Kinematic calibration from Python, as `parallel-npd collect` and `identify kinematics`: a
//! scene's robot measured at seeded poses (a dict of arrays), a measurement set calibrated into
//! a report dict whose `estimate` is the scene's new `[estimate]` (`Scene.with_estimate`), and
//! the measurement CSV read and written. Written once, generic over the kind.

use crate::convert::{json_to_py, matrix};
use crate::errors;
use crate::scene::Scene;
use numpy::PyArray1;
use parallel_npd::calibrate::{Index, Measurement, MeasurementSet};
use parallel_npd::scene::{CollectOptions, Prepared, SceneRobot};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A measurement set as a dict: `pose` (P), `theta` (P x N, rad: the encoders' readings),
/// `phi` (P x N, rad: the elbows' readings) where they are measured, `x` (P x D: the measured
/// pose).
fn to_py<'py, const D: usize>(
    py: Python<'py>,
    data: &MeasurementSet<D>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rows = data.rows();
    let pose: Vec<f64> = rows.iter().map(|r| r.pose).collect();
    d.set_item("pose", PyArray1::from_vec(py, pose))?;
    let theta: Vec<Vec<f64>> = rows.iter().map(|r| r.theta.clone()).collect();
    d.set_item("theta", matrix(py, theta, data.n()))?;
    if rows.iter().all(|r| r.phi.is_some()) {
        let phi: Vec<Vec<f64>> = rows.iter().flat_map(|r| r.phi.clone()).collect();
        d.set_item("phi", matrix(py, phi, data.n()))?;
    }
    let x: Vec<Vec<f64>> = rows.iter().map(|r| r.x.iter().copied().collect()).collect();
    d.set_item("x", matrix(py, x, D))?;
    Ok(d)
}

/// A measurement set from a dict of `theta` (P x N) and `x` (P x D), `phi` (P x N) and
/// `pose` optional.
fn from_py<const D: usize>(data: &Bound<'_, PyAny>, n: usize) -> PyResult<MeasurementSet<D>> {
    let get = |key: &str| -> PyResult<Vec<Vec<f64>>> {
        data.get_item(key)
            .map_err(|_| errors::argument("data", format!("needs `{key}`")))?
            .extract::<Vec<Vec<f64>>>()
            .map_err(|e| errors::argument(&format!("data.{key}"), e))
    };
    let (theta, x) = (get("theta")?, get("x")?);
    if theta.len() != x.len() {
        let reason = format!("{} rows of theta against {} of x", theta.len(), x.len());
        return Err(errors::argument("data", reason));
    }
    let pose: Option<Vec<f64>> = match data.get_item("pose") {
        Ok(p) => Some(p.extract().map_err(|e| errors::argument("data.pose", e))?),
        Err(_) => None,
    };
    let phi = match data.get_item("phi") {
        Ok(p) if !p.is_none() => Some(get("phi")?),
        _ => None,
    };
    if let Some(phi) = &phi
        && phi.len() != x.len()
    {
        let reason = format!("{} rows of phi against {} of x", phi.len(), x.len());
        return Err(errors::argument("data", reason));
    }
    let mut rows = Vec::with_capacity(x.len());
    for (k, (t, xk)) in theta.into_iter().zip(x).enumerate() {
        if xk.len() != D {
            let reason = format!("row {}: {} values where the task has {D}", k + 1, xk.len());
            return Err(errors::argument("data.x", reason));
        }
        rows.push(Measurement {
            pose: pose
                .as_ref()
                .and_then(|p| p.get(k).copied())
                .unwrap_or(k as f64),
            theta: t,
            phi: phi.as_ref().map(|p| p[k].clone()),
            x: nalgebra::SVector::from_column_slice(&xk),
        });
    }
    MeasurementSet::new(rows, n).map_err(|e| errors::argument("data", e))
}

fn index_of(name: &str) -> PyResult<Index> {
    match name {
        "o1" => Ok(Index::O1),
        "o2" => Ok(Index::O2),
        "o3" => Ok(Index::O3),
        "o4" => Ok(Index::O4),
        "o5" => Ok(Index::O5),
        other => Err(errors::argument(
            "select",
            format!("`{other}` is not an index: o1, o2, o3, o4 or o5"),
        )),
    }
}

/// Measures `scene`'s true robot at `poses` seeded poses around X(t0) with the scene's sensor
/// noise (or `camera_noise` m, `encoder_noise` rad) and encoder offsets (or
/// `encoder_offsets`); `region` the half-widths (m, m[, rad]); `select = "o4"` chooses the
/// poses among `candidates` by that observability index; `settle` s: measured on the engine,
/// each pose reached by the scene's law and read at rest; `elbows`: the passive joints read
/// too (with `elbow_noise`, default the encoders', and `elbow_offsets`). Returns `{"pose",
/// "theta", "x"}`, and `"phi"` with `elbows`.
#[pyfunction]
#[pyo3(signature = (scene, poses, seed = 1, region = None, camera_noise = None, encoder_noise = None, encoder_offsets = None, select = None, candidates = 200, settle = None, elbows = false, elbow_noise = None, elbow_offsets = None))]
#[allow(clippy::too_many_arguments)]
pub fn collect(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    poses: usize,
    seed: u64,
    region: Option<Vec<f64>>,
    camera_noise: Option<f64>,
    encoder_noise: Option<f64>,
    encoder_offsets: Option<Vec<f64>>,
    select: Option<&str>,
    candidates: usize,
    settle: Option<f64>,
    elbows: bool,
    elbow_noise: Option<f64>,
    elbow_offsets: Option<Vec<f64>>,
) -> PyResult<Py<PyAny>> {
    let options = CollectOptions {
        poses,
        seed,
        region,
        camera_noise,
        encoder_noise,
        encoder_offsets,
        elbows,
        elbow_noise,
        elbow_offsets,
        select: select.map(index_of).transpose()?.map(|i| (i, candidates)),
        engine_settle: settle,
    };
    let any = Scene::argument(scene)?;
    parallel_npd::for_any_scene!(&any, p => {
        let (data, _, _) = p.collect(&options).map_err(errors::scene)?;
        Ok(to_py(py, &data)?.into_any().unbind())
    })
}

/// Calibrates `scene`'s estimate from `data` (a dict from `collect` or `read_measurements`),
/// as `parallel-npd identify kinematics`: every `hold_out`-th pose held out (0: none),
/// residuals weighted by the scene's (or the given) noise (`elbow_noise` for a set that reads
/// the elbows; default the encoders'). Returns the report as a dict
/// (`estimates` with standard errors, `fixed`, `undetermined`, `train_rms_m`,
/// `held_out_rms_m`, `observability`, ...) and `estimate`, the calibrated `[estimate]` table.
#[pyfunction]
#[pyo3(signature = (scene, data, hold_out = 5, camera_noise = None, encoder_noise = None, elbow_noise = None))]
pub fn calibrate(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    data: &Bound<'_, PyAny>,
    hold_out: usize,
    camera_noise: Option<f64>,
    encoder_noise: Option<f64>,
    elbow_noise: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let any = Scene::argument(scene)?;
    let noise = (camera_noise, encoder_noise, elbow_noise);
    parallel_npd::for_any_scene!(&any, p => calibrate_scene(py, p, data, hold_out, noise))
}

fn calibrate_scene<R: SceneRobot<D>, const D: usize>(
    py: Python<'_>,
    p: &Prepared<R, D>,
    data: &Bound<'_, PyAny>,
    hold_out: usize,
    (camera, encoder, elbow): (Option<f64>, Option<f64>, Option<f64>),
) -> PyResult<Py<PyAny>> {
    let set = from_py::<D>(data, p.robot().n())?;
    let noise = p.sensor_noise(camera, encoder, elbow);
    let (c, fitted, held) = p.calibrate(&set, &noise, hold_out).map_err(errors::scene)?;
    let mut report = serde_json::to_value(&c).map_err(errors::internal)?;
    let estimate = parallel_npd::scene::estimate_of(&c.geometry);
    report["estimate"] = serde_json::to_value(estimate).map_err(errors::internal)?;
    report["fitted_poses"] = fitted.into();
    report["held_out_poses"] = held.into();
    json_to_py(py, &report)
}

/// Reads a measurement CSV (`pose, theta_1..theta_N[, phi_1..phi_N], x, y[, psi]`) for
/// `scene`'s robot, refused by row and column when it does not fit: `{"pose", "theta", "x"}`
/// (and `"phi"`).
#[pyfunction]
pub fn read_measurements(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    path: PathBuf,
) -> PyResult<Py<PyAny>> {
    let text = std::fs::read_to_string(&path)
        .map_err(|e| errors::argument("path", format!("{}: {e}", path.display())))?;
    let any = Scene::argument(scene)?;
    parallel_npd::for_any_scene!(&any, p => read_for(py, p, &text, &path))
}

fn read_for<R: SceneRobot<D>, const D: usize>(
    py: Python<'_>,
    p: &Prepared<R, D>,
    text: &str,
    path: &std::path::Path,
) -> PyResult<Py<PyAny>> {
    let set = MeasurementSet::<D>::from_csv(text, p.robot().n())
        .map_err(|e| errors::argument("path", format!("{}: {e}", path.display())))?;
    Ok(to_py(py, &set)?.into_any().unbind())
}

fn csv_for<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    data: &Bound<'_, PyAny>,
) -> PyResult<String> {
    Ok(from_py::<D>(data, p.robot().n())?.to_csv())
}

/// Writes `data` (`{"theta", "x"[, "phi", "pose"]}`) for `scene`'s robot as a measurement CSV.
#[pyfunction]
pub fn write_measurements(
    scene: &Bound<'_, PyAny>,
    data: &Bound<'_, PyAny>,
    path: PathBuf,
) -> PyResult<()> {
    let any = Scene::argument(scene)?;
    let text = parallel_npd::for_any_scene!(&any, p => csv_for(p, data))?;
    std::fs::write(&path, text).map_err(|e| errors::output(format!("{}: {e}", path.display())))
}
