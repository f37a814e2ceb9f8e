//! Weld's errors as Python exceptions, and the last guard against panics.
//!
//! [`weld::Error::Parse`] and [`weld::Error::Scene`] become `weld.SceneError` (with `file`,
//! `line`, `column` and `message`; defined in `weld/errors.py`), bad options and bad
//! image data `ValueError`, file-system errors `OSError`. A panic (a bug, never a
//! user's input) becomes `RuntimeError` instead of crossing into Python.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use weld::Error;

/// The Python exception for a Weld error.
pub fn to_py(py: Python<'_>, e: Error) -> PyErr {
    let text = e.to_string();
    match e {
        Error::Parse {
            file,
            line,
            column,
            message,
        } => scene_error(
            py,
            &text,
            Some(file.display().to_string()),
            line,
            column,
            &message,
        ),
        Error::Scene(message) => scene_error(py, &text, None, 0, 0, &message),
        Error::Usage(_) | Error::Image { .. } => PyValueError::new_err(text),
        Error::Io { .. } => PyOSError::new_err(text),
    }
}

/// A `weld.SceneError(text, file, line, column, message)`.
fn scene_error(
    py: Python<'_>,
    text: &str,
    file: Option<String>,
    line: u32,
    column: u32,
    message: &str,
) -> PyErr {
    let made = py
        .import("weld.errors")
        .and_then(|m| m.getattr("SceneError"))
        .and_then(|class| class.call1((text, file, line, column, message)));
    match made {
        Ok(instance) => PyErr::from_value(instance),
        // The package's Python half is missing (the module imported alone): the message
        // still arrives.
        Err(_) => PyValueError::new_err(text.to_string()),
    }
}

/// Extension trait: `weld::Result<T>` into `PyResult<T>`.
pub trait IntoPy<T> {
    fn py_err(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPy<T> for weld::Result<T> {
    fn py_err(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}

/// Runs `f`, turning a panic into `RuntimeError` (the boundary's last resort: a panic is
/// a bug in Weld, and Python must see an exception, not an abort).
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| Err(panic_error(&*payload)))
}

/// `RuntimeError` naming a panic's message.
pub fn panic_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    PyRuntimeError::new_err(format!("weld: internal error: {message}"))
}
