//! # easc-wire — what crosses the network between easc's layers
//!
//! The sequence layer (EaSC) and the loop layer (loop controller + robot) of
//! [`easc_core`] exchange two messages per loop tick when they run in separate processes:
//!
//! - [`Down`]: setpoint `sp(k)` and budget `ΔH_budget(k)` for loop tick `k`, with the sender's
//!   session id (epoch), a sequence number and the sender's running budget totals;
//! - [`Up`]: feedback `Fb_rbt` (position, velocity) and `Fb_LC` (force), energy state
//!   (`E_kin`, `E_pot`, `E_tank`, `ΔH_ex`) and the loop's ledger.
//!
//! The encoding ([`codec`]) is versioned, little-endian, fixed-length per kind and dimension,
//! and CRC-protected; decoding rejects anything malformed with a [`WireError`] and writes nothing.
//! The ledger ([`ledger`]) makes sure the network cannot create energy: each budget quantum is
//! credited at most once whatever the link does (loss, duplication, reordering, delay, a
//! restarted sender), the loop never credits more than the sequence side sent, and never more
//! than the per-tick quantum limit times the loop ticks it has counted itself, whatever a
//! sender writes. Both directions follow one sender session under the same rule ([`session`]);
//! the sequence side gates state reports with [`ReportGuard`].
//!
//! The crate has no network dependency; the transport lives in `easc-zenoh`.
//!
//! ```
//! use easc_wire::{BudgetLedger, BudgetSender, Down, Limits};
//! let mut tx = BudgetSender::new(7);
//! // the loop side: at most 1 J per loop tick; another session may take over after 50 silent ticks
//! let mut rx = BudgetLedger::new(Limits::default().max_budget_aj(), 50);
//! let mut d = Down::<1> { setpoint: [0.5], dh_budget: 0.01, tick: 1, ..Default::default() };
//! tx.stamp_down(&mut d).unwrap();
//! let mut buf = [0u8; Down::<1>::LEN];
//! let n = d.encode(&mut buf).unwrap();
//! let got = Down::<1>::decode(&buf[..n]).unwrap();
//! assert_eq!(got, d);
//! let credit = rx.offer_down(0, &got).unwrap(); // at loop tick 0
//! assert_eq!(credit.credit_aj, 10_000_000_000_000_000); // 0.01 J in attojoules
//! assert!(rx.offer_down(0, &got).is_err()); // a duplicate is ignored
//! tx.verify(rx.highest(), rx.credited_aj(), rx.debited_aj()).unwrap();
//! ```
#![warn(missing_docs)]

pub mod codec;
pub mod crc;
mod error;
pub mod guard;
pub mod ledger;
mod limits;
pub mod session;

pub use codec::{
    peek_header, Down, Header, PortKind, Up, FLAG_VELOCITY_MOMENTUM, MAX_DOF, MAX_MESSAGE_LEN,
    WIRE_VERSION,
};
pub use error::{LedgerReject, LedgerViolation, WireError};
pub use guard::{ReportGuard, ReportReject, ReportStats};
pub use ledger::{
    credit_exact, BudgetLedger, BudgetSender, Credit, Creditable, LedgerStats, Stamp,
    RETIRED_SESSIONS,
};
pub use limits::Limits;
pub use session::{Admission, SessionGate, SEQ_SLACK};
