//! Parameter sweeps run in Rust across cores.

use pyo3::prelude::*;

/// Register this module's functions.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
