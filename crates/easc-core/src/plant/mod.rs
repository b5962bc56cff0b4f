//! Robot models and the simulated physical system.
//!
//! [`MassDamper`] is used twice, with separate parameters: as the *robot model* inside the
//! energy estimator, and as the *physical system* (plant) in simulation — so that a mismatch
//! between model and reality (friction 3 Ns/m vs 1 Ns/m) is real.
//! [`Environment`] is the optional environment-model slot (paper Fig. 5).
//!
//! Further physical systems plug into the same [`PhysicalSystem`] slot, one file each:
//! [`MassSpringDamper`] (force/position, with spring energy) and [`VelocitySource`]
//! (velocity/momentum, eq. 2). [`PlantKind`] names them as the model language does (its table
//! [`PLANT_TYPES`]) and builds an [`AnyPlant`] chosen at run time.

mod environment;
mod kind;
mod mass_damper;
mod mass_spring_damper;
mod noisy_sensor;
mod physical;
mod velocity_source;

pub use environment::{Environment, WallContact};
pub use kind::{
    AnyPlant, PlantKind, PlantType, RobotDescription, RobotParams, PLANT_TYPES, PLANT_TYPE_NAMES,
    ROBOTS, ROBOT_NAMES,
};
pub(crate) use mass_damper::Interval;
pub use mass_damper::{Integrator, MassDamper, MassDamperParams};
pub use mass_spring_damper::{MassSpringDamper, MassSpringDamperParams};
pub use noisy_sensor::NoisySensor;
pub use physical::{FreeSpace, PhysicalSystem};
pub use velocity_source::{VelocitySource, VelocitySourceParams};
