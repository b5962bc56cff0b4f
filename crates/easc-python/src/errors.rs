//! Mapping of Rust errors and panics to Python exceptions.

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// A core error as a Python exception: every `easc_core::Error` is bad input (a parameter out
/// of its domain or its range in `easc_core::limits`, a non-finite or out-of-range signal), so
/// it is a `ValueError`; the message names the parameter or signal (and the range) and ends
/// with the error's stable kind.
pub fn core_err(e: easc_core::Error) -> PyErr {
    let hint = match &e {
        easc_core::Error::InvalidParameter { name, .. }
        | easc_core::Error::OutOfRange { name, .. } => keyword_of(name)
            .map(|k| format!("; keyword argument `{k}`"))
            .unwrap_or_default(),
        _ => String::new(),
    };
    PyValueError::new_err(format!("{e} ({}{hint})", e.kind()))
}

/// The `ScenarioConfig` keyword that sets a core parameter path, e.g. `plant.mass[0]` →
/// `plant_mass`, `tank.initial` → `tank_initial`.
pub fn keyword_of(path: &str) -> Option<String> {
    let base = path.split('[').next().unwrap_or(path);
    let k = base.replace('.', "_");
    if crate::scenario::KEYS.contains(&k.as_str()) {
        return Some(k);
    }
    match base {
        "controller.mass" => Some("controller_mass".into()),
        "trajectory.start" => Some("start".into()),
        b if b.starts_with("trajectory.waypoints") || b.starts_with("trajectory.") => {
            Some("waypoints".into())
        }
        b if b.starts_with("adaptation") || b.starts_with("tank_servo") => {
            Some("adaptation".into())
        }
        _ => None,
    }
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
