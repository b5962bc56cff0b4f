//! The battery and regeneration account of the loop layer (paper §6: the ≈0.7 J returned after
//! braking "can be used to recharge the mobile robot's battery through regenerative braking").
//!
//! Per tick, from the energy the loop exchanged with the robot, `ΔH_ex(k)` (eq. 4, rounded to
//! attojoules as the tank books it):
//!
//! - `ΔH_ex > 0` is **drawn** from the battery;
//! - `ΔH_ex < 0` is regenerated and **returned** to it, times the `efficiency` η ∈ (0, 1];
//! - the charge `c(k) = c(k−1) − drawn + η·regenerated` stays in `[0, capacity]`: a draw the
//!   charge cannot cover is counted as a **shortfall**, a return beyond the capacity as
//!   **spilled**.
//!
//! So `c = initial − Σ drawn + Σ returned + Σ shortfall − Σ spilled`, exactly in attojoules
//! (a test checks it). Allocates nothing.

use crate::config::ParamKey;
use crate::energy::{to_attojoules, to_joules};
use crate::error::Result;
use crate::limits::{BATTERY_CAPACITY, BATTERY_EFFICIENCY, BATTERY_INITIAL};

/// Settings of the battery account (`loop_controller.battery` in a model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryParams {
    /// The account is kept.
    pub enabled: bool,
    /// `capacity` [J], > 0.
    pub capacity: f64,
    /// `initial` charge [J], in `[0, capacity]`.
    pub initial: f64,
    /// `efficiency` of regeneration, in (0, 1].
    pub efficiency: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            enabled: false,
            capacity: 1000.0,
            initial: 1000.0,
            efficiency: 1.0,
        }
    }
}

impl BatteryParams {
    /// Check the values against the table of ranges (`loop_controller.battery.capacity`, …)
    /// and `initial ≤ capacity`.
    pub fn validate(&self) -> Result<()> {
        let [capacity, initial, efficiency] = &crate::config::BATTERY;
        for (p, limit, v) in [
            (capacity, &BATTERY_CAPACITY, self.capacity),
            (initial, &BATTERY_INITIAL, self.initial),
            (efficiency, &BATTERY_EFFICIENCY, self.efficiency),
        ] {
            if !limit.contains(v) {
                return Err(ParamKey::of(p).out_of_range(v, limit));
            }
        }
        if self.initial > self.capacity {
            return Err(ParamKey::of(initial).invalid(
                format!("{} J", self.initial),
                "a charge at most the battery's capacity (capacity) [J]",
            ));
        }
        Ok(())
    }
}

/// The account's state and totals, in attojoules.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    capacity: i128,
    charge: i128,
    efficiency: f64,
    drawn: i128,
    returned: i128,
    shortfall: i128,
    spilled: i128,
    initial: i128,
}

/// The totals of a [`Battery`], in joules.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BatteryTotals {
    /// Σ energy drawn [J].
    pub drawn: f64,
    /// Σ energy returned, after the efficiency [J].
    pub returned: f64,
    /// Charge now [J].
    pub remaining: f64,
    /// Σ draws the charge could not cover [J].
    pub shortfall: f64,
    /// Σ returns beyond the capacity [J].
    pub spilled: f64,
}

impl Battery {
    /// A battery from validated settings (see [`BatteryParams::validate`]).
    pub fn new(p: &BatteryParams) -> Result<Self> {
        p.validate()?;
        let initial = to_attojoules(p.initial);
        Ok(Self {
            capacity: to_attojoules(p.capacity),
            charge: initial,
            efficiency: p.efficiency,
            drawn: 0,
            returned: 0,
            shortfall: 0,
            spilled: 0,
            initial,
        })
    }

    /// Book one tick's exchange `ΔH_ex` [aJ].
    #[inline]
    pub fn book(&mut self, dh_ex_aj: i128) {
        if dh_ex_aj >= 0 {
            self.drawn += dh_ex_aj;
            let covered = dh_ex_aj.min(self.charge);
            self.shortfall += dh_ex_aj - covered;
            self.charge -= covered;
        } else {
            // one rounding per quantum (η·|ΔH_ex| to the attojoule); the sums stay exact
            let back = ((-dh_ex_aj) as f64 * self.efficiency).round() as i128;
            self.returned += back;
            let kept = back.min(self.capacity - self.charge);
            self.spilled += back - kept;
            self.charge += kept;
        }
    }

    /// Charge now [aJ].
    pub fn charge_aj(&self) -> i128 {
        self.charge
    }

    /// The totals in joules.
    pub fn totals(&self) -> BatteryTotals {
        BatteryTotals {
            drawn: to_joules(self.drawn),
            returned: to_joules(self.returned),
            remaining: to_joules(self.charge),
            shortfall: to_joules(self.shortfall),
            spilled: to_joules(self.spilled),
        }
    }

    /// `initial − drawn + returned + shortfall − spilled − charge` [aJ]: zero, always.
    pub fn imbalance_aj(&self) -> i128 {
        self.initial - self.drawn + self.returned + self.shortfall - self.spilled - self.charge
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(capacity: f64, initial: f64, efficiency: f64) -> BatteryParams {
        BatteryParams {
            enabled: true,
            capacity,
            initial,
            efficiency,
        }
    }

    #[test]
    fn closed_form_draw_and_return() {
        // 10 J battery at 5 J, η = 0.75: draw 2 J, return 4 J regenerated → +3 J; draw 9 J → 0
        // with a 3 J shortfall... then return 40 J → 30 J, 10 J kept, 20 J spilled
        let mut b = Battery::new(&params(10.0, 5.0, 0.75)).unwrap();
        b.book(to_attojoules(2.0));
        b.book(to_attojoules(-4.0));
        assert_eq!(b.charge_aj(), to_attojoules(6.0));
        b.book(to_attojoules(9.0));
        assert_eq!(b.charge_aj(), 0);
        b.book(to_attojoules(-40.0));
        let t = b.totals();
        assert_eq!(t.drawn, 11.0);
        assert_eq!(t.returned, 33.0);
        assert_eq!(t.shortfall, 3.0);
        assert_eq!(t.spilled, 20.0);
        assert_eq!(t.remaining, 10.0);
        assert_eq!(b.imbalance_aj(), 0);
    }

    #[test]
    fn bad_values_are_named() {
        for (p, what) in [
            (params(10.0, 5.0, 0.0), "loop_controller.battery.efficiency"),
            (params(10.0, 5.0, 1.5), "loop_controller.battery.efficiency"),
            (params(-1.0, 0.0, 0.9), "loop_controller.battery.capacity"),
            (params(0.0, 0.0, 0.9), "loop_controller.battery.capacity"),
            (params(10.0, -1.0, 0.9), "loop_controller.battery.initial"),
            (params(10.0, 11.0, 0.9), "loop_controller.battery.initial"),
            (
                params(10.0, f64::NAN, 0.9),
                "loop_controller.battery.initial",
            ),
        ] {
            let e = Battery::new(&p).unwrap_err().to_string();
            assert!(e.contains(what), "{e}");
        }
    }
}
