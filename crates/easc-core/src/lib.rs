//! # easc-core — energy-aware sequence control
//!
//! The components of Cobos Mendez et al., *On Structuring Energy-aware Sequence-control
//! Software* (RoSE'22), as plain, real-time-safe structs. Every per-tick method writes into
//! values the caller owns and allocates nothing, takes no lock and does no I/O.
//!
//! | paper                                   | here                                        |
//! |-----------------------------------------|---------------------------------------------|
//! | power ports, eq. 1 and 2                | [`ports`]: [`ForcePosition`], [`VelocityMomentum`] |
//! | energy sampling, eq. 3 / 4              | [`energy::EnergySampler`]                   |
//! | energy tank, eq. 5                      | [`energy::EnergyTank`]                      |
//! | energy observer (Fig. 3)                | [`energy::EnergyObserver`]                  |
//! | control law, loop controller (Fig. 3/7) | [`control::Pid`], [`control::LoopController`] |
//! | robot model, physical system            | [`plant::MassDamper`], [`plant::WallContact`] |
//! | energy estimator (Fig. 5/6)             | [`sequence::EnergyEstimator`]               |
//! | setpoint computing, adaptation (6.2)    | [`sequence::Trajectory`], [`sequence::Adaptation`] |
//! | EaSC (Fig. 3/4)                         | [`sequence::SequenceController`]            |
//! | use case (Fig. 7–10)                    | [`system::System`], [`ScenarioConfig::paper`] |
//! | configuration, by block (Fig. 3/4/7)    | [`config`]: [`ScenarioConfig`], [`config::PARAMS`] |
//!
//! ```
//! use easc_core::{simulate, PaperScenario, ScenarioConfig};
//! let (trace, summary) = simulate(&ScenarioConfig::paper(PaperScenario::Ideal)).unwrap();
//! assert_eq!(trace.len(), 3001);
//! // model = reality: the tank stays at zero while the budget flows ...
//! assert!(summary.e_tank_max_window.abs() < 1e-9);
//! // ... and rises when the cart brakes after the window (energy returned)
//! assert!(summary.energy_returned_after_window > 0.3);
//! ```
#![warn(missing_docs)]
// N-vector arithmetic indexes several arrays with one DOF index; iterator zips over four or
// five arrays would read worse and compile to the same code.
#![allow(clippy::needless_range_loop)]

pub mod batch;
pub mod config;
pub mod control;
pub mod dimensions;
pub mod energy;
mod error;
pub mod layers;
pub mod limits;
pub mod memory;
pub mod names;
pub mod plan;
pub mod plant;
pub mod policy;
pub mod ports;
pub mod sequence;
pub mod stack;
pub mod system;

pub use config::{PaperScenario, ScenarioConfig};
pub use dimensions::{AnyScenario, MAX_DIMENSION, MIN_DIMENSION, SUPPORTED_DIMENSIONS};
pub use error::{Error, Result};
pub use ports::{
    Causality, Force, ForcePosition, Momentum, Position, Quantity, Velocity, VelocityMomentum,
};
pub use system::{simulate, simulate_summary, Summary, SummaryBuilder, System, TickRecord};
