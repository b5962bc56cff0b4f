//! The paper's three scenarios, written as model files, lower to exactly
//! `ScenarioConfig::paper(...)`.

use easc_core::{AnyScenario, PaperScenario, ScenarioConfig};
use std::path::PathBuf;

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

#[test]
fn paper_files_equal_the_core_scenarios() {
    for (file, which) in [
        ("paper-ideal.yaml", PaperScenario::Ideal),
        ("paper-friction.yaml", PaperScenario::Friction),
        ("paper-adapted.yaml", PaperScenario::Adapted),
    ] {
        let m = easc_model::load_path(&example(file)).unwrap_or_else(|d| panic!("{d}"));
        assert_eq!(
            m.scenario,
            AnyScenario::D1(ScenarioConfig::paper(which)),
            "{file}"
        );
        assert_eq!(m.rates.loop_period, 1e-3);
        assert_eq!(m.rates.sequence_period, 1e-3);
        assert_eq!(m.rates.ratio(), 1);
        assert!(m.runtime.is_none() && m.deployment.is_none());
    }
}

#[test]
fn the_files_differ_where_the_scenarios_differ() {
    // an independent check that the equality above is not vacuous: the three files give
    // three different scenarios
    let load = |f: &str| easc_model::load_path(&example(f)).unwrap().scenario;
    let (a, b, c) = (
        load("paper-ideal.yaml"),
        load("paper-friction.yaml"),
        load("paper-adapted.yaml"),
    );
    assert_ne!(a, b);
    assert_ne!(b, c);
    let (AnyScenario::D1(a), AnyScenario::D1(b)) = (a, b) else {
        panic!("1 DOF expected")
    };
    assert_eq!(*a.plant.damping(), [1.0]);
    assert_eq!(*b.plant.damping(), [3.0]);
    assert_eq!(
        a.easc.energy_estimator.robot_model.damping(),
        b.easc.energy_estimator.robot_model.damping()
    );
}
