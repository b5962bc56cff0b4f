use super::SequenceFeedback;
use crate::error::{non_negative, positive, Error, Result};

/// Energy-aware adaptation of the setpoint trajectory (paper section 6.2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Adaptation {
    /// Follow the plan at nominal speed.
    #[default]
    None,
    /// Time-scale the plan from the tank level (see [`TankServo`]).
    TankServo(TankServo),
}

/// The policy of an [`Adaptation`], without its parameters (`adaptation: none` or
/// `adaptation: tank_servo` in a model file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AdaptationKind {
    /// [`Adaptation::None`].
    #[default]
    None,
    /// [`Adaptation::TankServo`].
    TankServo,
}

crate::named_enum!(AdaptationKind, "adaptation policy", {
    None => "none",
    TankServo => "tank_servo",
});

impl Adaptation {
    /// The policy.
    pub const fn kind(&self) -> AdaptationKind {
        match self {
            Adaptation::None => AdaptationKind::None,
            Adaptation::TankServo(_) => AdaptationKind::TankServo,
        }
    }
    /// The policy `kind` with its default parameters.
    pub fn of_kind(kind: AdaptationKind) -> Self {
        match kind {
            AdaptationKind::None => Adaptation::None,
            AdaptationKind::TankServo => Adaptation::TankServo(TankServo::default()),
        }
    }
}

impl core::fmt::Display for Adaptation {
    /// The policy's name (`none`, `tank_servo`).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.kind().name())
    }
}

/// Time scaling driven by the energy state fed back from the loop controller.
///
/// The planner advances its nominal time at a rate `r ∈ [min_rate, 1]` (1 = as planned):
///
/// `r* = clamp((E_tank + kinetic_credit·E_kin − floor)/band, min_rate, 1)`,
/// `r(k) = r(k−1) + clamp(r* − r(k−1), −slew·T, +slew·T)`.
///
/// A low tank slows the setpoint; the robot then spends less (viscous friction power falls with
/// v²) and, while braking, returns kinetic energy to the tank. `E_kin` is the robot's velocity
/// seen as energy: with `kinetic_credit > 0` the energy that braking will give back counts as
/// available. `slew` limits how fast the rate may change, which tames the switching the paper
/// notes in its Fig. 10.
///
/// **Which budget it must respect.** If the estimator followed the *adapted* setpoints in
/// lockstep, the budget would shrink with the robot's motion and keep the same ratio to the real
/// spending, so under 3× friction the tank would drain whatever the speed. The use case therefore
/// pairs this policy with [`BudgetSource::Preview`](super::BudgetSource::Preview): the budget is
/// the preview of the *nominal* plan, credited as the plan's nominal time advances. Slowing the
/// plan slows the credit in proportion (energy per metre stays as planned) while the real
/// friction cost per metre falls with speed, so a slow enough robot always stays within budget
/// and still reaches the goal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TankServo {
    /// Tank level above `floor` at which the plan runs at full speed [J], > 0.
    pub band: f64,
    /// Tank level at which the plan runs at `min_rate` [J].
    pub floor: f64,
    /// Lowest rate, in (0, 1]: the plan never stops, so the goal is reached.
    pub min_rate: f64,
    /// Largest rate change per second [1/s], > 0.
    pub slew: f64,
    /// Share of the robot's kinetic energy counted as available, in [0, 1].
    pub kinetic_credit: f64,
}

impl Default for TankServo {
    fn default() -> Self {
        Self {
            band: 0.05,
            floor: 0.0,
            min_rate: 0.05,
            slew: 20.0,
            kinetic_credit: 0.0,
        }
    }
}

impl TankServo {
    pub(crate) fn validate(&self) -> Result<()> {
        positive(
            || "adaptation.band".into(),
            self.band,
            "a finite energy > 0 [J]",
        )?;
        crate::error::finite(
            || "adaptation.floor".into(),
            self.floor,
            "a finite energy [J]",
        )?;
        if !(self.min_rate > 0.0 && self.min_rate <= 1.0) {
            return Err(Error::InvalidParameter {
                name: "adaptation.min_rate".into(),
                value: format!("{}", self.min_rate),
                expected: "a rate in (0, 1]",
                param: None,
            });
        }
        positive(
            || "adaptation.slew".into(),
            self.slew,
            "a finite rate of change > 0 [1/s]",
        )?;
        non_negative(
            || "adaptation.kinetic_credit".into(),
            self.kinetic_credit,
            "a share in [0, 1]",
        )?;
        if self.kinetic_credit > 1.0 {
            return Err(Error::InvalidParameter {
                name: "adaptation.kinetic_credit".into(),
                value: format!("{}", self.kinetic_credit),
                expected: "a share in [0, 1]",
                param: None,
            });
        }
        Ok(())
    }
}

impl Adaptation {
    pub(crate) fn validate(&self) -> Result<()> {
        match self {
            Adaptation::None => Ok(()),
            Adaptation::TankServo(s) => s.validate(),
        }
    }

    /// The new rate from the feedback and the previous rate.
    #[inline]
    pub fn rate<const N: usize>(
        &self,
        fb: &SequenceFeedback<N>,
        previous: f64,
        period: f64,
    ) -> f64 {
        match self {
            Adaptation::None => 1.0,
            Adaptation::TankServo(s) => {
                let avail = fb.e_tank + s.kinetic_credit * fb.e_kin - s.floor;
                if !avail.is_finite() {
                    // Corrupt energy state: keep the previous rate, never speed up on it.
                    return previous;
                }
                let target = (avail / s.band).clamp(s.min_rate, 1.0);
                let step = s.slew * period;
                (previous + (target - previous).clamp(-step, step)).clamp(s.min_rate, 1.0)
            }
        }
    }
}
