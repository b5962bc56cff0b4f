//! The sequence side's gate for state reports ([`Up`]): the same session rule as the loop's
//! ledger ([`crate::session`]), plus plausibility checks on what a report says.
//!
//! A report is acted on only if, in this order:
//!
//! 1. its values are within the [`Limits`] (positions, forces) — else `range`;
//! 2. it passes the session rule against the sequence node's own clock: it comes from the loop
//!    session followed (a second source is refused while the first is live, `session_busy`),
//!    its number is above the highest accepted (`already_credited`: a duplicate or an older
//!    report) and not ahead of the clock (`seq_jump`);
//! 3. what it says about this sender's budget is possible ([`BudgetSender::verify`]: the loop
//!    cannot have credited more than was sent, nor acknowledged a message never sent) — else
//!    `ledger` (a forged or corrupt report).
//!
//! A rejected report changes nothing but its counter.

use crate::codec::Up;
use crate::error::{LedgerReject, LedgerViolation, WireError};
use crate::ledger::BudgetSender;
use crate::limits::Limits;
use crate::session::{Admission, SessionGate};

/// Why a state report was not acted on.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ReportReject {
    /// A value beyond the limits.
    #[error("{0}")]
    Range(WireError),
    /// The session rule.
    #[error("{0}")]
    Session(LedgerReject),
    /// An impossible ledger for this sender.
    #[error("{0}")]
    Ledger(LedgerViolation),
}

impl ReportReject {
    /// A stable, machine-readable kind.
    pub const fn kind(&self) -> &'static str {
        match self {
            ReportReject::Range(_) => "range",
            ReportReject::Session(e) => e.kind(),
            ReportReject::Ledger(_) => "ledger",
        }
    }
}

/// Counters of the sequence side's report gate, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReportStats {
    /// Reports acted on.
    pub accepted: u64,
    /// Reports that did not decode (counted by the caller through
    /// [`ReportGuard::count_invalid`]).
    pub decode: u64,
    /// Reports beyond the limits.
    pub range: u64,
    /// Duplicates and older reports of the followed loop session.
    pub ignored: u64,
    /// Reports of another loop session while the followed one was live.
    pub session_busy: u64,
    /// Reports numbered ahead of the clock.
    pub seq_jump: u64,
    /// Reports with a ledger this sender could not have produced.
    pub ledger: u64,
    /// Loop sessions followed.
    pub sessions: u64,
}

impl ReportStats {
    /// Every report not acted on and not a duplicate.
    pub fn rejected(&self) -> u64 {
        self.decode + self.range + self.session_busy + self.seq_jump + self.ledger
    }
}

/// The gate (see the module documentation). `Copy`, no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportGuard {
    gate: SessionGate,
    limits: Limits,
    stats: ReportStats,
}

impl ReportGuard {
    /// A gate following no loop session yet; another one may take over after `takeover_ticks`
    /// ticks of the caller's clock without an accepted report.
    pub fn new(limits: Limits, takeover_ticks: u64) -> Self {
        Self {
            gate: SessionGate::new(takeover_ticks),
            limits,
            stats: ReportStats::default(),
        }
    }

    /// The same gate allowing report numbers to run `slack` ticks ahead of the caller's clock
    /// (delivery jitter: a burst of reports queued in the link).
    pub fn with_seq_slack(mut self, slack: u64) -> Self {
        self.gate = self.gate.with_seq_slack(slack);
        self
    }

    /// Loop session followed (0: none).
    pub fn epoch(&self) -> u64 {
        self.gate.epoch()
    }
    /// Highest report number accepted.
    pub fn highest(&self) -> Option<u64> {
        self.gate.highest()
    }
    /// Counters.
    pub fn stats(&self) -> &ReportStats {
        &self.stats
    }
    /// Count a report that did not decode.
    pub fn count_invalid(&mut self) {
        self.stats.decode += 1;
    }

    /// Decide on a decoded report at tick `now` of the caller's clock (loop periods elapsed
    /// plus messages sent: an upper bound of the loop's tick count), for the sender `sender`.
    /// On `Ok` (`true`: the report opened a loop session) the report may be acted on.
    pub fn offer<const N: usize>(
        &mut self,
        now: u64,
        up: &Up<N>,
        sender: &BudgetSender,
    ) -> Result<bool, ReportReject> {
        let r = self.check(now, up, sender);
        match &r {
            Ok(a) => {
                self.gate.commit(*a, now, up.epoch, up.seq);
                self.stats.accepted += 1;
                if matches!(a, Admission::Open { .. }) {
                    self.stats.sessions += 1;
                }
            }
            Err(ReportReject::Range(_)) => self.stats.range += 1,
            Err(ReportReject::Ledger(_)) => self.stats.ledger += 1,
            Err(ReportReject::Session(e)) => match e {
                LedgerReject::AlreadyCredited { .. } => self.stats.ignored += 1,
                LedgerReject::SeqJump { .. } => self.stats.seq_jump += 1,
                _ => self.stats.session_busy += 1,
            },
        }
        r.map(|a| matches!(a, Admission::Open { .. }))
    }

    fn check<const N: usize>(
        &self,
        now: u64,
        up: &Up<N>,
        sender: &BudgetSender,
    ) -> Result<Admission, ReportReject> {
        self.limits.check_up(up).map_err(ReportReject::Range)?;
        let a = self
            .gate
            .admit(now, up.epoch, up.seq)
            .map_err(ReportReject::Session)?;
        if up.down_epoch == sender.epoch() {
            sender
                .verify(up.applied_seq, up.credited_aj, up.debited_aj)
                .map_err(ReportReject::Ledger)?;
        }
        Ok(a)
    }
}
