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
        /// The parameter of a [`ScenarioConfig`](crate::ScenarioConfig), as data (`None` for
        /// a component built on its own).
        param: Option<crate::config::ParamKey>,
    },
    /// A configuration value is outside its range in [`limits`](crate::limits) (construction
    /// time).
    #[error("parameter `{name}` = {} {} is out of range: expected {limit}", crate::limits::Num(*.value), .limit.unit)]
    OutOfRange {
        /// Dotted path of the parameter, e.g. `tank.initial`.
        name: String,
        /// The rejected value.
        value: f64,
        /// The range it violates (its `key` is the model language's spelling).
        limit: &'static crate::limits::Limit,
        /// The parameter of a [`ScenarioConfig`](crate::ScenarioConfig), as data (`None` for
        /// a component built on its own).
        param: Option<crate::config::ParamKey>,
    },
    /// A finite signal entering a component at tick time is outside its range in
    /// [`limits`](crate::limits); the component's state is unchanged.
    #[error("{signal} = {} {} at degree of freedom {dof} in {component} is out of range: expected {limit}", crate::limits::Num(*.value), .limit.unit)]
    SignalOutOfRange {
        /// The component that rejected the signal.
        component: &'static str,
        /// Which signal.
        signal: &'static str,
        /// Index of the offending degree of freedom.
        dof: usize,
        /// The rejected value.
        value: f64,
        /// The range.
        limit: &'static crate::limits::Limit,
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
    /// The configuration parameter this error is about, as data: its block, key, waypoint and
    /// degree of freedom (front ends map it to a keyword or a place in a file with it).
    pub const fn param(&self) -> Option<&crate::config::ParamKey> {
        match self {
            Error::InvalidParameter { param, .. } | Error::OutOfRange { param, .. } => {
                param.as_ref()
            }
            _ => None,
        }
    }

    /// A stable, machine-readable kind for this error.
    pub const fn kind(&self) -> &'static str {
        match self {
            Error::InvalidParameter { .. } => "invalid_parameter",
            Error::OutOfRange { .. } => "out_of_range",
            Error::SignalOutOfRange { .. } => "signal_out_of_range",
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
            param: None,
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
            param: None,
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
            param: None,
        })
    }
}

/// Check every component of a signal against a run-time range (a NaN is reported as
/// non-finite, a finite value out of range as [`Error::SignalOutOfRange`]). Costs what a
/// finiteness check costs when every value is in range.
#[inline]
pub(crate) fn check_signal_range<const N: usize>(
    component: &'static str,
    signal: &'static str,
    v: &[f64; N],
    limit: &'static crate::limits::Limit,
) -> Result<()> {
    for (dof, x) in v.iter().enumerate() {
        if !in_signal_range(*x, limit) {
            return Err(signal_error(component, signal, dof, *x, limit));
        }
    }
    Ok(())
}

/// Whether [`check_signal_range`] accepts the value `x` (finite and within `limit`'s closed
/// range): the one test, also used by the batch kernel (`crate::batch`) to know which lanes the
/// system refuses.
#[inline(always)]
pub(crate) fn in_signal_range(x: f64, limit: &crate::limits::Limit) -> bool {
    x >= limit.min && x <= limit.max
}

#[cold]
fn signal_error(
    component: &'static str,
    signal: &'static str,
    dof: usize,
    value: f64,
    limit: &'static crate::limits::Limit,
) -> Error {
    if value.is_finite() {
        Error::SignalOutOfRange {
            component,
            signal,
            dof,
            value,
            limit,
        }
    } else {
        Error::NonFiniteSignal {
            component,
            signal,
            dof,
        }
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
