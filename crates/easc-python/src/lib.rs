//! `easc._easc`: the compiled half of the `easc` Python package (PyO3).
//!
//! Python users import `easc`; this module is private. Every entry point converts Rust errors
//! to `ValueError`/`TypeError` and catches panics (a panic never crosses into Python). Long
//! computations release the GIL.
#![warn(missing_docs)]

use pyo3::prelude::*;

pub mod components;
pub mod errors;
pub mod model;
pub mod run;
pub mod scenario;
pub mod sweep;

use errors::guard;

/// Run the `easc` command line (the same one as the Rust binary).
///
/// Parameters
/// ----------
/// argv : list of str
///     Arguments, the first being the program name.
///
/// Returns
/// -------
/// (code, runs) : tuple of (int, list of str)
///     The exit code and the run folders written (each holds ``timeseries.csv`` and
///     ``summary.json``), so that the caller can draw their figures.
#[pyfunction]
fn cli_main(py: Python<'_>, argv: Vec<String>) -> PyResult<(i32, Vec<String>)> {
    py.detach(|| {
        guard("the easc command line", || {
            let outcome = easc_cli::main_with_args(argv);
            Ok((
                outcome.code,
                outcome
                    .runs
                    .iter()
                    .map(|p| p.to_string_lossy().into_owned())
                    .collect(),
            ))
        })
    })
}

/// Raise a Rust panic on purpose (for the tests that check it becomes a clean error).
#[pyfunction]
fn _panic_for_tests() -> PyResult<()> {
    guard("_panic_for_tests", || panic!("deliberate panic"))
}

#[pymodule]
fn _easc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(cli_main, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add_class::<scenario::PyScenarioConfig>()?;
    run::register(m)?;
    components::register(m)?;
    sweep::register(m)?;
    model::register(m)?;
    Ok(())
}
