//! The fault and contact detector with the loop layer's passivity limiter on. The limiter keeps
//! the tank at its floor, so a robot that asks for more than its budget no longer drains it;
//! the loop layer counts the energy it withheld that the tank could not have paid
//! (`LoopCounters::unpaid_aj`) and carries the balance `E_tank − unpaid` up (`Up::e_balance`),
//! which the detector watches. Checked here: the count against its definition recomputed from
//! the records, the balance in every up message, the paper's friction fault detected with the
//! limiter on, no event in the ideal run with it, a wall contact reported, and a setpoint the
//! plan did not pay for reported as a fault.
use easc_core::config::{Detector as DetectorCfg, PaperScenario};
use easc_core::control::{Pid, PidGains};
use easc_core::energy::{to_attojoules, to_joules, EnergyTank};
use easc_core::layers::{Detector, Down, EventKind, LoopLayer, LoopParams, PassivityParams, Up};
use easc_core::plant::{MassDamper, MassDamperParams, PhysicalSystem, WallContact};
use easc_core::{ScenarioConfig, Summary, System, TickRecord};

const T: f64 = 1e-3;

fn limiter(floor: f64) -> PassivityParams {
    PassivityParams {
        enabled: true,
        floor,
        ..Default::default()
    }
}

/// Run `cfg` to the end: the records, the up message of every tick, and the summary.
fn run(cfg: &ScenarioConfig<1>) -> (Vec<TickRecord<1>>, Vec<Up<1>>, Summary, System<1>) {
    let mut sys = System::new(cfg).unwrap();
    let mut b = sys.summary_builder();
    let (mut rec, mut down, mut up) = (TickRecord::default(), Default::default(), Up::default());
    let (mut trace, mut ups) = (Vec::new(), Vec::new());
    for _ in 0..sys.total_ticks() {
        sys.step_messages(&mut rec, &mut down, &mut up).unwrap();
        b.push(&rec);
        trace.push(rec);
        ups.push(up);
    }
    let summary = sys.finish_summary(b);
    (trace, ups, summary, sys)
}

fn friction_with_limiter() -> ScenarioConfig<1> {
    let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
    cfg.loop_controller.passivity = limiter(0.0);
    cfg
}

#[test]
fn the_unpaid_count_is_its_definition_and_the_balance_is_the_tank_less_it() {
    for (initial, floor) in [(0.0, 0.0), (0.5, 0.2)] {
        let mut cfg = friction_with_limiter();
        cfg.loop_controller.energy_tank.initial = initial;
        cfg.loop_controller.passivity = limiter(floor);
        let (trace, ups, _, sys) = run(&cfg);
        // Σ over ticks after a limited one of max(0, withheld(k−1) − (E_tank(k) − floor)),
        // recomputed in attojoules from the records (the tank's level is E_tank to 1 ulp)
        let floor_aj = to_attojoules(floor);
        let mut unpaid = 0i128;
        for (k, w) in trace.windows(2).enumerate() {
            if w[0].limited {
                let over = to_attojoules(w[0].withheld) - (to_attojoules(w[1].e_tank) - floor_aj);
                unpaid += over.max(0);
            }
            // the up message of that tick carries the balance so far
            let u = &ups[k + 1];
            let want = w[1].e_tank - to_joules(unpaid);
            assert!(
                (u.e_balance - want).abs() <= 1e-9 * (1.0 + want.abs()),
                "tick {}: {} vs {want}",
                k + 1,
                u.e_balance
            );
            assert!(u.e_balance <= u.e_tank);
        }
        let counted = sys.loop_layer().counters().unpaid_aj;
        // each tick's to_attojoules(E_tank) is within a few aJ of the level
        assert!(
            (counted - unpaid).abs() <= 16 * trace.len() as i128,
            "{counted} vs {unpaid}"
        );
        // far more than the tank's whole budget: the limiter held back a real fault
        let budget: f64 = trace.iter().map(|r| r.dh_budget).sum();
        assert!(
            to_joules(counted) > 10.0 * budget,
            "{counted} aJ, budget {budget} J"
        );
    }
}

#[test]
fn without_the_limiter_the_balance_is_the_tank_to_the_bit() {
    for s in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let (trace, ups, _, sys) = run(&ScenarioConfig::paper(s));
        assert_eq!(sys.loop_layer().counters().unpaid_aj, 0);
        for (r, u) in trace.iter().zip(&ups) {
            assert_eq!(
                u.e_balance.to_bits(),
                u.e_tank.to_bits(),
                "{s:?} t = {}",
                r.t
            );
        }
    }
}

#[test]
fn the_friction_fault_is_detected_with_the_limiter_on() {
    // without the limiter: the paper's fault (power at 85 ms, energy at 169 ms, the tank
    // falling to −2.03 J)
    let (_, _, plain, _) = run(&ScenarioConfig::paper(PaperScenario::Friction));
    let first_plain = plain.events.first("fault").unwrap().t;
    // with it the tank stays at its floor in every tick, and still a fault is reported
    let (trace, _, s, _) = run(&friction_with_limiter());
    assert!(trace.iter().all(|r| r.e_tank >= 0.0));
    let ev = s.events.as_slice();
    assert!(!ev.is_empty(), "no event");
    assert!(ev.iter().all(|e| e.kind.name() == "fault"), "{ev:?}");
    let power = ev.iter().find(|e| e.kind == EventKind::FaultPower).unwrap();
    let energy = ev
        .iter()
        .find(|e| e.kind == EventKind::FaultEnergy)
        .unwrap();
    // within 15 ms of the unlimited run's first event, and before the energy alarm of the
    // unlimited run
    assert!(
        power.t <= first_plain + 0.015,
        "{} vs {first_plain}",
        power.t
    );
    assert!(energy.t < plain.events.as_slice()[1].t, "{:?}", energy);
    // the energy event's magnitude is the deepest balance below the start, which the up
    // messages carry: more than the unlimited tank's deficit (the limiter withheld the
    // demand of a robot that fell behind its plan)
    assert!(energy.magnitude > 2.03, "{}", energy.magnitude);
}

#[test]
fn the_ideal_run_with_the_limiter_reports_nothing() {
    for initial in [0.0, 0.1] {
        let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
        cfg.loop_controller.energy_tank.initial = initial;
        cfg.loop_controller.passivity = limiter(0.0);
        let (trace, _, s, sys) = run(&cfg);
        // the limiter acts (the floor is the initial tank: each tick's debit waits for its
        // budget), and what it withholds the tank could nearly always pay at the next tick
        assert!(trace.iter().filter(|r| r.limited).count() > 100 || initial > 0.0);
        assert!(s.events.is_empty(), "{:?}", s.events.as_slice());
        let unpaid = to_joules(sys.loop_layer().counters().unpaid_aj);
        assert!(unpaid < 1e-5, "{unpaid}");
    }
}

#[test]
fn a_wall_contact_with_the_limiter_on_is_reported() {
    // the ideal cart with a wall at 0.6 m (10 kN/m, 10 N·s/m) the estimator's model lacks
    // (examples/detect-contact.yaml), the limiter on
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.environment = Some(WallContact {
        position: [0.6],
        stiffness: [1e4],
        damping: [10.0],
    });
    cfg.loop_controller.passivity = limiter(0.0);
    let (trace, _, s, _) = run(&cfg);
    let reach = trace.iter().find(|r| r.x[0] >= 0.6).unwrap().t;
    let contact = s.events.first("contact").expect("a contact");
    assert!(
        contact.t > reach && contact.t < reach + 0.05,
        "{} vs {reach}",
        contact.t
    );
    // nothing before the wall
    assert!(s.events.as_slice().iter().all(|e| e.t > reach));
}

#[test]
fn a_setpoint_the_plan_did_not_pay_for_is_a_fault() {
    // a loop layer with the limiter at 0 J around the paper's cart, offered a setpoint jump of
    // 0.5 m at tick 0 with a budget of 0.2 W: the jump needs about 10 J, the plan pays 0.2 J
    // over the second. The tank stays at the floor; the balance shows the demand.
    let gains = PidGains::uniform(400.0, 1000.0, 40.0);
    let mut plant = MassDamper::new("cart", MassDamperParams::new([1.0], [1.0]), T).unwrap();
    let law = Pid::new("pid", gains, T).unwrap();
    let mut lc = LoopLayer::new(
        law,
        LoopParams::new(T, [1.0]),
        plant.feedback(),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap()
    .with_passivity(&limiter(0.0), [0.0])
    .unwrap();
    // the detector of a plan of 0.2 J over 1 s (its thresholds: 40 mJ, 40 mW + 20 %)
    let mut det = Detector::new(&DetectorCfg::default(), 0.2, 1.0, T, 0.0);
    let mut up = Up::default();
    let mut det_plain = det.clone();
    for k in 0..1000u64 {
        let d = Down {
            tick: k,
            setpoint: [0.5],
            ..Down::default()
        }
        .with_budget(0.2 * T);
        lc.offer(&d, k).unwrap();
        let f = lc.tick(k, &plant.feedback(), &mut up).unwrap();
        assert!(up.e_tank >= 0.0);
        det.observe(k, up.e_balance, up.dh_ex, true);
        det_plain.observe(k, up.e_tank, up.dh_ex, true);
        plant.advance(&f, &[0.0]);
    }
    let ev = det.events().as_slice();
    assert_eq!(ev[0].kind, EventKind::FaultPower, "{ev:?}");
    assert!(ev[0].t <= 0.005, "{ev:?}");
    assert!(ev.iter().any(|e| e.kind == EventKind::FaultEnergy));
    assert!(ev.iter().all(|e| e.kind.name() == "fault"), "{ev:?}");
    // the tank alone (what the detector watched before) shows nothing
    assert!(det_plain.events().is_empty(), "{:?}", det_plain.events());
}
