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
    /// Time-scale the plan so that the predicted tank stays above a floor (see [`Guaranteed`]).
    Guaranteed(Guaranteed),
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
    /// [`Adaptation::Guaranteed`].
    Guaranteed,
}

crate::named_enum!(AdaptationKind, "adaptation policy", {
    None => "none",
    TankServo => "tank_servo",
    Guaranteed => "guaranteed",
});

impl AdaptationKind {
    /// The fields a model may give this policy (`adaptation: {policy: .., <fields>}`).
    pub const fn fields(self) -> &'static [&'static str] {
        match self {
            AdaptationKind::None => &[],
            AdaptationKind::TankServo => &["band", "floor", "min_rate", "slew", "kinetic_credit"],
            AdaptationKind::Guaranteed => &[
                "floor",
                "min_rate",
                "slew",
                "loss_bound",
                "evidence",
                "margin",
            ],
        }
    }
}

impl Adaptation {
    /// The policy.
    pub const fn kind(&self) -> AdaptationKind {
        match self {
            Adaptation::None => AdaptationKind::None,
            Adaptation::TankServo(_) => AdaptationKind::TankServo,
            Adaptation::Guaranteed(_) => AdaptationKind::Guaranteed,
        }
    }
    /// The policy `kind` with its default parameters.
    pub fn of_kind(kind: AdaptationKind) -> Self {
        match kind {
            AdaptationKind::None => Adaptation::None,
            AdaptationKind::TankServo => Adaptation::TankServo(TankServo::default()),
            AdaptationKind::Guaranteed => Adaptation::Guaranteed(Guaranteed::default()),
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
            Adaptation::Guaranteed(g) => g.validate(),
        }
    }

    /// The new rate from the feedback and the previous rate. The [`Guaranteed`] policy needs
    /// the plan as well: the [`SequenceController`](super::SequenceController) computes its
    /// rate ([`Guaranteed::rate`]); here it keeps the previous rate.
    #[inline(always)]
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
                if !crate::energy::tank::finite(avail) {
                    // Corrupt energy state: keep the previous rate, never speed up on it.
                    return previous;
                }
                let target = (avail / s.band).clamp(s.min_rate, 1.0);
                let step = s.slew * period;
                (previous + (target - previous).clamp(-step, step)).clamp(s.min_rate, 1.0)
            }
            Adaptation::Guaranteed(g) => previous.clamp(g.min_rate, 1.0),
        }
    }
}

/// Time scaling with a guarantee: the rate is the largest one for which the tank, predicted to
/// the end of the plan, stays at or above `floor` (derivation: docs/adaptation.md).
///
/// The budget is the preview of the nominal plan ([`BudgetSource::Preview`](super::BudgetSource)),
/// split along the plan into the model's kinetic energy `K̃(φ)` and its losses
/// `D̃(φ) = C(φ) − K̃(φ)` (`C` the cumulative budget). The real robot's losses over a stretch of
/// the plan run at rate `r` are `κ·r·ΔD̃`: viscous loss per metre scales with speed, and `κ` is
/// the ratio of real to modelled losses, estimated from what the tank has seen
/// ([`loss_ratio`](Self::loss_ratio)). With [`Prediction`] the known terms, the tank at the end
/// of the plan at a constant rate `r` is
///
/// `E_end(r) = floor + S + R − κ·r·R − r²·Q̂` ([`predicted_end`](Self::predicted_end)),
///
/// `S` the slack ([`slack`](Self::slack)), `R` the modelled losses still to come and `Q̂` the
/// kinetic reserve (what a robot at rate `r` may carry beyond the model's kinetic energy, per
/// `r²`), so the largest safe rate is the root `r*` of `E_end(r*) = floor`
/// ([`bound`](Self::bound)); the rate used is `r*` clamped to `[min_rate, 1]`, raised by at
/// most `slew·T` per tick and lowered at once, and, while the plan brakes, not raised above the
/// rate it had when the braking began (the sequence controller applies this). Before
/// there is evidence, `κ` is `(1 + margin)·loss_bound` (the law starts at about
/// `1/(1.1·loss_bound)`), so the prediction holds from the first tick for real losses up to
/// `loss_bound` times the model's. The sweep over the stated envelope is in docs/adaptation.md.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guaranteed {
    /// The tank level the prediction must keep [J].
    pub floor: f64,
    /// Lowest rate, in (0, 1]: the plan never stops, so the goal is reached.
    pub min_rate: f64,
    /// Largest rate increase per second [1/s], > 0 (decreases take effect at once).
    pub slew: f64,
    /// The ratio of real to modelled losses assumed before there is evidence, ≥ 1.
    pub loss_bound: f64,
    /// The weight of that prior, as a share of the plan's modelled losses, in (0, 1].
    pub evidence: f64,
    /// Share added to the estimated loss ratio, and the share of its kinetic energy by which the
    /// robot may overshoot the model's (`γ` in docs/adaptation.md), ≥ 0.
    pub margin: f64,
}

impl Default for Guaranteed {
    fn default() -> Self {
        Self {
            floor: 0.0,
            min_rate: 0.05,
            slew: 20.0,
            loss_bound: 10.0,
            evidence: 0.001,
            margin: 0.1,
        }
    }
}

/// What the [`Guaranteed`] law knows at one tick [J]. "At the feedback" means at the credit
/// position of the last budget the fed-back tank has booked.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Prediction {
    /// `E_tank` fed back.
    pub e_tank: f64,
    /// The robot's kinetic energy fed back (returned to the tank when it brakes).
    pub e_kin: f64,
    /// The model's kinetic energy at the feedback, `K̃(c_fb)`: budget credited for motion that
    /// the plan takes back when the model brakes.
    pub model_kinetic: f64,
    /// Modelled losses credited since the feedback, `D̃(c) − D̃(c_fb)`.
    pub pending_losses: f64,
    /// The same, each tick weighted by its rate, `Σ r·ΔD̃` since the feedback.
    pub pending_weighted: f64,
    /// Modelled losses still to be credited, `R = D̃(end) − D̃(c)`.
    pub remaining_losses: f64,
    /// The kinetic reserve per `r²` on the rest of the plan, `Q̂ = max (1 + γ)·K_ref(φ) − K̃(φ)`
    /// over `φ ≥ c`, with `K_ref = max(K̃, K_sp)` and `K_sp` the model's kinetic energy at the
    /// setpoint's nominal velocity (`γK̂` when the model never lags behind the setpoint).
    pub kinetic_reserve: f64,
    /// The loss ratio `κ` to predict with.
    pub loss_ratio: f64,
}

impl Guaranteed {
    pub(crate) fn validate(&self) -> Result<()> {
        use crate::limits::{
            GUARD_EVIDENCE, GUARD_LOSS_BOUND, GUARD_MARGIN, SERVO_FLOOR, SERVO_MIN_RATE, SERVO_SLEW,
        };
        for (l, v) in [
            (&SERVO_FLOOR, self.floor),
            (&SERVO_MIN_RATE, self.min_rate),
            (&SERVO_SLEW, self.slew),
            (&GUARD_LOSS_BOUND, self.loss_bound),
            (&GUARD_EVIDENCE, self.evidence),
            (&GUARD_MARGIN, self.margin),
        ] {
            if !l.contains(v) {
                return Err(Error::OutOfRange {
                    name: format!("adaptation.{}", l.key),
                    value: v,
                    limit: l,
                    param: None,
                });
            }
        }
        Ok(())
    }

    /// The loss ratio to predict with, `κ = (1 + margin)·(loss_bound·W₀ + D)/(W₀ + W)`:
    /// the real losses observed so far `D` (`Σ ΔH_budget − ΔE_tank − E_kin`) over the
    /// rate-weighted modelled losses `W = Σ r·ΔD̃`, shrunk toward `loss_bound` with the weight
    /// `W₀ = evidence·plan_losses`.
    pub fn loss_ratio(&self, observed: f64, weighted: f64, plan_losses: f64) -> f64 {
        let w0 = self.evidence * plan_losses.max(f64::MIN_POSITIVE);
        (1.0 + self.margin) * (self.loss_bound * w0 + observed.max(0.0)) / (w0 + weighted.max(0.0))
    }

    /// The slack `S = E_tank − floor + E_kin − K̃(c_fb) + (D̃(c) − D̃(c_fb)) − κ·Σ r·ΔD̃`: the
    /// tank above the floor, with the energy the robot will give back, less what the plan will
    /// take back, with the budget and the predicted losses since the feedback.
    pub fn slack(&self, p: &Prediction) -> f64 {
        p.e_tank - self.floor + p.e_kin - p.model_kinetic + p.pending_losses
            - p.loss_ratio * p.pending_weighted
    }

    /// The tank predicted for the end of the plan if the rest of it runs at rate `r`, with the
    /// robot's kinetic energy beyond the model's held in reserve:
    /// `floor + S + R − κ·r·R − r²·Q̂` [J].
    pub fn predicted_end(&self, p: &Prediction, r: f64) -> f64 {
        self.floor + self.slack(p) + p.remaining_losses
            - p.loss_ratio * r * p.remaining_losses
            - r * r * p.kinetic_reserve
    }

    /// The largest rate whose [predicted end tank](Self::predicted_end) is at or above the
    /// floor: the root of `Q̂·r² + κR·r − (S + R) = 0`, `r* = 2(S + R)/(κR + √((κR)² +
    /// 4Q̂(S + R)))` (+∞ when nothing is left to lose or to overshoot and the slack holds; 0
    /// when no rate holds).
    pub fn bound(&self, p: &Prediction) -> f64 {
        let c = self.slack(p) + p.remaining_losses;
        let a = p.kinetic_reserve.max(0.0);
        let b = p.loss_ratio * p.remaining_losses;
        if c.is_nan() || a.is_nan() || b.is_nan() {
            return f64::NAN;
        }
        if c < 0.0 {
            return 0.0;
        }
        let den = b + (b * b + 4.0 * a * c).sqrt();
        if den > 0.0 {
            2.0 * c / den
        } else {
            f64::INFINITY
        }
    }

    /// The rate of this tick from the bound and the previous rate: the bound clamped to
    /// `[min_rate, 1]`, reached at once when it is lower, and by at most `slew·period` when
    /// higher. A non-finite bound input keeps the previous rate.
    pub fn rate(&self, p: &Prediction, previous: f64, period: f64) -> f64 {
        let b = self.bound(p);
        if b.is_nan() {
            return previous.clamp(self.min_rate, 1.0);
        }
        let target = b.clamp(self.min_rate, 1.0);
        if target <= previous {
            target
        } else {
            (previous + self.slew * period).min(target)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(margin: f64) -> Guaranteed {
        Guaranteed {
            floor: 0.25,
            margin,
            ..Guaranteed::default()
        }
    }

    fn prediction() -> Prediction {
        Prediction {
            e_tank: 1.0,
            e_kin: 0.5,
            model_kinetic: 1.25,
            pending_losses: 0.25,
            pending_weighted: 0.1,
            remaining_losses: 2.0,
            kinetic_reserve: 1.0,
            loss_ratio: 1.5,
        }
    }

    /// [`prediction`] with nothing held for the robot's kinetic energy.
    fn no_reserve() -> Prediction {
        Prediction {
            kinetic_reserve: 0.0,
            ..prediction()
        }
    }

    #[test]
    fn slack_is_the_sum_of_its_terms() {
        // S = 1 − 0.25 + 0.5 − 1.25 + 0.25 − 1.5·0.1 = 0.1
        assert!((law(0.1).slack(&prediction()) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn bound_without_overshoot_reserve_is_linear() {
        // Q̂ = 0: r* = (S + R)/(κR) = 2.1/3 = 0.7, and the predicted end tank is the floor
        let (g, p) = (law(0.0), no_reserve());
        let r = g.bound(&p);
        assert!((r - 0.7).abs() < 1e-15, "{r}");
        assert!((g.predicted_end(&p, r) - g.floor).abs() < 1e-14);
    }

    #[test]
    fn bound_is_the_root_of_the_quadratic() {
        // a = Q̂ = 1; b = κR = 3; c = S + R = 2.1:
        // r* = (−3 + √(9 + 8.4))/2 by the textbook formula
        let (g, p) = (law(0.1), prediction());
        let r = g.bound(&p);
        let textbook = (-3.0 + (9.0f64 + 4.0 * 2.1).sqrt()) / 2.0;
        assert!((r - textbook).abs() < 1e-14, "{r} vs {textbook}");
        assert!((g.predicted_end(&p, r) - g.floor).abs() < 1e-13);
        // a little faster breaks the floor, a little slower keeps it
        assert!(g.predicted_end(&p, r * 1.001) < g.floor);
        assert!(g.predicted_end(&p, r * 0.999) > g.floor);
    }

    #[test]
    fn bound_edge_cases() {
        let g = law(0.1);
        // nothing left to lose or to overshoot and the slack holds: any rate
        let done = Prediction {
            remaining_losses: 0.0,
            kinetic_reserve: 0.0,
            ..prediction()
        };
        assert_eq!(g.bound(&done), f64::INFINITY);
        // the tank is already predicted below the floor whatever the rate: the slowest
        let broke = Prediction {
            e_tank: -10.0,
            ..prediction()
        };
        assert_eq!(g.bound(&broke), 0.0);
        assert_eq!(g.rate(&broke, 0.8, 1e-3), g.min_rate);
        // corrupt energy state: keep the previous rate
        let nan = Prediction {
            e_tank: f64::NAN,
            ..prediction()
        };
        assert!(g.bound(&nan).is_nan());
        assert_eq!(g.rate(&nan, 0.3, 1e-3), 0.3);
    }

    #[test]
    fn rate_falls_at_once_and_rises_by_the_slew() {
        let g = law(0.0); // bound 0.7
        let p = no_reserve();
        assert!((g.rate(&p, 0.9, 1e-3) - 0.7).abs() < 1e-15);
        assert!((g.rate(&p, 0.5, 1e-3) - (0.5 + 20.0 * 1e-3)).abs() < 1e-15);
        assert!((g.rate(&p, 0.69, 1e-3) - 0.7).abs() < 1e-15);
        // the first tick starts at the bound (infinite step)
        assert!((g.rate(&p, 0.0, f64::INFINITY) - 0.7).abs() < 1e-15);
    }

    #[test]
    fn loss_ratio_moves_from_the_prior_to_the_evidence() {
        let g = law(0.1);
        // no evidence: (1 + margin)·loss_bound
        assert!((g.loss_ratio(0.0, 0.0, 5.0) - 11.0).abs() < 1e-12);
        // evidence much larger than the prior's weight W₀ = 0.001·5: (1 + margin)·D/W
        let k = g.loss_ratio(30.0, 10.0, 5.0);
        let exact = 1.1 * (10.0 * 0.005 + 30.0) / (0.005 + 10.0);
        assert!((k - exact).abs() < 1e-12 && (k - 3.3).abs() < 0.02, "{k}");
    }

    #[test]
    fn validation_names_the_field() {
        for (g, key) in [
            (
                Guaranteed {
                    loss_bound: 0.5,
                    ..Guaranteed::default()
                },
                "adaptation.loss_bound",
            ),
            (
                Guaranteed {
                    evidence: 0.0,
                    ..Guaranteed::default()
                },
                "adaptation.evidence",
            ),
            (
                Guaranteed {
                    min_rate: 0.0,
                    ..Guaranteed::default()
                },
                "adaptation.min_rate",
            ),
        ] {
            let e = Adaptation::Guaranteed(g)
                .validate()
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e}");
        }
        assert!(Adaptation::Guaranteed(Guaranteed::default())
            .validate()
            .is_ok());
    }
}
