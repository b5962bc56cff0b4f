//! The paper's qualitative claims (section 6, Fig. 8–10), checked on the simulated runs.
use easc_core::{simulate, PaperScenario, ScenarioConfig, Summary, TickRecord};

fn run(which: PaperScenario) -> (Vec<TickRecord<1>>, Summary) {
    simulate(&ScenarioConfig::paper(which)).unwrap()
}

#[test]
fn ideal_tank_stays_at_zero_then_rises() {
    let (trace, s) = run(PaperScenario::Ideal);
    // model = reality and the same exact discretisation: budget = exchange in every tick
    assert!(
        s.e_tank_min_window.abs() < 1e-9 && s.e_tank_max_window.abs() < 1e-9,
        "{s:?}"
    );
    assert!((s.window_end - 1.0).abs() < 1e-12);
    // after the window the cart brakes and returns its kinetic energy (½ m v² ≈ 0.5 J at 1 m/s)
    // minus what friction takes while it stops
    assert!(
        s.energy_returned_after_window > 0.4 && s.energy_returned_after_window < 0.5,
        "{s:?}"
    );
    assert!(s.goal_reached.unwrap() < 1.3);
    assert!(s.final_position_error < 1e-3);
    assert!(trace.iter().all(|r| (r.x[0] - r.x_model[0]).abs() < 1e-12));
}

#[test]
fn friction_tank_negative_robot_lags() {
    let (trace, s) = run(PaperScenario::Friction);
    let (_, ideal) = run(PaperScenario::Ideal);
    assert!(s.fraction_negative_window > 0.8, "{s:?}");
    assert!(s.e_tank_end_window < -1.0);
    // the robot lags the model during the window
    let window: Vec<_> = trace.iter().filter(|r| r.in_window && r.t > 0.05).collect();
    let lagging = window.iter().filter(|r| r.x[0] < r.x_model[0]).count();
    assert!(lagging as f64 > 0.9 * window.len() as f64);
    assert!(s.max_model_deviation > 1e-3);
    // the same budget was sent, but the robot spent about twice as much
    assert!((s.budget_sent - ideal.budget_sent).abs() < 1e-12);
    assert!(s.energy_exchanged > 2.0 * ideal.energy_exchanged);
}

#[test]
fn adapted_tank_nonnegative_goal_later_less_energy() {
    let (trace, s) = run(PaperScenario::Adapted);
    let (_, friction) = run(PaperScenario::Friction);
    let (_, ideal) = run(PaperScenario::Ideal);
    assert!(s.e_tank_min_window >= 0.0, "{s:?}");
    assert!(trace
        .iter()
        .filter(|r| r.in_window)
        .all(|r| r.e_tank >= 0.0));
    let reached = s.goal_reached.expect("reaches the goal");
    assert!(
        reached > ideal.goal_reached.unwrap() + 0.5,
        "later: {reached}"
    );
    assert!(s.energy_exchanged < 0.6 * friction.energy_exchanged);
    // it never spends more than the plan's preview budget
    assert!(s.energy_exchanged <= s.preview_budget);
    assert!(trace.iter().any(|r| r.rate < 0.9), "the plan was slowed");
}

#[test]
fn unexpected_contact_drains_tank_modelled_contact_does_not() {
    use easc_core::plant::WallContact;
    // A wall at 0.8 m that the plan runs into (goal 1 m).
    let wall = WallContact::new([0.8], [2000.0], [5.0]).unwrap();
    let mut surprise = ScenarioConfig::paper(PaperScenario::Ideal);
    surprise.environment = Some(wall);
    let (_, s) = simulate(&surprise).unwrap();
    assert!(
        s.e_tank_min_window < -0.05,
        "contact is not in the budget: {s:?}"
    );
    // The same wall in the estimator's environment model: the budget accounts for it.
    let mut modelled = surprise.clone();
    modelled.easc.energy_estimator.environment_model = Some(wall);
    let (_, m) = simulate(&modelled).unwrap();
    assert!(
        m.e_tank_min_window.abs() < 1e-9 && m.e_tank_max_window.abs() < 1e-9,
        "{m:?}"
    );
}

#[test]
fn three_dof_decoupled_axes_add_up() {
    use easc_core::control::PidGains;
    use easc_core::plant::MassDamperParams;
    use easc_core::sequence::{Profile, Segment};
    // A 3-DOF system whose axes are three copies of the 1-DOF friction scenario scaled in
    // distance: the energies add up axis by axis (E ∝ distance² for a linear system).
    let one = ScenarioConfig::paper(PaperScenario::Friction);
    let mut cfg3 = ScenarioConfig::<3>::broadcast(&one);
    cfg3.name = "3dof".into();
    cfg3.easc.setpoint_computing.waypoints = vec![Segment {
        goal: [1.0, 2.0, -0.5],
        duration: 1.0,
    }];
    assert_eq!(cfg3.plant, MassDamperParams::new([1.0; 3], [3.0; 3]).into());
    assert_eq!(
        cfg3.loop_controller.control_law,
        PidGains::uniform(400.0, 1000.0, 40.0)
    );
    assert_eq!(cfg3.easc.setpoint_computing.profile, Profile::Linear);
    let (_, s1) = simulate(&one).unwrap();
    let (_, s3) = simulate(&cfg3).unwrap();
    let scale = 1.0 + 4.0 + 0.25;
    assert!((s3.budget_sent - scale * s1.budget_sent).abs() < 1e-9);
    assert!((s3.energy_exchanged - scale * s1.energy_exchanged).abs() < 1e-9);
    assert!((s3.e_tank_final - scale * s1.e_tank_final).abs() < 1e-9);
}

#[test]
fn multi_rate_sequence_layer() {
    use easc_core::System;
    // Divider 1 is the single-rate system, bit for bit.
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let (single, _) = simulate(&cfg).unwrap();
    let mut one = System::multi_rate(&cfg, 1).unwrap();
    assert_eq!(one.run().unwrap(), single);
    // Without adaptation the EaSC's output does not depend on feedback, so a 100 Hz sequence
    // layer computing bursts of 10 gives the same run as the 1 kHz one.
    let mut ten = System::multi_rate(&cfg, 10).unwrap();
    assert_eq!(ten.run().unwrap(), single);
    // With adaptation the feedback is up to 10 ms old inside a burst. The 1 kHz tuning then
    // lets the tank dip below zero; slowing the servo's slew to match the slower loop keeps it
    // >= 0 and the goal is still reached.
    let ad = ScenarioConfig::paper(PaperScenario::Adapted);
    let run = |cfg: &ScenarioConfig<1>| {
        let mut sys = System::multi_rate(cfg, 10).unwrap();
        let trace = sys.run().unwrap();
        Summary::from_trace(&trace, sys.goal(), sys.goal_tolerance(), 0.0, 0.0)
    };
    let fast = run(&ad);
    assert!(fast.e_tank_min_window < 0.0, "{fast:?}");
    let mut retuned = ad.clone();
    if let easc_core::sequence::Adaptation::TankServo(s) =
        &mut retuned.easc.setpoint_computing.adaptation
    {
        s.slew = 2.0;
        s.band = 0.1;
        s.floor = 0.02;
    }
    let s = run(&retuned);
    assert!(s.goal_reached.is_some());
    assert!(s.e_tank_min_window >= 0.0, "{s:?}");
    assert!(System::multi_rate(&ad, 0).is_err());
}
