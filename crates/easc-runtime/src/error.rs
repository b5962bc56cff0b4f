//! Errors of the runtime crate.
//!
//! Every variant has a stable [`RuntimeError::kind`] code. Tick-time errors
//! ([`HardwareError`]) carry only `'static` data, so a driver can raise one on the hot path
//! without allocating.

use std::path::PathBuf;

/// A fault reported by a [`HardwareInterface`](crate::HardwareInterface) implementation.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum HardwareError {
    /// The device did not answer or reported an error code.
    #[error("hardware `{device}` failed to {operation}: code {code}")]
    Device {
        /// Device or driver name.
        device: &'static str,
        /// `read feedback` or `write steering`.
        operation: &'static str,
        /// Driver-specific error code.
        code: i32,
    },
    /// A signal going to or coming from the device is NaN or infinite.
    #[error("hardware `{device}`: non-finite {signal} at degree of freedom {dof}")]
    NonFinite {
        /// Device or driver name.
        device: &'static str,
        /// `feedback` or `steering`.
        signal: &'static str,
        /// Offending degree of freedom.
        dof: usize,
    },
}

impl HardwareError {
    /// Stable machine-readable kind.
    pub const fn kind(&self) -> &'static str {
        match self {
            HardwareError::Device { .. } => "hardware_device",
            HardwareError::NonFinite { .. } => "hardware_non_finite",
        }
    }
}

/// Everything that can go wrong in `easc-runtime`.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// An executor or recorder setting is out of its domain.
    #[error("invalid setting `{name}` = {value}: expected {expected}")]
    InvalidSetting {
        /// The setting, e.g. `loop_period`.
        name: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What would be valid.
        expected: &'static str,
    },
    /// Building the control components failed (an invalid scenario).
    #[error("invalid scenario: {0}")]
    Scenario(#[from] easc_core::Error),
    /// The hardware failed during a run; the run was stopped at `tick`.
    #[error("hardware fault at loop tick {tick}: {source}")]
    Hardware {
        /// Loop tick at which the fault occurred.
        tick: u64,
        /// The driver's error.
        source: HardwareError,
    },
    /// The loop controller rejected a signal during a run (e.g. non-finite feedback).
    #[error("loop controller fault at tick {tick}: {source}")]
    Control {
        /// Loop tick at which the fault occurred.
        tick: u64,
        /// The core's error.
        source: easc_core::Error,
    },
    /// A thread of the executor panicked or could not be started.
    #[error("executor thread `{thread}` failed: {detail}")]
    Thread {
        /// Thread name.
        thread: &'static str,
        /// What happened.
        detail: String,
    },
    /// Reading or writing a file failed.
    #[error("{operation} `{path}`: {detail}")]
    Io {
        /// What was attempted (`create recording`, `read recording`, `write csv`...).
        operation: &'static str,
        /// The file.
        path: PathBuf,
        /// The OS or library error.
        detail: String,
    },
    /// A recording is not a valid easc MCAP file.
    #[error("malformed recording `{path}`: {detail}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming topic/field and expected vs found.
        detail: String,
    },
}

impl RuntimeError {
    /// Stable machine-readable kind.
    pub fn kind(&self) -> &'static str {
        match self {
            RuntimeError::InvalidSetting { .. } => "invalid_setting",
            RuntimeError::Scenario(_) => "invalid_scenario",
            RuntimeError::Hardware { .. } => "hardware_fault",
            RuntimeError::Control { .. } => "control_fault",
            RuntimeError::Thread { .. } => "thread",
            RuntimeError::Io { .. } => "io",
            RuntimeError::Malformed { .. } => "malformed_recording",
        }
    }

    pub(crate) fn malformed(path: &std::path::Path, detail: impl Into<String>) -> Self {
        RuntimeError::Malformed {
            path: path.to_path_buf(),
            detail: detail.into(),
        }
    }

    pub(crate) fn io(
        operation: &'static str,
        path: &std::path::Path,
        e: impl std::fmt::Display,
    ) -> Self {
        RuntimeError::Io {
            operation,
            path: path.to_path_buf(),
            detail: e.to_string(),
        }
    }
}

/// Result alias of the runtime crate.
pub type Result<T, E = RuntimeError> = core::result::Result<T, E>;
