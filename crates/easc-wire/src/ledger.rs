//! The energy-budget ledger on both ends of the link.
//!
//! # The rule
//!
//! The sequence side ([`BudgetSender`]) numbers its down messages `0, 1, 2, …` within an epoch
//! (a session id, new with every start of the sequence process) and keeps two running totals,
//! in integer attojoules: the positive budget quanta sent (`credit_total`) and the magnitudes
//! of the negative ones (`debit_total`). Every down message carries both totals through itself.
//!
//! The loop side ([`BudgetLedger`]) follows one epoch at a time under the session rule of
//! [`crate::session`] (a different session is accepted only after the followed one has been
//! silent for the takeover time, counted in the loop's own ticks; numbering may not run ahead
//! of the loop's clock). It credits differences of the totals — so duplicates, reordering and
//! loss never credit a quantum twice or invent one — and never more than its **credit line**:
//! `max_quantum` per loop tick since the session opened, plus `1 + slack` (8 ticks). The bound is the receiver's
//! own tick count times the model's per-tick limit, never a figure derived from what a sender
//! writes (its sequence numbers or totals); what a message declares beyond the line stays owed
//! and is credited on later ticks ([`BudgetLedger::release`]) while the session is live.
//!
//! Hence, per epoch and stream, at every instant: **credited ≤ the total declared by its
//! newest accepted message**, so for a sender nobody forges, credited ≤ sent; and with a
//! lossless link whose sender keeps within `max_quantum` per loop tick, once the last message
//! is delivered, credited = sent exactly — in attojoules, so "exactly" means bit for bit. A
//! forger (possible only without authentication) gets at most the credit line.
//! [`BudgetSender::verify`] checks a loop report against the sender's own history.

use easc_core::control::LoopController;
use easc_core::energy::EnergyTank;

use crate::codec::Down;
use crate::error::{LedgerReject, LedgerViolation};
use crate::session::{Admission, SessionGate, SEQ_SLACK};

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
    /// own accounting: never more than sent, and never more than the totals through
    /// `applied_seq` when that stamp is still in the history. (Less is allowed: the receiver
    /// withholds what its credit line does not allow yet and what was sent before it followed
    /// the session; a test compares the final figures for equality.)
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
        // less than sent through `seq` is the receiver's protection at work (a session picked
        // up after its start, or budget withheld by the credit line), never energy created
        if credited_aj > ec {
            return Err(LedgerViolation::Mismatch {
                stream: "credit",
                seq,
                credited: credited_aj,
                sent: ec,
            });
        }
        if debited_aj > ed {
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
    /// The message opened a session (the first one, or in place of a silent one).
    pub new_epoch: bool,
    /// The session it opened replaced a followed one that had fallen silent.
    pub takeover: bool,
    /// Sequence numbers skipped since the last accepted message (lost or still in flight).
    pub skipped: u64,
    /// Part of what the message declared that the credit line did not allow yet (aJ, both
    /// streams): owed, credited on later ticks by [`BudgetLedger::release`] while the session
    /// is live.
    pub withheld_aj: i128,
}

impl Credit {
    /// Net energy for the tank (aJ).
    pub fn net_aj(&self) -> i128 {
        self.credit_aj - self.debit_aj
    }
}

/// Counters of a receiver: what it accepted, and every rejection by kind. A rejection changes
/// nothing but its counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct LedgerStats {
    /// Messages accepted.
    pub accepted: u64,
    /// Duplicates and reordered older messages ignored (`already_credited`).
    pub ignored: u64,
    /// Messages of another session while the followed one was live (`session_busy`), or of
    /// epoch 0 (`stale_epoch`).
    pub stale: u64,
    /// Messages numbered further ahead than the receiver's clock allows (`seq_jump`).
    pub seq_jump: u64,
    /// Messages whose totals went backwards (`total_backwards`).
    pub total_backwards: u64,
    /// Messages whose totals grew by more than one quantum per sequence number (`total_jump`).
    pub total_jump: u64,
    /// Messages rejected before the ledger (decode, range), counted by the caller through
    /// [`BudgetLedger::count_invalid`].
    pub invalid: u64,
    /// Sessions opened.
    pub epochs: u64,
    /// Sessions opened in place of a followed one that had fallen silent.
    pub takeovers: u64,
    /// Sequence numbers skipped over (lost or overtaken).
    pub skipped: u64,
    /// Accepted messages whose declared budget the credit line did not allow in full.
    pub clipped: u64,
    /// Positive budget credited over all sessions (aJ).
    pub lifetime_credit_aj: i128,
    /// Negative budget debited over all sessions (aJ).
    pub lifetime_debit_aj: i128,
}

impl LedgerStats {
    /// Every message not accepted and not a duplicate: the ledger's rejections plus those of
    /// the caller ([`BudgetLedger::count_invalid`]).
    pub fn rejected(&self) -> u64 {
        self.stale + self.seq_jump + self.total_backwards + self.total_jump + self.invalid
    }

    fn count(&mut self, e: &LedgerReject) {
        match e {
            LedgerReject::StaleEpoch { .. } | LedgerReject::SessionBusy { .. } => self.stale += 1,
            LedgerReject::AlreadyCredited { .. } => self.ignored += 1,
            LedgerReject::SeqJump { .. } => self.seq_jump += 1,
            LedgerReject::TotalBackwards { .. } => self.total_backwards += 1,
            LedgerReject::TotalJump { .. } => self.total_jump += 1,
        }
    }
}

/// Sessions remembered after they were left (see [`BudgetLedger`]: a session that comes back
/// never gets the budget it was credited before a second time).
pub const RETIRED_SESSIONS: usize = 8;

/// One stream (credit or debit) of the followed session, in the sender's units (aJ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
struct Stream {
    /// The sender's total up to which this session's budget is not owed (see "zero credit").
    base: i128,
    /// Credited in this session (aJ); `base + credited ≤ claimed`.
    credited: i128,
    /// Total declared by the last accepted message.
    claimed: i128,
}

impl Stream {
    /// The sender's total up to which the receiver has credited (or disowned) this stream.
    fn covered(&self) -> i128 {
        self.base.saturating_add(self.credited)
    }
}

/// The loop side's ledger.
///
/// It follows one sender session at a time under the rule of [`crate::session`] (takeover only
/// after the followed session has been silent for the takeover time, numbering bounded by the
/// receiver's clock) and credits, per accepted message and per stream (credit and debit):
///
/// ```text
/// owed   = total − covered              (covered = what this session's budget already covers)
/// line   = max_quantum · (now − t_open + 1 + slack) − credited_in_session
/// credit = min(owed, line)              (the rest stays owed: credited by `release` on later
///                                        ticks while the session is live)
/// ```
///
/// so a session is **never credited more than `max_quantum` per receiver tick it has been
/// followed, plus `1 + slack`** ([`SEQ_SLACK`] = 8 ticks: the delay a legitimate opening
/// message may have) — whatever sequence numbers or totals it sends. Totals that go
/// backwards or grow by more than `max_quantum` per sequence number are rejected as forged.
///
/// **Zero credit at opening.** A session opens with an empty credit line: it grows by
/// `max_quantum` per receiver tick from the opening tick (`1 + slack` quanta at the opening
/// tick), and
/// whatever the opening message declares beyond it stays owed until the line allows. Budget of
/// an epoch that was followed before (one of the last [`RETIRED_SESSIONS`], or the session it
/// replaces) is owed only beyond what was covered then: no quantum is credited twice. Hence,
/// per epoch and stream, **credited ≤ the total its accepted messages declared**, and for a
/// sender nobody else forges, credited ≤ sent at every step; a legitimate sender, restarted or
/// not, whose quanta stay within `max_quantum` per receiver tick is credited exactly what it
/// sent once its last message is delivered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BudgetLedger {
    gate: SessionGate,
    /// Ticks of credit line a session has at its opening tick beyond the one of that tick.
    head_start: u64,
    credit: Stream,
    debit: Stream,
    max_quantum_aj: i128,
    retired: [(u64, i128, i128); RETIRED_SESSIONS],
    retired_next: usize,
    stats: LedgerStats,
}

impl BudgetLedger {
    /// A ledger following no session yet. `max_quantum_aj` bounds one quantum and the credit
    /// per receiver tick (see [`crate::Limits::max_budget_aj`]); another session may take over
    /// after `takeover_ticks` receiver ticks without an accepted message (the watchdog time).
    pub fn new(max_quantum_aj: i128, takeover_ticks: u64) -> Self {
        Self {
            gate: SessionGate::new(takeover_ticks),
            head_start: SEQ_SLACK,
            credit: Stream::default(),
            debit: Stream::default(),
            max_quantum_aj: max_quantum_aj.max(0),
            retired: [(0, 0, 0); RETIRED_SESSIONS],
            retired_next: 0,
            stats: LedgerStats::default(),
        }
    }

    /// The same ledger with a numbering slack of `slack` messages (see
    /// [`SessionGate::with_seq_slack`]): bursts of messages queued in the link. The credit line
    /// does not change (its head start stays [`SEQ_SLACK`] ticks).
    pub fn with_seq_slack(mut self, slack: u64) -> Self {
        self.gate = self.gate.with_seq_slack(slack);
        self
    }

    /// Epoch followed (0: none).
    pub fn epoch(&self) -> u64 {
        self.gate.epoch()
    }
    /// Highest sequence number accepted in the followed session (since it was opened).
    pub fn highest(&self) -> Option<u64> {
        self.gate.highest()
    }
    /// Positive budget credited in the followed session since it was opened (aJ): at most the
    /// sender's total through [`highest`](Self::highest).
    pub fn credited_aj(&self) -> i128 {
        self.credit.credited
    }
    /// Negative budget debited in the followed session since it was opened (aJ), likewise.
    pub fn debited_aj(&self) -> i128 {
        self.debit.credited
    }
    /// Budget the followed session declared and has not been credited (aJ): (credit, debit).
    pub fn withheld_aj(&self) -> (i128, i128) {
        (
            (self.credit.claimed - self.credit.covered()).max(0),
            (self.debit.claimed - self.debit.covered()).max(0),
        )
    }
    /// The session rule in use.
    pub fn gate(&self) -> &SessionGate {
        &self.gate
    }
    /// Counters.
    pub fn stats(&self) -> &LedgerStats {
        &self.stats
    }

    /// Count a message rejected before it reached the ledger (decode or range error).
    pub fn count_invalid(&mut self) {
        self.stats.invalid += 1;
    }

    /// What the sender's totals of `epoch` are already covered up to, if it was followed.
    fn covered_before(&self, epoch: u64) -> (i128, i128) {
        if epoch == self.gate.epoch() {
            return (self.credit.covered(), self.debit.covered());
        }
        self.retired
            .iter()
            .find(|r| r.0 == epoch && epoch != 0)
            .map_or((0, 0), |r| (r.1, r.2))
    }

    /// Offer the ledger fields of a down message at receiver tick `now` (the loop's own tick
    /// count). On `Ok` the caller must apply the returned credit to the tank (e.g. with
    /// [`credit_exact`]); on `Err` nothing changed but a counter. Allocates nothing.
    pub fn offer(
        &mut self,
        now: u64,
        epoch: u64,
        seq: u64,
        credit_total_aj: i128,
        debit_total_aj: i128,
    ) -> Result<Credit, LedgerReject> {
        let r = self.try_offer(now, epoch, seq, credit_total_aj, debit_total_aj);
        if let Err(e) = &r {
            self.stats.count(e);
        }
        r
    }

    fn try_offer(
        &mut self,
        now: u64,
        epoch: u64,
        seq: u64,
        credit_total_aj: i128,
        debit_total_aj: i128,
    ) -> Result<Credit, LedgerReject> {
        let admission = self.gate.admit(now, epoch, seq)?;
        match self.credit_for(admission, now, epoch, seq, credit_total_aj, debit_total_aj) {
            // totals a forger pushed out of reach of the sender's own must not lock the
            // session: after the takeover time of silence the message reopens it
            Err(LedgerReject::TotalBackwards { .. } | LedgerReject::TotalJump { .. })
                if matches!(admission, Admission::Next { .. })
                    && self.gate.silent_ticks(now) >= self.gate.takeover_ticks() =>
            {
                let reopen = Admission::Open {
                    takeover: true,
                    same_epoch: true,
                };
                self.credit_for(reopen, now, epoch, seq, credit_total_aj, debit_total_aj)
            }
            r => r,
        }
    }

    fn credit_for(
        &mut self,
        admission: Admission,
        now: u64,
        epoch: u64,
        seq: u64,
        credit_total_aj: i128,
        debit_total_aj: i128,
    ) -> Result<Credit, LedgerReject> {
        let opening = matches!(admission, Admission::Open { .. });
        let q = self.max_quantum_aj;
        // the streams this message continues (or opens)
        let (mut c, mut d, steps) = match admission {
            Admission::Next { steps } => (self.credit, self.debit, steps),
            Admission::Open { .. } => {
                let (cc, cd) = self.covered_before(epoch);
                let from = |total: i128, covered: i128| Stream {
                    base: covered,
                    credited: 0,
                    claimed: total,
                };
                (
                    from(credit_total_aj, cc),
                    from(debit_total_aj, cd),
                    seq.saturating_add(1),
                )
            }
        };
        let open_tick = if opening { now } else { self.gate.open_tick() };
        let ticks = now
            .saturating_sub(open_tick)
            .saturating_add(1 + self.head_start);
        let line_total = (ticks.min(1 << 62) as i128).saturating_mul(q);
        let jump_max = (steps.min(1 << 62) as i128).saturating_mul(q);
        let mut grant = [0i128; 2];
        let mut withheld = 0i128;
        for (i, (stream, s, total)) in [
            ("credit", &mut c, credit_total_aj),
            ("debit", &mut d, debit_total_aj),
        ]
        .into_iter()
        .enumerate()
        {
            // a continued session's totals never go backwards; they grow by at most one
            // quantum per sequence number (an opening message: its total from 0)
            let last = if opening { 0 } else { s.claimed };
            if total < last {
                return Err(LedgerReject::TotalBackwards {
                    stream,
                    got: total,
                    credited: last,
                });
            }
            let growth = total - last;
            if growth > jump_max {
                return Err(LedgerReject::TotalJump {
                    stream,
                    delta: growth,
                    steps,
                    max: jump_max,
                });
            }
            let owed = total.saturating_sub(s.covered()).max(0);
            let line = line_total.saturating_sub(s.credited).max(0);
            let g = owed.min(line);
            grant[i] = g;
            withheld = withheld.saturating_add(owed - g);
            s.credited += g;
            s.claimed = total;
        }
        // accepted: commit
        if let Admission::Open { takeover, .. } = admission {
            let old = self.gate.epoch();
            if old != 0 && old != epoch {
                self.retired[self.retired_next] =
                    (old, self.credit.covered(), self.debit.covered());
                self.retired_next = (self.retired_next + 1) % RETIRED_SESSIONS;
            }
            self.stats.epochs += 1;
            if takeover {
                self.stats.takeovers += 1;
            }
        }
        self.gate.commit(admission, now, epoch, seq);
        self.credit = c;
        self.debit = d;
        let skipped = if opening { 0 } else { steps - 1 };
        self.stats.accepted += 1;
        self.stats.skipped += skipped;
        if withheld > 0 {
            self.stats.clipped += 1;
        }
        self.stats.lifetime_credit_aj = self.stats.lifetime_credit_aj.saturating_add(grant[0]);
        self.stats.lifetime_debit_aj = self.stats.lifetime_debit_aj.saturating_add(grant[1]);
        Ok(Credit {
            credit_aj: grant[0],
            debit_aj: grant[1],
            new_epoch: opening,
            takeover: matches!(admission, Admission::Open { takeover: true, .. }),
            skipped,
            withheld_aj: withheld,
        })
    }

    /// Once per receiver tick: credit what the followed session declared and the credit line
    /// withheld, as far as the line allows now — only while the session is live (silent for
    /// less than the takeover time), so a session that stops sending stops receiving. Apply
    /// the returned credit to the tank like an offer's. Allocates nothing.
    pub fn release(&mut self, now: u64) -> Credit {
        let gate = self.gate;
        if gate.epoch() == 0 || gate.silent_ticks(now) >= gate.takeover_ticks() {
            return Credit::default();
        }
        let ticks = now
            .saturating_sub(gate.open_tick())
            .saturating_add(1 + self.head_start);
        let line_total = (ticks.min(1 << 62) as i128).saturating_mul(self.max_quantum_aj);
        let mut grant = [0i128; 2];
        for (i, s) in [&mut self.credit, &mut self.debit].into_iter().enumerate() {
            let owed = s.claimed.saturating_sub(s.covered()).max(0);
            let line = line_total.saturating_sub(s.credited).max(0);
            grant[i] = owed.min(line);
            s.credited += grant[i];
        }
        self.stats.lifetime_credit_aj = self.stats.lifetime_credit_aj.saturating_add(grant[0]);
        self.stats.lifetime_debit_aj = self.stats.lifetime_debit_aj.saturating_add(grant[1]);
        let (wc, wd) = self.withheld_aj();
        Credit {
            credit_aj: grant[0],
            debit_aj: grant[1],
            withheld_aj: wc.saturating_add(wd),
            ..Credit::default()
        }
    }

    /// [`offer`](Self::offer) the ledger fields of a decoded down message at receiver tick
    /// `now`.
    pub fn offer_down<const N: usize>(
        &mut self,
        now: u64,
        d: &Down<N>,
    ) -> Result<Credit, LedgerReject> {
        self.offer(now, d.epoch, d.seq, d.credit_total_aj, d.debit_total_aj)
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
