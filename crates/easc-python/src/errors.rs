//! Mapping of Rust errors and panics to Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A core error as a Python exception: every `easc_core::Error` is bad input (a parameter out
/// of its domain or its range in `easc_core::limits`, a non-finite or out-of-range signal), so
/// it is a `ValueError`; the message names the parameter or signal (and the range) and ends
/// with the error's stable kind and, for a parameter of a configuration, the keyword argument
/// that sets it (from the error's `ParamKey`, as data).
pub fn core_err(e: easc_core::Error) -> PyErr {
    let hint = e
        .param()
        .map(|k| format!("; keyword argument `{}`", k.keyword()))
        .unwrap_or_default();
    PyValueError::new_err(format!("{e} ({}{hint})", e.kind()))
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Run `f`, turning a Rust panic into a clean `RuntimeError` (never a `PanicException`).
pub fn guard<T>(what: &str, f: impl FnOnce() -> Result<T, PyErr>) -> Result<T, PyErr> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => Err(PyRuntimeError::new_err(format!(
            "internal error in {what}: {} (this is a bug in easc; please report it)",
            panic_message(p.as_ref())
        ))),
    }
}

/// A model (or other input) file that cannot be opened, as the `OSError` subclass Python's
/// own `open(path, "rb")` raises (`FileNotFoundError`, `PermissionError`,
/// `IsADirectoryError`, ...: Python's `OSError(errno, strerror, filename)` picks the subclass
/// from the errno), naming the path. Every entry point of the module that takes a model path
/// calls this before reading it, so that `easc.load_model`, `easc.simulate(path)` and
/// `easc.plan(path)` raise the same exception for the same file.
pub fn check_readable(path: &std::path::Path) -> Result<(), PyErr> {
    use pyo3::exceptions::PyOSError;
    let os_error = |e: std::io::Error| {
        let code = e.raw_os_error().unwrap_or(0);
        let text = e.to_string();
        let strerror = text.split(" (os error").next().unwrap_or(&text).to_string();
        PyOSError::new_err((code, strerror, path.display().to_string()))
    };
    let file = std::fs::File::open(path).map_err(os_error)?;
    match file.metadata() {
        Ok(m) if m.is_dir() => Err(os_error(std::io::Error::from_raw_os_error(21))),
        Ok(_) => Ok(()),
        Err(e) => Err(os_error(e)),
    }
}
