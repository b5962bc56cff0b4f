//! `LoopLayer::with_watchdog` sets the watchdog and safe behaviour of a layer built by
//! `Components`; `LoopLayer::resume` leaves the latched safe behaviour for a re-established
//! setpoint source: budget offered while safe stays discarded, budget after it is booked.
use easc_core::layers::{Down, TripCause, Up};
use easc_core::policy::SafeBehaviour;
use easc_core::system::Components;
use easc_core::{PaperScenario, Position, ScenarioConfig};

#[test]
fn watchdog_trips_after_its_ticks_and_resume_books_budget_again() {
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let c = Components::new(&cfg).unwrap();
    let mut lc = c.lc.with_watchdog(5, SafeBehaviour::HoldPosition);
    assert_eq!(lc.params().watchdog_ticks, 5);
    assert_eq!(lc.params().safe_behaviour, SafeBehaviour::HoldPosition);
    let mut up = Up::default();
    let quantum: i128 = 1_000_000_000_000_000; // 1 mJ
    assert_eq!(easc_core::energy::to_attojoules(1e-3), quantum);
    let down = |tick| {
        Down {
            tick,
            setpoint: [0.0],
            ..Down::default()
        }
        .with_budget(1e-3)
    };
    let x = Position([0.0]);
    for k in 0..10 {
        lc.offer(&down(k), k).unwrap();
        lc.tick(k, &x, &mut up).unwrap();
        assert!(!up.safe);
    }
    // silent: ticks 10..=14 are within the watchdog (5 ticks after the last delivery at 9)
    for k in 10..=14 {
        lc.tick(k, &x, &mut up).unwrap();
        assert!(!up.safe, "tick {k}");
    }
    lc.tick(15, &x, &mut up).unwrap();
    assert!(up.safe);
    assert_eq!(lc.counters().tripped, Some((15, TripCause::Watchdog)));
    // while safe: discarded
    lc.offer(&down(16), 16).unwrap();
    lc.tick(16, &x, &mut up).unwrap();
    assert_eq!(up.dh_budget, 0.0);
    assert_eq!(lc.counters().discarded_aj, quantum);
    // resumed: booked again, and not re-tripped by the old silence
    lc.resume(17);
    assert!(!lc.is_safe());
    lc.offer(&down(17), 17).unwrap();
    lc.tick(17, &x, &mut up).unwrap();
    assert!(!up.safe);
    assert_eq!(up.dh_budget, 1e-3);
    let c = lc.counters();
    assert_eq!(lc.tank().credited_attojoules(), 11 * quantum);
    assert_eq!(c.discarded_aj, quantum);
    assert_eq!(
        c.tripped,
        Some((15, TripCause::Watchdog)),
        "the first trip stays"
    );
    assert_eq!(lc.tank().snapshot().credited_aj, 11 * quantum);
}
