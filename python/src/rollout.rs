//! `rollout`: many simulations of one scene (of either kind) at once on rayon, the GIL
//! released, each with its own parameters drawn like a sweep's `[[vary]]` (the same seeded
//! streams: the same draws for any thread count), returning `[n, steps, ...]` arrays. The
//! analytic model runs the neural PD, or a law without state, four simulations per core in
//! SIMD lanes, with the same numbers as one at a time.

use crate::convert::py_to_json;
use crate::errors;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use parallel_npd::control::{ControlError, ControlLoop, Controller, Observation, StaticLaw};
use parallel_npd::for_any_scene;
use parallel_npd::robot::{LANES, Mechanism, PlatformRobot, Robot};
use parallel_npd::runner::{AnalyticLanes, AnalyticSim, ModelKind, Sample, Simulation};
use parallel_npd::scene::{AnyScene, Prepared, SceneRobot};
use parallel_npd::sweep::{Draw, SweepFile, SweepPlan, Vary, thread_pool};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One simulation's record: per control step the state after it, and the fault if any.
struct Record {
    x: Vec<f64>,
    xdot: Vec<f64>,
    q: Vec<f64>,
    tau: Vec<f64>,
    fault: Option<String>,
}

impl Record {
    /// NaN everywhere, for `steps` control steps of a robot with `m` branches in `d` task
    /// coordinates.
    fn empty(d: usize, m: usize, steps: usize) -> Self {
        Self {
            x: vec![f64::NAN; d * steps],
            xdot: vec![f64::NAN; d * steps],
            q: vec![f64::NAN; 2 * m * steps],
            tau: vec![f64::NAN; m * steps],
            fault: None,
        }
    }

    /// Control step `k`'s state and commanded torque.
    fn write<const D: usize>(&mut self, k: usize, s: &Sample<D>, tau: &[f64]) {
        let (nq, m) = (s.q.len(), tau.len());
        self.x[D * k..D * (k + 1)].copy_from_slice(s.x.as_slice());
        self.xdot[D * k..D * (k + 1)].copy_from_slice(s.xdot.as_slice());
        self.q[nq * k..nq * (k + 1)].copy_from_slice(&s.q);
        self.tau[m * k..m * (k + 1)].copy_from_slice(tau);
    }
}

/// The torques of one simulation, one row of `m` per control step.
struct Schedule {
    tau: Vec<f64>,
    m: usize,
    step: AtomicUsize,
}

impl<const D: usize> StaticLaw<D> for Schedule {
    fn actuators(&self) -> usize {
        self.m
    }
    fn torque(&self, _: &Observation<D>, tau: &mut [f64]) -> Result<(), ControlError> {
        let k = self.step.fetch_add(1, Ordering::Relaxed);
        let row =
            self.tau
                .get(k * self.m..(k + 1) * self.m)
                .ok_or_else(|| ControlError::Setting {
                    field: "torques",
                    reason: format!("no torques for control step {k}"),
                })?;
        tau.copy_from_slice(row);
        Ok(())
    }
}

/// The plan that draws the simulations' scenes: the sweep machinery over `base`.
fn plan(base: &AnyScene, vary: &[serde_json::Value], seed: u64, n: u64) -> PyResult<SweepPlan> {
    let file: SweepFile = serde_json::from_value(serde_json::json!({
        "description": "rollout", "scene": base.name(), "seed": seed, "vary": vary,
    }))
    .map_err(|e| errors::argument("vary", e))?;
    let vary = file
        .vary
        .iter()
        .enumerate()
        .map(|(i, v)| Vary::parse(v, i))
        .collect::<Result<Vec<_>, _>>()
        .map_err(errors::sweep)?;
    let grid = vary
        .iter()
        .any(|v| matches!(v.dist, parallel_npd::sweep::Dist::Grid(_)));
    let duration = base.scene().simulation.duration;
    Ok(SweepPlan {
        name: "rollout".into(),
        path: String::new(),
        file,
        base: base.clone(),
        laws: vec![(base.law_name().to_string(), base.scene().controller.clone())],
        vary,
        per_cell: if grid { 1 } else { n },
        seed,
        model: ModelKind::Analytic,
        duration,
        tolerance: 1e-3,
        angle_tolerance: parallel_npd::runner::ANGLE_TUBE_RAD,
        fingerprint: 0,
        roots: parallel_npd::scene::Roots::none(),
        estimate: None,
        lanes: true,
    })
}

fn run_one<R: SceneRobot<D>, const D: usize>(
    p: &Prepared<R, D>,
    model: ModelKind,
    steps: usize,
    torques: Option<Vec<f64>>,
) -> Result<Record, String> {
    let m = p.robot().n();
    let control = match torques {
        Some(tau) => {
            let law = Controller::fixed(Schedule {
                tau,
                m,
                step: AtomicUsize::new(0),
            });
            ControlLoop::new(law, p.target().clone(), None).map_err(|e| e.to_string())?
        }
        None => p.controller().map_err(|e| e.to_string())?,
    };
    let mut sim: Box<dyn Simulation<D>> = match model {
        ModelKind::Engine => Box::new(p.engine_with(control).map_err(|e| e.to_string())?),
        _ => Box::new(p.analytic_with(control).map_err(|e| e.to_string())?),
    };
    let substeps = p.substeps();
    let mut r = Record::empty(D, m, steps);
    for k in 0..steps {
        for _ in 0..substeps {
            if let Err(e) = sim.step() {
                r.fault = Some(e.to_string());
                return Ok(r);
            }
        }
        r.write(k, &sim.sample(), &sim.commanded_tau()[..m]);
    }
    Ok(r)
}

/// `n` simulations of `scene` (a `Scene`, path, shipped name or dict) for `steps` control
/// periods each (default: the scene's duration), on `model` ("analytic" or "engine"), in
/// parallel on `threads` threads (0: one per core) with the GIL released. On the analytic
/// model the neural PD or a law without state (either kind) runs four simulations per core in
/// SIMD lanes, with the numbers each gives alone.
///
/// `torques` (array `[n, steps, m]`, N m) drives each simulation open loop, one row held over
/// each control period; without it the scene's law runs, or `law`: a `[controller]` table as a
/// dict (`{"law": "slotine_li", "omega": 28.0, "zeta": 1.0, "gamma": 5.0}`, a registered law's
/// name with its `params`). `vary` is a list of dicts like a
/// sweep file's `[[vary]]` entries (`{"param": "robot.payload", "dist": "uniform", "lo": 0,
/// "hi": 1}`), drawn from `seed` as a sweep draws them (invalid draws redrawn).
///
/// Returns a dict: `t` (`[steps]`, s), `x`, `xdot` (`[n, steps, D]`: 2, or a platform's 3),
/// `q` (`[n, steps, 2N]`),
/// `tau` (`[n, steps, m]`), each the state after the control step (NaN after a fault);
/// `values` (`[n, len(vary)]`, the drawn parameters), `params` (their names), `fault` (a list of
/// None or why each stopped).
#[pyfunction]
#[pyo3(signature = (scene, n, steps = None, torques = None, law = None, vary = None, seed = 0, model = "analytic", threads = 0))]
#[allow(clippy::too_many_arguments)]
pub fn rollout<'py>(
    py: Python<'py>,
    scene: &Bound<'py, PyAny>,
    n: usize,
    steps: Option<usize>,
    torques: Option<PyReadonlyArray3<'py, f64>>,
    law: Option<&Bound<'py, PyAny>>,
    vary: Option<&Bound<'py, PyAny>>,
    seed: u64,
    model: &str,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let mut base = crate::scene::Scene::argument(scene)?;
    if let Some(law) = law {
        base = with_law(&base, law)?;
    }
    let model = crate::scene::model_kind(model)?;
    if n == 0 {
        return Err(errors::argument("n", "needs at least 1 simulation"));
    }
    let sim = &base.scene().simulation;
    let period = for_any_scene!(&base, p => p.control_period());
    let steps = steps.unwrap_or((sim.duration / period).round() as usize);
    let m = for_any_scene!(&base, p => p.robot().n());
    let schedules = torque_rows(torques, n, steps, m)?;
    let vary: Vec<serde_json::Value> = match vary {
        Some(v) => match py_to_json(v)? {
            serde_json::Value::Array(a) => a,
            _ => return Err(errors::argument("vary", "expected a list of dicts")),
        },
        None => vec![],
    };
    let plan = plan(&base, &vary, seed, n as u64)?;
    if plan.total() < n as u64 {
        return Err(errors::argument(
            "n",
            format!(
                "the grid in vary has {} cells: n must not exceed it",
                plan.total()
            ),
        ));
    }
    let pool = thread_pool(threads).map_err(errors::sweep)?;
    // The scene's own law on the analytic model: four simulations per core in SIMD lanes.
    let group = match (model, &schedules) {
        (ModelKind::Analytic, None) => LANES,
        _ => 1,
    };
    let ids: Vec<usize> = (0..n).collect();
    let groups: Vec<Vec<Outcome>> = py.detach(|| {
        pool.install(|| {
            ids.par_chunks(group)
                .map(|chunk| run_group(&plan, chunk, model, steps, schedules.as_deref()))
                .collect()
        })
    });
    let results = groups.into_iter().flatten();
    let mut records = Vec::with_capacity(n);
    for r in results {
        records.push(r.map_err(|e| errors::argument("rollout", e))?);
    }
    output(py, &records, steps, period, &plan)
}

/// One simulation's drawn values and record, or why it could not run.
type Outcome = Result<(Vec<f64>, Record), String>;

/// Simulations `ids`: in the SIMD lanes of one core when they can share them (the analytic
/// model's neural PD, Slotine-Li or a law without state; the same numbers as alone), one at a time
/// otherwise.
fn run_group(
    plan: &SweepPlan,
    ids: &[usize],
    model: ModelKind,
    steps: usize,
    schedules: Option<&[Vec<f64>]>,
) -> Vec<Outcome> {
    let draws: Vec<Result<Draw, String>> = ids
        .iter()
        .map(|i| plan.draw(*i as u64).map_err(|e| e.to_string()))
        .collect();
    let valid: Option<Vec<&Draw>> = draws.iter().map(|d| d.as_ref().ok()).collect();
    if let Some(records) = valid
        .filter(|v| v.len() > 1)
        .and_then(|v| in_lanes(&v, steps))
    {
        return draws
            .into_iter()
            .zip(records)
            .map(|(d, r)| d.map(|d| (d.values, r)))
            .collect();
    }
    ids.iter()
        .zip(draws)
        .map(|(i, draw)| {
            let draw = draw?;
            let scene = draw.scenes.first().ok_or("no scene drawn")?;
            let tau = schedules.map(|s| s[*i].clone());
            let run = for_any_scene!(scene, p => run_one(p, model, steps, tau));
            run.map(|r| (draw.values, r))
        })
        .collect()
}

/// The scene's law on `draws` in the lanes of one core ([`AnalyticLanes`]), recorded as
/// [`run_one`] records; `None` when the lanes cannot take them.
fn in_lanes(draws: &[&Draw], steps: usize) -> Option<Vec<Record>> {
    match draws.first()?.scenes.first()? {
        AnyScene::Point(_) => kind_in_lanes::<Robot, 2>(draws, steps),
        AnyScene::Platform(_) => kind_in_lanes::<PlatformRobot, 3>(draws, steps),
    }
}

/// [`in_lanes`] on scenes of one kind.
fn kind_in_lanes<R: SceneRobot<D>, const D: usize>(
    draws: &[&Draw],
    steps: usize,
) -> Option<Vec<Record>> {
    let scenes: Vec<&Prepared<R, D>> = draws
        .iter()
        .map(|d| R::of_any(d.scenes.first()?))
        .collect::<Option<_>>()?;
    let sims: Vec<AnalyticSim<R, D>> = scenes
        .iter()
        .map(|p| p.analytic().ok())
        .collect::<Option<_>>()?;
    let mut lanes = AnalyticLanes::pack(sims).ok()?;
    let (m, substeps) = (scenes[0].robot().n(), scenes[0].substeps());
    let mut records: Vec<Record> = scenes.iter().map(|_| Record::empty(D, m, steps)).collect();
    for k in 0..steps {
        for _ in 0..substeps {
            for (r, f) in records.iter_mut().zip(lanes.step()) {
                if let Some(f) = f {
                    r.fault = Some(f.to_string());
                }
            }
        }
        for (l, r) in records.iter_mut().enumerate() {
            if lanes.running(l) {
                let sim = &lanes.sims()[l];
                r.write(k, &sim.sample(), sim.commanded_tau());
            }
        }
    }
    Some(records)
}

/// `base` with the `[controller]` table `law` (a dict).
fn with_law(base: &AnyScene, law: &Bound<'_, PyAny>) -> PyResult<AnyScene> {
    let json = py_to_json(law)?;
    let controller: parallel_npd::scene::ControllerSpec = serde_path_to_error::deserialize(json)
        .map_err(|e| {
            let path = format!("law.{}", e.path());
            errors::argument(&path, e.into_inner())
        })?;
    let mut s = base.scene().clone();
    s.controller = controller;
    AnyScene::new(s).map_err(errors::scene)
}

/// Each simulation's torques as one flat row-major vector of `steps x m`.
fn torque_rows(
    torques: Option<PyReadonlyArray3<'_, f64>>,
    n: usize,
    steps: usize,
    m: usize,
) -> PyResult<Option<Vec<Vec<f64>>>> {
    let Some(t) = torques else { return Ok(None) };
    let shape = t.shape();
    if shape != [n, steps, m] {
        return Err(errors::argument(
            "torques",
            format!("needs shape [n, steps, m] = [{n}, {steps}, {m}], got {shape:?}"),
        ));
    }
    let flat = t.to_vec()?;
    if !flat.iter().all(|v| v.is_finite()) {
        return Err(errors::argument("torques", "must be finite (N m)"));
    }
    Ok(Some(flat.chunks(steps * m).map(<[f64]>::to_vec).collect()))
}

fn output<'py>(
    py: Python<'py>,
    records: &[(Vec<f64>, Record)],
    steps: usize,
    period: f64,
    plan: &SweepPlan,
) -> PyResult<Bound<'py, PyDict>> {
    let n = records.len();
    let d = PyDict::new(py);
    let t: Vec<f64> = (1..=steps).map(|k| k as f64 * period).collect();
    d.set_item("t", PyArray1::from_vec(py, t))?;
    let stack = |f: &dyn Fn(&Record) -> &Vec<f64>, k: usize| -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<f64> = records
            .iter()
            .flat_map(|(_, r)| f(r).iter().copied())
            .collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([n, steps, k])?
            .into_any())
    };
    let m = for_any_scene!(&plan.base, p => p.robot().n());
    let dim = plan.base.kind().task_dim();
    d.set_item("x", stack(&|r| &r.x, dim)?)?;
    d.set_item("xdot", stack(&|r| &r.xdot, dim)?)?;
    d.set_item("q", stack(&|r| &r.q, 2 * m)?)?;
    d.set_item("tau", stack(&|r| &r.tau, m)?)?;
    let k = plan.vary.len();
    let values: Vec<f64> = records
        .iter()
        .flat_map(|(v, _)| v.iter().copied())
        .collect();
    d.set_item("values", PyArray1::from_vec(py, values).reshape([n, k])?)?;
    let names: Vec<String> = plan.file.vary.iter().map(|v| v.param.clone()).collect();
    d.set_item("params", names)?;
    let faults: Vec<Option<String>> = records.iter().map(|(_, r)| r.fault.clone()).collect();
    d.set_item("fault", faults)?;
    Ok(d)
}
