//! The loop controller (paper section 5.3): a control law plus an energy observer.

mod law;
mod loop_controller;
mod pid;
mod velocity_law;

pub use law::ControlLaw;
pub use loop_controller::{LoopController, LoopOutput};
pub(crate) use pid::PidDof;
pub use pid::{Pid, PidGains};
pub use velocity_law::VelocityLaw;
