//! The paper's two layers (Fig. 3 and 4) and the two messages between them — the one control
//! stack every host runs.
//!
//! ```text
//!        ┌──────────────── SequenceLayer (EaSC) ────────────────┐
//!        │ setpoint computing + adaptation ── energy estimator   │
//!        └──────────┬───────────────────────────────▲────────────┘
//!          Down: sp(k), ΔH_budget(k) [aJ]     Up: Fb(k), E_kin, E_pot, E_tank
//!        ┌──────────▼───────────────────────────────┴────────────┐
//!        │ LoopLayer: control law + energy observer (tank)       │
//!        │            + watchdog + safe behaviour                │
//!        └──────────┬───────────────────────────────▲────────────┘
//!              steering St(k)                  feedback Fb(k)
//!        ┌──────────▼───────────────────────────────┴────────────┐
//!        │ physical system (simulated, or real hardware)          │
//!        └────────────────────────────────────────────────────────┘
//! ```
//!
//! A host owns the clock, the transport of the two messages (a function call, a lock-free
//! queue, a network link) and the physical system or the hardware; it does not compute a
//! setpoint, credit energy, run a watchdog or summarise a run itself. See
//! `docs/architecture.md`.

mod detector;
mod loop_layer;
mod passivity;
mod reaction;
mod sequence_layer;

pub use detector::{Detector, Event, EventKind, Events, EVENT_CAPACITY};

pub use loop_layer::{LoopCounters, LoopLayer, LoopParams, TripCause};
pub use passivity::{Limited, PassivityParams};
pub use reaction::Reaction;
pub use sequence_layer::SequenceLayer;

/// Down the stack (Fig. 4, EaSC → loop controller): the setpoint of one loop tick and the
/// energy budget that pays for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Down<const N: usize> {
    /// Loop tick the setpoint is for (tick 0 at t = 0).
    pub tick: u64,
    /// `sp(k)`: position setpoint [m].
    pub setpoint: [f64; N],
    /// Setpoint velocity d sp/dt [m/s] (time scaling included).
    pub setpoint_velocity: [f64; N],
    /// `ΔH_budget(k)`, exactly, in attojoules (1e-18 J): what the tank books, to the attojoule.
    pub budget_aj: i128,
    /// `ΔH_budget(k)` [J] as the estimator computed it, for records and reports only (the
    /// sequence layer sets `budget_aj = to_attojoules(dh_budget)`; a joule value converted
    /// back from attojoules can differ in its last bits, so records keep this one).
    pub dh_budget: f64,
    /// Position of the robot model in the estimator [m] (for records).
    pub x_model: [f64; N],
    /// Time-scaling rate in use (1 = nominal).
    pub rate: f64,
    /// Nominal time reached on the plan [s].
    pub tau: f64,
    /// The budget window is open (the plan has not reached its end).
    pub in_window: bool,
}

impl<const N: usize> Default for Down<N> {
    fn default() -> Self {
        Self {
            tick: 0,
            setpoint: [0.0; N],
            setpoint_velocity: [0.0; N],
            budget_aj: 0,
            dh_budget: 0.0,
            x_model: [0.0; N],
            rate: 1.0,
            tau: 0.0,
            in_window: true,
        }
    }
}

impl<const N: usize> Down<N> {
    /// A down message whose budget is `dh_budget` joules (booked as `to_attojoules(dh_budget)`).
    pub fn with_budget(mut self, dh_budget: f64) -> Self {
        self.budget_aj = crate::energy::to_attojoules(dh_budget);
        self.dh_budget = dh_budget;
        self
    }
}

/// Up the stack (Fig. 4, loop controller → EaSC): feedback and energy state after one loop
/// tick.
// The fields are laid out (`repr(C)`, in this order) so that no two that a host copies together
// into one record (`TickRecord`: steering, ΔH_budget, ΔH_ex, E_tank, E_kin, E_pot; the sequence
// layer's feedback: position, steering, E_kin, E_pot, E_tank) lie next to each other: the
// compiler would read such a pair back with one 16-byte load right after the tick's two 8-byte
// stores, which the store buffer cannot forward (a stall of about a dozen cycles per pair).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Up<const N: usize> {
    /// Loop tick.
    pub tick: u64,
    /// `ΔH_ex(k)` [J] (eq. 4).
    pub dh_ex: f64,
    /// `Fb_rbt`: the port's feedback (position [m] or momentum [N·s]).
    pub feedback: [f64; N],
    /// `E_tank(k)` [J] (eq. 5).
    pub e_tank: f64,
    /// The setpoint the law used this tick [m] (the held one in safe behaviour).
    pub setpoint: [f64; N],
    /// `E_kin` [J].
    pub e_kin: f64,
    /// `ΔH_budget` booked this tick, exactly [aJ] (what a recording or a link must carry for
    /// the ledger to be reproduced: above 2^51 aJ the joules no longer name one count).
    pub budget_aj: i128,
    /// `E_pot` [J].
    pub e_pot: f64,
    /// The robot position the control law believes in [m] (the feedback on a force/position
    /// port).
    pub position: [f64; N],
    /// `ΔH_budget` booked this tick [J]: the sum of the offered messages' joule values (the
    /// tank booked their exact attojoules).
    pub dh_budget: f64,
    /// A setpoint for this very tick had arrived.
    pub fresh: bool,
    /// The safe behaviour is active (watchdog, stall or deadline policy).
    pub safe: bool,
    /// `Fb_LC`: the steering computed this tick, held over the next interval (force [N] or
    /// velocity [m/s]).
    pub steering: [f64; N],
    /// The energy balance the sequence layer's detector watches [J]: `E_tank(k)` less the
    /// energy the passivity limiter withheld that the tank could not have paid, summed up to
    /// this tick (`e_tank` less [`LoopCounters::unpaid_aj`] in joules, the loop layer's exact
    /// count), so `≤ e_tank`; `e_tank` itself, bit for bit, without the limiter. The limiter
    /// keeps `E_tank` at its floor, so a robot that asks for more than its budget (a fault, a
    /// setpoint the plan did not pay for) no longer drains the tank: this is the deficit the
    /// tank would show (see `layers/detector.rs`).
    pub e_balance: f64,
}

impl<const N: usize> Default for Up<N> {
    fn default() -> Self {
        Self {
            tick: 0,
            feedback: [0.0; N],
            position: [0.0; N],
            steering: [0.0; N],
            dh_ex: 0.0,
            dh_budget: 0.0,
            budget_aj: 0,
            e_kin: 0.0,
            e_pot: 0.0,
            e_tank: 0.0,
            setpoint: [0.0; N],
            fresh: false,
            safe: false,
            e_balance: 0.0,
        }
    }
}
