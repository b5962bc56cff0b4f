//! # easc-runtime — real-time execution, recording and replay for easc
//!
//! - [`HardwareInterface`]: the physical side a robot driver implements (read feedback, write
//!   steering, with timestamps; generic over the power-port causality). [`SimulatedPlant`] is
//!   the easc-core mass–damper running against the wall clock.
//! - [`executor`]: the loop controller and the EaSC as two threads on absolute-time schedules
//!   (`clock_nanosleep(TIMER_ABSTIME)`), multi-rate (the EaSC computes the next `divider`
//!   setpoints and budgets per sequence tick), connected by preallocated lock-free SPSC queues;
//!   opt-in `SCHED_FIFO`, `mlockall`, CPU affinity; timing statistics; deadline-miss policy;
//!   watchdog with a safe behaviour. See `docs/realtime.md`.
//! - [`record`]: MCAP recording fed off the real-time threads through bounded queues, reading
//!   back, `log summary`, `log export --csv`. See `docs/recording.md`.
//! - [`replay`]: feeds recorded feedback through a fresh energy observer and checks E_tank bit
//!   for bit.
//! - [`cli`]: clap argument structs and functions for the `easc` command.
#![warn(missing_docs)]

pub mod cli;
pub mod clock;
mod error;
pub mod executor;
pub mod hardware;
pub mod record;
pub mod replay;
pub mod rt;
pub mod simulation;
pub mod stats;

pub use error::{HardwareError, Result, RuntimeError};
pub use executor::{
    run_realtime, run_scenario, ExecutorConfig, FaultPlan, RunReport, SafeBehaviour, ThreadHooks,
};
pub use hardware::{HardwareInterface, SimulatedPlant, Stamped, VelocitySourcePlant};
pub use replay::{replay, ReplayReport};
pub use rt::RtSettings;
pub use simulation::record_simulation;
