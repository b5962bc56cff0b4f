use super::{Adaptation, BudgetProfile, EnergyEstimator, Estimator, EstimatorOutput, Trajectory};
use crate::error::{positive, Result};
use crate::ports::{Force, Position, Velocity};

/// Where the energy budget sent to the loop controller comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BudgetSource {
    /// The estimator simulates its models in lockstep with the setpoints actually sent.
    #[default]
    Lockstep,
    /// The budget profile of the *nominal* plan, computed ahead of time, credited as the plan's
    /// nominal time advances (see [`TankServo`](super::TankServo) for why adaptation needs it).
    Preview,
}

crate::named_enum!(BudgetSource, "budget source", {
    Lockstep => "lockstep",
    Preview => "preview",
});

/// Feedback and energy state the EaSC receives from the loop controller (paper Fig. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceFeedback<const N: usize> {
    /// `Fb_rbt`: robot position [m].
    pub position: Position<N>,
    /// `Fb_LC`: the loop controller's steering [N].
    pub force: Force<N>,
    /// `E_kin` [J].
    pub e_kin: f64,
    /// `E_pot` [J].
    pub e_pot: f64,
    /// `E_tank` [J].
    pub e_tank: f64,
}

impl<const N: usize> SequenceFeedback<N> {
    /// Feedback before the first loop-controller tick.
    pub fn initial(position: Position<N>, e_tank: f64) -> Self {
        Self {
            position,
            force: Force::ZERO,
            e_kin: 0.0,
            e_pot: 0.0,
            e_tank,
        }
    }
}

/// What the EaSC sends down each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SequenceOutput<const N: usize> {
    /// `sp(k)`: position setpoint [m].
    pub setpoint: Position<N>,
    /// Setpoint velocity d sp/dt [m/s] (time scaling included).
    pub setpoint_velocity: Velocity<N>,
    /// `ΔH_budget(k)` [J].
    pub dh_budget: f64,
    /// Position of the robot model in the estimator [m].
    pub x_model: Position<N>,
    /// Time-scaling rate in use (1 = nominal).
    pub rate: f64,
    /// Nominal time reached on the plan [s].
    pub tau: f64,
    /// True while the budget window is open (the plan has not reached its end).
    pub in_window: bool,
}

impl<const N: usize> Default for SequenceOutput<N> {
    fn default() -> Self {
        Self {
            setpoint: Position::ZERO,
            setpoint_velocity: Velocity::ZERO,
            dh_budget: 0.0,
            x_model: Position::ZERO,
            rate: 1.0,
            tau: 0.0,
            in_window: true,
        }
    }
}

/// The Energy-aware Sequence Controller (paper Fig. 3/4): setpoint computing (a
/// [`Trajectory`] time-scaled by an [`Adaptation`] policy, fed back robot/LC state and energy
/// state) plus an [`EnergyEstimator`].
///
/// Per tick: the rate `r(k)` from the adaptation policy and last feedback; the plan's nominal
/// phase advances by `r(k)` ticks (`τ = phase·T`); `sp(k) = trajectory(τ)`; the budget comes from
/// the [`BudgetSource`]. The **budget window** is open while the plan has not reached its end;
/// after it the budget is zero (the sequence has been paid for), so energy the robot returns when
/// it stops shows up as a rising tank (paper Fig. 8).
///
/// The EaSC never touches the physical world: it only reads feedback and writes setpoints and
/// budgets.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceController<const N: usize, M: Estimator<N> = EnergyEstimator<N>> {
    trajectory: Trajectory<N>,
    estimator: M,
    profile: BudgetProfile<N>,
    source: BudgetSource,
    adaptation: Adaptation,
    period: f64,
    end_phase: f64,
    phase: f64,
    rate: f64,
    credit_phase: f64,
    ticks: u64,
}

impl<const N: usize, M: Estimator<N>> SequenceController<N, M> {
    /// Build. With [`BudgetSource::Preview`] the preview profile of the nominal plan is computed
    /// here, once (bounded: a plan whose profile would not fit is refused with
    /// [`Error::TooLarge`](crate::Error::TooLarge) naming its tick count and the limit). With
    /// [`BudgetSource::Lockstep`] nothing proportional to the plan is computed here: the
    /// profile only holds the plan's total, summed on first use in constant memory.
    pub fn new(
        trajectory: Trajectory<N>,
        estimator: M,
        source: BudgetSource,
        adaptation: Adaptation,
        period: f64,
    ) -> Result<Self> {
        positive(
            || "sequence.period".into(),
            period,
            "a finite period > 0 [s]",
        )?;
        adaptation.validate()?;
        let end_phase = (trajectory.duration() / period - 1e-9).ceil().max(0.0);
        let profile = match source {
            BudgetSource::Preview => {
                estimator.try_preview(&trajectory, period, end_phase as u64)?
            }
            BudgetSource::Lockstep => estimator.lazy_total(&trajectory, period, end_phase as u64),
        };
        Ok(Self {
            trajectory,
            estimator,
            profile,
            source,
            adaptation,
            period,
            end_phase,
            phase: 0.0,
            rate: 1.0,
            credit_phase: 0.0,
            ticks: 0,
        })
    }

    /// One tick; writes into `out`. Allocates nothing.
    #[inline]
    pub fn tick_into(&mut self, feedback: &SequenceFeedback<N>, out: &mut SequenceOutput<N>) {
        let previous_phase = if self.ticks == 0 { -1.0 } else { self.phase };
        if self.ticks == 0 {
            // Start at the rate the policy asks for now, without slew (a low tank starts slow).
            self.rate = self.adaptation.rate(feedback, 0.0, f64::INFINITY);
        } else {
            self.rate = self.adaptation.rate(feedback, self.rate, self.period);
            self.phase += self.rate;
        }
        self.ticks += 1;
        let in_window = previous_phase < self.end_phase;
        let tau = self.phase * self.period;
        let (sp, mut spv) = self.trajectory.evaluate(tau);
        for v in spv.0.iter_mut() {
            *v *= self.rate;
        }
        let (dh_budget, x_model) = match self.source {
            BudgetSource::Lockstep => {
                let EstimatorOutput {
                    dh_budget, x_model, ..
                } = self.estimator.step(&sp);
                (if in_window { dh_budget } else { 0.0 }, x_model)
            }
            BudgetSource::Preview => {
                // The motion a setpoint at phase φ causes is paid for by the preview quanta up
                // to φ + 1 (force at the tick, motion over the next interval, sampled one tick
                // later), and the robot reports that energy one tick later: tick k credits
                // C(φ(k−1) + 1) − C(φ(k−2) + 1). At the nominal rate this is exactly the
                // lockstep quantum b_k.
                let credit_phase = if previous_phase < 0.0 {
                    0.0
                } else {
                    previous_phase + 1.0
                };
                let b = self.profile.cumulative_at(credit_phase)
                    - self.profile.cumulative_at(self.credit_phase);
                self.credit_phase = credit_phase;
                (b, self.profile.x_model_at(self.phase))
            }
        };
        *out = SequenceOutput {
            setpoint: sp,
            setpoint_velocity: spv,
            dh_budget,
            x_model,
            rate: self.rate,
            tau,
            in_window,
        };
    }

    /// One tick, returning the output.
    pub fn tick(&mut self, feedback: &SequenceFeedback<N>) -> SequenceOutput<N> {
        let mut out = SequenceOutput::default();
        self.tick_into(feedback, &mut out);
        out
    }

    /// The preview budget profile of the nominal plan (paper 6.3: known before it runs).
    pub fn preview(&self) -> &BudgetProfile<N> {
        &self.profile
    }
    /// The plan.
    pub fn trajectory(&self) -> &Trajectory<N> {
        &self.trajectory
    }
    /// The estimator.
    pub fn estimator(&self) -> &M {
        &self.estimator
    }
    /// Budget source in use.
    pub fn budget_source(&self) -> BudgetSource {
        self.source
    }
    /// Whether the budget window is still open for the next tick.
    pub fn window_open(&self) -> bool {
        self.ticks == 0 || self.phase < self.end_phase
    }
    /// Nominal phase [ticks].
    pub fn phase(&self) -> f64 {
        self.phase
    }
}
