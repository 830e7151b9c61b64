//! Dynamic identification from Python, as `parallel-npd identify dynamics` and `excite`: the
//! base parameters of eq. (8) from a log (a CSV path or a dict of arrays), the consistent
//! physical fit with its `[estimate]` (`Scene.with_estimate`), and the excitation trajectory
//! with the scene that follows it. Written once, generic over the kind.

use crate::convert::json_to_py;
use crate::errors;
use crate::scene::Scene;
use parallel_npd::calibrate::{Criterion, ExcitationDesign};
use parallel_npd::scene::{ExciteOptions, Prepared, SceneRobot};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Identifies `scene`'s base dynamic parameters from a log, as `parallel-npd identify
/// dynamics`: `log` a CSV path (a `run --csv` file's engine rows, or a robot's log with `t`,
/// `x`, `y`[, `psi`], `tau_1..`) or a dict `{"t": (n,), "x": (n, D), "tau": (n, N)}`;
/// derivatives over windows of `2 window + 1` samples; the last `hold_out` fraction predicted;
/// `torque` "held" (a command held over the step that ends at its row, as `run --csv` writes
/// it), "held_from" (held from its row on) or "sampled" (measured at the instant); with
/// `consistent`, also the physical fit (`consistent`) and its `[estimate]` (`estimate`, for
/// `Scene.with_estimate`). Returns the report as a dict (`base` with what each absorbs,
/// `dependent`, `rank`, `train_rms`, `held_out_rms`, `inconsistent`).
#[pyfunction]
#[pyo3(signature = (scene, log, window = 10, hold_out = 0.25, torque = "held", consistent = false))]
pub fn identify_dynamics(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    log: &Bound<'_, PyAny>,
    window: usize,
    hold_out: f64,
    torque: &str,
    consistent: bool,
) -> PyResult<Py<PyAny>> {
    use parallel_npd::calibrate::LogTorque;
    let torque: LogTorque = torque
        .parse()
        .map_err(|e: String| errors::argument("torque", e))?;
    if !(0.0..0.9).contains(&hold_out) {
        return Err(errors::argument(
            "hold_out",
            format!("a fraction in [0, 0.9), got {hold_out}"),
        ));
    }
    let any = Scene::argument(scene)?;
    let settings = (window, hold_out, torque, consistent);
    parallel_npd::for_any_scene!(&any, p => dynamics_for(py, p, log, settings))
}

fn dynamics_for<R: SceneRobot<D>, const D: usize>(
    py: Python<'_>,
    p: &Prepared<R, D>,
    log: &Bound<'_, PyAny>,
    (window, hold_out, torque, consistent): (usize, f64, parallel_npd::calibrate::LogTorque, bool),
) -> PyResult<Py<PyAny>> {
    use parallel_npd::calibrate::{Log, identify_consistent, identify_dynamics};
    let n = p.robot().n();
    let log: Log<D> = if let Ok(path) = log.extract::<PathBuf>() {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| errors::argument("log", format!("{}: {e}", path.display())))?;
        Log::from_csv(&text, n)
            .map_err(|e| errors::argument("log", format!("{}: {e}", path.display())))?
    } else {
        let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
            log.get_item(key)
                .map_err(|_| errors::argument("log", format!("needs `{key}`")))
        };
        let t: Vec<f64> = get("t")?
            .extract()
            .map_err(|e| errors::argument("log.t", e))?;
        let x: Vec<Vec<f64>> = get("x")?
            .extract()
            .map_err(|e| errors::argument("log.x", e))?;
        let tau: Vec<Vec<f64>> = get("tau")?
            .extract()
            .map_err(|e| errors::argument("log.tau", e))?;
        if x.len() != t.len() || tau.len() != t.len() || x.iter().any(|r| r.len() != D) {
            return Err(errors::argument(
                "log",
                format!("t, x (n x {D}) and tau (n x {n}) must have one row per sample"),
            ));
        }
        Log {
            t,
            x: x.iter()
                .map(|r| nalgebra::SVector::from_column_slice(r))
                .collect(),
            tau,
        }
    };
    let samples = log
        .samples(window, torque)
        .map_err(|e| errors::argument("log", e))?;
    let split = ((1.0 - hold_out) * samples.len() as f64) as usize;
    let (train, test) = samples.split_at(split);
    let test = (!test.is_empty()).then_some(test);
    let id =
        identify_dynamics(p.estimated(), train, test).map_err(|e| errors::argument("log", e))?;
    let mut v = serde_json::to_value(&id).map_err(errors::internal)?;
    if consistent {
        let c = identify_consistent(p.estimated(), train, test)
            .map_err(|e| errors::argument("log", e))?;
        let offsets = p
            .scene()
            .estimate
            .as_ref()
            .and_then(|e| e.encoder_offsets.clone());
        let estimate = parallel_npd::scene::dynamics_estimate(p.estimated(), &c, offsets);
        v["consistent"] = serde_json::to_value(&c).map_err(errors::internal)?;
        v["estimate"] = serde_json::to_value(estimate).map_err(errors::internal)?;
    }
    json_to_py(py, &v)
}

/// The excitation trajectory of `scene`'s estimate about X(t0), as `parallel-npd excite`: a
/// Fourier series of `harmonics` over `period` s minimising `criterion` ("condition" or
/// "d_optimal") within `region` half-widths (m, m[, rad]), `margin` from singularities and
/// `torque_limit` N m. Returns a dict: `condition`, `start_condition`, `information`,
/// `peak_torque`, `least_distance`, `evaluations`, `period`, `offset` (D), `sine` and `cosine`
/// (L x D), and `scene`, the scene that follows it (for `Scene.from_dict`).
#[pyfunction]
#[pyo3(signature = (scene, harmonics = 5, period = 2.0, criterion = "condition", region = None, margin = 0.1, torque_limit = None, samples = 100, starts = 4, iterations = 3000, seed = 1, duration = None))]
#[allow(clippy::too_many_arguments)]
pub fn excite(
    py: Python<'_>,
    scene: &Bound<'_, PyAny>,
    harmonics: usize,
    period: f64,
    criterion: &str,
    region: Option<Vec<f64>>,
    margin: f64,
    torque_limit: Option<f64>,
    samples: usize,
    starts: usize,
    iterations: u64,
    seed: u64,
    duration: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let criterion: Criterion = criterion
        .parse()
        .map_err(|e: String| errors::argument("criterion", e))?;
    let options = ExciteOptions {
        design: ExcitationDesign {
            criterion,
            harmonics,
            period,
            samples,
            starts,
            iterations,
            seed,
        },
        region,
        margin: Some(margin),
        torque_limit,
        duration,
    };
    let any = Scene::argument(scene)?;
    parallel_npd::for_any_scene!(&any, p => excite_scene(py, p, &options))
}

fn excite_scene<R: SceneRobot<D>, const D: usize>(
    py: Python<'_>,
    p: &Prepared<R, D>,
    options: &ExciteOptions,
) -> PyResult<Py<PyAny>> {
    let stop = || py.check_signals().is_err();
    let (e, scene) = p.excite(options, &stop).map_err(errors::scene)?;
    let rows = |v: &[nalgebra::SVector<f64, D>]| -> Vec<Vec<f64>> {
        v.iter().map(|r| r.iter().copied().collect()).collect()
    };
    let v = serde_json::json!({
        "condition": e.condition,
        "start_condition": e.start_condition,
        "information": e.information,
        "peak_torque": e.peak_torque,
        "least_distance": e.least_distance,
        "evaluations": e.evaluations,
        "period": e.period,
        "offset": e.offset.iter().copied().collect::<Vec<f64>>(),
        "sine": rows(&e.sine),
        "cosine": rows(&e.cosine),
        "scene": serde_json::to_value(&scene).map_err(errors::internal)?,
    });
    json_to_py(py, &v)
}
