//! Robot models and the simulated physical system.
//!
//! [`MassDamper`] is used twice, with separate parameters: as the *robot model* inside the
//! energy estimator, and as the *physical system* (plant) in simulation — so that a mismatch
//! between model and reality (friction 3 Ns/m vs 1 Ns/m) is real.
//! [`Environment`] is the optional environment-model slot (paper Fig. 5).

mod environment;
mod mass_damper;
mod physical;

pub use environment::{Environment, WallContact};
pub use mass_damper::{Integrator, MassDamper, MassDamperParams};
pub use physical::{FreeSpace, PhysicalSystem};
