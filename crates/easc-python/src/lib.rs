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

/// Ahead-of-time go/no-go of a model file (the same as ``easc plan``, docs/plan.md).
///
/// Parameters
/// ----------
/// model : str or os.PathLike
///     Model file; its ``safety:`` section holds the limits.
/// speed : float
///     Speed scale of the plan (2: every segment twice as fast), 0.001 to 1000.
/// max_speed : bool
///     Also search the largest speed scale that passes (``max_speed_scale``).
///
/// Returns
/// -------
/// dict
///     The report ``easc plan --json`` writes: ``go``, ``segments`` (``budget_J``,
///     ``peak_power_W``, ``peak_kinetic_energy_J`` each), ``violations``, ``limits``.
///
/// Raises
/// ------
/// OSError
///     The model file cannot be opened: ``FileNotFoundError``, ``PermissionError``,
///     ``IsADirectoryError`` (as :func:`load_model`), naming the path.
/// ValueError
///     The model does not conform, or a limit or the speed is out of range (the message names
///     it).
#[pyfunction]
#[pyo3(signature = (model, speed = 1.0, max_speed = false))]
fn plan<'py>(
    py: Python<'py>,
    model: std::path::PathBuf,
    speed: f64,
    max_speed: bool,
) -> PyResult<Bound<'py, PyAny>> {
    errors::check_readable(&model)?;
    let text = py.detach(|| {
        guard("plan", || {
            easc_cli::cmd::plan::assess_file(&model, speed, max_speed)
                .map(|a| a.json.to_string())
                .map_err(pyo3::exceptions::PyValueError::new_err)
        })
    })?;
    py.import("json")?.call_method1("loads", (text,))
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
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_class::<scenario::PyScenarioConfig>()?;
    m.add("KEYS", scenario::keys().to_vec())?;
    run::register(m)?;
    components::register(m)?;
    sweep::register(m)?;
    model::register(m)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::scenario::{keys, lift, set_scalar, sweep_keys};
    use crate::sweep::batchable;
    use easc_core::sequence::Segment;
    use easc_core::{AnyScenario, PaperScenario, ScenarioConfig, System};

    #[test]
    fn core_errors_name_their_keyword_from_the_key_they_carry() {
        type Case = (fn(&mut ScenarioConfig<1>), &'static str, &'static str);
        let cases: [Case; 7] = [
            (
                |c| *c.plant.mass_mut() = [0.0],
                "plant.mass[0]",
                "plant_mass",
            ),
            (
                |c| c.loop_controller.control_law.kp = [-1.0],
                "loop_controller.control_law.kp[0]",
                "control_law_kp",
            ),
            (
                |c| c.easc.energy_estimator.lc_model.kd = [1e300],
                "easc.energy_estimator.lc_model.kd[0]",
                "lc_model_kd",
            ),
            (
                |c| c.loop_controller.energy_tank.initial = 1e13,
                "loop_controller.energy_tank.initial",
                "energy_tank_initial",
            ),
            (|c| c.rates.loop_period = 0.0, "rates.loop", "rates_loop"),
            (
                |c| c.loop_controller.kinetic_mass = [0.0],
                "loop_controller.kinetic_mass[0]",
                "kinetic_mass",
            ),
            (
                |c| {
                    c.easc.setpoint_computing.waypoints.push(Segment {
                        goal: [0.0],
                        duration: -1.0,
                    })
                },
                "easc.setpoint_computing.waypoints[1].duration",
                "waypoints",
            ),
        ];
        for (set, path, kw) in cases {
            let mut c = ScenarioConfig::paper(PaperScenario::Friction);
            set(&mut c);
            let e = System::new(&c).unwrap_err();
            let k = e.param().unwrap_or_else(|| panic!("{e} carries no key"));
            assert_eq!(k.to_string(), path);
            assert_eq!(k.keyword(), kw);
            assert!(keys().contains(&kw.to_string()), "{kw}");
        }
    }

    #[test]
    fn every_sweep_key_sets_a_value_and_unknown_keys_are_refused() {
        // a mass-spring-damper plant and robot model take every plant key (a mass-damper
        // has no stiffness or rest position)
        let mut spring = ScenarioConfig::paper(PaperScenario::Friction);
        spring.plant = spring.plant.with_type("mass_spring_damper").unwrap();
        spring.easc.energy_estimator.robot_model = spring
            .easc
            .energy_estimator
            .robot_model
            .with_type("mass_spring_damper")
            .unwrap();
        for key in sweep_keys() {
            let mut c = ScenarioConfig::paper(PaperScenario::Friction);
            if ["payload", "friction"].iter().any(|k| key.ends_with(k)) {
                // `type: mujoco` parameters (an arm model), refused on a point mass
                assert!(!set_scalar(&mut c, key, 0.123), "{key}");
                assert_eq!(c, ScenarioConfig::paper(PaperScenario::Friction), "{key}");
                continue;
            }
            if key.ends_with("back_off_time") {
                // a field of the reaction `back_off`: refused under another reaction
                assert!(!set_scalar(&mut c, key, 0.123), "{key}");
                assert_eq!(c, ScenarioConfig::paper(PaperScenario::Friction), "{key}");
                c.easc.detector.reaction = easc_core::layers::Reaction::BackOff { time: 1.0 };
                let before = c.clone();
                assert!(set_scalar(&mut c, key, 0.123), "{key}");
                assert_ne!(c, before, "{key} changed nothing");
                continue;
            }
            if !set_scalar(&mut c, key, 0.123) {
                assert!(
                    key.contains("stiffness") || key.contains("rest_position"),
                    "{key}"
                );
                c = spring.clone();
                assert!(set_scalar(&mut c, key, 0.123), "{key}");
                assert_ne!(c, spring, "{key} changed nothing");
            } else {
                assert_ne!(c, ScenarioConfig::paper(PaperScenario::Friction), "{key}");
            }
        }
        let mut c = ScenarioConfig::paper(PaperScenario::Friction);
        assert!(!set_scalar(&mut c, "plant_friction", 1.0));
        assert!(!set_scalar(&mut c, "adaptation_speed", 1.0));
        assert!(!set_scalar(&mut c, "profile", 1.0));
        assert_eq!(c, ScenarioConfig::paper(PaperScenario::Friction));
        // sweep keys are a subset of the constructor's keywords, or tank-servo fields
        for key in sweep_keys() {
            assert!(
                keys().contains(key) || key.starts_with("adaptation_"),
                "{key}"
            );
        }
        // sweeping the loop period keeps a single-rate scenario single-rate
        let mut c = ScenarioConfig::paper(PaperScenario::Friction);
        assert!(set_scalar(&mut c, "rates_loop", 2e-3));
        assert_eq!(c.rates.sequence_period, 2e-3);
    }

    #[test]
    fn lift_broadcasts_every_dof() {
        let one = ScenarioConfig::paper(PaperScenario::Adapted);
        let three: ScenarioConfig<3> = lift(&one);
        assert_eq!(*three.plant.damping(), [3.0; 3]);
        assert_eq!(
            three.loop_controller.control_law.kp,
            [one.loop_controller.control_law.kp[0]; 3]
        );
        assert_eq!(three.easc.setpoint_computing.waypoints[0].goal, [1.0; 3]);
        assert_eq!(
            three.easc.setpoint_computing.adaptation,
            one.easc.setpoint_computing.adaptation
        );
        assert_eq!(
            three.easc.energy_estimator.budget,
            one.easc.energy_estimator.budget
        );
    }

    #[test]
    fn batch_eligibility() {
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let friction = AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Friction));
        assert!(batchable(&friction, &names(&["plant_damping", "control_law_kp"])).is_ok());
        assert!(batchable(&friction, &names(&["rates_loop"])).is_err());
        assert!(batchable(&friction, &names(&["adaptation_band"])).is_err());
        let adapted = AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Adapted));
        assert!(batchable(&adapted, &names(&["plant_damping"])).is_err());
        let two = AnyScenario::D2(lift(&ScenarioConfig::paper(PaperScenario::Friction)));
        assert!(batchable(&two, &[]).is_err());
    }
}
