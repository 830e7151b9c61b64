//! Laws written in Python, registered by name in the library's law registry: then
//! `law = "their_name"` works in scenes, sweeps, the suite and `compare`, beside the built-in
//! laws.
//!
//! A Python law runs under the GIL: one call at a time in the whole process, whatever the
//! thread count of a sweep or rollout (they serialize on it). For parallel Python laws, run one
//! process per shard (`sweep(..., shard=(k, n))`, the Dask example).

use crate::convert::{json_to_py, vector};
use crate::errors;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use parallel_npd::control::{AdaptiveLaw, ControlError, Controller, Observation, StaticLaw};
use parallel_npd::robot::{Mechanism, PlatformRobot, Robot};
use parallel_npd::scene::{GenericLaw, Law, LawContext, Registry, registered_laws};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A law object of Python: `torque(obs)` or `evaluate(obs, state)`.
struct PyLaw {
    obj: Py<PyAny>,
    m: usize,
    state_dim: usize,
    initial: Vec<f64>,
}

fn law_failed(e: impl std::fmt::Display) -> ControlError {
    ControlError::Setting {
        field: "python",
        reason: format!("the law raised: {e}"),
    }
}

/// `obs` as the dict a Python law gets: `t`, `x`, `xdot`, `q`, `qdot`, `x_d`, `xdot_d`,
/// `xddot_d` (task vectors of the robot's dimension: 2, or a platform's 3).
fn obs_dict<'py, const D: usize>(
    py: Python<'py>,
    obs: &Observation<D>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", obs.t)?;
    d.set_item("x", vector(py, &obs.x))?;
    d.set_item("xdot", vector(py, &obs.xdot))?;
    d.set_item("q", PyArray1::from_slice(py, obs.q.as_slice()))?;
    d.set_item("qdot", PyArray1::from_slice(py, obs.qdot.as_slice()))?;
    d.set_item("x_d", vector(py, &obs.reference.x))?;
    d.set_item("xdot_d", vector(py, &obs.reference.xdot))?;
    d.set_item("xddot_d", vector(py, &obs.reference.xddot))?;
    Ok(d)
}

/// Copies a returned array of `n` finite values into `out`.
fn copy_out(value: &Bound<'_, PyAny>, out: &mut [f64], what: &str) -> Result<(), ControlError> {
    let arr: PyReadonlyArray1<'_, f64> = value
        .extract()
        .map_err(|e| law_failed(format!("{what}: {e}")))?;
    let s = arr.as_slice().map_err(law_failed)?;
    if s.len() != out.len() || !s.iter().all(|v| v.is_finite()) {
        return Err(law_failed(format!(
            "{what}: needs {} finite values, got {s:?}",
            out.len()
        )));
    }
    out.copy_from_slice(s);
    Ok(())
}

impl<const D: usize> StaticLaw<D> for PyLaw {
    fn actuators(&self) -> usize {
        self.m
    }
    fn torque(&self, obs: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        Python::attach(|py| {
            let d = obs_dict(py, obs).map_err(law_failed)?;
            let r = self
                .obj
                .bind(py)
                .call_method1("torque", (d,))
                .map_err(law_failed)?;
            copy_out(&r, tau, "torque(obs)")
        })
    }
}

impl<const D: usize> AdaptiveLaw<D> for PyLaw {
    fn actuators(&self) -> usize {
        self.m
    }
    fn state_dim(&self) -> usize {
        self.state_dim
    }
    fn initial_state(&self, state: &mut [f64]) {
        state.copy_from_slice(&self.initial[..state.len()]);
    }
    fn evaluate(
        &self,
        obs: &Observation<D>,
        state: &[f64],
        tau: &mut [f64],
        rate: &mut [f64],
    ) -> Result<(), ControlError> {
        Python::attach(|py| {
            let d = obs_dict(py, obs).map_err(law_failed)?;
            let w = PyArray1::from_slice(py, state);
            let r = self
                .obj
                .bind(py)
                .call_method1("evaluate", (d, w))
                .map_err(law_failed)?;
            let (t, dw): (Bound<'_, PyAny>, Bound<'_, PyAny>) = r.extract().map_err(|e| {
                law_failed(format!("evaluate(obs, state) must return (tau, rate): {e}"))
            })?;
            copy_out(&t, tau, "tau")?;
            copy_out(&dw, rate, "rate")
        })
    }
}

/// The controller's estimated robot of any kind as a Python `Robot`.
fn robot_of<R: Mechanism<D>, const D: usize>(r: &R) -> Option<crate::robot::Robot> {
    let any: &dyn std::any::Any = r;
    any.downcast_ref::<Robot>()
        .map(|r| crate::robot::Robot::point(r.clone()))
        .or_else(|| {
            any.downcast_ref::<PlatformRobot>()
                .map(|r| crate::robot::Robot::platform(r.clone()))
        })
}

/// The context a factory gets: `kind` (`"point"` or `"platform"`), `actuators`, `x_d` (m, a
/// platform's m, m, rad), `control_period` (s), `estimated` (the controller's `Robot`).
fn context<'py, R: Mechanism<D>, const D: usize>(
    py: Python<'py>,
    at: &LawContext<'_, R, D>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", at.kind().as_str())?;
    d.set_item("actuators", at.actuators())?;
    d.set_item("x_d", vector(py, &at.x_d()))?;
    d.set_item("control_period", at.control_period())?;
    d.set_item("estimated", robot_of(at.estimated()))?;
    Ok(d)
}

/// A law written in Python: its factory, for every kind of robot.
struct PyFactory(Py<PyAny>);

impl GenericLaw for PyFactory {
    type Params = serde_json::Value;
    fn build<R: Mechanism<D>, const D: usize>(
        &self,
        params: &serde_json::Value,
        at: &LawContext<'_, R, D>,
    ) -> Result<Controller<D>, ControlError> {
        build(&self.0, params, at)
    }
}

/// Calls the factory and wraps what it returns.
fn build<R: Mechanism<D>, const D: usize>(
    factory: &Py<PyAny>,
    params: &serde_json::Value,
    at: &LawContext<'_, R, D>,
) -> Result<Controller<D>, ControlError> {
    Python::attach(|py| {
        let p = json_to_py(py, params).map_err(law_failed)?;
        let ctx = context(py, at).map_err(law_failed)?;
        let obj = factory.bind(py).call1((p, ctx)).map_err(law_failed)?;
        let m = at.actuators();
        if obj.hasattr("evaluate").map_err(law_failed)? {
            let init = obj.call_method0("initial_state").map_err(law_failed)?;
            let arr: PyReadonlyArray1<'_, f64> = init
                .extract()
                .map_err(|e| law_failed(format!("initial_state(): {e}")))?;
            let initial = arr.to_vec().map_err(law_failed)?;
            let law = PyLaw {
                obj: obj.unbind(),
                m,
                state_dim: initial.len(),
                initial,
            };
            return Ok(Controller::adaptive(law));
        }
        if !obj.hasattr("torque").map_err(law_failed)? {
            return Err(law_failed(
                "the factory's law has neither torque(obs) nor evaluate(obs, state)",
            ));
        }
        let law = PyLaw {
            obj: obj.unbind(),
            m,
            state_dim: 0,
            initial: vec![],
        };
        Ok(Controller::fixed(law))
    })
}

/// Registers a law written in Python under `name`, for every kind of robot.
/// `factory(params, context)` is called for every run with the scene's `[controller.params]`
/// as a dict and a context dict (`kind`, `actuators`, `x_d`, `control_period`, `estimated`),
/// and returns the law: an object with `torque(obs) -> array` (a static law) or with
/// `initial_state() -> array` and `evaluate(obs, state) -> (tau, rate)` (an adaptive law, its
/// state integrated with the robot). `obs` is a dict of `t`, `x`, `xdot`, `q`, `qdot`, `x_d`,
/// `xdot_d`, `xddot_d` (task vectors of the robot's dimension). Python laws hold the GIL while
/// they run: one at a time in the process.
#[pyfunction]
pub fn register_law(name: &str, factory: Py<PyAny>) -> PyResult<()> {
    let registry = Registry::new()
        .with_generic_law(name, PyFactory(factory))
        .map_err(|e| errors::argument("name", e))?;
    registry.install().map_err(|e| errors::argument("name", e))
}

/// The laws a scene may name: the built-in ones, then the registered ones.
#[pyfunction]
pub fn laws() -> Vec<String> {
    let mut names: Vec<String> = Law::BUILT_IN.iter().map(|l| l.name().to_string()).collect();
    names.extend(registered_laws());
    names
}
