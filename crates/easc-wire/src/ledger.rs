//! The energy-budget ledger on both ends of the link.
//!
//! # The rule
//!
//! The sequence side ([`BudgetSender`]) numbers its down messages `0, 1, 2, …` within an epoch
//! (a session id that grows with every start of the sequence process) and keeps two running
//! totals, in integer attojoules: the positive budget quanta sent (`credit_total`) and the
//! magnitudes of the negative ones (`debit_total`). Every down message carries both totals
//! through itself.
//!
//! The loop side ([`BudgetLedger`]) follows one epoch at a time and remembers the highest
//! sequence number it accepted and the totals it credited. For a message of epoch `e`, number
//! `s`:
//!
//! - `e` below the followed epoch: a **stale or unknown session** (e.g. a message of a killed
//!   sequence process delivered late): rejected, counted, nothing credited;
//! - `e` above it: a **new session**; the old one is closed for good and the new one is followed
//!   from this message on (its totals start at 0);
//! - `s` not above the highest accepted: a **duplicate or a reordered older message**; its
//!   quantum is already contained in the totals credited: ignored, counted;
//! - otherwise the message is accepted and the loop credits exactly `credit_total − credited`
//!   and debits `debit_total − debited`. A message that arrives late but is still the newest is
//!   therefore credited late, once. The quanta of lost messages in between are contained in these
//!   differences: they are the sender's own numbers, never an estimate, and a lost message is
//!   never replaced by an invented one (the loop holds the last setpoint, see the loop process).
//!   Totals that go backwards, or grow by more than `max_budget` per sequence number, are
//!   rejected as corrupt or forged.
//!
//! Hence, for each stream, at every instant: **credited = sent through the highest sequence
//! number delivered ≤ sent** (totals are monotone), and with a lossless link, once the last
//! message is delivered, credited = sent exactly — in attojoules, so "exactly" means bit for
//! bit. [`BudgetSender::verify`] checks a loop report against the sender's own history.

use easc_core::control::LoopController;
use easc_core::energy::EnergyTank;

use crate::codec::Down;
use crate::error::{LedgerReject, LedgerViolation};

/// Running totals after one stamped quantum.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// Sequence number of the message.
    pub seq: u64,
    /// Σ positive quanta through this message (aJ).
    pub credit_total_aj: i128,
    /// Σ |negative quanta| through this message (aJ).
    pub debit_total_aj: i128,
}

/// The sequence side's ledger: numbers messages, keeps the totals, and remembers the last
/// [`BudgetSender::HISTORY`] stamps to check the loop's reports exactly.
#[derive(Debug, Clone)]
pub struct BudgetSender {
    epoch: u64,
    next_seq: u64,
    sent: EnergyTank,
    history: Box<[(i128, i128)]>,
}

impl BudgetSender {
    /// Stamps remembered for exact checks.
    pub const HISTORY: usize = 4096;

    /// A sender for session `epoch` (must not be 0). Allocates its history once.
    pub fn new(epoch: u64) -> Self {
        assert!(epoch != 0, "epoch 0 is reserved");
        Self {
            epoch,
            next_seq: 0,
            sent: EnergyTank::new(0.0).expect("0 is finite"),
            history: vec![(0, 0); Self::HISTORY].into_boxed_slice(),
        }
    }

    /// Session id.
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
    /// Messages stamped so far.
    pub fn sent_messages(&self) -> u64 {
        self.next_seq
    }
    /// Σ positive quanta sent (aJ).
    pub fn credit_total_aj(&self) -> i128 {
        self.sent.snapshot().credited_aj
    }
    /// Σ |negative quanta| sent (aJ).
    pub fn debit_total_aj(&self) -> i128 {
        self.sent.snapshot().debited_aj
    }
    /// Net budget sent (aJ).
    pub fn net_aj(&self) -> i128 {
        self.credit_total_aj() - self.debit_total_aj()
    }

    /// Account one quantum (J) and number its message. A non-finite quantum is refused and
    /// changes nothing. Allocates nothing.
    pub fn stamp(&mut self, dh_budget: f64) -> easc_core::Result<Stamp> {
        if dh_budget >= 0.0 {
            self.sent.credit(dh_budget)?;
        } else {
            self.sent.debit(-dh_budget)?;
        }
        let s = self.sent.snapshot();
        let seq = self.next_seq;
        self.history[(seq % Self::HISTORY as u64) as usize] = (s.credited_aj, s.debited_aj);
        self.next_seq += 1;
        Ok(Stamp {
            seq,
            credit_total_aj: s.credited_aj,
            debit_total_aj: s.debited_aj,
        })
    }

    /// Fill the ledger fields of a down message (epoch, seq, totals) from a fresh stamp.
    pub fn stamp_down<const N: usize>(&mut self, d: &mut Down<N>) -> easc_core::Result<()> {
        let s = self.stamp(d.dh_budget)?;
        d.epoch = self.epoch;
        d.seq = s.seq;
        d.credit_total_aj = s.credit_total_aj;
        d.debit_total_aj = s.debit_total_aj;
        Ok(())
    }

    /// Check a loop report (`applied_seq`, credited, debited of this epoch) against this side's
    /// own accounting: never more than sent, and exactly the totals through `applied_seq` when
    /// that stamp is still in the history.
    pub fn verify(
        &self,
        applied_seq: Option<u64>,
        credited_aj: i128,
        debited_aj: i128,
    ) -> Result<(), LedgerViolation> {
        let sent_c = self.credit_total_aj();
        let sent_d = self.debit_total_aj();
        if credited_aj > sent_c {
            return Err(LedgerViolation::MoreThanSent {
                stream: "credit",
                credited: credited_aj,
                sent: sent_c,
            });
        }
        if debited_aj > sent_d {
            return Err(LedgerViolation::MoreThanSent {
                stream: "debit",
                credited: debited_aj,
                sent: sent_d,
            });
        }
        let (ec, ed, seq) = match applied_seq {
            None => (0, 0, 0),
            Some(s) => {
                if s >= self.next_seq {
                    return Err(LedgerViolation::UnknownSequence {
                        seq: s,
                        sent: self.next_seq,
                    });
                }
                if self.next_seq - s > Self::HISTORY as u64 {
                    return Ok(()); // too old to check exactly; the bound above still holds
                }
                let (c, d) = self.history[(s % Self::HISTORY as u64) as usize];
                (c, d, s)
            }
        };
        if credited_aj != ec {
            return Err(LedgerViolation::Mismatch {
                stream: "credit",
                seq,
                credited: credited_aj,
                sent: ec,
            });
        }
        if debited_aj != ed {
            return Err(LedgerViolation::Mismatch {
                stream: "debit",
                seq,
                credited: debited_aj,
                sent: ed,
            });
        }
        Ok(())
    }
}

/// What an accepted message adds to the tank.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Credit {
    /// Positive budget to credit (aJ) (≥ 0).
    pub credit_aj: i128,
    /// Negative budget to debit, magnitude (aJ) (≥ 0).
    pub debit_aj: i128,
    /// The message opened a new session.
    pub new_epoch: bool,
    /// Sequence numbers skipped since the last accepted message (lost or still in flight).
    pub skipped: u64,
}

impl Credit {
    /// Net energy for the tank (aJ).
    pub fn net_aj(&self) -> i128 {
        self.credit_aj - self.debit_aj
    }
}

/// Counters of the loop-side ledger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LedgerStats {
    /// Messages accepted.
    pub accepted: u64,
    /// Duplicates and reordered older messages ignored.
    pub ignored: u64,
    /// Messages of stale or unknown sessions rejected.
    pub stale: u64,
    /// Messages with impossible totals rejected.
    pub invalid: u64,
    /// Sessions followed.
    pub epochs: u64,
    /// Sequence numbers skipped over (lost or overtaken).
    pub skipped: u64,
    /// Positive budget credited over all sessions (aJ).
    pub lifetime_credit_aj: i128,
    /// Negative budget debited over all sessions (aJ).
    pub lifetime_debit_aj: i128,
}

/// The loop side's ledger (see the module documentation for the rule).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BudgetLedger {
    epoch: u64,
    highest: Option<u64>,
    credited_aj: i128,
    debited_aj: i128,
    max_quantum_aj: i128,
    stats: LedgerStats,
}

impl BudgetLedger {
    /// A ledger following no session yet; `max_quantum_aj` bounds one quantum (see
    /// [`crate::Limits::max_budget_aj`]).
    pub fn new(max_quantum_aj: i128) -> Self {
        Self {
            epoch: 0,
            highest: None,
            credited_aj: 0,
            debited_aj: 0,
            max_quantum_aj: max_quantum_aj.max(0),
            stats: LedgerStats::default(),
        }
    }

    /// Epoch followed (0: none).
    pub fn epoch(&self) -> u64 {
        self.epoch
    }
    /// Highest sequence number accepted in the followed epoch.
    pub fn highest(&self) -> Option<u64> {
        self.highest
    }
    /// Positive budget credited in the followed epoch (aJ).
    pub fn credited_aj(&self) -> i128 {
        self.credited_aj
    }
    /// Negative budget debited in the followed epoch (aJ).
    pub fn debited_aj(&self) -> i128 {
        self.debited_aj
    }
    /// Counters.
    pub fn stats(&self) -> &LedgerStats {
        &self.stats
    }

    /// Count a message rejected before it reached the ledger (decode or range error).
    pub fn count_invalid(&mut self) {
        self.stats.invalid += 1;
    }

    /// Offer the ledger fields of a down message. On `Ok` the caller must apply the returned
    /// credit to the tank (e.g. with [`credit_exact`]); on `Err` nothing changed but a counter.
    pub fn offer(
        &mut self,
        epoch: u64,
        seq: u64,
        credit_total_aj: i128,
        debit_total_aj: i128,
    ) -> Result<Credit, LedgerReject> {
        let new_epoch = epoch > self.epoch;
        if epoch < self.epoch || epoch == 0 {
            self.stats.stale += 1;
            return Err(LedgerReject::StaleEpoch {
                current: self.epoch,
                got: epoch,
            });
        }
        let (highest, credited, debited) = if new_epoch {
            (None, 0, 0)
        } else {
            (self.highest, self.credited_aj, self.debited_aj)
        };
        if let Some(h) = highest {
            if seq <= h {
                self.stats.ignored += 1;
                return Err(LedgerReject::AlreadyCredited {
                    epoch,
                    seq,
                    highest: h,
                });
            }
        }
        let steps = match highest {
            Some(h) => seq - h,
            None => seq.saturating_add(1),
        };
        let max = (steps.min(1 << 40) as i128).saturating_mul(self.max_quantum_aj);
        let mut deltas = [0i128; 2];
        for (i, (stream, total, done)) in [
            ("credit", credit_total_aj, credited),
            ("debit", debit_total_aj, debited),
        ]
        .into_iter()
        .enumerate()
        {
            let delta = total - done;
            if delta < 0 {
                self.stats.invalid += 1;
                return Err(LedgerReject::TotalBackwards {
                    stream,
                    got: total,
                    credited: done,
                });
            }
            if delta > max {
                self.stats.invalid += 1;
                return Err(LedgerReject::TotalJump {
                    stream,
                    delta,
                    steps,
                    max,
                });
            }
            deltas[i] = delta;
        }
        if new_epoch {
            self.epoch = epoch;
            self.stats.epochs += 1;
        }
        self.highest = Some(seq);
        self.credited_aj = credit_total_aj;
        self.debited_aj = debit_total_aj;
        self.stats.accepted += 1;
        self.stats.skipped += steps - 1;
        self.stats.lifetime_credit_aj += deltas[0];
        self.stats.lifetime_debit_aj += deltas[1];
        Ok(Credit {
            credit_aj: deltas[0],
            debit_aj: deltas[1],
            new_epoch,
            skipped: steps - 1,
        })
    }

    /// [`offer`](Self::offer) the ledger fields of a decoded down message.
    pub fn offer_down<const N: usize>(&mut self, d: &Down<N>) -> Result<Credit, LedgerReject> {
        self.offer(d.epoch, d.seq, d.credit_total_aj, d.debit_total_aj)
    }
}

/// Something whose energy ledger can be credited in joules and read in attojoules: an
/// [`EnergyTank`], or the tank inside a [`LoopController`].
pub trait Creditable {
    /// Credit `joules` (rounded to attojoules by the tank).
    fn credit_joules(&mut self, joules: f64) -> easc_core::Result<()>;
    /// Σ credited so far (aJ), exact.
    fn credited_attojoules(&self) -> i128;
}

impl Creditable for EnergyTank {
    fn credit_joules(&mut self, joules: f64) -> easc_core::Result<()> {
        self.credit(joules).map(|_| ())
    }
    fn credited_attojoules(&self) -> i128 {
        self.snapshot().credited_aj
    }
}

impl<const N: usize> Creditable for LoopController<N> {
    fn credit_joules(&mut self, joules: f64) -> easc_core::Result<()> {
        self.credit(joules).map(|_| ())
    }
    fn credited_attojoules(&self) -> i128 {
        self.tank().snapshot().credited_aj
    }
}

/// Credit exactly `aj` attojoules (signed) through the joule interface: one credit of the
/// nearest `f64`, then corrections of the (few-attojoule) residual, each of which the tank
/// rounds back exactly. Returns the number of corrections (≤ 3 in practice). Allocates nothing.
/// (A direct attojoule credit on `LoopController` would make this unnecessary.)
pub fn credit_exact<C: Creditable>(tank: &mut C, aj: i128) -> easc_core::Result<u32> {
    if aj == 0 {
        return Ok(0);
    }
    let target = tank.credited_attojoules() + aj;
    tank.credit_joules(aj as f64 / 1e18)?;
    let mut corrections = 0;
    loop {
        let residual = target - tank.credited_attojoules();
        if residual == 0 {
            return Ok(corrections);
        }
        corrections += 1;
        assert!(corrections < 16, "residual {residual} aJ does not converge");
        tank.credit_joules(residual as f64 * 1e-18)?;
    }
}
