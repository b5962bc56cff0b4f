//! Errors of the wire format and of the budget ledger.
//!
//! Every variant carries only `Copy` data (no `String`), so raising one on the hot path
//! allocates nothing. A function that returns one has changed no state: a decoder writes its
//! output only after the whole message checked out, and the ledger moves only on acceptance.

/// A message that cannot be decoded, encoded or accepted.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum WireError {
    /// Fewer bytes than the header, or than the length the header announces.
    #[error("truncated {what}: need {needed} bytes, got {got}")]
    Truncated {
        /// Which message (`header`, `down`, `up`).
        what: &'static str,
        /// Bytes needed.
        needed: usize,
        /// Bytes received.
        got: usize,
    },
    /// More bytes than any message of this version can have.
    #[error("oversized message: at most {max} bytes, got {got}")]
    Oversized {
        /// Largest valid message (bytes).
        max: usize,
        /// Bytes received.
        got: usize,
    },
    /// The byte count does not match what the header's kind and dimension imply.
    #[error("length mismatch in {what}: expected {expected} bytes, got {got}")]
    LengthMismatch {
        /// Which message.
        what: &'static str,
        /// Expected length (bytes).
        expected: usize,
        /// Received length (bytes).
        got: usize,
    },
    /// The first two bytes are not the easc magic `ES`.
    #[error("bad magic: expected [0x45, 0x53] (\"ES\"), got {got:#04x?}")]
    BadMagic {
        /// The bytes found.
        got: [u8; 2],
    },
    /// A version this decoder does not speak.
    #[error("unsupported wire version: expected {expected}, got {got}")]
    UnsupportedVersion {
        /// The version this build speaks.
        expected: u8,
        /// The version in the message.
        got: u8,
    },
    /// A message kind other than the one asked for (or unknown).
    #[error("wrong message kind: expected {expected}, got {got}")]
    WrongKind {
        /// Kind asked for (1 = down, 2 = up).
        expected: u8,
        /// Kind in the message.
        got: u8,
    },
    /// The message is for another number of degrees of freedom.
    #[error("wrong dimension: expected {expected} degrees of freedom, got {got}")]
    DofMismatch {
        /// DOF of the receiver.
        expected: usize,
        /// DOF in the message.
        got: usize,
    },
    /// Flag bits this version does not define are set.
    #[error("unknown flag bits {flags:#04x} (defined: {defined:#04x})")]
    UnknownFlags {
        /// Flags received.
        flags: u8,
        /// Bits defined for this kind.
        defined: u8,
    },
    /// A message from a peer whose layers run the other power port (causality).
    #[error("{what} message of a {got} peer, but this node runs {expected}: the two nodes must load models of the same causality")]
    PortMismatch {
        /// `down` or `up`.
        what: &'static str,
        /// The port this node runs.
        expected: crate::PortKind,
        /// The port of the message's sender.
        got: crate::PortKind,
    },
    /// The CRC-32 trailer does not match the content.
    #[error("checksum mismatch: computed {computed:#010x}, message says {got:#010x}")]
    Checksum {
        /// CRC-32 of the received bytes.
        computed: u32,
        /// CRC-32 carried by the message.
        got: u32,
    },
    /// Epoch 0 is reserved for "no session".
    #[error("epoch 0 is reserved (no session) and cannot carry a {what} message")]
    ZeroEpoch {
        /// Which message.
        what: &'static str,
    },
    /// A NaN or infinite number.
    #[error("non-finite {field}[{index}] = {value}")]
    NonFinite {
        /// Field name.
        field: &'static str,
        /// Component index (0 for scalars).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A finite number beyond the configured limit.
    #[error("{field}[{index}] = {value} is beyond the limit ±{max}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Component index (0 for scalars).
        index: usize,
        /// The value.
        value: f64,
        /// The limit (absolute value).
        max: f64,
    },
    /// Ledger totals that are negative.
    #[error("negative ledger total {field} = {value} aJ")]
    NegativeTotal {
        /// Field name.
        field: &'static str,
        /// The value (aJ).
        value: i128,
    },
    /// The encoder's output buffer is too small.
    #[error("output buffer too small: need {needed} bytes, have {have}")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        have: usize,
    },
}

impl WireError {
    /// A stable, machine-readable kind.
    pub const fn kind(&self) -> &'static str {
        match self {
            WireError::Truncated { .. } => "truncated",
            WireError::Oversized { .. } => "oversized",
            WireError::LengthMismatch { .. } => "length_mismatch",
            WireError::BadMagic { .. } => "bad_magic",
            WireError::UnsupportedVersion { .. } => "unsupported_version",
            WireError::WrongKind { .. } => "wrong_kind",
            WireError::DofMismatch { .. } => "dof_mismatch",
            WireError::UnknownFlags { .. } => "unknown_flags",
            WireError::PortMismatch { .. } => "port_mismatch",
            WireError::Checksum { .. } => "checksum",
            WireError::ZeroEpoch { .. } => "zero_epoch",
            WireError::NonFinite { .. } => "non_finite",
            WireError::OutOfRange { .. } => "out_of_range",
            WireError::NegativeTotal { .. } => "negative_total",
            WireError::BufferTooSmall { .. } => "buffer_too_small",
        }
    }
}

/// Why the loop-side ledger did not credit a budget message. None of these changes the ledger.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LedgerReject {
    /// The message belongs to a session older than the current one (e.g. delivered late after
    /// the sequence process restarted) or to no session the loop knows.
    #[error("stale or unknown session: current epoch {current}, message epoch {got}")]
    StaleEpoch {
        /// The epoch the loop follows.
        current: u64,
        /// The epoch of the message.
        got: u64,
    },
    /// A message of another session while the followed one is live: a session is replaced only
    /// after it has been silent (nothing accepted) for the takeover time.
    #[error("session {got} refused: following session {current}, silent for {silent_ticks} ticks, takeover after {needed}")]
    SessionBusy {
        /// The epoch followed.
        current: u64,
        /// The epoch of the message.
        got: u64,
        /// Receiver ticks since the followed session's last accepted message.
        silent_ticks: u64,
        /// Ticks of silence after which another session may take over.
        needed: u64,
    },
    /// A sequence number further ahead than the receiver's own clock allows: a sender numbers
    /// one message per receiver tick (plus a short burst).
    #[error("sequence {seq} in epoch {epoch} runs ahead of the receiver's clock: highest {highest}, at most {max} now")]
    SeqJump {
        /// Epoch.
        epoch: u64,
        /// Sequence number of the message.
        seq: u64,
        /// Highest sequence number accepted.
        highest: u64,
        /// Largest number plausible at this receiver tick.
        max: u64,
    },
    /// Sequence number not above the highest accepted: a duplicate or a reordered older
    /// message, whose budget is already contained in the totals credited.
    #[error("already credited: sequence {seq} <= highest accepted {highest} in epoch {epoch}")]
    AlreadyCredited {
        /// Epoch.
        epoch: u64,
        /// Sequence number of the message.
        seq: u64,
        /// Highest sequence number accepted.
        highest: u64,
    },
    /// A running total is below what has already been credited from it: the sender's ledger
    /// cannot go backwards, so the message is corrupt or forged.
    #[error("{stream} total went backwards: {got} aJ < {credited} aJ already credited")]
    TotalBackwards {
        /// `credit` or `debit`.
        stream: &'static str,
        /// Total carried (aJ).
        got: i128,
        /// Already credited (aJ).
        credited: i128,
    },
    /// A total grew by more than `max_budget` per sequence number since the last accepted.
    #[error("{stream} total jumped by {delta} aJ over {steps} messages, at most {max} aJ allowed")]
    TotalJump {
        /// `credit` or `debit`.
        stream: &'static str,
        /// Growth (aJ).
        delta: i128,
        /// Sequence numbers covered.
        steps: u64,
        /// Allowed growth (aJ).
        max: i128,
    },
}

impl LedgerReject {
    /// A stable, machine-readable kind.
    pub const fn kind(&self) -> &'static str {
        match self {
            LedgerReject::StaleEpoch { .. } => "stale_epoch",
            LedgerReject::SessionBusy { .. } => "session_busy",
            LedgerReject::SeqJump { .. } => "seq_jump",
            LedgerReject::AlreadyCredited { .. } => "already_credited",
            LedgerReject::TotalBackwards { .. } => "total_backwards",
            LedgerReject::TotalJump { .. } => "total_jump",
        }
    }
}

/// A violation of the ledger invariant found by the sending side (never expected; a test and
/// the sequence process check it on every report).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LedgerViolation {
    /// The loop reports more than was ever sent.
    #[error("{stream}: loop credited {credited} aJ > {sent} aJ sent")]
    MoreThanSent {
        /// `credit` or `debit`.
        stream: &'static str,
        /// Reported by the loop (aJ).
        credited: i128,
        /// Sent so far (aJ).
        sent: i128,
    },
    /// The loop reports more than was sent up to the sequence number it reports.
    #[error("{stream}: loop credited {credited} aJ through sequence {seq}, more than the {sent} aJ the sender sent through it")]
    Mismatch {
        /// `credit` or `debit`.
        stream: &'static str,
        /// Sequence number reported.
        seq: u64,
        /// Reported (aJ).
        credited: i128,
        /// Sent through `seq` (aJ).
        sent: i128,
    },
    /// The loop reports a sequence number this sender never sent.
    #[error("loop reports sequence {seq}, only {sent} sent")]
    UnknownSequence {
        /// Reported.
        seq: u64,
        /// Messages sent.
        sent: u64,
    },
}

impl LedgerViolation {
    /// A stable, machine-readable kind.
    pub const fn kind(&self) -> &'static str {
        match self {
            LedgerViolation::MoreThanSent { .. } => "more_than_sent",
            LedgerViolation::Mismatch { .. } => "mismatch",
            LedgerViolation::UnknownSequence { .. } => "unknown_sequence",
        }
    }
}
