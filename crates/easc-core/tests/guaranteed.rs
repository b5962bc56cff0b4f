//! The guaranteed adaptation (docs/adaptation.md) on the core's own runs: the tank stays within
//! 1 % of the budget below the floor and the goal is reached, where the paper's tank servo does
//! not hold; bad combinations are refused with the parameter named.
use easc_core::config::{scalar_by_keyword, BUDGET};
use easc_core::sequence::{Adaptation, BudgetSource, Guaranteed};
use easc_core::{simulate, PaperScenario, ScenarioConfig, Summary};

/// The paper's adapted cart with real friction `rho` times the model's, `v` m/s and a
/// sequence divider, under `adaptation`.
fn cart(adaptation: Adaptation, rho: f64, v: f64, divider: u32) -> ScenarioConfig<1> {
    let mut c = ScenarioConfig::paper(PaperScenario::Adapted);
    c.easc.setpoint_computing.adaptation = adaptation;
    c.easc.setpoint_computing.waypoints[0].goal = [v];
    *c.plant.damping_mut() = [rho];
    c.rates.sequence_period = c.rates.loop_period * divider as f64;
    c.duration = 3.0 + 1.5 * rho;
    c
}

fn run(c: &ScenarioConfig<1>) -> Summary {
    simulate(c).unwrap().1
}

fn min_tank(s: &Summary) -> f64 {
    s.e_tank_min_window.min(s.e_tank_min_after)
}

#[test]
fn holds_where_the_tank_servo_does_not() {
    // 3 m/s, 3× friction, sequence at 1/10 of the loop rate
    let servo = run(&cart(
        ScenarioConfig::paper(PaperScenario::Adapted)
            .easc
            .setpoint_computing
            .adaptation,
        3.0,
        3.0,
        10,
    ));
    assert!(
        min_tank(&servo) < -0.05 * servo.preview_budget,
        "the tank servo is expected to fail here: {servo:?}"
    );
    let g = run(&cart(
        Adaptation::Guaranteed(Guaranteed::default()),
        3.0,
        3.0,
        10,
    ));
    assert!(min_tank(&g) >= -0.01 * g.preview_budget, "{g:?}");
    assert!(g.goal_reached.is_some(), "{g:?}");
    // the same plan, so the same preview budget
    assert_eq!(g.preview_budget, servo.preview_budget);
}

#[test]
fn without_mismatch_it_runs_near_nominal_speed() {
    // model = plant: the law learns κ ≈ 1 and the goal comes within 1 s of the nominal 1 s
    let g = run(&cart(
        Adaptation::Guaranteed(Guaranteed::default()),
        1.0,
        1.0,
        1,
    ));
    let t = g.goal_reached.expect("reaches the goal");
    assert!(t < 2.0, "{t}");
    assert!(min_tank(&g) >= -0.01 * g.preview_budget, "{g:?}");
}

#[test]
fn needs_the_preview_budget() {
    let mut c = cart(Adaptation::Guaranteed(Guaranteed::default()), 3.0, 1.0, 1);
    c.easc.energy_estimator.budget = BudgetSource::Lockstep;
    let e = simulate(&c).unwrap_err();
    assert_eq!(e.param().map(|k| k.param), Some(&BUDGET), "{e}");
    assert!(
        e.to_string().contains("easc.energy_estimator.budget"),
        "{e}"
    );
}

#[test]
fn a_guaranteed_field_switches_the_policy_on() {
    let mut c = ScenarioConfig::paper(PaperScenario::Friction);
    assert_eq!(c.easc.setpoint_computing.adaptation, Adaptation::None);
    assert!(c.set_scalar(scalar_by_keyword("adaptation_loss_bound").unwrap(), 4.0));
    assert_eq!(
        c.easc.setpoint_computing.adaptation,
        Adaptation::Guaranteed(Guaranteed {
            loss_bound: 4.0,
            ..Guaranteed::default()
        })
    );
    // a servo field is not one of the guaranteed law's: refused, nothing changed
    assert!(!c.set_scalar(scalar_by_keyword("adaptation_band").unwrap(), 1.0));
    // out of range is named by its path
    c.set_scalar(scalar_by_keyword("adaptation_loss_bound").unwrap(), 0.5);
    let e = c.check_ranges().unwrap_err().to_string();
    assert!(
        e.contains("easc.setpoint_computing.adaptation.loss_bound"),
        "{e}"
    );
}
