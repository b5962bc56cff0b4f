//! The loop controller (paper section 5.3): a control law plus an energy observer.

mod loop_controller;
mod pid;

pub use loop_controller::{LoopController, LoopOutput};
pub use pid::{Pid, PidGains};
