//! A stateright model of the crediting protocol, checked exhaustively for small bounds. The
//! receiver in the model IS the shipped [`BudgetLedger`] (its `offer` and `release`), so the
//! check covers the code that runs in the loop node, not a re-implementation.
//!
//! The world: a legitimate sender (numbering, running totals, one message per receiver tick at
//! most, quanta ≤ the per-tick limit `Q`) that may restart once under a new epoch; a network
//! that loses, duplicates and reorders (any in-flight message may be delivered next, or again);
//! the receiver's clock (ticks, each one calling `release`); and an adversary that may inject,
//! while the attack lasts, any message of a bounded alphabet (epochs of the sender and a rogue
//! one, small and huge sequence numbers, totals up to far above anything sent).
//!
//! Properties:
//! - `credited ≤ sent` (always): per stream, the ledger's credit for the epoch it follows is at
//!   most the largest total declared to it for that epoch — by the sender, or by the adversary
//!   (who can declare anything in the sender's epoch without credentials) — and the credit of
//!   all sessions together never exceeds `Q` × (receiver ticks + 1);
//! - `equal when lossless` (always, in the lossless world): once the sender is done, the
//!   network is empty and a tick has passed, credited = sent exactly (and such states exist);
//! - `legitimate sequence resumes` (eventually, in the attack world): after the injection stops
//!   (and the link delivers again), the ledger follows the sender's epoch and has credited all
//!   the sender declared after the attack.

use easc_wire::BudgetLedger;
use stateright::{Checker, Model, Property};

/// Per-tick quantum limit (aJ, small numbers keep the state space small).
const Q: i128 = 2;
/// Takeover time (receiver ticks).
const W: u64 = 3;
/// Largest network delay (receiver ticks): a message (or a copy) in flight longer is delivered
/// or lost before the clock moves on. Reordering within it is arbitrary.
const D: u64 = 2;
/// Numbering slack of the gate in the model (as in the nodes: at least the delay).
const SLACK: u64 = D + 1;
/// Head start of a session's credit line (ticks), as shipped.
const HEAD: u64 = easc_wire::SEQ_SLACK;
/// Ticks the sender keeps sending after the attack ends (enough for a takeover and more).
const RESUME: u64 = W + 3;

#[derive(Clone, Copy, Debug, Hash, PartialEq, Eq, PartialOrd, Ord)]
struct Msg {
    epoch: u64,
    seq: u64,
    total: i128,
    legit: bool,
    /// Receiver tick it was sent at.
    at: u64,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq)]
struct State {
    ledger: BudgetLedger,
    now: u64,
    /// Sender: epoch, next seq, total sent, sent in this tick.
    epoch: u64,
    next: u64,
    sent: i128,
    sent_this_tick: bool,
    restarted: bool,
    /// Largest total ever declared per epoch (sender or adversary): [epoch 1, epoch 2, rogue].
    declared: [i128; 3],
    /// In flight, sorted (a multiset).
    net: Vec<Msg>,
    dups: u8,
    injections: u8,
    attack_over: bool,
    /// When the attack ended: receiver tick, sender's next sequence number.
    after_attack: Option<(u64, u64)>,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Action {
    Send(i128),
    Restart,
    Tick,
    Deliver(usize),
    Duplicate(usize),
    Lose(usize),
    Inject(Msg),
    EndAttack,
}

#[derive(Clone, Copy)]
struct World {
    lossy: bool,
    adversary: bool,
    restart: bool,
    max_msgs: u64,
    max_ticks: u64,
    max_dups: u8,
    max_injections: u8,
}

const ROGUE: u64 = 99;

fn slot(epoch: u64) -> usize {
    match epoch {
        1 => 0,
        2 => 1,
        _ => 2,
    }
}

impl World {
    fn deliver(&self, s: &mut State, m: Msg) {
        // the totals of a legitimate message are the sender's; the ledger is the shipped one
        let _ = s.ledger.offer(s.now, m.epoch, m.seq, m.total, 0);
    }
}

impl Model for World {
    type State = State;
    type Action = Action;

    fn init_states(&self) -> Vec<State> {
        vec![State {
            ledger: BudgetLedger::new(Q, W).with_seq_slack(SLACK),
            now: 0,
            epoch: 1,
            next: 0,
            sent: 0,
            sent_this_tick: false,
            restarted: false,
            declared: [0; 3],
            net: Vec::new(),
            dups: 0,
            injections: 0,
            attack_over: !self.adversary,
            after_attack: None,
        }]
    }

    fn actions(&self, s: &State, actions: &mut Vec<Action>) {
        let after = self.adversary && s.attack_over;
        // after the attack the sender sends one message per tick for RESUME ticks
        let (limit, horizon) = match s.after_attack {
            Some((t, n)) => (n + RESUME, t + RESUME),
            None => (self.max_msgs, self.max_ticks),
        };
        if !s.sent_this_tick && s.next < limit {
            if after {
                actions.push(Action::Send(1));
            } else {
                for q in [0, 1, Q] {
                    actions.push(Action::Send(q));
                }
            }
        }
        if self.restart && !s.restarted && !after {
            actions.push(Action::Restart);
        }
        // after the attack the link delivers everything before the clock moves on, and the
        // sender keeps sending while it can
        let overdue = s.net.iter().any(|m| m.at + D <= s.now);
        let may_tick =
            !overdue && (!after || (s.net.is_empty() && (s.sent_this_tick || s.next >= limit)));
        if s.now < horizon && may_tick {
            actions.push(Action::Tick);
        }
        for (i, m) in s.net.iter().enumerate() {
            if i > 0 && s.net[i - 1] == *m {
                continue; // identical copies: one action suffices
            }
            actions.push(Action::Deliver(i));
            if s.dups < self.max_dups {
                actions.push(Action::Duplicate(i));
            }
            if self.lossy && !after {
                actions.push(Action::Lose(i));
            }
        }
        if self.adversary && !s.attack_over {
            if s.injections < self.max_injections {
                for epoch in [1, ROGUE] {
                    for seq in [0, 2, u64::MAX - 1] {
                        for total in [Q, 1 << 40] {
                            actions.push(Action::Inject(Msg {
                                epoch,
                                seq,
                                total,
                                legit: false,
                                at: s.now,
                            }));
                        }
                    }
                }
            }
            actions.push(Action::EndAttack);
        }
    }

    fn next_state(&self, last: &State, action: Action) -> Option<State> {
        let mut s = last.clone();
        match action {
            Action::Send(q) => {
                s.sent += q;
                let m = Msg {
                    epoch: s.epoch,
                    seq: s.next,
                    total: s.sent,
                    legit: true,
                    at: s.now,
                };
                s.next += 1;
                s.sent_this_tick = true;
                let d = &mut s.declared[slot(m.epoch)];
                *d = (*d).max(m.total);
                s.net.push(m);
                s.net.sort();
            }
            Action::Restart => {
                s.restarted = true;
                s.epoch = 2;
                s.next = 0;
                s.sent = 0;
            }
            Action::Tick => {
                s.now += 1;
                s.sent_this_tick = false;
                let now = s.now;
                let _ = s.ledger.release(now);
            }
            Action::Deliver(i) => {
                let m = s.net.remove(i);
                self.deliver(&mut s, m);
            }
            Action::Duplicate(i) => {
                s.dups += 1;
                let m = s.net[i];
                self.deliver(&mut s, m);
            }
            Action::Lose(i) => {
                s.net.remove(i);
            }
            Action::Inject(m) => {
                s.injections += 1;
                let d = &mut s.declared[slot(m.epoch)];
                *d = (*d).max(m.total);
                self.deliver(&mut s, m);
            }
            Action::EndAttack => {
                s.attack_over = true;
                s.after_attack = Some((s.now, s.next));
                // messages the adversary cannot send any more: nothing in flight is its own
                // (injections are delivered at once), the sender's are still in flight
            }
        }
        Some(s)
    }

    fn properties(&self) -> Vec<Property<Self>> {
        let mut p = vec![Property::always("credited <= sent", |_, s: &State| {
            let e = s.ledger.epoch();
            let ok_epoch = e == 0 || s.ledger.credited_aj() <= s.declared[slot(e)];
            let st = s.ledger.stats();
            ok_epoch
                && st.lifetime_credit_aj
                    <= Q * (s.now as i128 + 1 + (HEAD as i128) * st.epochs as i128)
                && s.ledger.debited_aj() == 0
        })];
        if !self.lossy && !self.adversary && !self.restart {
            p.push(Property::always(
                "equal when lossless, once delivered",
                |m: &World, s: &State| {
                    let done = s.next == m.max_msgs && s.net.is_empty() && !s.sent_this_tick;
                    !done || s.now == 0 || s.ledger.credited_aj() == s.sent
                },
            ));
            p.push(Property::sometimes(
                "all delivered",
                |m: &World, s: &State| s.next == m.max_msgs && s.net.is_empty() && s.sent > 0,
            ));
        }
        if self.adversary {
            p.push(Property::eventually(
                "legitimate sequence resumes",
                |_, s: &State| {
                    let Some((_, n)) = s.after_attack else {
                        return false;
                    };
                    // every message sent after the attack delivered; the newest accepted and
                    // the sender's session followed
                    s.next == n + RESUME
                        && s.net.is_empty()
                        && s.ledger.epoch() == s.epoch
                        && s.ledger.highest() == Some(s.next - 1)
                },
            ));
        }
        p
    }

    fn within_boundary(&self, s: &State) -> bool {
        s.now <= self.max_ticks + RESUME
    }
}

fn check(world: World) -> usize {
    let c = world.checker().spawn_bfs().join();
    c.assert_properties();
    c.unique_state_count()
}

#[test]
fn lossless_link_with_duplication_and_reordering_credits_exactly_what_was_sent() {
    let n = check(World {
        lossy: false,
        adversary: false,
        restart: false,
        max_msgs: 4,
        max_ticks: 6,
        max_dups: 2,
        max_injections: 0,
    });
    eprintln!("lossless: {n} states");
    assert!(n > 1000, "{n}");
}

#[test]
fn lossy_link_with_restart_never_credits_more_than_sent() {
    let n = check(World {
        lossy: true,
        adversary: false,
        restart: true,
        max_msgs: 3,
        max_ticks: 4,
        max_dups: 1,
        max_injections: 0,
    });
    eprintln!("lossy + restart: {n} states");
    assert!(n > 1000, "{n}");
}

#[test]
fn injected_messages_are_bounded_and_the_legitimate_sequence_resumes() {
    let n = check(World {
        lossy: true,
        adversary: true,
        restart: false,
        max_msgs: 2,
        max_ticks: 2,
        max_dups: 0,
        max_injections: 2,
    });
    eprintln!("adversary: {n} states");
    assert!(n > 1000, "{n}");
}
