//! Errors of the core crate.
//!
//! Construction-time errors ([`Error::InvalidParameter`]) name the parameter, the offending value
//! and what would be valid. Tick-time errors ([`Error::NonFiniteSignal`], [`Error::NonFiniteEnergy`])
//! carry only `'static` data, so raising one on the hot path allocates nothing; a component that
//! returns one has left its state exactly as it was before the call (no energy is created or lost
//! by a fault).

/// Everything that can go wrong in `easc-core`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of its domain (construction time).
    #[error("invalid parameter `{name}` = {value}: expected {expected}")]
    InvalidParameter {
        /// Dotted path of the parameter, e.g. `plant.mass[0]`.
        name: String,
        /// The rejected value, formatted.
        value: String,
        /// What would be valid, e.g. `a finite number > 0 [kg]`.
        expected: &'static str,
    },
    /// A signal entering a component at tick time is NaN or infinite.
    #[error("non-finite {signal} signal at degree of freedom {dof} in {component}")]
    NonFiniteSignal {
        /// The component that rejected the signal.
        component: &'static str,
        /// Which signal (e.g. `feedback`, `steering`, `setpoint`).
        signal: &'static str,
        /// Index of the offending degree of freedom.
        dof: usize,
    },
    /// An energy quantum is NaN or infinite.
    #[error("non-finite energy quantum `{what}` ({value}) offered to {component}")]
    NonFiniteEnergy {
        /// The component that rejected the quantum.
        component: &'static str,
        /// Which quantum (`dH_budget` or `dH_ex`).
        what: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A run, buffer or file would not fit in the memory or disk available, or exceeds a stated
    /// limit; refused before anything is allocated or written.
    #[error("{what} needs an estimated {estimate} bytes, more than the limit of {limit} bytes ({limit_source})")]
    TooLarge {
        /// What was asked for, e.g. `the in-memory trace of 100000001 ticks`.
        what: String,
        /// Estimated size [bytes].
        estimate: u64,
        /// The limit it exceeds [bytes].
        limit: u64,
        /// Where the limit comes from, e.g. `memory available to this process`.
        limit_source: &'static str,
    },
}

impl Error {
    /// A stable, machine-readable kind for this error.
    pub const fn kind(&self) -> &'static str {
        match self {
            Error::InvalidParameter { .. } => "invalid_parameter",
            Error::NonFiniteSignal { .. } => "non_finite_signal",
            Error::NonFiniteEnergy { .. } => "non_finite_energy",
            Error::TooLarge { .. } => "too_large",
        }
    }
}

/// Result alias of the core crate.
pub type Result<T, E = Error> = core::result::Result<T, E>;

/// Reject a parameter that is not finite and strictly positive.
pub(crate) fn positive(name: impl FnOnce() -> String, v: f64, unit: &'static str) -> Result<f64> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidParameter {
            name: name(),
            value: format!("{v}"),
            expected: unit,
        })
    }
}

/// Reject a parameter that is not finite and non-negative.
pub(crate) fn non_negative(
    name: impl FnOnce() -> String,
    v: f64,
    unit: &'static str,
) -> Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(Error::InvalidParameter {
            name: name(),
            value: format!("{v}"),
            expected: unit,
        })
    }
}

/// Reject a parameter that is not finite.
pub(crate) fn finite(name: impl FnOnce() -> String, v: f64, unit: &'static str) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::InvalidParameter {
            name: name(),
            value: format!("{v}"),
            expected: unit,
        })
    }
}

/// Check every component of a signal; name the first non-finite one.
#[inline]
pub(crate) fn check_signal<const N: usize>(
    component: &'static str,
    signal: &'static str,
    v: &[f64; N],
) -> Result<()> {
    for (dof, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::NonFiniteSignal {
                component,
                signal,
                dof,
            });
        }
    }
    Ok(())
}
