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

#[cfg(test)]
mod tests {
    use crate::errors::keyword_of;
    use crate::scenario::{lift, set_scalar, KEYS, SWEEP_KEYS};
    use crate::sweep::batchable;
    use easc_core::{AnyScenario, PaperScenario, ScenarioConfig};

    #[test]
    fn core_parameter_paths_map_to_keywords() {
        assert_eq!(keyword_of("plant.mass[0]").as_deref(), Some("plant_mass"));
        assert_eq!(
            keyword_of("controller.kp[2]").as_deref(),
            Some("controller_kp")
        );
        assert_eq!(keyword_of("lc_model.kd[0]").as_deref(), Some("lc_model_kd"));
        assert_eq!(keyword_of("tank.initial").as_deref(), Some("tank_initial"));
        assert_eq!(keyword_of("period").as_deref(), Some("period"));
        assert_eq!(
            keyword_of("controller.mass[0]").as_deref(),
            Some("controller_mass")
        );
        assert_eq!(keyword_of("trajectory.start[0]").as_deref(), Some("start"));
        assert_eq!(
            keyword_of("trajectory.waypoints[1].duration").as_deref(),
            Some("waypoints")
        );
        assert_eq!(
            keyword_of("adaptation.min_rate").as_deref(),
            Some("adaptation")
        );
        assert_eq!(keyword_of("something.else"), None);
    }

    #[test]
    fn every_sweep_key_sets_a_value_and_unknown_keys_are_refused() {
        for key in SWEEP_KEYS {
            let mut c = ScenarioConfig::paper(PaperScenario::Friction);
            let before = c.clone();
            assert!(set_scalar(&mut c, key, 0.123), "{key}");
            assert_ne!(c, before, "{key} changed nothing");
        }
        let mut c = ScenarioConfig::paper(PaperScenario::Friction);
        assert!(!set_scalar(&mut c, "plant_friction", 1.0));
        assert!(!set_scalar(&mut c, "tank_servo_speed", 1.0));
        assert_eq!(c, ScenarioConfig::paper(PaperScenario::Friction));
        // sweep keys are a subset of the constructor's keywords, or tank-servo fields
        for key in SWEEP_KEYS {
            assert!(
                KEYS.contains(key) || key.starts_with("tank_servo_"),
                "{key}"
            );
        }
    }

    #[test]
    fn lift_broadcasts_every_dof() {
        let one = ScenarioConfig::paper(PaperScenario::Adapted);
        let three: ScenarioConfig<3> = lift(&one);
        assert_eq!(three.plant.damping, [3.0; 3]);
        assert_eq!(three.controller.kp, [one.controller.kp[0]; 3]);
        assert_eq!(three.waypoints[0].goal, [1.0; 3]);
        assert_eq!(three.adaptation, one.adaptation);
        assert_eq!(three.budget, one.budget);
    }

    #[test]
    fn batch_eligibility() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let friction = AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Friction));
        assert!(batchable(&friction, &names(&["plant_damping", "controller_kp"])).is_ok());
        assert!(batchable(&friction, &names(&["period"])).is_err());
        assert!(batchable(&friction, &names(&["tank_servo_band"])).is_err());
        let adapted = AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Adapted));
        assert!(batchable(&adapted, &names(&["plant_damping"])).is_err());
        let two = AnyScenario::D2(lift(&ScenarioConfig::paper(PaperScenario::Friction)));
        assert!(batchable(&two, &[]).is_err());
    }
}
