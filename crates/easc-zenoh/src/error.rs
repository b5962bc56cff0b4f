//! Errors of the distributed runtime.

use std::path::PathBuf;

/// Everything that can stop a node.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    /// The scenario or model cannot be used.
    #[error("scenario: {0}")]
    Scenario(#[from] easc_core::Error),
    /// The model file does not load.
    #[error("model {path}: {message}")]
    Model {
        /// The file.
        path: PathBuf,
        /// The loader's diagnostics.
        message: String,
    },
    /// A configuration value is out of its domain.
    #[error("invalid option `{name}` = {value}: expected {expected}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// The value given.
        value: String,
        /// What would be valid.
        expected: &'static str,
    },
    /// Zenoh refused to open a session, declare an entity or send.
    #[error("zenoh {what}: {message}")]
    Zenoh {
        /// What was attempted.
        what: &'static str,
        /// Zenoh's message.
        message: String,
    },
    /// The peer stopped talking.
    #[error("no {what} received for {waited_ms} ms (timeout {timeout_ms} ms)")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// How long (ms).
        waited_ms: u64,
        /// The timeout (ms).
        timeout_ms: u64,
    },
    /// The loop reported a ledger that violates the invariant (never expected).
    #[error("ledger invariant violated: {0}")]
    Ledger(#[from] easc_wire::LedgerViolation),
    /// Reading or writing a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Stopped by SIGTERM/SIGINT before the end of the plan (the report was written).
    #[error("{what} interrupted by a signal after {ticks} ticks (report and outputs written)")]
    Interrupted {
        /// Which node.
        what: &'static str,
        /// Ticks run.
        ticks: u64,
    },
    /// A child process of `launch` failed.
    #[error("{role} process: {message}")]
    Child {
        /// `sequence` or `loop`.
        role: &'static str,
        /// What happened.
        message: String,
    },
}

impl NetError {
    /// A stable, machine-readable kind.
    pub fn kind(&self) -> &'static str {
        match self {
            NetError::Scenario(_) => "scenario",
            NetError::Model { .. } => "model",
            NetError::InvalidOption { .. } => "invalid_option",
            NetError::Zenoh { .. } => "zenoh",
            NetError::Timeout { .. } => "timeout",
            NetError::Ledger(_) => "ledger",
            NetError::Io { .. } => "io",
            NetError::Child { .. } => "child",
            NetError::Interrupted { .. } => "interrupted",
        }
    }

    pub(crate) fn zenoh(what: &'static str, e: impl std::fmt::Display) -> Self {
        NetError::Zenoh {
            what,
            message: e.to_string(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        NetError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias.
pub type Result<T, E = NetError> = core::result::Result<T, E>;
