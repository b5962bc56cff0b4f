//! Fault-injection harness: the sequence side's sender and the loop side's ledger talk through
//! a simulated link (in-process, simulated time) that drops, duplicates, reorders, delays and
//! corrupts messages; the sequence side is sometimes restarted mid-run (new epoch) while its old
//! messages are still in flight. Every run checks the invariant from both sides' own accounting:
//!
//! - loop side, at every delivery: credited ≤ sent, per stream (credit and debit);
//! - sequence side, on every loop report it receives: [`BudgetSender::verify`] (≤ sent, and
//!   exactly the totals through the sequence number the loop reports);
//! - at the end: with a lossless link credited = sent exactly (attojoules), otherwise credited =
//!   the sender's totals through the highest number delivered; the tank always holds exactly the
//!   ledger's net credit; stale-epoch messages never add anything.

use easc_core::energy::EnergyTank;
use easc_wire::{credit_exact, BudgetLedger, BudgetSender, Down, Limits, WireError};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

/// A one-way link: messages delivered at `send time + delay` (so jitter reorders them).
struct Link {
    queue: BinaryHeap<Reverse<(u64, u64, Vec<u8>)>>,
    counter: u64,
    loss: f64,
    dup: f64,
    corrupt: f64,
    max_delay_us: u64,
    dropped: u64,
    corrupted: u64,
}

impl Link {
    fn new(rng: &mut Rng, lossless: bool) -> Self {
        let (loss, dup, corrupt) = if lossless {
            (0.0, rng.unit() * 0.3, 0.0)
        } else {
            (rng.unit() * 0.5, rng.unit() * 0.3, rng.unit() * 0.02)
        };
        Self {
            queue: BinaryHeap::new(),
            counter: 0,
            loss,
            dup,
            corrupt,
            max_delay_us: rng.below(100_001),
            dropped: 0,
            corrupted: 0,
        }
    }
    fn send(&mut self, rng: &mut Rng, now: u64, bytes: &[u8]) {
        let copies = if rng.unit() < self.dup {
            1 + rng.below(3)
        } else {
            1
        };
        for _ in 0..copies {
            if rng.unit() < self.loss {
                self.dropped += 1;
                continue;
            }
            let mut b = bytes.to_vec();
            if rng.unit() < self.corrupt {
                let i = rng.below(b.len() as u64) as usize;
                b[i] ^= 1 << rng.below(8);
                self.corrupted += 1;
            }
            let at = now + rng.below(self.max_delay_us + 1);
            self.counter += 1;
            self.queue.push(Reverse((at, self.counter, b)));
        }
    }
    fn due(&mut self, now: u64) -> Option<Vec<u8>> {
        if self
            .queue
            .peek()
            .is_some_and(|Reverse((t, _, _))| *t <= now)
        {
            self.queue.pop().map(|Reverse((_, _, b))| b)
        } else {
            None
        }
    }
}

/// What the loop reports up (the ledger fields of an `Up` message).
#[derive(Clone, Copy)]
struct Report {
    epoch: u64,
    applied: Option<u64>,
    credited: i128,
    debited: i128,
}

#[derive(Default)]
struct Totals {
    runs: u64,
    lossless_runs: u64,
    restarts: u64,
    delivered: u64,
    ignored: u64,
    stale: u64,
    invalid: u64,
    verified_reports: u64,
    withheld_runs: u64,
}

fn run(seed: u64, t: &mut Totals) {
    let mut rng = Rng(seed);
    let lossless = seed % 4 == 0;
    let mut down = Link::new(&mut rng, lossless);
    let mut up = Link::new(&mut rng, lossless);
    let ticks = 200 + rng.below(400);
    let period_us = 1000;
    let limits = Limits {
        max_position: 10.0,
        max_budget: 0.06,
        max_force: 100.0,
        max_velocity: 10.0,
        max_unpaid: 1.0,
    };
    let restart_at = (!lossless && rng.unit() < 0.3).then(|| 1 + rng.below(ticks - 1));
    let mut epoch = 1_000 + seed * 10;
    let mut sender = BudgetSender::new(epoch);
    let mut old_senders: Vec<BudgetSender> = Vec::new();
    // takeover after 20 silent loop ticks; numbering may run ahead of the loop's clock by as
    // much as this link reorders (up to 100 ticks)
    let mut ledger = BudgetLedger::new(limits.max_budget_aj(), 20).with_seq_slack(128);
    let mut tank = EnergyTank::new(0.0).unwrap();
    let mut buf = [0u8; Down::<1>::LEN];
    let mut rx = Down::<1>::default();
    let mut up_sent = 0u64;
    let end = ticks * period_us + 200_000; // drain: longer than any delay
    let mut now = 0;
    while now <= end {
        if now % period_us == 0 && now / period_us < ticks {
            let k = now / period_us;
            if restart_at == Some(k) {
                // the sequence process dies and a new one starts: larger epoch, fresh totals
                epoch += 1;
                old_senders.push(std::mem::replace(&mut sender, BudgetSender::new(epoch)));
                t.restarts += 1;
            }
            let q = match rng.below(5) {
                0 => 0.0,
                1 => -rng.unit() * 0.05,
                _ => rng.unit() * 0.05,
            };
            let mut d = Down::<1> {
                tick: k,
                setpoint: [rng.unit()],
                dh_budget: q,
                in_window: true,
                ..Default::default()
            };
            sender.stamp_down(&mut d).unwrap();
            let n = d.encode(&mut buf).unwrap();
            down.send(&mut rng, now, &buf[..n]);
        }
        // loop side: each tick releases what the credit line withheld
        if now % period_us == 0 {
            let c = ledger.release(now / period_us);
            credit_exact(&mut tank, c.net_aj()).unwrap();
        }
        // loop side: deliveries due now
        while let Some(bytes) = down.due(now) {
            let before = ledger;
            let tank_before = tank;
            match rx.decode_into(&bytes).and_then(|()| limits.check_down(&rx)) {
                Err(e) => {
                    assert!(!matches!(e, WireError::BufferTooSmall { .. }));
                    ledger.count_invalid();
                    t.invalid += 1;
                }
                Ok(()) => match ledger.offer_down(now / period_us, &rx) {
                    Ok(c) => {
                        credit_exact(&mut tank, c.net_aj()).unwrap();
                        t.delivered += 1;
                    }
                    Err(e) => {
                        match e.kind() {
                            "already_credited" => t.ignored += 1,
                            "session_busy" => t.stale += 1,
                            k => panic!("seed {seed}: unexpected rejection {k}: {e}"),
                        }
                        assert_eq!(tank, tank_before, "a rejected message moved the tank");
                        assert_eq!(
                            (ledger.epoch(), ledger.highest(), ledger.credited_aj()),
                            (before.epoch(), before.highest(), before.credited_aj())
                        );
                    }
                },
            }
            // loop side's own check, against the truth of the epoch it follows
            let truth = std::iter::once(&sender)
                .chain(old_senders.iter())
                .find(|s| s.epoch() == ledger.epoch());
            if let Some(s) = truth {
                assert!(
                    ledger.credited_aj() <= s.credit_total_aj(),
                    "seed {seed}: credited > sent"
                );
                assert!(
                    ledger.debited_aj() <= s.debit_total_aj(),
                    "seed {seed}: debited > sent"
                );
            }
            // the tank holds exactly the ledger's lifetime net credit
            let st = ledger.stats();
            assert_eq!(
                tank.snapshot().credited_aj,
                st.lifetime_credit_aj - st.lifetime_debit_aj
            );
            // report up
            let r = Report {
                epoch: ledger.epoch(),
                applied: ledger.highest(),
                credited: ledger.credited_aj(),
                debited: ledger.debited_aj(),
            };
            let mut b = Vec::with_capacity(48);
            b.extend_from_slice(&r.epoch.to_le_bytes());
            b.extend_from_slice(&r.applied.map_or(u64::MAX, |a| a).to_le_bytes());
            b.extend_from_slice(&r.credited.to_le_bytes());
            b.extend_from_slice(&r.debited.to_le_bytes());
            up.corrupt = 0.0; // the up path's integrity is the codec's job, tested elsewhere
            up.send(&mut rng, now, &b);
            up_sent += 1;
        }
        // sequence side: reports due now, checked with its own accounting
        while let Some(b) = up.due(now) {
            let epoch_r = u64::from_le_bytes(b[0..8].try_into().unwrap());
            let applied = u64::from_le_bytes(b[8..16].try_into().unwrap());
            let r = Report {
                epoch: epoch_r,
                applied: (applied != u64::MAX).then_some(applied),
                credited: i128::from_le_bytes(b[16..32].try_into().unwrap()),
                debited: i128::from_le_bytes(b[32..48].try_into().unwrap()),
            };
            let s = std::iter::once(&sender)
                .chain(old_senders.iter())
                .find(|s| s.epoch() == r.epoch);
            if let Some(s) = s {
                s.verify(r.applied, r.credited, r.debited)
                    .unwrap_or_else(|e| panic!("seed {seed}: sequence side found {e}"));
                t.verified_reports += 1;
            }
        }
        now += 100; // 0.1 ms resolution of simulated time
    }
    assert!(down.queue.is_empty() && up.queue.is_empty());
    // end of run: both sides agree
    if let Some(s) = std::iter::once(&sender)
        .chain(old_senders.iter())
        .find(|s| s.epoch() == ledger.epoch())
    {
        s.verify(ledger.highest(), ledger.credited_aj(), ledger.debited_aj())
            .unwrap();
    } else {
        assert_eq!(
            ledger.epoch(),
            0,
            "seed {seed}: the loop follows a session nobody started"
        );
    }
    if ledger.epoch() == sender.epoch() && ledger.highest() == Some(sender.sent_messages() - 1) {
        // credited, or still owed (withheld by the credit line: after a takeover the line
        // starts at zero while the sender had numbered on), never more than sent; a late
        // duplicate arriving after the takeover time may reopen the session and forget what
        // was owed, never credit it twice
        let (wc, wd) = ledger.withheld_aj();
        assert!(ledger.credited_aj() + wc <= sender.credit_total_aj());
        assert!(ledger.debited_aj() + wd <= sender.debit_total_aj());
        if ledger.credited_aj() != sender.credit_total_aj() {
            t.withheld_runs += 1;
        }
    }
    let st = *ledger.stats();
    let net_sent: i128 = sender.net_aj() + old_senders.iter().map(|s| s.net_aj()).sum::<i128>();
    let credit_sent: i128 = sender.credit_total_aj()
        + old_senders
            .iter()
            .map(|s| s.credit_total_aj())
            .sum::<i128>();
    assert!(
        st.lifetime_credit_aj <= credit_sent,
        "seed {seed}: lifetime credit > sent"
    );
    if lossless {
        // nothing lost: every quantum credited exactly once, bit for bit (over the whole run: a
        // late duplicate arriving after the takeover time may reopen the session, which then
        // credits from zero and never again what it covered)
        assert_eq!(down.dropped, 0);
        assert_eq!(
            st.lifetime_credit_aj,
            sender.credit_total_aj(),
            "seed {seed}"
        );
        assert_eq!(st.lifetime_debit_aj, sender.debit_total_aj(), "seed {seed}");
        assert_eq!(tank.snapshot().credited_aj, net_sent);
        t.lossless_runs += 1;
    }
    if let (Some(k), Some(old)) = (restart_at, old_senders.first()) {
        // only the two sessions that really sent were ever followed, and together they were
        // credited at most what they sent (checked above); the old one may be followed again
        // only after the new one fell silent for the takeover time
        assert!(
            ledger.epoch() == old.epoch() || ledger.epoch() == sender.epoch(),
            "seed {seed}, restart at {k}"
        );
    }
    assert!(up_sent > 0 || down.dropped > 0 || down.corrupted > 0);
    t.runs += 1;
}

#[test]
fn thousand_randomised_faulty_links_never_create_energy() {
    let mut t = Totals::default();
    for seed in 0..1200 {
        run(seed, &mut t);
    }
    assert_eq!(t.runs, 1200);
    // the faults really happened
    assert!(t.lossless_runs >= 250);
    assert!(t.restarts >= 100, "{}", t.restarts);
    assert!(t.ignored > 10_000, "duplicates/reordered: {}", t.ignored);
    assert!(t.stale > 100, "stale-epoch deliveries: {}", t.stale);
    assert!(t.invalid > 1000, "corrupted deliveries: {}", t.invalid);
    assert!(t.verified_reports > 100_000);
    // the credit line withholds only after a takeover, never on a lossless link
    assert!(
        t.withheld_runs <= t.restarts,
        "{} {}",
        t.withheld_runs,
        t.restarts
    );
    eprintln!(
        "runs {} (lossless {}), restarts {}, accepted {}, ignored {}, busy {}, invalid {}, reports verified {}, runs whose last session credited less than its sender's total (withheld, or reopened by a late duplicate) {}",
        t.runs, t.lossless_runs, t.restarts, t.delivered, t.ignored, t.stale, t.invalid, t.verified_reports, t.withheld_runs
    );
}

#[test]
fn restart_never_credits_stale_budget() {
    // A deterministic scenario: session 10 sends 3 quanta; the second and third are delayed past
    // the restart; session 11 starts (first too early: session 10 is still live), takes over
    // once session 10 has been silent for the takeover time; the late messages of session 10
    // must then be rejected.
    let lim = Limits::default();
    let mut old = BudgetSender::new(10);
    let mut ledger = BudgetLedger::new(lim.max_budget_aj(), 50);
    let mut tank = EnergyTank::new(0.0).unwrap();
    let msgs: Vec<Down<1>> = [0.1, 0.2, 0.3]
        .iter()
        .map(|&q| {
            let mut d = Down::<1> {
                dh_budget: q,
                ..Default::default()
            };
            old.stamp_down(&mut d).unwrap();
            d
        })
        .collect();
    let c = ledger.offer_down(0, &msgs[0]).unwrap();
    credit_exact(&mut tank, c.net_aj()).unwrap();
    let mut new = BudgetSender::new(11);
    let mut d = Down::<1> {
        dh_budget: 0.05,
        ..Default::default()
    };
    new.stamp_down(&mut d).unwrap();
    // 49 ticks of silence are not enough
    assert_eq!(
        ledger.offer_down(49, &d).unwrap_err().kind(),
        "session_busy"
    );
    let c = ledger.offer_down(50, &d).unwrap();
    assert!(c.new_epoch && c.takeover);
    credit_exact(&mut tank, c.net_aj()).unwrap();
    for late in &msgs[1..] {
        let e = ledger.offer_down(51, late).unwrap_err();
        assert_eq!(e.kind(), "session_busy");
    }
    assert_eq!(ledger.stats().stale, 3);
    assert_eq!(ledger.stats().takeovers, 1);
    let expect = EnergyTank::new(0.0)
        .map(|mut t| {
            t.credit(0.1).unwrap();
            t.credit(0.05).unwrap();
            t.snapshot().credited_aj
        })
        .unwrap();
    assert_eq!(tank.snapshot().credited_aj, expect);
    new.verify(ledger.highest(), ledger.credited_aj(), ledger.debited_aj())
        .unwrap();
    assert_eq!(ledger.credited_aj(), new.credit_total_aj());
}

#[test]
fn forged_totals_are_rejected() {
    let lim = Limits {
        max_budget: 0.1,
        ..Default::default()
    };
    let mut ledger = BudgetLedger::new(lim.max_budget_aj(), 50);
    // a first message claiming 1 J in one quantum
    let e = ledger
        .offer(0, 5, 0, 1_000_000_000_000_000_000, 0)
        .unwrap_err();
    assert!(
        matches!(e, easc_wire::LedgerReject::TotalJump { steps: 1, .. }),
        "{e}"
    );
    ledger.offer(0, 5, 0, 50_000_000_000_000_000, 0).unwrap();
    // totals may not go backwards
    assert_eq!(
        ledger
            .offer(1, 5, 1, 40_000_000_000_000_000, 0)
            .unwrap_err()
            .kind(),
        "total_backwards"
    );
    // a gap of 3 numbers allows 3 quanta
    ledger
        .offer(3, 5, 3, 50_000_000_000_000_000 + 300_000_000_000_000_000, 0)
        .unwrap();
    assert_eq!(ledger.stats().total_jump, 1);
    assert_eq!(ledger.stats().total_backwards, 1);
    assert_eq!(ledger.stats().rejected(), 2);
    assert_eq!(ledger.stats().skipped, 2);
    assert_eq!(ledger.credited_aj(), 350_000_000_000_000_000);
}

#[test]
fn credit_exact_through_loop_controller_matches_sender() {
    use easc_core::control::{LoopController, PidGains};
    use easc_core::Position;
    let mut lc = LoopController::<1>::new(
        PidGains::uniform(1.0, 0.0, 0.0),
        1e-3,
        [1.0],
        Position([0.0]),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let mut rng = Rng(42);
    let mut sender = BudgetSender::new(3);
    for _ in 0..100_000 {
        let q = (rng.unit() - 0.3) * 0.9; // up to ±0.63 J: far beyond the exact f64 range of aJ
        let before = sender.net_aj();
        sender.stamp(q).unwrap();
        credit_exact(&mut lc, sender.net_aj() - before).unwrap();
    }
    assert_eq!(lc.tank().snapshot().credited_aj, sender.net_aj());
}
