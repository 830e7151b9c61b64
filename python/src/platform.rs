//! `PlatformScene`: a checked scene of a platform robot (`X = (x, y, psi)`) from a file, a
//! shipped name, TOML text or a dict; its runs with numpy traces whose pose columns are of the
//! task dimension 3, and the robot's kinematics and task-space dynamics as arrays.

use crate::convert::{json_to_py, matrix, py_to_json};
use crate::errors;
use crate::scene::PySignals;
use nalgebra::Vector3;
use numpy::{PyArray1, PyReadonlyArray1};
use parallel_npd::model::platform_task_space;
use parallel_npd::runner::PlatformRun;
use parallel_npd::scene::platform::{
    PlatformPrepared, PlatformReport, PlatformScene as SceneSpec, is_platform_scene, parse_platform,
};
use parallel_npd::scene::{Kind, ModelChoice, Source};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// A platform-robot scene ready to run: the robot, the estimate, the start, the target, the law
/// and the simulation settings, all checked.
#[pyclass(module = "parallel_npd", frozen)]
pub struct PlatformScene {
    prepared: PlatformPrepared,
}

/// A pose or twist argument: three finite numbers.
fn pose(name: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vector3<f64>> {
    let v = a.as_slice().map_err(|e| errors::argument(name, e))?;
    match v {
        [x, y, psi] if v.iter().all(|c| c.is_finite()) => Ok(Vector3::new(*x, *y, *psi)),
        _ => Err(errors::argument(
            name,
            format!("expected 3 finite values (m, m, rad), got {v:?}"),
        )),
    }
}

/// A run as a dict of arrays: `t` (n), `x`, `xdot`, `x_d` (n x 3), `tau` (n x k), `q` (n x 2k),
/// `loop_gap`, `weights_norm` (n).
fn run_to_py<'py>(py: Python<'py>, run: &PlatformRun) -> PyResult<Bound<'py, PyDict>> {
    let s = &run.samples;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&parallel_npd::runner::PlatformSample) -> f64| -> Vec<f64> {
        s.iter().map(f).collect()
    };
    d.set_item("t", PyArray1::from_vec(py, col(&|x| x.t)))?;
    let triples = |f: &dyn Fn(&parallel_npd::runner::PlatformSample) -> Vector3<f64>| {
        matrix(py, s.iter().map(|x| f(x).as_slice().to_vec()).collect(), 3)
    };
    d.set_item("x", triples(&|x| x.x))?;
    d.set_item("xdot", triples(&|x| x.xdot))?;
    d.set_item("x_d", triples(&|x| x.x_desired))?;
    let k = s.first().map_or(0, |x| x.tau.len());
    d.set_item(
        "tau",
        matrix(py, s.iter().map(|x| x.tau.clone()).collect(), k),
    )?;
    d.set_item(
        "q",
        matrix(
            py,
            s.iter().map(|x| x.q.as_slice().to_vec()).collect(),
            2 * k,
        ),
    )?;
    d.set_item("loop_gap", PyArray1::from_vec(py, col(&|x| x.loop_gap)))?;
    d.set_item(
        "weights_norm",
        PyArray1::from_vec(py, col(&|x| x.state_norm)),
    )?;
    Ok(d)
}

fn report_to_py<'py>(py: Python<'py>, report: &PlatformReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", json_to_py(py, &report.to_json())?)?;
    let traces = PyDict::new(py);
    for m in &report.models {
        traces.set_item(m.summary.model.to_string(), run_to_py(py, &m.run)?)?;
    }
    d.set_item("traces", traces)?;
    let fault = report
        .models
        .iter()
        .find_map(|m| m.run.fault.as_ref().map(|f| f.to_string()));
    d.set_item("stop", fault)?;
    Ok(d)
}

#[pymethods]
impl PlatformScene {
    /// A platform scene from a file path or the name of a shipped one (`"three_rrr"`,
    /// `"four_rrr"`).
    #[staticmethod]
    fn open(source: PathBuf) -> PyResult<Self> {
        let name = source.to_string_lossy();
        let source = Source::resolve(&name, Kind::Platform)
            .or_else(|_| Source::resolve(&name, Kind::Scene))
            .map_err(errors::scene)?;
        let text = source.read().map_err(errors::scene)?;
        Self::from_toml(&text, &source.display_name())
    }

    /// A platform scene from TOML text; `name` names it in messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "scene"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        if !is_platform_scene(text) {
            return Err(errors::argument(
                "robot",
                "not a platform scene: [robot] names no platform preset and has no `platform` \
                 (open it with Scene)",
            ));
        }
        parse_platform(text, name)
            .map(|prepared| Self { prepared })
            .map_err(errors::scene)
    }

    /// A platform scene from a dict of the scene file's shape.
    #[staticmethod]
    #[pyo3(signature = (d, name = "scene"))]
    fn from_dict(d: &Bound<'_, PyDict>, name: &str) -> PyResult<Self> {
        let json = py_to_json(d.as_any())?;
        let spec: SceneSpec = serde_path_to_error::deserialize(json).map_err(|e| {
            let path = e.path().to_string();
            errors::argument(&path, e.into_inner())
        })?;
        PlatformPrepared::new(spec, name)
            .map(|prepared| Self { prepared })
            .map_err(errors::scene)
    }

    /// The scene as a dict of the file's shape (to change and pass to `from_dict`).
    fn to_dict(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = serde_json::to_value(self.prepared.scene()).map_err(errors::internal)?;
        json_to_py(py, &v)
    }

    /// Its name (`{scene}` in output paths).
    #[getter]
    fn name(&self) -> String {
        self.prepared.name().to_string()
    }

    /// The number of actuators (branches) k.
    #[getter]
    fn actuators(&self) -> usize {
        self.prepared.robot().k()
    }

    /// The initial pose `(x, y, psi)`.
    #[getter]
    fn x0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.prepared.x0().as_slice())
    }

    /// Runs the scene on `model` (`"engine"`, `"analytic"`, `"both"`; the scene's when None)
    /// for `duration` s (the scene's when None): `{"summary": dict, "traces": {model: arrays},
    /// "stop": None or why it stopped}`. Ctrl-C stops it where it is (KeyboardInterrupt).
    #[pyo3(signature = (model = None, duration = None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        model: Option<&str>,
        duration: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = model
            .map(|m| {
                m.parse::<ModelChoice>()
                    .map_err(|e| errors::argument("model", e))
            })
            .transpose()?;
        if let Some(d) = duration
            && !(d.is_finite() && d > 0.0)
        {
            return Err(errors::argument("duration", "must be finite and > 0 s"));
        }
        let signals = PySignals::new();
        let report = py
            .detach(|| self.prepared.run(model, duration, &signals))
            .map_err(errors::scene)?;
        signals.raise_if_interrupted()?;
        report_to_py(py, &report)
    }

    /// The true robot's inverse kinematics at pose `x` (3 values): `theta`, `phi` (k), `W`
    /// (2k x 3), `S` (k x 3), the platform conditioning.
    fn kinematics<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let robot = self.prepared.robot();
        let m = robot
            .ik(&pose("x", &x)?)
            .map_err(|e| errors::argument("x", e))?;
        let d = PyDict::new(py);
        d.set_item("theta", PyArray1::from_slice(py, &m.theta))?;
        d.set_item("phi", PyArray1::from_slice(py, &m.phi))?;
        let rows = |t: &parallel_npd::robot::TaskMatrix| {
            (0..t.nrows())
                .map(|i| t.row(i).iter().copied().collect())
                .collect::<Vec<Vec<f64>>>()
        };
        d.set_item("W", matrix(py, rows(&m.w), 3))?;
        d.set_item("S", matrix(py, rows(&m.s), 3))?;
        d.set_item("conditioning", robot.platform_conditioning(&m))?;
        Ok(d)
    }

    /// The true robot's task-space model at pose `x` and twist `xdot` (3 values each): `M`,
    /// `C` (3 x 3), `G` (3), eq. (8) with the platform.
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray1<'py, f64>,
        xdot: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (x, xdot) = (pose("x", &x)?, pose("xdot", &xdot)?);
        let (ts, _) = platform_task_space(self.prepared.robot(), &x, &xdot)
            .map_err(|e| errors::argument("x", e))?;
        let m3 = |m: &nalgebra::Matrix3<f64>| {
            (0..3)
                .map(|i| m.row(i).iter().copied().collect())
                .collect::<Vec<Vec<f64>>>()
        };
        let d = PyDict::new(py);
        d.set_item("M", matrix(py, m3(&ts.m), 3))?;
        d.set_item("C", matrix(py, m3(&ts.c), 3))?;
        d.set_item("G", PyArray1::from_slice(py, ts.g.as_slice()))?;
        Ok(d)
    }
}
