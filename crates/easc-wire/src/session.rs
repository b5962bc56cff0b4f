//! Which sender a receiver follows, and whether a message's numbering is plausible: the rule
//! both directions share (down messages at the loop node in [`crate::BudgetLedger`], up
//! messages at the sequence node in [`crate::ReportGuard`]).
//!
//! Time is the **receiver's own clock**, in ticks it counts itself (the loop node: its loop
//! ticks; the sequence node: loop periods elapsed plus setpoints sent), passed in as `now`.
//! Nothing a sender writes into a message moves that clock.
//!
//! For a message of session (epoch) `e`, number `s`, at receiver tick `now`:
//!
//! 1. no session followed yet: `e` is **opened** (followed from this message on);
//! 2. `e` is the followed session, `s` is above the highest accepted and
//!    `s − s_open ≤ (now − t_open) + SEQ_SLACK` (a sender numbers one message per receiver tick,
//!    give or take a short burst): **next** message, accepted;
//! 3. otherwise, if the followed session has been **silent** (nothing accepted) for at least
//!    the takeover time (the watchdog time, in receiver ticks): `e` is **opened** in place of
//!    it (a restarted sender, or the same sender after an outage or after an injection stopped);
//! 4. otherwise rejected, by kind: `already_credited` (same session, `s` not above the highest:
//!    a duplicate or reordered older message), `seq_jump` (same session, numbering ahead of the
//!    receiver's clock), `session_busy` (another session while the followed one is live).
//!
//! Rule 3 also reopens the sender's own session when a forger (or a late duplicate) left its
//! numbering out of the sender's reach; a reopened session starts from zero credit and never
//! owes again what was covered before (see [`crate::BudgetLedger`]).
//!
//! A rogue sender therefore cannot take a live session over, and cannot hold one once it stops
//! sending: after the takeover time the legitimate sender's next message opens it again.

use crate::error::LedgerReject;

/// How far (messages) a sender's numbering may run ahead of the receiver's clock within a
/// session: bursts of messages queued while one side was busy.
pub const SEQ_SLACK: u64 = 8;

/// What [`SessionGate::admit`] decided for an acceptable message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    /// The message opens a session (`takeover`: in place of a followed one that fell silent;
    /// `same_epoch`: of the same epoch as the one it replaces).
    Open {
        /// A followed session was replaced.
        takeover: bool,
        /// The replaced session had the same epoch.
        same_epoch: bool,
    },
    /// The next message of the followed session; `steps` sequence numbers after the highest.
    Next {
        /// `seq − highest` (≥ 1).
        steps: u64,
    },
}

/// The session a receiver follows (see the module documentation). `Copy`, no allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SessionGate {
    takeover_ticks: u64,
    seq_slack: u64,
    epoch: u64,
    highest: u64,
    open_seq: u64,
    open_tick: u64,
    last_accept: u64,
}

impl SessionGate {
    /// A gate following nothing; another session may replace a followed one after
    /// `takeover_ticks` receiver ticks without an accepted message (at least 1).
    pub const fn new(takeover_ticks: u64) -> Self {
        Self {
            takeover_ticks: if takeover_ticks == 0 {
                1
            } else {
                takeover_ticks
            },
            seq_slack: SEQ_SLACK,
            epoch: 0,
            highest: 0,
            open_seq: 0,
            open_tick: 0,
            last_accept: 0,
        }
    }

    /// The same gate allowing numbering to run `slack` messages ahead of the clock instead of
    /// [`SEQ_SLACK`] (links that reorder by more than a few ticks).
    pub const fn with_seq_slack(mut self, slack: u64) -> Self {
        self.seq_slack = slack;
        self
    }

    /// Epoch followed (0: none).
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
    /// Highest sequence number accepted in the followed session.
    pub fn highest(&self) -> Option<u64> {
        (self.epoch != 0).then_some(self.highest)
    }
    /// Receiver tick at which the followed session was opened.
    pub fn open_tick(&self) -> u64 {
        self.open_tick
    }
    /// Receiver tick of the last accepted message.
    pub fn last_accept(&self) -> u64 {
        self.last_accept
    }
    /// How far (ticks) numbering may run ahead of the clock.
    pub fn seq_slack(&self) -> u64 {
        self.seq_slack
    }
    /// The takeover time (receiver ticks).
    pub fn takeover_ticks(&self) -> u64 {
        self.takeover_ticks
    }
    /// Receiver ticks since the last accepted message.
    pub fn silent_ticks(&self, now: u64) -> u64 {
        now.saturating_sub(self.last_accept)
    }

    /// Decide on a message of session `epoch`, number `seq`, at receiver tick `now`. Changes
    /// nothing; call [`commit`](Self::commit) when the message is accepted.
    pub fn admit(&self, now: u64, epoch: u64, seq: u64) -> Result<Admission, LedgerReject> {
        if epoch == 0 {
            return Err(LedgerReject::StaleEpoch {
                current: self.epoch,
                got: 0,
            });
        }
        if self.epoch == 0 {
            return Ok(Admission::Open {
                takeover: false,
                same_epoch: false,
            });
        }
        let reason = if epoch != self.epoch {
            LedgerReject::SessionBusy {
                current: self.epoch,
                got: epoch,
                silent_ticks: self.silent_ticks(now),
                needed: self.takeover_ticks,
            }
        } else if seq <= self.highest {
            LedgerReject::AlreadyCredited {
                epoch,
                seq,
                highest: self.highest,
            }
        } else {
            let max = now
                .saturating_sub(self.open_tick)
                .saturating_add(self.seq_slack)
                .saturating_add(self.open_seq);
            if seq <= max {
                return Ok(Admission::Next {
                    steps: seq - self.highest,
                });
            }
            LedgerReject::SeqJump {
                epoch,
                seq,
                highest: self.highest,
                max,
            }
        };
        if self.silent_ticks(now) >= self.takeover_ticks {
            Ok(Admission::Open {
                takeover: true,
                same_epoch: epoch == self.epoch,
            })
        } else {
            Err(reason)
        }
    }

    /// Record an accepted message (after [`admit`](Self::admit) returned `a` for it).
    pub fn commit(&mut self, a: Admission, now: u64, epoch: u64, seq: u64) {
        if let Admission::Open { .. } = a {
            // the numbering bound restarts here; a session reopened in its own epoch (a late
            // duplicate after a silence) keeps numbering from its highest so far
            self.open_seq = if epoch == self.epoch && self.epoch != 0 {
                seq.max(self.highest)
            } else {
                seq
            };
            self.epoch = epoch;
            self.open_tick = now;
        }
        self.highest = seq;
        self.last_accept = now;
    }
}
