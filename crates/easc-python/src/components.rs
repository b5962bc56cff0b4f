//! Single components (tank, sampler, PID, loop controller) for use and testing from Python.

use pyo3::prelude::*;

/// Register this module's classes.
pub fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
