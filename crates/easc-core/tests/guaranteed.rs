//! The guaranteed adaptation (docs/adaptation.md) on the core's own runs: the tank stays within
//! 1 % of the budget below the floor and the goal is reached, where the paper's tank servo does
//! not hold; bad combinations are refused with the parameter named.
use easc_core::config::{scalar_by_keyword, Rates, BUDGET};
use easc_core::control::PidGains;
use easc_core::ports::Velocity;
use easc_core::sequence::{Adaptation, BudgetSource, Guaranteed, Profile, Segment};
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

/// The envelope's cart (bench/adapt_envelope.py's model) with profile `profile`: `v` m/s over
/// 1 s, real friction `rho` times the model's 1 N·s/m, mass `m` kg in the model, the plant and
/// the loop's kinetic mass, the paper's gains per kg, loop period `t_ms`, sequence divider `d`.
fn envelope_cart(
    profile: Profile,
    v: f64,
    rho: f64,
    m: f64,
    t_ms: f64,
    d: u32,
) -> ScenarioConfig<1> {
    let mut c = cart(Adaptation::Guaranteed(Guaranteed::default()), rho, v, d);
    c.easc.setpoint_computing.profile = profile;
    let gains = PidGains::uniform(400.0 * m, 1000.0 * m, 40.0 * m);
    c.easc.energy_estimator.lc_model = gains;
    c.loop_controller.control_law = gains;
    *c.easc.energy_estimator.robot_model.mass_mut() = [m];
    *c.plant.mass_mut() = [m];
    c.loop_controller.kinetic_mass = [m];
    c.rates = Rates::single(t_ms * 1e-3);
    c.rates.sequence_period = c.rates.loop_period * d as f64;
    c
}

/// Minimum-jerk corners inside the envelope where the law (before it held the rate while the
/// plan brakes and before its kinetic reference counted the setpoint's speed) took the tank to
/// the measured share of the budget given: each must now stay within 1 % of the budget below
/// the floor and reach the goal.
const MINIMUM_JERK_CORNERS: &[(f64, f64, f64, f64, u32)] = &[
    (1.0, 6.0, 10.0, 1.0, 1),         // was −6.0 %
    (1.0, 6.0, 10.0, 5.0, 9),         // was −5.1 %
    (0.478, 5.695, 10.024, 1.518, 4), // was −7.0 %
    (1.0, 1.0, 10.0, 10.0, 4),        // was −63 % (heavy cart, slow loop)
    (1.0, 1.0, 20.0, 5.0, 1),         // was −49 %
    (3.0, 10.0, 20.0, 10.0, 10),
    (0.3, 10.0, 0.2, 0.1, 10),
    (3.0, 3.0, 1.0, 1.0, 10),
];

#[test]
fn minimum_jerk_corners_hold_and_reach_the_goal() {
    for &(v, rho, m, t, d) in MINIMUM_JERK_CORNERS {
        let c = envelope_cart(Profile::MinimumJerk, v, rho, m, t, d);
        let s = run(&c);
        let share = min_tank(&s) / s.preview_budget;
        assert!(
            share >= -0.01,
            "v {v} rho {rho} m {m} T {t} ms d {d}: min E_tank {share:.4} of the budget"
        );
        let t_goal = s
            .goal_reached
            .unwrap_or_else(|| panic!("v {v} rho {rho} m {m} T {t} d {d}: goal not reached"));
        assert!(t_goal < c.duration, "{t_goal}");
    }
}

#[test]
fn the_rate_does_not_rise_while_a_minimum_jerk_plan_brakes() {
    // the corner that lost 6 % of the budget: the rate raced up over the plan's last tenth
    let c = envelope_cart(Profile::MinimumJerk, 1.0, 6.0, 10.0, 1.0, 1);
    let (trace, s) = simulate(&c).unwrap();
    assert!(s.goal_reached.is_some());
    // the setpoint of a minimum-jerk segment brakes over its second half (s(u) = 1/2 at u = 1/2)
    let braking: Vec<_> = trace
        .iter()
        .filter(|r| r.in_window && r.sp[0] > 0.5 + 1e-9 && r.sp[0] < 1.0)
        .collect();
    assert!(braking.len() > 100, "{}", braking.len());
    let first = braking[0].rate;
    let highest = braking.iter().map(|r| r.rate).fold(0.0, f64::max);
    assert!(
        highest <= first + 1e-12,
        "rose from {first} to {highest} while braking"
    );
    // and it did rise before (the law learns the loss ratio while the plan accelerates)
    assert!(first > 1.5 * trace[1].rate, "{first} vs {}", trace[1].rate);
}

#[test]
fn the_kinetic_reference_counts_the_setpoint_speed() {
    // a robot model that knows its mass gives the law K_sp = ½ m v_sp²: for the cart at the
    // minimum-jerk peak speed (1.875 m/s for 1 m in 1 s), 0.5·10·1.875² J
    let est = envelope_cart(Profile::MinimumJerk, 1.0, 1.0, 10.0, 1.0, 1);
    let m = est.easc.energy_estimator.robot_model;
    let plant = m.build("model", 1e-3).unwrap();
    let k = easc_core::plant::PhysicalSystem::kinetic_energy_at(&plant, &Velocity([1.875]));
    assert_eq!(k, Some(0.5 * 10.0 * 1.875 * 1.875));
}

#[test]
fn minimum_jerk_through_waypoints_holds() {
    // three segments, each braking to rest at its waypoint (one reverses the direction)
    for &(v, rho, m, t, d) in &[
        (1.0, 6.0, 10.0, 1.0, 1),
        (1.0, 1.0, 20.0, 5.0, 4),
        (2.0, 3.0, 0.5, 0.2, 10),
    ] {
        let mut c = envelope_cart(Profile::MinimumJerk, v, rho, m, t, d);
        let segments = &mut c.easc.setpoint_computing.waypoints;
        segments.push(Segment {
            goal: [-0.5 * v],
            duration: 0.7,
        });
        segments.push(Segment {
            goal: [0.3 * v],
            duration: 0.5,
        });
        c.duration = 5.0 + 4.0 * rho;
        let s = run(&c);
        let share = min_tank(&s) / s.preview_budget;
        assert!(
            share >= -0.01,
            "v {v} rho {rho} m {m} T {t} d {d}: {share:.4}"
        );
        assert!(
            s.goal_reached.is_some(),
            "v {v} rho {rho} m {m} T {t} d {d}"
        );
    }
}
