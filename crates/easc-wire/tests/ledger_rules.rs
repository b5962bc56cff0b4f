//! The receiver's rules, one by one: the credit line bounded by the receiver's own ticks, the
//! session takeover only after silence, and the same rule for state reports.

use easc_wire::{
    BudgetLedger, BudgetSender, Down, LedgerReject, Limits, ReportGuard, Up, SEQ_SLACK,
};
use proptest::prelude::*;

const J: i128 = 1_000_000_000_000_000_000; // 1 J in aJ

fn legit(sender: &mut BudgetSender, q: f64) -> Down<1> {
    let mut d = Down::<1> {
        dh_budget: q,
        setpoint: [0.1],
        ..Default::default()
    };
    sender.stamp_down(&mut d).unwrap();
    d
}

/// The example: a well-formed message with a new huge session id, a huge sequence
/// number and a matching huge running total, sent in the middle of a run.
#[test]
fn a_rogue_session_with_huge_numbers_credits_nothing_while_the_real_one_is_live() {
    let mut ledger = BudgetLedger::new(J, 50);
    let mut sender = BudgetSender::new(1_700_000_000_000_000_000);
    let mut net = 0i128;
    for k in 0..200u64 {
        if k == 100 {
            let seq = (1u64 << 40) - 1;
            let e = ledger
                .offer(k, u64::MAX - 1, seq, (seq as i128 + 1) * J, 0)
                .unwrap_err();
            assert_eq!(e.kind(), "session_busy", "{e}");
        }
        let d = legit(&mut sender, 0.01);
        net += ledger.offer_down(k, &d).unwrap().net_aj();
    }
    assert_eq!(ledger.epoch(), sender.epoch());
    assert_eq!(ledger.credited_aj(), sender.credit_total_aj());
    assert_eq!(net, sender.net_aj());
    assert_eq!(ledger.stats().stale, 1);
    assert_eq!(ledger.stats().lifetime_credit_aj, sender.credit_total_aj());
}

/// At an idle receiver the same message opens a session, but is credited only the opening
/// line (1 + slack quanta), not its declared 1.1e12 J; the real sender takes over once the
/// rogue has been silent for the takeover time and is then credited exactly what it sends.
#[test]
fn a_rogue_at_an_idle_receiver_gets_only_the_opening_line_and_loses_the_session() {
    let q = J / 20; // 50 mJ per tick
    let mut ledger = BudgetLedger::new(q, 50);
    let seq = (1u64 << 40) - 1;
    let c = ledger
        .offer(0, u64::MAX - 1, seq, (seq as i128 + 1) * q, 0)
        .unwrap();
    let line = q * (1 + SEQ_SLACK as i128);
    assert_eq!(c.credit_aj, line);
    assert!(c.withheld_aj > 1_000_000 * q);
    // the line grows with the receiver's ticks while the rogue is live, never faster
    let mut credited = c.credit_aj;
    for k in 1..=10 {
        credited += ledger.release(k).credit_aj;
        assert!(credited <= q * (k as i128 + 1 + SEQ_SLACK as i128));
    }
    let mut sender = BudgetSender::new(7);
    // busy until 50 ticks without an accepted rogue message (its last one: tick 0)
    let d = legit(&mut sender, 0.01);
    assert_eq!(
        ledger.offer_down(49, &d).unwrap_err().kind(),
        "session_busy"
    );
    // silent: release stops, nothing more for the rogue
    assert_eq!(ledger.release(50).credit_aj, 0);
    let d = legit(&mut sender, 0.01);
    let c = ledger.offer_down(50, &d).unwrap();
    assert!(c.new_epoch && c.takeover);
    for k in 51..150 {
        let d = legit(&mut sender, 0.01);
        ledger.offer_down(k, &d).unwrap();
    }
    // the session opened at sequence 1: its total includes message 0, withheld by nothing
    // (0.02 J < the opening line), so the new session is credited all it sent
    assert_eq!(ledger.credited_aj(), sender.credit_total_aj());
    assert_eq!(ledger.stats().takeovers, 1);
    assert_eq!(
        ledger.stats().lifetime_credit_aj,
        credited + sender.credit_total_aj()
    );
}

/// A forger in the sender's own session cannot jump the numbering ahead of the receiver's
/// clock; within the slack it can, and the real sequence resumes once it passes it.
#[test]
fn numbering_is_bounded_by_the_receivers_clock() {
    let mut ledger = BudgetLedger::new(J, 50);
    let mut sender = BudgetSender::new(3);
    for k in 0..10 {
        ledger.offer_down(k, &legit(&mut sender, 0.001)).unwrap();
    }
    let total = sender.credit_total_aj();
    let e = ledger.offer(10, 3, 1 << 40, total, 0).unwrap_err();
    assert!(matches!(e, LedgerReject::SeqJump { .. }), "{e}");
    // inside the slack: accepted (it is a message of this session as far as anyone can tell)
    let top = 10 + SEQ_SLACK;
    ledger.offer(10, 3, top, total, 0).unwrap();
    // the real messages are duplicates until they pass it, then accepted again
    let mut resumed = None;
    for k in 11..40 {
        let d = legit(&mut sender, 0.001);
        if ledger.offer_down(k, &d).is_ok() && resumed.is_none() {
            resumed = Some(d.seq);
        }
    }
    assert_eq!(resumed, Some(top + 1));
    assert_eq!(ledger.credited_aj(), sender.credit_total_aj());
    assert_eq!(ledger.stats().seq_jump, 1);
}

/// Totals a forger pushed beyond the sender's own lock nothing: after the takeover time the
/// sender's next message reopens its session from zero credit, and nothing is credited twice.
#[test]
fn forged_totals_in_the_senders_session_do_not_lock_it() {
    let mut ledger = BudgetLedger::new(J / 10, 5);
    let mut sender = BudgetSender::new(3);
    ledger.offer_down(0, &legit(&mut sender, 0.05)).unwrap();
    // forged: as far ahead as the clock allows (tick 1: number 1 + slack), total at the edge
    // of what that many steps allow
    let seq = 1 + SEQ_SLACK;
    let forged = sender.credit_total_aj() + seq as i128 * (J / 10);
    ledger.offer(1, 3, seq, forged, 0).unwrap();
    // the real messages are duplicates up to that number (then their totals would be below
    // the forged one): refused until the session has been silent for the takeover time of 5
    // ticks (ticks 2..=5), then the next one reopens it, and the rest follow
    let mut kinds = Vec::new();
    for k in 1..30 {
        match ledger.offer_down(k, &legit(&mut sender, 0.05)) {
            Ok(c) => kinds.push(if c.takeover { "reopened" } else { "ok" }),
            Err(e) => kinds.push(e.kind()),
        }
    }
    assert!(
        kinds[..5].iter().all(|k| *k == "already_credited"),
        "{kinds:?}"
    );
    assert_eq!(kinds[5], "reopened", "{kinds:?}");
    assert!(kinds[6..].iter().all(|k| *k == "ok"), "{kinds:?}");
    assert_eq!(ledger.epoch(), 3);
    // what the receiver credited for epoch 3 in all never exceeds the largest total declared
    let declared = sender.credit_total_aj().max(forged);
    assert!(ledger.stats().lifetime_credit_aj <= declared);
    assert!(ledger.stats().takeovers >= 1);
}

proptest! {
    /// Any stream of messages (any epochs, numbers, totals) at any pace: per session never more
    /// than the credit line, so over the run never more than max_quantum × (ticks + 1 + slack)
    /// per session opened; a rejection changes nothing but a counter.
    #[test]
    fn no_sender_gets_more_than_the_receivers_clock_allows(
        msgs in prop::collection::vec(
            (0u64..3, prop::sample::select(vec![1u64, 2, 99, u64::MAX - 1]), 0u64..64,
             prop::sample::select(vec![0u64, 1, 5, 1 << 40, u64::MAX]), 0i128..(1i128 << 80),
             0i128..(1i128 << 70)),
            1..200),
    ) {
        let q = 1_000i128;
        let mut ledger = BudgetLedger::new(q, 4);
        let mut now = 0u64;
        let mut granted = 0i128;
        for (dt, epoch, seq_small, seq_big, credit, debit) in msgs {
            now += dt;
            granted += ledger.release(now).credit_aj;
            let seq = seq_small.saturating_add(seq_big);
            let before = ledger;
            match ledger.offer(now, epoch, seq, credit, debit) {
                Ok(c) => {
                    prop_assert!(c.credit_aj >= 0 && c.debit_aj >= 0);
                    granted += c.credit_aj;
                }
                Err(_) => {
                    // nothing but the counters moved
                    prop_assert_eq!(ledger.epoch(), before.epoch());
                    prop_assert_eq!(ledger.highest(), before.highest());
                    prop_assert_eq!(ledger.credited_aj(), before.credited_aj());
                    prop_assert_eq!(ledger.withheld_aj(), before.withheld_aj());
                }
            }
            let st = ledger.stats();
            let bound = q * (now as i128 + 1 + (SEQ_SLACK as i128) * st.epochs as i128);
            prop_assert!(st.lifetime_credit_aj <= bound, "{} > {}", st.lifetime_credit_aj, bound);
            prop_assert!(st.lifetime_debit_aj <= bound);
            prop_assert_eq!(st.lifetime_credit_aj, granted);
        }
    }
}

fn report(epoch: u64, seq: u64, down_epoch: u64, applied: Option<u64>, credited: i128) -> Up<1> {
    Up::<1> {
        epoch,
        seq,
        tick: seq,
        idle: false,
        down_epoch,
        applied_seq: applied,
        position: [0.2],
        credited_aj: credited,
        ..Default::default()
    }
}

/// State reports: one loop session is followed, a second source is refused while it is live,
/// numbers are monotone and bounded by the clock, values within the limits, and the ledger a
/// report claims must be possible for this sender.
#[test]
fn state_reports_from_a_second_source_or_with_impossible_content_are_refused() {
    let mut sender = BudgetSender::new(10);
    let mut guard = ReportGuard::new(Limits::default(), 20);
    assert!(guard.offer(0, &report(5, 0, 0, None, 0), &sender).unwrap());
    let d = legit(&mut sender, 0.5);
    let sent = d.credit_total_aj;
    // the loop's own next report: fine
    assert!(!guard
        .offer(1, &report(5, 1, 10, Some(0), sent), &sender)
        .unwrap());
    let kind = |g: &mut ReportGuard, now, u: &Up<1>| g.offer(now, u, &sender).unwrap_err().kind();
    // a forger's session (the case: final error 0.3 m and E_tank 0 J)
    let mut forged = report(77, 2, 10, Some(0), sent);
    forged.position = [0.7];
    assert_eq!(kind(&mut guard, 2, &forged), "session_busy");
    // the loop's session, but a number already seen, or far ahead of the clock
    assert_eq!(
        kind(&mut guard, 2, &report(5, 1, 10, Some(0), sent)),
        "already_credited"
    );
    assert_eq!(
        kind(&mut guard, 2, &report(5, 1 << 40, 10, Some(0), sent)),
        "seq_jump"
    );
    // more credited than sent, or an acknowledgement of a message never sent
    assert_eq!(
        kind(&mut guard, 2, &report(5, 2, 10, Some(0), sent + 1)),
        "ledger"
    );
    assert_eq!(
        kind(&mut guard, 2, &report(5, 2, 10, Some(1), sent)),
        "ledger"
    );
    let mut far = report(5, 2, 10, Some(0), sent);
    far.position = [1e9];
    assert_eq!(kind(&mut guard, 2, &far), "range");
    let st = *guard.stats();
    assert_eq!(
        (
            st.session_busy,
            st.ignored,
            st.seq_jump,
            st.ledger,
            st.range
        ),
        (1, 1, 1, 2, 1)
    );
    assert_eq!(st.rejected(), 5);
    assert_eq!(st.accepted, 2);
    // nothing of it moved the gate
    assert_eq!((guard.epoch(), guard.highest()), (5, Some(1)));
    // a new loop session only after the followed one was silent for the takeover time
    assert_eq!(
        kind(&mut guard, 20, &report(6, 0, 0, None, 0)),
        "session_busy"
    );
    assert!(guard.offer(21, &report(6, 0, 0, None, 0), &sender).unwrap());
}
