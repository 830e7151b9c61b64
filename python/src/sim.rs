//! `Sim`: a stepping simulation of a scene on either model, under the scene's law or under
//! torques the caller gives each control period (a policy, a Gymnasium agent).

use crate::convert::json_to_py;
use crate::errors;
use crate::scene::model_kind;
use numpy::PyArray1;
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, Observation, StaticLaw, TorqueLimits,
};
use parallel_npd::runner::{ModelKind, Simulation};
use parallel_npd::scene::{Prepared, SceneError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

/// Torques set from outside, held until the next set (the law of a policy).
struct External {
    tau: Arc<Mutex<Vec<f64>>>,
}

impl StaticLaw for External {
    fn actuators(&self) -> usize {
        self.tau.lock().map_or(0, |t| t.len())
    }
    fn torque(&self, _: &Observation, tau: &mut [f64]) -> Result<(), ControlError> {
        let held = self.tau.lock().map_err(|_| ControlError::Setting {
            field: "torques",
            reason: "poisoned".into(),
        })?;
        tau.copy_from_slice(&held[..tau.len()]);
        Ok(())
    }
}

/// A simulation of a scene that the caller steps: `reset` to a state, `step` (under the scene's
/// law, or under `torques` held over each control period when built with
/// `law="external"`), `observation` for `X, X', q, q'`, the reference and the engine's loop
/// gap. A fault (an unreachable pose, a singularity, a non-finite state) ends it: `step`
/// returns False and `fault` says why, until the next `reset`.
#[pyclass(module = "parallel_npd")]
pub struct Sim {
    base: Prepared,
    prepared: Prepared,
    model: ModelKind,
    external: Option<Arc<Mutex<Vec<f64>>>>,
    inner: Mutex<Box<dyn Simulation + Send>>,
    fault: Option<String>,
}

impl Sim {
    fn build(&mut self) -> Result<(), SceneError> {
        let p = &self.prepared;
        let control = match &self.external {
            Some(tau) => {
                let law = Controller::fixed(External { tau: tau.clone() });
                let limits = match &p.scene().controller.torque_limit {
                    Some(_) => Some(self.limits_of(p)?),
                    None => None,
                };
                ControlLoop::new(law, p.target().clone(), limits).map_err(|e| {
                    SceneError::Field {
                        path: "controller".into(),
                        reason: e.to_string(),
                    }
                })?
            }
            None => p.controller()?,
        };
        let inner: Box<dyn Simulation + Send> = match self.model {
            ModelKind::Engine => Box::new(p.engine_with(control)?),
            _ => Box::new(p.analytic_with(control)?),
        };
        self.inner = Mutex::new(inner);
        self.fault = None;
        Ok(())
    }

    fn limits_of(&self, p: &Prepared) -> Result<TorqueLimits, SceneError> {
        let limits = self.torque_limits_of(p);
        TorqueLimits::new(limits).map_err(|e| SceneError::Field {
            path: "controller.torque_limit".into(),
            reason: e.to_string(),
        })
    }

    fn torque_limits_of(&self, p: &Prepared) -> Vec<f64> {
        use parallel_npd::scene::Diagonal;
        let n = p.robot().n();
        match &p.scene().controller.torque_limit {
            Some(Diagonal::Scalar(v)) => vec![*v; n],
            Some(Diagonal::Entries(e)) => e.clone(),
            _ => vec![f64::INFINITY; n],
        }
    }

    /// The scene with the start and the set point changed.
    fn moved(
        &self,
        x: Option<[f64; 2]>,
        xdot: Option<[f64; 2]>,
        target: Option<[f64; 2]>,
    ) -> Result<Prepared, SceneError> {
        if x.is_none() && xdot.is_none() && target.is_none() {
            return Ok(self.base.clone());
        }
        let mut s = self.base.scene().clone();
        if let Some(x) = x {
            s.initial.x = x;
        }
        if let Some(v) = xdot {
            s.initial.xdot = v;
        }
        if let Some(t) = target {
            s.target.x = Some(t);
            s.target.path = None;
            s.target.schedule = None;
        }
        Prepared::new(s)
    }
}

#[pymethods]
impl Sim {
    /// A simulation of `scene` (a `Scene`, a path or shipped name, or a dict) on `model`
    /// ("analytic" or "engine"), under the scene's law (`law="scene"`) or under the torques
    /// given to `step` (`law="external"`; the scene's `torque_limit` clips them).
    #[new]
    #[pyo3(signature = (scene, model = "analytic", law = "scene"))]
    fn new(scene: &Bound<'_, PyAny>, model: &str, law: &str) -> PyResult<Self> {
        let prepared = crate::scene::Scene::argument(scene)?;
        let model = model_kind(model)?;
        let external = match law {
            "scene" => None,
            "external" => Some(Arc::new(Mutex::new(vec![0.0; prepared.robot().n()]))),
            other => {
                return Err(errors::argument(
                    "law",
                    format!("`{other}`: expected \"scene\" or \"external\""),
                ));
            }
        };
        let inner: Box<dyn Simulation + Send> =
            Box::new(prepared.analytic().map_err(errors::scene)?);
        let mut sim = Self {
            base: prepared.clone(),
            prepared,
            model,
            external,
            inner: Mutex::new(inner),
            fault: None,
        };
        sim.build().map_err(errors::scene)?;
        Ok(sim)
    }

    /// Back to `t = 0` at `x` (m) with `xdot` (m/s), the set point `target` (m); each
    /// defaults to the scene's. The new start and target are checked as a scene's are.
    #[pyo3(signature = (x = None, xdot = None, target = None))]
    fn reset(
        &mut self,
        x: Option<[f64; 2]>,
        xdot: Option<[f64; 2]>,
        target: Option<[f64; 2]>,
    ) -> PyResult<()> {
        self.prepared = self.moved(x, xdot, target).map_err(errors::scene)?;
        self.build().map_err(errors::scene)
    }

    /// `steps` physics steps (dt each); with `torques` (N m, one per actuator) the torques the
    /// law holds from now on (`law="external"` only). False when a fault ended the run
    /// (`fault` says why).
    #[pyo3(signature = (torques = None, steps = 1))]
    fn step(
        &mut self,
        torques: Option<numpy::PyReadonlyArray1<'_, f64>>,
        steps: u64,
    ) -> PyResult<bool> {
        if let Some(t) = torques {
            self.set_torques(t.as_slice()?)?;
        }
        if self.fault.is_some() {
            return Ok(false);
        }
        let mut inner = self.sim();
        for _ in 0..steps {
            if let Err(e) = inner.step() {
                drop(inner);
                self.fault = Some(e.to_string());
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// The state as one array: `[x, y, x', y', q (2N), q' (2N)]`.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = self.sim().sample();
        let mut v = vec![s.x[0], s.x[1], s.xdot[0], s.xdot[1]];
        v.extend_from_slice(&s.q);
        v.extend(self.joint_rates(&s)?);
        Ok(PyArray1::from_vec(py, v))
    }

    /// What a law would see now: `t`, `x`, `xdot`, `q`, `qdot`, `x_d`, the torque commanded
    /// `tau`, `cond_s`, `loop_gap` (the engine's; None for the analytic model), `fault`.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.sim().sample();
        let d = PyDict::new(py);
        d.set_item("t", s.t)?;
        d.set_item("x", PyArray1::from_slice(py, &s.x))?;
        d.set_item("xdot", PyArray1::from_slice(py, &s.xdot))?;
        d.set_item("q", PyArray1::from_slice(py, &s.q))?;
        d.set_item("qdot", PyArray1::from_vec(py, self.joint_rates(&s)?))?;
        d.set_item("x_d", PyArray1::from_slice(py, &s.x_d))?;
        d.set_item("tau", PyArray1::from_slice(py, self.sim().commanded_tau()))?;
        d.set_item("cond_s", s.cond_s)?;
        d.set_item("loop_gap", s.loop_gap)?;
        d.set_item("fault", self.fault.clone())?;
        Ok(d)
    }

    /// The time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.sim().sample().t
    }

    /// The physics step and the control period, s.
    #[getter]
    fn timing(&self) -> (f64, f64) {
        let s = &self.prepared.scene().simulation;
        (s.dt, s.control_period)
    }

    /// The actuators' torque limits (N m; infinite where the scene sets none).
    #[getter]
    fn torque_limits(&self) -> Vec<f64> {
        self.torque_limits_of(&self.prepared)
    }

    /// Why the run stopped, or None.
    #[getter]
    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }

    /// Torque-limit hits so far, as a dict.
    fn saturation(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = serde_json::to_value(self.sim().saturation()).map_err(errors::internal)?;
        json_to_py(py, &v)
    }
}

impl Sim {
    /// The simulation (a poisoned lock only follows a panic, which the library does not do).
    fn sim(&self) -> std::sync::MutexGuard<'_, Box<dyn Simulation + Send>> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn set_torques(&self, t: &[f64]) -> PyResult<()> {
        let Some(held) = &self.external else {
            return Err(errors::argument(
                "torques",
                "this Sim runs the scene's law: build it with law=\"external\" to give torques",
            ));
        };
        let n = self.prepared.robot().n();
        if t.len() != n || !t.iter().all(|v| v.is_finite()) {
            return Err(errors::argument(
                "torques",
                format!("needs {n} finite torques (N m), got {t:?}"),
            ));
        }
        if let Ok(mut h) = held.lock() {
            h.copy_from_slice(t);
        }
        Ok(())
    }

    fn joint_rates(&self, s: &parallel_npd::runner::Sample) -> PyResult<Vec<f64>> {
        let robot = self.prepared.robot();
        let q = parallel_npd::robot::Configuration::from_slice(&s.q)
            .map_err(|e| errors::argument("q", e))?;
        let v = nalgebra::Vector2::new(s.xdot[0], s.xdot[1]);
        match robot.joint_rates(&q, &v) {
            Ok(qd) => Ok(qd.as_slice().to_vec()),
            Err(_) => Ok(vec![f64::NAN; s.q.len()]),
        }
    }
}
