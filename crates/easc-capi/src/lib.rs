//! # easc-capi — the C ABI of easc
//!
//! A C or C++ host (a ros2_control controller, a robot vendor's real-time loop) embeds the
//! paper's two layers through this ABI: the core's [`LoopLayer`](easc_core::layers::LoopLayer)
//! (control law + energy observer + tank + watchdog and safe behaviour) and
//! [`SequenceLayer`](easc_core::layers::SequenceLayer) (the EaSC), built from a model file or a
//! built-in configuration by the core's `system::Components`, exactly as every other host
//! builds them. This crate only moves values across the ABI; the tick, the crediting, the
//! watchdog and the safe behaviour are the core's.
//!
//! Conventions (see `docs/capi.md` and the generated header `include/easc.h`):
//!
//! - Handles are opaque pointers ([`EascModel`], [`EascLoop`], [`EascSequence`]), created by a
//!   `*_new`/`easc_model_*` function into an out-pointer and released by their `*_free`.
//!   A handle is used by one thread at a time; the two layer handles are independent of each
//!   other (a host may run them on two threads).
//! - The degrees of freedom are chosen at run time (the model's `dimension`, one of
//!   `easc_core::SUPPORTED_DIMENSIONS`). The messages [`EascDown`] and [`EascUp`] are plain
//!   structs with fixed arrays of [`EASC_MAX_DOF`] entries and a `dof` field; entries past
//!   `dof` are zero on output and ignored on input. Signals into a tick (the feedback) are a
//!   pointer and a length, which must equal the handle's DOF.
//! - Every function returns an [`EascStatus`]; on an error the function changed nothing, and
//!   [`easc_last_error`] gives a message naming the function, the argument and the place
//!   (degree of freedom, parameter, file:line:col). No panic crosses the ABI: each entry point
//!   catches one, reports [`EascStatus::Internal`] and poisons the handle it was working on.
//! - Nothing allocates per tick: the tick-time functions (`easc_loop_offer`, `easc_loop_tick`,
//!   `easc_sequence_feedback`, `easc_sequence_next`, `easc_sequence_burst`) allocate nothing,
//!   on success or on an error (the last error is a fixed per-thread buffer).
#![warn(missing_docs)]

mod error;
mod layers;
mod message;
mod model;

pub use error::{easc_last_error, easc_status_name, EascStatus};
pub use layers::*;
pub use message::{
    easc_attojoules_to_joules, easc_joules_to_attojoules, EascAttojoules, EascDown, EascLoopState,
    EascUp,
};
pub use model::*;

/// Largest number of degrees of freedom: the length of the arrays in `EascDown` and
/// `EascUp` (`easc_core::MAX_DIMENSION`).
pub const EASC_MAX_DOF: usize = 12;
const _: () = assert!(EASC_MAX_DOF == easc_core::MAX_DIMENSION);

/// The largest number of degrees of freedom the library supports (equals `EASC_MAX_DOF` of
/// the header it was built with; a host checks this against its header at start-up).
#[no_mangle]
pub extern "C" fn easc_max_dof() -> u32 {
    EASC_MAX_DOF as u32
}

/// Whether `dof` degrees of freedom are supported (1 to `EASC_MAX_DOF`).
#[no_mangle]
pub extern "C" fn easc_dof_supported(dof: u32) -> bool {
    easc_core::dimensions::is_supported(dof as usize)
}
