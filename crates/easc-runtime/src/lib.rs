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
//! - [`mod@replay`]: feeds recorded feedback through a fresh energy observer and checks E_tank bit
//!   for bit.
//! - [`cli`]: clap argument structs and functions for the `easc` command.
//!
//! ```
//! use easc_core::{PaperScenario, ScenarioConfig};
//! use easc_runtime::{record_simulation, replay, run_scenario, ExecutorConfig};
//! let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
//! // a plain simulation, recorded to MCAP and replayed bit for bit
//! let path = std::env::temp_dir().join(format!("easc-doc-{}.mcap", std::process::id()));
//! let (_trace, summary, _messages) = record_simulation(&cfg, &path).unwrap();
//! let r = replay(&path).unwrap();
//! assert!(r.exact());
//! assert_eq!(r.e_tank_replayed.to_bits(), summary.e_tank_final.to_bits());
//! // 0.1 s against the wall clock: loop at 1 kHz, EaSC at 100 Hz, simulated plant
//! let ex = ExecutorConfig {
//!     loop_period_ns: 1_000_000,
//!     divider: 10,
//!     duration_s: 0.1,
//!     ..ExecutorConfig::default()
//! };
//! let (report, _plant) = run_scenario(&cfg, &ex).unwrap();
//! // every release is run or skipped, never lost
//! assert_eq!(report.loop_stats.ticks_run + report.loop_stats.ticks_skipped, 101);
//! # std::fs::remove_file(&path).ok();
//! ```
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
    run_layers, run_realtime, run_scenario, ExecutorConfig, FaultPlan, RunReport, SafeBehaviour,
    ThreadHooks,
};
pub use hardware::{HardwareInterface, SimulatedPlant, Stamped, VelocitySourcePlant};
pub use replay::{replay, ReplayReport};
pub use rt::RtSettings;
pub use simulation::{record_simulation, record_simulation_multi_rate};
