//! Range checks on what crosses the link.

use crate::codec::{Down, PortKind, Up};
use crate::error::WireError;

/// Limits a message must respect to be acted on. Decoding already rejects NaN and infinity;
/// these bounds reject finite values a plan or robot of this model can never produce.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest |setpoint| and |position| (m).
    pub max_position: f64,
    /// Largest |ΔH_budget| of one quantum (J).
    pub max_budget: f64,
    /// Largest |force| reported (N), on a force/position port.
    pub max_force: f64,
    /// Largest |velocity| reported as steering (m/s), on a velocity/momentum port.
    pub max_velocity: f64,
    /// Largest energy withheld unpaid a state report may carry (J, `Up::unpaid_aj`).
    pub max_unpaid: f64,
}

impl Default for Limits {
    /// 1 km, 1 J per tick, 10 kN, 1 km/s: far beyond the paper's cart (≈0.05 J per tick at most), still
    /// small enough that a forged message cannot fill the tank. 1 MJ withheld unpaid: the
    /// paper's friction fault with the passivity limiter on withholds 43 J unpaid in its 1 s
    /// plan, so this is hours of a far larger fault.
    fn default() -> Self {
        Self {
            max_position: 1e3,
            max_budget: 1.0,
            max_force: 1e4,
            max_velocity: 1e3,
            max_unpaid: 1e6,
        }
    }
}

fn bound(field: &'static str, index: usize, value: f64, max: f64) -> Result<(), WireError> {
    if value.abs() <= max {
        Ok(())
    } else {
        Err(WireError::OutOfRange {
            field,
            index,
            value,
            max,
        })
    }
}

impl Limits {
    /// Check that every limit is a finite number > 0; the error names the first bad one.
    pub fn validate(&self) -> Result<(), WireError> {
        for (field, v) in [
            ("max_position", self.max_position),
            ("max_budget", self.max_budget),
            ("max_force", self.max_force),
            ("max_velocity", self.max_velocity),
            ("max_unpaid", self.max_unpaid),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(WireError::OutOfRange {
                    field,
                    index: 0,
                    value: v,
                    max: f64::MAX,
                });
            }
        }
        Ok(())
    }

    /// Largest budget quantum in attojoules (rounded up).
    pub fn max_budget_aj(&self) -> i128 {
        (self.max_budget * 1e18).ceil() as i128
    }

    /// Setpoints within ±`max_position`, budget within ±`max_budget`.
    pub fn check_down<const N: usize>(&self, d: &Down<N>) -> Result<(), WireError> {
        for (i, x) in d.setpoint.iter().enumerate() {
            bound("setpoint", i, *x, self.max_position)?;
        }
        bound("dh_budget", 0, d.dh_budget, self.max_budget)
    }

    /// Positions within ±`max_position`; the steering within ±`max_force` (a force) or
    /// ±`max_velocity` (a velocity), as the message's port says; the energy withheld unpaid
    /// within `max_unpaid` (decoding already refused a negative one).
    pub fn check_up<const N: usize>(&self, u: &Up<N>) -> Result<(), WireError> {
        for (i, x) in u.position.iter().enumerate() {
            bound("position", i, *x, self.max_position)?;
        }
        for (i, x) in u.law_position.iter().enumerate() {
            bound("law_position", i, *x, self.max_position)?;
        }
        let (field, max) = match u.port {
            PortKind::ForcePosition => ("force", self.max_force),
            PortKind::VelocityMomentum => ("velocity", self.max_velocity),
        };
        for (i, f) in u.steering.iter().enumerate() {
            bound(field, i, *f, max)?;
        }
        // in attojoules, as the field is
        bound(
            "unpaid_aj",
            0,
            u.unpaid_aj as f64,
            self.max_unpaid * easc_core::energy::ATTOJOULES_PER_JOULE,
        )
    }
}
