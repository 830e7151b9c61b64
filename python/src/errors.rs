//! The library's errors as Python exceptions, with the messages the command-line tool prints:
//! `SceneError` (a `ValueError`: a scene, sweep or suite that cannot be used, or a bad
//! argument), with `.field` the dotted field path when there is one; `OutputError` (an
//! `OSError`: a file or recording that could not be written). A law written in Python that
//! raises stops its run like any controller fault: the run's `stop` says why.

use parallel_npd::scene::SceneError as RustSceneError;
use parallel_npd::sweep::SweepError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    parallel_npd,
    SceneError,
    PyValueError,
    "A scene, sweep or suite that cannot be used, or a bad argument; `.field` is the dotted field path (`controller.kp`) when the error has one, else None."
);
pyo3::create_exception!(
    parallel_npd,
    OutputError,
    PyOSError,
    "An output (file, directory, recording) that could not be written."
);

/// Adds the exception classes to the module.
pub(crate) fn add(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("SceneError", py.get_type::<SceneError>())?;
    m.add("OutputError", py.get_type::<OutputError>())?;
    Ok(())
}

/// A `SceneError` with its message and field path.
fn scene_error(message: String, field: Option<String>) -> PyErr {
    Python::attach(|py| {
        let err = SceneError::new_err(parallel_npd::scene::printable(&message));
        let _ = err.value(py).setattr("field", field);
        err
    })
}

/// A scene error of the library.
pub(crate) fn scene(e: RustSceneError) -> PyErr {
    let field = match &e {
        RustSceneError::Field { path, .. } => Some(path.clone()),
        _ => None,
    };
    scene_error(e.to_string(), field)
}

/// A sweep or suite error: bad input, or an output that failed.
pub(crate) fn sweep(e: SweepError) -> PyErr {
    match e {
        SweepError::Scene(s) => scene(s),
        SweepError::Field { ref path, .. } => {
            let path = path.clone();
            scene_error(e.to_string(), Some(path))
        }
        e if e.is_input() => scene_error(e.to_string(), None),
        e => OutputError::new_err(e.to_string()),
    }
}

/// A bad argument, named.
pub(crate) fn argument(name: &str, reason: impl std::fmt::Display) -> PyErr {
    scene_error(format!("{name}: {reason}"), Some(name.to_string()))
}

/// Something that should not fail (a serialization of our own values).
pub(crate) fn internal(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(format!("internal error: {e}"))
}

/// An output error.
pub(crate) fn output(e: impl std::fmt::Display) -> PyErr {
    OutputError::new_err(e.to_string())
}
