//! `parallel_npd._native`: the library's scenes, runs, robot, stepping simulations, rollouts,
//! sweeps and suite for Python, every array a numpy array. The Python package
//! (`python/parallel_npd/`) re-exports it and adds the Gymnasium environment.

mod calibrate;
mod convert;
mod dynamics;
mod errors;
mod laws;
mod robot;
mod rollout;
mod scene;
mod sim;
mod sweeps;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::add(m)?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<robot::Robot>()?;
    m.add_class::<sim::Sim>()?;
    m.add_function(wrap_pyfunction!(rollout::rollout, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::merge, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::suite, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::read_samples, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::read_summary, m)?)?;
    m.add_function(wrap_pyfunction!(laws::register_law, m)?)?;
    m.add_function(wrap_pyfunction!(laws::laws, m)?)?;
    m.add_function(wrap_pyfunction!(scene::shipped, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::collect, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::read_measurements, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate::write_measurements, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::identify_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::excite, m)?)?;
    m.add_function(wrap_pyfunction!(build_info, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

/// The versions this build came from (the crate, the engine and its precision, rerun), as a
/// dict.
#[pyfunction]
fn build_info(py: Python<'_>) -> PyResult<Py<PyAny>> {
    let v = serde_json::to_value(parallel_npd::build_info()).map_err(errors::internal)?;
    convert::json_to_py(py, &v)
}
