//! `Sim`: a stepping simulation of a scene of either kind on either model, under the scene's
//! law or under torques the caller gives each control period (a policy, a Gymnasium agent).
//! The stepper is written once, generic over the kind; the kind is chosen where the scene is.

use crate::convert::{json_to_py, task_vector, vector};
use crate::errors;
use crate::scene::model_kind;
use numpy::PyArray1;
use parallel_npd::control::SaturationStats;
use parallel_npd::control::{
    ControlError, ControlLoop, Controller, Observation, StaticLaw, TorqueLimits,
};
use parallel_npd::robot::{Configuration, PlatformRobot, Robot};
use parallel_npd::runner::{ModelKind, Sample, Simulation};
use parallel_npd::scene::{AnyScene, Diagonal, Prepared, SceneError, SceneRobot};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, Mutex};

/// Torques set from outside, held until the next set (the law of a policy).
struct External {
    tau: Arc<Mutex<Vec<f64>>>,
}

impl<const D: usize> StaticLaw<D> for External {
    fn actuators(&self) -> usize {
        self.tau.lock().map_or(0, |t| t.len())
    }
    fn torque(&self, _: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let held = self.tau.lock().map_err(|_| ControlError::Setting {
            field: "torques",
            reason: "poisoned".into(),
        })?;
        tau.copy_from_slice(&held[..tau.len()]);
        Ok(())
    }
}

/// The scene's torque limits, one per actuator (infinite where it sets none).
fn torque_limits_of<R: SceneRobot<D>, const D: usize>(p: &Prepared<R, D>) -> Vec<f64> {
    let n = p.robot().n();
    match &p.scene().controller.torque_limit {
        Some(Diagonal::Scalar(v)) => vec![*v; n],
        Some(Diagonal::Entries(e)) => e.clone(),
        _ => vec![f64::INFINITY; n],
    }
}

fn field(path: &str, e: impl std::fmt::Display) -> SceneError {
    SceneError::Field {
        path: path.into(),
        reason: e.to_string(),
    }
}

/// A simulation of one kind: the scene, the current start and target, the stepper.
struct Stepper<R: SceneRobot<D>, const D: usize> {
    base: Prepared<R, D>,
    prepared: Prepared<R, D>,
    model: ModelKind,
    external: Option<Arc<Mutex<Vec<f64>>>>,
    inner: Box<dyn Simulation<D> + Send>,
}

impl<R: SceneRobot<D>, const D: usize> Stepper<R, D> {
    fn new(base: Prepared<R, D>, model: ModelKind, external: bool) -> Result<Self, SceneError> {
        let external = external.then(|| Arc::new(Mutex::new(vec![0.0; base.robot().n()])));
        let inner = Self::build(&base, model, external.as_ref())?;
        Ok(Self {
            prepared: base.clone(),
            base,
            model,
            external,
            inner,
        })
    }

    fn build(
        p: &Prepared<R, D>,
        model: ModelKind,
        external: Option<&Arc<Mutex<Vec<f64>>>>,
    ) -> Result<Box<dyn Simulation<D> + Send>, SceneError> {
        let control = match external {
            Some(tau) => {
                let law = Controller::fixed(External { tau: tau.clone() });
                let limits = match &p.scene().controller.torque_limit {
                    Some(_) => Some(
                        TorqueLimits::new(torque_limits_of(p))
                            .map_err(|e| field("controller.torque_limit", e))?,
                    ),
                    None => None,
                };
                ControlLoop::new(law, p.target().clone(), limits)
                    .map_err(|e| field("controller", e))?
            }
            None => p.controller()?,
        };
        Ok(match model {
            ModelKind::Engine => Box::new(p.engine_with(control)?),
            _ => Box::new(p.analytic_with(control)?),
        })
    }

    /// Back to `t = 0` with the start and the set point changed (each the scene's when None).
    fn reset(
        &mut self,
        x: Option<&[f64]>,
        xdot: Option<&[f64]>,
        target: Option<&[f64]>,
    ) -> PyResult<()> {
        let mut s = self.base.scene().clone();
        let unit = if D == 2 { "m" } else { "m, m, rad" };
        if let Some(x) = x {
            s.initial.x = task_vector::<D>(x, "x", unit)?.as_slice().to_vec();
        }
        if let Some(v) = xdot {
            s.initial.xdot = Some(task_vector::<D>(v, "xdot", unit)?.as_slice().to_vec());
        }
        if let Some(t) = target {
            s.target.x = Some(task_vector::<D>(t, "target", unit)?.as_slice().to_vec());
            s.target.path = None;
            s.target.schedule = None;
        }
        let moved = x.is_some() || xdot.is_some() || target.is_some();
        self.prepared = if moved {
            Prepared::new(s).map_err(errors::scene)?
        } else {
            self.base.clone()
        };
        self.inner = Self::build(&self.prepared, self.model, self.external.as_ref())
            .map_err(errors::scene)?;
        Ok(())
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

    /// The joint rates `q' = W X'` at the sample (NaN where the inverse kinematics fails).
    fn joint_rates(&self, s: &Sample<D>) -> Vec<f64> {
        let rates = Configuration::from_slice(&s.q)
            .and_then(|q| self.prepared.robot().joint_rates_at(&q, &s.x, &s.xdot));
        match rates {
            Ok(qd) => qd.as_slice().to_vec(),
            Err(_) => vec![f64::NAN; s.q.len()],
        }
    }

    /// `[X, X', q, q']`.
    fn state(&self) -> Vec<f64> {
        let s = self.inner.sample();
        let mut v: Vec<f64> = s.x.iter().chain(s.xdot.iter()).copied().collect();
        v.extend_from_slice(&s.q);
        v.extend(self.joint_rates(&s));
        v
    }

    fn observation<'py>(
        &self,
        py: Python<'py>,
        fault: Option<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.sample();
        let d = PyDict::new(py);
        d.set_item("t", s.t)?;
        d.set_item("x", vector(py, &s.x))?;
        d.set_item("xdot", vector(py, &s.xdot))?;
        d.set_item("q", PyArray1::from_slice(py, &s.q))?;
        d.set_item("qdot", PyArray1::from_vec(py, self.joint_rates(&s)))?;
        d.set_item("x_d", vector(py, &s.x_d))?;
        d.set_item("tau", PyArray1::from_slice(py, self.inner.commanded_tau()))?;
        d.set_item("cond_s", s.cond_s)?;
        d.set_item("loop_gap", s.loop_gap)?;
        d.set_item("fault", fault)?;
        Ok(d)
    }

    fn timing(&self) -> (f64, f64) {
        (
            self.prepared.scene().simulation.dt,
            self.prepared.control_period(),
        )
    }
}

/// A stepper of either kind.
enum AnyStepper {
    Point(Box<Stepper<Robot, 2>>),
    Platform(Box<Stepper<PlatformRobot, 3>>),
}

/// Evaluates `$body` with `$s` bound to the typed stepper.
macro_rules! with_stepper {
    ($stepper:expr, $s:ident => $body:expr) => {
        match $stepper {
            AnyStepper::Point($s) => $body,
            AnyStepper::Platform($s) => $body,
        }
    };
}

/// A simulation of a scene that the caller steps: `reset` to a state, `step` (under the scene's
/// law, or under `torques` held over each control period when built with
/// `law="external"`), `observation` for `X, X', q, q'`, the reference and the engine's loop
/// gap (task vectors of the scene's dimension: 2, or a platform's 3). A fault (an unreachable
/// pose, a singularity, a non-finite state) ends it: `step` returns False and `fault` says why,
/// until the next `reset`.
#[pyclass(module = "parallel_npd")]
pub struct Sim {
    stepper: Mutex<AnyStepper>,
    fault: Option<String>,
}

impl Sim {
    /// The stepper (a poisoned lock only follows a panic, which the library does not do).
    fn stepper(&self) -> std::sync::MutexGuard<'_, AnyStepper> {
        self.stepper.lock().unwrap_or_else(|e| e.into_inner())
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
        let scene = crate::scene::Scene::argument(scene)?;
        let model = model_kind(model)?;
        let external = match law {
            "scene" => false,
            "external" => true,
            other => {
                return Err(errors::argument(
                    "law",
                    format!("`{other}`: expected \"scene\" or \"external\""),
                ));
            }
        };
        let stepper = match scene {
            AnyScene::Point(p) => {
                Stepper::new(p, model, external).map(|s| AnyStepper::Point(s.into()))
            }
            AnyScene::Platform(p) => {
                Stepper::new(p, model, external).map(|s| AnyStepper::Platform(s.into()))
            }
        }
        .map_err(errors::scene)?;
        Ok(Self {
            stepper: Mutex::new(stepper),
            fault: None,
        })
    }

    /// Back to `t = 0` at `x` with `xdot`, the set point `target` (task vectors: m, or a
    /// platform's m, m, rad); each defaults to the scene's. The new start and target are
    /// checked as a scene's are.
    #[pyo3(signature = (x = None, xdot = None, target = None))]
    fn reset(
        &mut self,
        x: Option<Vec<f64>>,
        xdot: Option<Vec<f64>>,
        target: Option<Vec<f64>>,
    ) -> PyResult<()> {
        with_stepper!(&mut *self.stepper(), s => {
            s.reset(x.as_deref(), xdot.as_deref(), target.as_deref())
        })?;
        self.fault = None;
        Ok(())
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
            let t = t.as_slice()?;
            with_stepper!(&*self.stepper(), s => s.set_torques(t))?;
        }
        if self.fault.is_some() {
            return Ok(false);
        }
        let failed = with_stepper!(&mut *self.stepper(), s => {
            (0..steps).find_map(|_| s.inner.step().err()).map(|e| e.to_string())
        });
        self.fault = failed;
        Ok(self.fault.is_none())
    }

    /// The state as one array: `[X (D), X' (D), q (2N), q' (2N)]`.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, with_stepper!(&*self.stepper(), s => s.state()))
    }

    /// What a law would see now: `t`, `x`, `xdot`, `q`, `qdot`, `x_d`, the torque commanded
    /// `tau`, `cond_s`, `loop_gap` (the engine's; None for the analytic model), `fault`.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let fault = self.fault.clone();
        with_stepper!(&*self.stepper(), s => s.observation(py, fault))
    }

    /// The time, s.
    #[getter]
    fn t(&self) -> f64 {
        with_stepper!(&*self.stepper(), s => s.inner.sample().t)
    }

    /// The task dimension: 2 (`(x, y)`) or 3 (a platform's `(x, y, psi)`).
    #[getter]
    fn dim(&self) -> usize {
        match &*self.stepper() {
            AnyStepper::Point(_) => 2,
            AnyStepper::Platform(_) => 3,
        }
    }

    /// The physics step and the control period, s.
    #[getter]
    fn timing(&self) -> (f64, f64) {
        with_stepper!(&*self.stepper(), s => s.timing())
    }

    /// The actuators' torque limits (N m; infinite where the scene sets none).
    #[getter]
    fn torque_limits(&self) -> Vec<f64> {
        with_stepper!(&*self.stepper(), s => torque_limits_of(&s.prepared))
    }

    /// Why the run stopped, or None.
    #[getter]
    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }

    /// Torque-limit hits so far, as a dict.
    fn saturation(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let stats: SaturationStats =
            with_stepper!(&*self.stepper(), s => s.inner.saturation().clone());
        let v = serde_json::to_value(stats).map_err(errors::internal)?;
        json_to_py(py, &v)
    }
}
