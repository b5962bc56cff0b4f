//! The two messages between the layers (the core's `Down` and `Up`) and the loop layer's
//! counters, as `#[repr(C)]` structs with fixed arrays of `EASC_MAX_DOF` entries.

use crate::error::Fail;
use crate::EASC_MAX_DOF;
use easc_core::control::ControlLaw;
use easc_core::layers::{Down, LoopLayer, TripCause, Up};

/// An exact energy in attojoules (1e-18 J), a signed 128-bit integer in two halves:
/// value = `hi` · 2^64 + `lo` (two's complement; `hi` = -1, `lo` = 2^64 - 5 is -5 aJ).
/// `easc_attojoules_to_joules` converts one to joules.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EascAttojoules {
    /// Low 64 bits.
    pub lo: u64,
    /// High 64 bits, signed.
    pub hi: i64,
}

impl From<i128> for EascAttojoules {
    fn from(v: i128) -> Self {
        Self {
            lo: v as u64,
            hi: (v >> 64) as i64,
        }
    }
}

impl From<EascAttojoules> for i128 {
    fn from(a: EascAttojoules) -> Self {
        ((a.hi as i128) << 64) | a.lo as i128
    }
}

/// Down the stack (sequence layer → loop layer): the setpoint of one loop tick and the energy
/// budget that pays for it (the core's `easc_core::layers::Down`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EascDown {
    /// Loop tick the setpoint is for (tick 0 at t = 0).
    pub tick: u64,
    /// Degrees of freedom of the arrays below (entries past it are zero / ignored).
    pub dof: u32,
    /// 1 while the budget window is open (the plan has not reached its end), else 0.
    pub in_window: u8,
    /// `sp(k)`: position setpoint [m].
    pub setpoint: [f64; EASC_MAX_DOF],
    /// Setpoint velocity [m/s].
    pub setpoint_velocity: [f64; EASC_MAX_DOF],
    /// Position of the robot model in the energy estimator [m] (for records).
    pub x_model: [f64; EASC_MAX_DOF],
    /// `ΔH_budget(k)`, exactly: what the tank books.
    pub budget_aj: EascAttojoules,
    /// `ΔH_budget(k)` [J] as the estimator computed it (for records; must be finite).
    pub dh_budget: f64,
    /// Time-scaling rate in use (1 = nominal).
    pub rate: f64,
    /// Nominal time reached on the plan [s].
    pub tau: f64,
}

/// Up the stack (loop layer → sequence layer): feedback and energy state after one loop tick
/// (the core's `easc_core::layers::Up`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EascUp {
    /// Loop tick.
    pub tick: u64,
    /// Degrees of freedom of the arrays below (entries past it are zero / ignored).
    pub dof: u32,
    /// 1 if a setpoint for this very tick had arrived, else 0.
    pub fresh: u8,
    /// 1 while the safe behaviour is active (watchdog, stall, deadline policy), else 0.
    pub safe: u8,
    /// `Fb(k)`: the feedback (position [m]).
    pub feedback: [f64; EASC_MAX_DOF],
    /// The robot position the control law believes in [m].
    pub position: [f64; EASC_MAX_DOF],
    /// `St(k)`: the steering to hold over the next interval (force [N]).
    pub steering: [f64; EASC_MAX_DOF],
    /// The setpoint the law used this tick [m].
    pub setpoint: [f64; EASC_MAX_DOF],
    /// `ΔH_ex(k)` [J] (eq. 4).
    pub dh_ex: f64,
    /// `ΔH_budget` booked this tick [J].
    pub dh_budget: f64,
    /// `ΔH_budget` booked this tick, exactly.
    pub budget_aj: EascAttojoules,
    /// `E_kin` [J] (estimated by the loop layer).
    pub e_kin: f64,
    /// `E_pot` [J] (in the control law).
    pub e_pot: f64,
    /// `E_tank(k)` [J] (eq. 5).
    pub e_tank: f64,
    /// Σ energy the passivity limiter withheld that the tank could not have paid, up to this
    /// tick [J] (≥ 0; 0 without the limiter, so a zeroed message is right for a loop without
    /// one). The sequence layer's detector watches `e_tank − unpaid` (the core's
    /// `Up::e_balance`); the exact count is `EascLoopState::unpaid_aj`.
    pub unpaid: f64,
}

/// What the loop layer counted, and its tank's exact ledger.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EascLoopState {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks run without a setpoint for that tick (outside the safe behaviour).
    pub starved: u64,
    /// Ticks run in the safe behaviour.
    pub safe_ticks: u64,
    /// Loop tick of the trip (valid when `tripped` is 1).
    pub trip_tick: u64,
    /// 1 once the safe behaviour was latched, else 0.
    pub tripped: u8,
    /// The cause of the trip: an `EascTripCause` (valid when `tripped` is 1).
    pub trip_cause: u32,
    /// 1 if the tank's ledger ever left its range and saturated, else 0.
    pub tank_fault: u8,
    /// `E_tank` now [J].
    pub e_tank: f64,
    /// `E_tank` now, exactly.
    pub tank_level_aj: EascAttojoules,
    /// Σ budget booked into the tank, exactly.
    pub tank_credited_aj: EascAttojoules,
    /// Σ energy exchanged out of the tank, exactly.
    pub tank_debited_aj: EascAttojoules,
    /// Σ budget that arrived in the safe behaviour and was discarded, exactly.
    pub discarded_aj: EascAttojoules,
    /// Budget offered and not booked yet (booked by the next tick), exactly.
    pub pending_aj: EascAttojoules,
    /// Σ energy the passivity limiter withheld that the tank could not have paid, exactly (0
    /// without the limiter).
    pub unpaid_aj: EascAttojoules,
}

/// The first `N` entries of a message array.
#[inline]
fn take<const N: usize>(a: &[f64; EASC_MAX_DOF]) -> [f64; N] {
    let mut v = [0.0; N];
    v.copy_from_slice(&a[..N]);
    v
}

/// `v` into a message array, zero past `N`.
#[inline]
fn put<const N: usize>(v: &[f64; N]) -> [f64; EASC_MAX_DOF] {
    let mut a = [0.0; EASC_MAX_DOF];
    a[..N].copy_from_slice(v);
    a
}

/// Refuse a message of another DOF.
#[inline]
pub(crate) fn check_dof<const N: usize>(what: &'static str, dof: usize) -> Result<(), Fail> {
    match dof == N {
        true => Ok(()),
        false => Err(Fail::Dof {
            what,
            got: dof,
            expected: N,
        }),
    }
}

/// Refuse a non-finite entry of `v`, naming `what` and the DOF.
#[inline]
pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), Fail> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(dof) => Err(Fail::NonFinite { what, dof }),
        None => Ok(()),
    }
}

impl EascDown {
    pub(crate) fn from_core<const N: usize>(d: &Down<N>) -> Self {
        Self {
            tick: d.tick,
            dof: N as u32,
            in_window: d.in_window as u8,
            setpoint: put(&d.setpoint),
            setpoint_velocity: put(&d.setpoint_velocity),
            x_model: put(&d.x_model),
            budget_aj: d.budget_aj.into(),
            dh_budget: d.dh_budget,
            rate: d.rate,
            tau: d.tau,
        }
    }

    /// The core message, for a handle of `N` DOF (a message of another DOF is refused; the
    /// loop layer range-checks the setpoint and the joule value itself).
    pub(crate) fn checked<const N: usize>(&self) -> Result<Down<N>, Fail> {
        check_dof::<N>("down.dof", self.dof as usize)?;
        Ok(Down {
            tick: self.tick,
            setpoint: take(&self.setpoint),
            setpoint_velocity: take(&self.setpoint_velocity),
            budget_aj: self.budget_aj.into(),
            dh_budget: self.dh_budget,
            x_model: take(&self.x_model),
            rate: self.rate,
            tau: self.tau,
            in_window: self.in_window != 0,
        })
    }
}

impl EascUp {
    pub(crate) fn from_core<const N: usize>(u: &Up<N>) -> Self {
        Self {
            tick: u.tick,
            dof: N as u32,
            fresh: u.fresh as u8,
            safe: u.safe as u8,
            feedback: put(&u.feedback),
            position: put(&u.position),
            steering: put(&u.steering),
            setpoint: put(&u.setpoint),
            dh_ex: u.dh_ex,
            dh_budget: u.dh_budget,
            budget_aj: u.budget_aj.into(),
            e_kin: u.e_kin,
            e_pot: u.e_pot,
            e_tank: u.e_tank,
            unpaid: u.e_tank - u.e_balance,
        }
    }

    /// The core message, for a handle of `N` DOF. The fields the sequence layer reads
    /// (position, steering, energies) must be finite: a NaN from a host's transport is refused
    /// before it reaches the estimator.
    pub(crate) fn checked<const N: usize>(&self) -> Result<Up<N>, Fail> {
        check_dof::<N>("up.dof", self.dof as usize)?;
        let u = Up {
            tick: self.tick,
            feedback: take(&self.feedback),
            position: take(&self.position),
            steering: take(&self.steering),
            dh_ex: self.dh_ex,
            dh_budget: self.dh_budget,
            budget_aj: self.budget_aj.into(),
            e_kin: self.e_kin,
            e_pot: self.e_pot,
            e_tank: self.e_tank,
            setpoint: take(&self.setpoint),
            fresh: self.fresh != 0,
            safe: self.safe != 0,
            e_balance: if self.unpaid == 0.0 {
                self.e_tank
            } else {
                self.e_tank - self.unpaid
            },
        };
        check_finite("up.position", &u.position)?;
        check_finite("up.steering", &u.steering)?;
        check_finite("up.e_kin", &[u.e_kin])?;
        check_finite("up.e_pot", &[u.e_pot])?;
        check_finite("up.e_tank", &[u.e_tank])?;
        check_finite("up.unpaid", &[self.unpaid])?;
        if self.unpaid < 0.0 {
            return Err(Fail::Negative {
                what: "up.unpaid",
                value: self.unpaid,
            });
        }
        Ok(u)
    }
}

impl EascLoopState {
    pub(crate) fn of<const N: usize, L: ControlLaw<N>>(lc: &LoopLayer<L, N>) -> Self {
        let c = lc.counters();
        let tank = lc.tank();
        let (tripped, trip_tick, cause) = match c.tripped {
            Some((k, cause)) => (1, k, cause),
            None => (0, 0, TripCause::Watchdog),
        };
        Self {
            ticks: c.ticks,
            starved: c.starved,
            safe_ticks: c.safe_ticks,
            trip_tick,
            tripped,
            trip_cause: crate::layers::EascTripCause::of(cause) as u32,
            tank_fault: lc.tank_fault().is_some() as u8,
            e_tank: tank.level(),
            tank_level_aj: tank.level_attojoules().into(),
            tank_credited_aj: tank.credited_attojoules().into(),
            tank_debited_aj: tank.debited_attojoules().into(),
            discarded_aj: c.discarded_aj.into(),
            pending_aj: lc.pending_aj().into(),
            unpaid_aj: c.unpaid_aj.into(),
        }
    }
}

/// An exact energy in joules (the core's `to_joules`: correctly rounded below 2^63 aJ).
#[no_mangle]
pub extern "C" fn easc_attojoules_to_joules(aj: EascAttojoules) -> f64 {
    easc_core::energy::to_joules(aj.into())
}

/// Joules to an exact energy in attojoules, as the sequence layer rounds a budget (the core's
/// `to_attojoules`; NaN gives 0, beyond the ledger's range saturates).
#[no_mangle]
pub extern "C" fn easc_joules_to_attojoules(joules: f64) -> EascAttojoules {
    easc_core::energy::to_attojoules(joules).into()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attojoules_round_trip_through_the_two_halves() {
        for v in [
            0i128,
            1,
            -1,
            -5,
            i64::MAX as i128 + 7,
            -(1i128 << 100) - 3,
            i128::MAX,
            i128::MIN,
        ] {
            let a = EascAttojoules::from(v);
            assert_eq!(i128::from(a), v, "{v}");
        }
        let m5 = EascAttojoules::from(-5i128);
        assert_eq!((m5.hi, m5.lo), (-1, u64::MAX - 4));
    }
}
