//! The energy observer and its parts (paper section 5.3, eq. 3–5).
//!
//! - [`EnergySampler`]: a pass-through that computes the energy quantum of a power port per
//!   tick (eq. 3 in the estimator, eq. 4 in the loop controller) and never alters the signals.
//! - [`EnergyTank`]: the memory element of eq. 5, with exact integer accounting.
//! - [`EnergyObserver`]: sampling + tank, the loop controller's half of the energy bookkeeping.

mod battery;
mod observer;
mod sampling;
pub(crate) mod tank;

pub use battery::{Battery, BatteryParams, BatteryTotals};
pub use observer::{EnergyObserver, ObserverOutput};
pub(crate) use sampling::quantum;
pub use sampling::EnergySampler;
pub use tank::{
    to_attojoules, to_joules, EnergyTank, TankFault, TankSnapshot, ATTOJOULES_PER_JOULE,
};
