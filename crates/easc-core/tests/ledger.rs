//! Issue 9, class 2: every ledger operation is checked. In range the ledger is exact; a result
//! out of range saturates at the bound (keeping `level = initial + credited − debited`
//! exactly), latches a fault with the first operation and a count, and stops crediting; a
//! refused input changes nothing. Checked against an independent reference: the exact sums in
//! an `i128` (inputs small enough that the reference itself cannot overflow).
use easc_core::control::{LoopController, PidGains};
use easc_core::energy::{EnergyTank, TankSnapshot};
use easc_core::limits::{LEDGER_MAX_AJ, LEDGER_MAX_J};
use easc_core::Position;
use proptest::prelude::*;

const M: i128 = LEDGER_MAX_AJ;

fn aj(x: f64) -> i128 {
    aj_clamped(x)
}

/// The tank's documented conversion, written independently of it: the product `x·1e18` in f64,
/// rounded half away from zero (`f64::round`), clamped to ±1e38 aJ (far outside the ledger).
fn aj_clamped(x: f64) -> i128 {
    (x * 1e18).round().clamp(-1e38, 1e38) as i128
}

/// Quanta in joules, from tiny to far beyond the bound (5e19 J).
fn quantum() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -4.5f64..4.5, // the conversion's fast path (below 2^62 aJ)
        4 => -1e3f64..1e3,
        3 => -3e19f64..3e19,
        1 => -1e25f64..1e25,
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(f64::MAX), Just(-f64::MAX)],
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2048, ..ProptestConfig::default() })]

    #[test]
    fn ledger_is_exact_in_range_then_saturates_latches_and_stops_crediting(
        init in -1e12f64..1e12,
        ops in proptest::collection::vec((quantum(), quantum()), 1..24),
    ) {
        let mut t = EnergyTank::new(init).unwrap();
        let i0 = aj(init);
        // exact reference sums, kept until the first result out of range
        let (mut c_ref, mut d_ref) = (0i128, 0i128);
        let mut faulted_at: Option<u64> = None;
        for (k, &(b, e)) in ops.iter().enumerate() {
            let before = t;
            let level = t.update(b, e).unwrap();
            prop_assert_eq!(level, t.level());
            let s = t.snapshot();
            // always: the identity, exactly, and every term within the bound
            prop_assert_eq!(t.level_attojoules(), s.initial_aj + s.credited_aj - s.debited_aj);
            for x in [s.credited_aj, s.debited_aj, t.level_attojoules()] {
                prop_assert!(x.abs() <= M, "{} beyond the bound", x);
            }
            if faulted_at.is_none() {
                let (c, d) = (c_ref + aj_clamped(b), d_ref + aj_clamped(e));
                if c.abs() <= M && d.abs() <= M && (i0 + c - d).abs() <= M {
                    // in range: exact, no fault
                    prop_assert_eq!((s.credited_aj, s.debited_aj), (c, d));
                    prop_assert_eq!(t.fault(), None);
                    c_ref = c;
                    d_ref = d;
                    continue;
                }
                // the first result out of range: saturated at a bound, fault latched here
                faulted_at = Some(k as u64);
                let f = t.fault().expect("a fault");
                prop_assert_eq!((f.first_op, f.count), (k as u64, 1));
                prop_assert!(
                    s.credited_aj.abs() == M || s.debited_aj.abs() == M
                        || t.level_attojoules().abs() == M,
                    "saturated but at no bound: {:?}", s
                );
            } else {
                // faulted: no credit any more; the level moves only by the debit, clamped
                prop_assert_eq!(s.credited_aj, before.snapshot().credited_aj);
                let moved = t.level_attojoules() - before.level_attojoules();
                let de = aj_clamped(e);
                prop_assert!(moved == -de || (moved.signum() == -de.signum() || moved == 0) && moved.abs() <= de.abs());
                prop_assert_eq!(t.fault().unwrap().first_op, faulted_at.unwrap());
            }
        }
        if let Some(f) = t.fault() {
            prop_assert!(f.count >= 1 && f.count <= t.operations() - f.first_op);
        }
        prop_assert_eq!(t.operations(), ops.len() as u64);
    }

    #[test]
    fn small_quanta_near_the_bound_latch_exactly_where_the_exact_sum_leaves_it(
        room in 0i128..(1i128 << 68),
        quanta in proptest::collection::vec(0.0f64..4.5, 1..300),
    ) {
        // a ledger `room` attojoules below the bound, then small credits (the unchecked fast
        // path while the tank can prove there is room, the checked path near the bound)
        let mut t = EnergyTank::new(0.0).unwrap();
        t.restore(TankSnapshot { initial_aj: 0, credited_aj: M - room, debited_aj: 0 }).unwrap();
        let mut exact = M - room;
        for (k, q) in quanta.iter().enumerate() {
            t.credit(*q).unwrap();
            if t.fault().is_none() {
                exact += aj(*q);
                prop_assert!(exact <= M, "passed the bound unnoticed at {}", k);
                prop_assert_eq!(t.level_attojoules(), exact);
            } else {
                let f = t.fault().unwrap();
                // latched at the first credit whose exact sum would pass the bound
                prop_assert_eq!(f.first_op as usize, k.min(f.first_op as usize));
                prop_assert!(exact + aj(quanta[f.first_op as usize]) > M);
                prop_assert_eq!(t.level_attojoules(), M);
            }
        }
    }

    #[test]
    fn after_a_fault_budget_is_dropped_and_exchange_still_debited(
        more in proptest::collection::vec((-1e3f64..1e3, -1e3f64..1e3), 1..50),
    ) {
        let mut t = EnergyTank::new(0.0).unwrap();
        t.credit_attojoules(M); // exactly at the bound: fine
        prop_assert_eq!(t.fault(), None);
        t.credit(1e-9).unwrap(); // one attojoule... a billion of them over the bound
        let f = t.fault().expect("saturated");
        prop_assert_eq!(f.first_op, 1);
        prop_assert_eq!(t.level_attojoules(), M);
        let credited = t.snapshot().credited_aj;
        let mut level = t.level_attojoules();
        for (b, e) in more {
            t.update(b, e).unwrap();
            // no credit ever again; the debit is booked (clamped at the upper bound when the
            // robot returns energy, e < 0)
            prop_assert_eq!(t.snapshot().credited_aj, credited);
            let want = level - aj(e);
            if want >= M {
                prop_assert_eq!(t.level_attojoules(), M);
            } else {
                prop_assert_eq!(t.level_attojoules(), want);
            }
            let s = t.snapshot();
            prop_assert_eq!(t.level_attojoules(), s.initial_aj + s.credited_aj - s.debited_aj);
            level = t.level_attojoules();
        }
        prop_assert_eq!(t.fault().unwrap().first_op, 1);
    }

    #[test]
    fn refused_inputs_change_nothing(
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        good in -1e300f64..1e300,
        first in any::<bool>(),
    ) {
        let mut t = EnergyTank::new(0.25).unwrap();
        t.update(0.5, 0.125).unwrap();
        let before = t;
        let r = if first { t.update(bad, good) } else { t.update(good, bad) };
        prop_assert!(r.is_err());
        prop_assert_eq!(t, before);
    }

    #[test]
    fn huge_finite_quanta_saturate_never_wrap(q in prop_oneof![1e20f64..1e300, -1e300f64..-1e20], k in 1usize..6) {
        let mut t = EnergyTank::new(0.0).unwrap();
        for _ in 0..k {
            let l = t.update(q, 0.0).unwrap();
            // the sign is kept: a huge credit never turns into a negative level (or back)
            prop_assert_eq!(l, LEDGER_MAX_J.copysign(q));
        }
        let f = t.fault().unwrap();
        prop_assert_eq!((f.first_op, f.count), (0, k as u64));
    }
}

#[test]
fn exact_at_the_bound_then_one_attojoule_more_saturates() {
    let mut t = EnergyTank::new(0.0).unwrap();
    assert_eq!(t.credit_attojoules(M - 1), (M - 1) as f64 / 1e18);
    assert_eq!(t.fault(), None);
    t.credit_attojoules(1);
    assert_eq!((t.level_attojoules(), t.fault()), (M, None));
    t.credit_attojoules(1);
    assert_eq!(t.level_attojoules(), M);
    let f = t.fault().unwrap();
    assert_eq!((f.first_op, f.count), (2, 1));
    // after the fault: budget dropped, exchange still debited
    t.credit_attojoules(i128::MIN); // a budget: dropped (stopped crediting), counted
    assert_eq!(t.level_attojoules(), M);
    assert_eq!(t.fault().unwrap().count, 2);
    t.debit(LEDGER_MAX_J).unwrap();
    assert_eq!(t.level_attojoules(), M - aj(LEDGER_MAX_J)); // 5e19 J is not exact in f64
    assert!(t.level_attojoules().abs() < 1e22 as i128);
    // Σ debited saturates at its own bound: the level stops at credited − M = 0
    t.debit(LEDGER_MAX_J * 3.0).unwrap();
    let s = t.snapshot();
    assert_eq!(
        (s.credited_aj, s.debited_aj, t.level_attojoules()),
        (M, M, 0)
    );
    assert_eq!(t.fault().unwrap().count, 3);
    t.reset();
    assert_eq!(
        (t.level_attojoules(), t.fault(), t.operations()),
        (0, None, 0)
    );
}

#[test]
fn out_of_range_snapshots_are_refused_unchanged() {
    let mut t = EnergyTank::new(1.0).unwrap();
    t.update(0.5, 0.25).unwrap();
    let before = t;
    for s in [
        TankSnapshot {
            initial_aj: M + 1,
            credited_aj: 0,
            debited_aj: 0,
        },
        TankSnapshot {
            initial_aj: 0,
            credited_aj: i128::MAX,
            debited_aj: 0,
        },
        TankSnapshot {
            initial_aj: 0,
            credited_aj: 0,
            debited_aj: i128::MIN,
        },
        TankSnapshot {
            initial_aj: M,
            credited_aj: M,
            debited_aj: 0,
        },
    ] {
        let e = t.restore(s).unwrap_err();
        assert_eq!(e.kind(), "out_of_range", "{e}");
        assert_eq!(t, before);
    }
}

#[test]
fn initial_levels_outside_the_table_are_refused() {
    for x in [1e21, -1e21, 1.000001e12, f64::MAX] {
        let e = EnergyTank::new(x).unwrap_err();
        assert!(e.to_string().contains("tank.initial"), "{e}");
        assert!(e.to_string().contains("[-1e12, 1e12] J"), "{e}");
    }
    assert_eq!(EnergyTank::new(1e12).unwrap().level(), 1e12);
    assert_eq!(EnergyTank::new(1e-300).unwrap().level_attojoules(), 0);
}

fn controller() -> LoopController<1> {
    LoopController::new(
        PidGains::uniform(400.0, 1000.0, 40.0),
        1e-3,
        [1.0],
        Position([0.0]),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap()
}

#[test]
fn loop_controller_refuses_runaway_feedback_without_state_change() {
    let mut lc = controller();
    lc.tick(&Position([0.001]), 0.0, &Position([0.0])).unwrap();
    lc.tick(&Position([0.002]), 1e-3, &Position([0.0005]))
        .unwrap();
    let before = lc;
    for x in [1e9, -1e9, 1e300, 1.000001e6, f64::NAN, f64::INFINITY] {
        let e = lc
            .tick(&Position([0.003]), 1e-3, &Position([x]))
            .unwrap_err();
        let want = if x.is_finite() {
            "signal_out_of_range"
        } else {
            "non_finite_signal"
        };
        assert_eq!(e.kind(), want, "{x}: {e}");
        if x.is_finite() {
            assert!(e.to_string().contains("[-1e6, 1e6] m"), "{e}");
        }
        assert_eq!(lc, before, "{x}");
        let e = lc
            .tick(&Position([x]), 1e-3, &Position([0.001]))
            .unwrap_err();
        assert_eq!(e.kind(), want);
        assert_eq!(lc, before);
    }
    // within the range: accepted, and the energy figure is the closed form F(k−1)·Δx
    let held = lc.held_force().0[0];
    let o = lc.tick(&Position([0.003]), 0.0, &Position([1e6])).unwrap();
    assert_eq!(o.dh_ex, held * (1e6 - 0.0005));
    assert_eq!(lc.tank_fault(), None);
}

#[test]
fn loop_controller_tank_fault_is_visible_and_crediting_stops() {
    let mut lc = controller();
    let l = lc.credit(1e30).unwrap();
    assert_eq!(l, LEDGER_MAX_J);
    let f = lc.tank_fault().unwrap();
    assert_eq!((f.first_op, f.count), (0, 1));
    assert_eq!(lc.credit(1.0).unwrap(), LEDGER_MAX_J);
    assert_eq!(lc.tank_fault().unwrap().count, 2);
}

/// Rounding cases where `a + 0.5` would round twice: above 2^52 aJ (spacing 1 aJ) and just
/// below one half. The rule is the f64 product `j·1e18` rounded half away from zero. For the
/// first two, that is also the exact decimal value rounded (worked out with Python's
/// `fractions`: …500.745 and …151.206); 2.5e-18 and 1.5e-18 J give products of exactly 2.5 and
/// 1.5 in f64.
#[test]
fn conversion_rounds_once() {
    for (j, expect) in [
        (0.006583413951936501, 6_583_413_951_936_501i128),
        (0.004742180001222151, 4_742_180_001_222_151),
        (4.999_999_999_999_999e-19, 0),
        (2.5e-18, 3),
        (1.5e-18, 2),
    ] {
        for sign in [1i128, -1] {
            let mut t = EnergyTank::new(0.0).unwrap();
            t.update(sign as f64 * j, 0.0).unwrap();
            assert_eq!(t.level_attojoules(), sign * expect, "{} J", sign as f64 * j);
        }
    }
}
