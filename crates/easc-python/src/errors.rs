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
