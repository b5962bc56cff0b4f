//! Issue 9, class 2: the batch kernel and the full System agree at the extremes — both refuse
//! the same out-of-range inputs with the same error, or both give the same result, with the
//! same tank fault. A property test over values at and beyond the ends of the table.
use easc_core::batch::Batch;
use easc_core::limits;
use easc_core::{simulate, Error, PaperScenario, ScenarioConfig};
use proptest::prelude::*;

/// The batch's error for lane 0 without its `batch[0].` prefix.
fn unprefixed(e: &Error) -> String {
    e.to_string().replace("batch[0].", "")
}

/// Compare one scenario through both paths.
fn agree(c: &ScenarioConfig<1>) -> Result<(), String> {
    let sys = simulate(c);
    let batch = Batch::new(std::slice::from_ref(c));
    match (sys, batch) {
        (Err(a), Err(b)) => {
            if a.to_string() != unprefixed(&b) || a.kind() != b.kind() {
                return Err(format!("different refusals: system `{a}`, batch `{b}`"));
            }
        }
        (Err(a), Ok(mut b)) => {
            b.run();
            match b.failure() {
                Some((0, e)) if e == &a => {}
                other => return Err(format!("system refuses `{a}`, batch gives {other:?}")),
            }
        }
        (Ok(_), Err(b)) => return Err(format!("batch refuses `{b}`, system runs")),
        (Ok((trace, s)), Ok(mut b)) => {
            b.run();
            if let Some((_, e)) = b.failure() {
                return Err(format!("batch fails `{e}`, system runs"));
            }
            let r = b.results()[0];
            let pairs = [
                ("e_tank_final", r.e_tank_final, s.e_tank_final),
                (
                    "e_tank_min_window",
                    r.e_tank_min_window,
                    s.e_tank_min_window,
                ),
                (
                    "e_tank_max_window",
                    r.e_tank_max_window,
                    s.e_tank_max_window,
                ),
                (
                    "e_tank_end_window",
                    r.e_tank_end_window,
                    s.e_tank_end_window,
                ),
                ("budget_sent", r.budget_sent, s.budget_sent),
                ("energy_exchanged", r.energy_exchanged, s.energy_exchanged),
                (
                    "final_position",
                    r.final_position,
                    trace.last().unwrap().x[0],
                ),
            ];
            // The batch kernel computes each lane with the system's own formulas, in the same
            // order, and books the same integer ledger: every figure is the same to the bit.
            for (name, x, y) in pairs {
                if x.to_bits() != y.to_bits() {
                    return Err(format!("{name}: batch {x:e} vs system {y:e}"));
                }
            }
            if (r.tank_fault, r.tank_fault_at, r.tank_fault_count)
                != (s.tank_fault, s.tank_fault_at, s.tank_fault_count)
            {
                return Err(format!("fault: batch {r:?} vs system {s:?}"));
            }
        }
    }
    Ok(())
}

fn base() -> ScenarioConfig<1> {
    ScenarioConfig::paper(PaperScenario::Ideal)
}

#[test]
fn the_issues_cases_agree() {
    // 1e21 J initial tank: refused by both, naming tank.initial and the range
    let mut c = base();
    c.loop_controller.energy_tank.initial = 1e21;
    agree(&c).unwrap();
    let e = simulate(&c).unwrap_err();
    assert_eq!(
        e.to_string(),
        "parameter `loop_controller.energy_tank.initial` = 1e21 J is out of range: expected [-1e12, 1e12] J"
    );
    // gains of 1e300: refused by both
    for set in [
        |c: &mut ScenarioConfig<1>| c.loop_controller.control_law.kp = [1e300],
        |c: &mut ScenarioConfig<1>| c.loop_controller.control_law.ki = [1e300],
        |c: &mut ScenarioConfig<1>| c.easc.energy_estimator.lc_model.kd = [1e300],
    ] {
        let mut c = base();
        set(&mut c);
        agree(&c).unwrap();
        assert_eq!(simulate(&c).unwrap_err().kind(), "out_of_range");
    }
    // gains of 1e-300: both run, to the same result
    let mut c = base();
    c.loop_controller.control_law.kp = [1e-300];
    c.easc.energy_estimator.lc_model.kp = [1e-300];
    agree(&c).unwrap();
    // masses at the ends of the range run; just beyond them both refuse
    for m in [limits::MASS.min, limits::MASS.max] {
        let mut c = base();
        *c.plant.mass_mut() = [m];
        *c.easc.energy_estimator.robot_model.mass_mut() = [m];
        agree(&c).unwrap();
    }
    for m in [
        limits::MASS.min / 2.0,
        limits::MASS.max * 2.0,
        1e-300,
        1e300,
    ] {
        let mut c = base();
        *c.plant.mass_mut() = [m];
        agree(&c).unwrap();
        assert!(simulate(&c)
            .unwrap_err()
            .to_string()
            .contains("plant.mass[0]"));
    }
}

#[test]
fn a_runaway_lane_fails_in_both_with_the_systems_error() {
    // a light cart and a stiff, undamped loop at a long period: the discrete loop is unstable
    // and the cart leaves the run-time position range (±1e6 m) within the run
    let mut c = base();
    c.rates.set_loop_period(1e-2);
    c.duration = 30.0;
    c.easc.setpoint_computing.waypoints[0].duration = 1.0;
    *c.plant.mass_mut() = [1e-3];
    *c.easc.energy_estimator.robot_model.mass_mut() = [1e-3];
    c.loop_controller.control_law.kp = [1e6];
    c.easc.energy_estimator.lc_model.kp = [1e6];
    let e = simulate(&c).unwrap_err();
    assert_eq!(e.kind(), "signal_out_of_range", "{e}");
    agree(&c).unwrap();
    // next to good lanes in one batch: only that lane fails, the others are untouched
    let good = {
        let mut g = c.clone();
        *g.plant.mass_mut() = [1.0];
        *g.easc.energy_estimator.robot_model.mass_mut() = [1.0];
        g.loop_controller.control_law.kp = [400.0];
        g.easc.energy_estimator.lc_model.kp = [400.0];
        g
    };
    let mut b = Batch::new(&[good.clone(), c.clone(), good.clone()]).unwrap();
    b.run();
    assert_eq!(
        b.failure().map(|(i, e)| (*i, e.kind())),
        Some((1, "signal_out_of_range"))
    );
    let (_, s) = simulate(&good).unwrap();
    assert!((b.results()[2].e_tank_final - s.e_tank_final).abs() < 1e-12);
}

/// A scenario whose ledger saturates without any refused signal: a 1 µg cart at the end of
/// the position range, the stiffest and most damped loop and plant the table allows, at 1 µs.
/// The plant's damping dissipates ~1e20 W: Σ ΔH_ex passes the bound 5e19 J within the run.
fn saturating() -> ScenarioConfig<1> {
    let mut c = base();
    c.rates.set_loop_period(1e-6);
    c.duration = 3000.0 * c.rates.loop_period;
    c.easc.setpoint_computing.waypoints[0].duration = 1000.0 * c.rates.loop_period;
    c.loop_controller.control_law.kp = [1e9];
    c.easc.energy_estimator.lc_model.kp = [1e9];
    c.loop_controller.control_law.kd = [1e9];
    c.easc.energy_estimator.lc_model.kd = [1e9];
    *c.plant.mass_mut() = [1e-6];
    *c.easc.energy_estimator.robot_model.mass_mut() = [1e-6];
    c.loop_controller.kinetic_mass = [1e-6];
    *c.plant.damping_mut() = [1e9];
    *c.easc.energy_estimator.robot_model.damping_mut() = [1e9];
    c.easc.setpoint_computing.start = [1e4];
    c
}

#[test]
fn a_saturating_run_reports_the_fault_in_both_and_never_wraps() {
    let c = saturating();
    let (trace, s) = simulate(&c).unwrap();
    assert!(s.tank_fault);
    let at = s.tank_fault_at.unwrap();
    assert!(s.tank_fault_count >= 1);
    // the first saturated tick is the first whose exact sum would leave the bound: before it,
    // every level is the exact ledger (|E| ≤ 5e19 J), from it on the level is clamped
    for r in &trace {
        assert!(r.e_tank.abs() <= limits::LEDGER_MAX_J, "{}", r.e_tank);
    }
    let k = (at / c.rates.loop_period).round() as usize;
    assert!(k > 0 && k < trace.len());
    // the fields of summary.json
    let f: Vec<_> = s.fields().iter().map(|(n, v)| (*n, *v)).collect();
    assert!(f.contains(&("tank_fault", Some(1.0))));
    assert!(f.contains(&("tank_fault_at_s", Some(at))));
    assert!(f.contains(&("tank_fault_count", Some(s.tank_fault_count as f64))));
    agree(&c).unwrap();
}

/// The case the property test found (seed-independent): a huge integral gain on a heavy cart
/// under a force limit. The loop is far from stable, so the smallest difference in rounding
/// between the kernel and the system grows into a different trajectory: before the kernel
/// shared the system's formulas (it fused multiply-adds, summed the PID terms in another order,
/// computed the setpoint as `k·(T/d)` instead of `(k·T)/d`, and kept an `f64` tank), the final
/// positions were -2.0780070671737008 m (batch) and -2.0830656561204144 m (system).
#[test]
fn a_chaotic_loop_agrees_to_the_bit() {
    let mut c = base();
    c.duration = 500.0 * c.rates.loop_period;
    c.loop_controller.control_law.kp = [1e-300];
    c.easc.energy_estimator.lc_model.kd = [0.0];
    c.loop_controller.control_law.ki = [1e12];
    *c.plant.mass_mut() = [979.5399998109091];
    *c.easc.energy_estimator.robot_model.damping_mut() = [0.0];
    c.loop_controller.energy_tank.initial = -1e12;
    *c.plant.initial_velocity_mut() = [3333.3333333333335];
    c.loop_controller.control_law.force_limit = [1e9];
    let (trace, _) = simulate(&c).unwrap();
    assert_eq!(trace.last().unwrap().x[0], -2.0830656561204144);
    agree(&c).unwrap();
}

fn extreme(lim: &'static limits::Limit) -> impl Strategy<Value = f64> {
    let (lo, hi) = (lim.min, lim.max);
    let inside: Vec<f64> = [lo, hi, 1e-300, 0.0, -1e-300, hi / 3.0]
        .into_iter()
        .filter(|x| lim.contains(*x))
        .collect();
    prop_oneof![
        6 => proptest::sample::select(inside),
        2 => lo.max(-1e3)..hi.min(1e3),
        1 => proptest::sample::select(vec![
            hi * 1.5,
            if lo > 0.0 { lo / 2.0 } else { lo - 1.0 },
            1e300,
            -1e300,
        ]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn batch_and_system_agree_at_the_extremes(
        kp in extreme(&limits::KP),
        kd in extreme(&limits::KD),
        ki in extreme(&limits::KI),
        mass in extreme(&limits::MASS),
        damping in extreme(&limits::DAMPING),
        tank in extreme(&limits::TANK_INITIAL),
        v0 in extreme(&limits::VELOCITY),
        limit in prop_oneof![Just(f64::INFINITY), extreme(&limits::FORCE_LIMIT)],
        saturate in any::<bool>(),
    ) {
        let mut c = if saturate { saturating() } else { base() };
        c.duration = 500.0 * c.rates.loop_period; // 501 ticks: enough to diverge, short enough for many cases
        c.loop_controller.control_law.kp = [kp];
        c.easc.energy_estimator.lc_model.kd = [kd];
        c.loop_controller.control_law.ki = [ki];
        *c.plant.mass_mut() = [mass];
        *c.easc.energy_estimator.robot_model.damping_mut() = [damping];
        c.loop_controller.energy_tank.initial = tank;
        *c.plant.initial_velocity_mut() = [v0];
        c.loop_controller.control_law.force_limit = [limit];
        if let Err(why) = agree(&c) {
            prop_assert!(false, "{}", why);
        }
    }
}

/// A plan and a loop for one lane of [`batch_and_system_agree_on_any_plan`].
fn lane(
    period: f64,
    segment: f64,
    (start, goal): (f64, f64),
    (kp, ki, kd, limit): (f64, f64, f64, f64),
    (mass, damping): (f64, f64),
    min_jerk: bool,
) -> ScenarioConfig<1> {
    let mut c = base();
    c.rates.set_loop_period(period);
    c.duration = 400.0 * period;
    c.easc.setpoint_computing.profile = if min_jerk {
        easc_core::sequence::Profile::MinimumJerk
    } else {
        easc_core::sequence::Profile::Linear
    };
    c.easc.setpoint_computing.start = [start];
    c.easc.setpoint_computing.waypoints[0].goal = [goal];
    c.easc.setpoint_computing.waypoints[0].duration = segment * c.duration;
    let g = &mut c.loop_controller.control_law;
    (g.kp, g.ki, g.kd, g.force_limit) = ([kp], [ki], [kd], [limit]);
    let m = &mut c.easc.energy_estimator.lc_model;
    (m.kp, m.ki, m.kd) = ([kp * 0.9], [ki], [kd * 1.1]);
    *c.plant.mass_mut() = [mass];
    *c.plant.damping_mut() = [damping];
    *c.easc.energy_estimator.robot_model.mass_mut() = [mass * 1.05];
    c
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Eight lanes of one batch (one vector of the kernel) with their own periods, plans and
    /// loops, each against the system, to the bit: periods and plan lengths whose setpoint
    /// `(k·T)/d` differs from `k·(T/d)`, both profiles, loops from sluggish to unstable.
    #[test]
    fn batch_and_system_agree_on_any_plan(
        lanes in proptest::collection::vec((
            prop_oneof![Just(1e-3), Just(3.3e-4), 1e-5..2e-2f64],
            0.05..1.5f64,
            (-2.0..2.0f64, -2.0..2.0f64),
            (0.0..1e5f64, 0.0..1e4f64, 0.0..300.0f64, prop_oneof![Just(f64::INFINITY), 1.0..500.0f64]),
            (0.05..50.0f64, 0.0..20.0f64),
        ), 8),
        min_jerk in any::<bool>(),
    ) {
        // the same number of ticks in every lane (400 periods each)
        let cfgs: Vec<_> = lanes
            .iter()
            .map(|&(t, s, plan, pid, body)| lane(t, s, plan, pid, body, min_jerk))
            .collect();
        for c in &cfgs {
            if let Err(why) = agree(c) {
                prop_assert!(false, "{}", why);
            }
        }
        // and all eight in one batch: lane for lane the same as one at a time
        let mut b = Batch::new(&cfgs).unwrap();
        b.run();
        let together = b.results().to_vec();
        for (c, r) in cfgs.iter().zip(together) {
            let mut one = Batch::new(std::slice::from_ref(c)).unwrap();
            one.run();
            prop_assert_eq!(format!("{:?}", one.results()[0]), format!("{r:?}"));
        }
    }
}
