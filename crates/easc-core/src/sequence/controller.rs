use super::{
    Adaptation, BudgetProfile, EnergyEstimator, Estimator, EstimatorOutput, Guaranteed, Prediction,
    Trajectory,
};
use crate::error::{positive, Error, Result};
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
    /// `C(credit_phase)`: the preview's cumulative budget at the credit position (0 for the
    /// lockstep source, which does not read it).
    credit_cum: f64,
    ticks: u64,
    guard: Guard<N>,
}

/// The state of the [`Guaranteed`] law (empty for the other policies): the model's kinetic
/// energy along the plan, and what the tank has been sent and has seen.
#[derive(Debug, Clone, PartialEq, Default)]
struct Guard<const N: usize> {
    /// `K̃` at nominal tick `j` (the same ticks as the preview profile).
    kinetic: Vec<f64>,
    /// The kinetic reserve ahead: `max (1 + γ)·K_ref − K̃` over nominal ticks `j..`, with
    /// `K_ref = max(K̃, K_sp)` and `K_sp` the model's kinetic energy at the setpoint's velocity.
    reserve_ahead: Vec<f64>,
    /// `D̃(end)`: the plan's modelled losses.
    plan_losses: f64,
    /// The tank level at the first tick.
    e0: f64,
    /// The feedback the law last saw (a new one has booked every budget sent before it).
    last: Option<SequenceFeedback<N>>,
    /// Σ budget sent.
    credited: f64,
    /// Σ r·ΔD̃ over the budget sent.
    weighted: f64,
    /// Credit position, Σ budget and Σ r·ΔD̃ when the last new feedback arrived.
    fb_phase: f64,
    fb_credited: f64,
    fb_weighted: f64,
    /// While the plan brakes, the rate it had when the braking began, or the rate the robot
    /// moved at then if higher (the most the law may raise the rate to until the braking
    /// ends); `None` while it does not brake.
    brake_cap: Option<f64>,
}

impl<const N: usize> Guard<N> {
    /// `K̃` at nominal phase `phase` (in ticks), linear between ticks.
    fn kinetic_at(&self, phase: f64) -> f64 {
        let Some(last) = self.kinetic.len().checked_sub(1) else {
            return 0.0;
        };
        let p = phase.clamp(0.0, last as f64);
        let j = (p as usize).min(last);
        let frac = p - j as f64;
        if frac == 0.0 || j == last {
            self.kinetic[j]
        } else {
            self.kinetic[j] + frac * (self.kinetic[j + 1] - self.kinetic[j])
        }
    }

    /// The kinetic reserve from nominal phase `phase` on.
    fn reserve_ahead_at(&self, phase: f64) -> f64 {
        let Some(last) = self.reserve_ahead.len().checked_sub(1) else {
            return 0.0;
        };
        self.reserve_ahead[(phase.max(0.0) as usize).min(last)]
    }

    /// `D̃(phase) = C(phase) − K̃(phase)`: the modelled losses credited up to `phase`.
    fn losses_at(&self, profile: &BudgetProfile<N>, phase: f64) -> f64 {
        profile.cumulative_at(phase) - self.kinetic_at(phase)
    }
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
        let guard = match adaptation {
            Adaptation::Guaranteed(g) => {
                Self::guard(&trajectory, &estimator, &profile, period, g.margin)?
            }
            _ => Guard::default(),
        };
        let credit_cum = match source {
            BudgetSource::Preview => profile.cumulative_at(0.0),
            BudgetSource::Lockstep => 0.0,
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
            credit_cum,
            ticks: 0,
            guard,
        })
    }

    /// The model's kinetic energy along the nominal plan (one more pass of the estimator over
    /// the ticks of the preview) and the kinetic reserve ahead, for the [`Guaranteed`] law
    /// with overshoot share `margin`; it needs the preview.
    fn guard(
        trajectory: &Trajectory<N>,
        estimator: &M,
        profile: &BudgetProfile<N>,
        period: f64,
        margin: f64,
    ) -> Result<Guard<N>> {
        if profile.is_lazy() {
            return Err(Error::InvalidParameter {
                name: "easc.energy_estimator.budget".into(),
                value: "\"lockstep\"".into(),
                expected: "\"preview\" with adaptation \"guaranteed\" (it predicts the tank from the preview of the rest of the plan)",
                param: Some(crate::config::ParamKey::of(&crate::config::BUDGET)),
            });
        }
        let n = profile.quanta.len();
        let what = || {
            format!("the kinetic energy profile of the plan ({n} ticks, adaptation \"guaranteed\")")
        };
        let mut kinetic = crate::memory::try_vec(n as u64, what)?;
        let mut reserve_ahead = crate::memory::try_vec(n as u64, what)?;
        let mut est = estimator.clone();
        for j in 0..n {
            let (sp, v) = trajectory.evaluate(j as f64 * period);
            let k = est.step(&sp).e_kin_model;
            kinetic.push(k);
            // K_ref = max(K̃, K_sp): a robot that follows the setpoint more closely than the
            // model does at nominal speed carries up to r²·K_sp
            let k_ref = estimator.kinetic_energy_at(&v).map_or(k, |ks| k.max(ks));
            reserve_ahead.push((1.0 + margin) * k_ref - k);
        }
        for j in (0..n.saturating_sub(1)).rev() {
            reserve_ahead[j] = reserve_ahead[j].max(reserve_ahead[j + 1]);
        }
        let mut g = Guard {
            kinetic,
            reserve_ahead,
            ..Guard::default()
        };
        g.plan_losses = g.losses_at(profile, profile.last_tick());
        Ok(g)
    }

    /// The [`Guaranteed`] law's rate from the feedback (see its derivation in
    /// docs/adaptation.md). Allocates nothing. Out of line: the other policies' ticks, which
    /// inline [`tick_into`](Self::tick_into), do not carry it.
    #[inline(never)]
    fn guaranteed_rate(
        &mut self,
        g: &Guaranteed,
        fb: &SequenceFeedback<N>,
        previous: f64,
        period: f64,
    ) -> f64 {
        let gd = &mut self.guard;
        if self.ticks == 0 {
            gd.e0 = fb.e_tank;
        }
        if gd.last.as_ref() != Some(fb) {
            // a new feedback: the loop layer has booked every budget sent before this tick
            gd.last = Some(*fb);
            gd.fb_phase = self.credit_phase;
            gd.fb_credited = gd.credited;
            gd.fb_weighted = gd.weighted;
        }
        let d_fb = gd.losses_at(&self.profile, gd.fb_phase);
        let d_now = gd.losses_at(&self.profile, self.credit_phase);
        let observed = gd.fb_credited - (fb.e_tank - gd.e0) - fb.e_kin;
        let p = Prediction {
            e_tank: fb.e_tank,
            e_kin: fb.e_kin,
            model_kinetic: gd.kinetic_at(gd.fb_phase),
            pending_losses: d_now - d_fb,
            pending_weighted: gd.weighted - gd.fb_weighted,
            remaining_losses: (gd.plan_losses - d_now).max(0.0),
            kinetic_reserve: gd.reserve_ahead_at(self.credit_phase),
            loss_ratio: g.loss_ratio(observed, gd.fb_weighted, gd.plan_losses),
        };
        let rate = g.rate(&p, previous, period);
        // While the plan brakes (the setpoint's velocity one nominal tick ahead has a smaller
        // component along its velocity now) the rate does not rise above the one it had when
        // the braking began, or the robot's if higher (docs/adaptation.md, "Braking"): a faster
        // phase would take the model's kinetic energy back before the robot, which follows
        // with the loop's lag, returns its own.
        let braking = self.ticks > 0 && {
            let (_, now) = self.trajectory.evaluate(self.phase * self.period);
            let (_, ahead) = self.trajectory.evaluate((self.phase + 1.0) * self.period);
            let (mut along, mut sq) = (0.0, 0.0);
            for i in 0..N {
                along += ahead.0[i] * now.0[i];
                sq += now.0[i] * now.0[i];
            }
            along < sq
        };
        if !braking {
            self.guard.brake_cap = None;
            return rate;
        }
        let cap = match self.guard.brake_cap {
            Some(cap) => cap,
            None => {
                let cap = previous.max(self.moving_rate(g, fb)).max(g.min_rate);
                *self.guard.brake_cap.insert(cap)
            }
        };
        rate.min(cap)
    }

    /// The rate at which the robot moves by its fed-back kinetic energy,
    /// `√(K_fb / ((1 + γ)·K_ref(c_fb)))` at most 1 (0 when it cannot tell): just after the rate
    /// fell the robot still moves at the rate before.
    fn moving_rate(&self, g: &Guaranteed, fb: &SequenceFeedback<N>) -> f64 {
        let gd = &self.guard;
        let (_, v) = self.trajectory.evaluate(gd.fb_phase * self.period);
        let k_model = gd.kinetic_at(gd.fb_phase);
        let k_ref = self
            .estimator
            .kinetic_energy_at(&v)
            .map_or(k_model, |k| k.max(k_model));
        let r = (fb.e_kin / ((1.0 + g.margin) * k_ref)).sqrt();
        if r.is_finite() {
            r.min(1.0)
        } else {
            0.0
        }
    }

    /// The [`Guaranteed`] law's books of a tick's preview credit `b` over the stretch up to
    /// `credit_phase` (out of line, as [`guaranteed_rate`](Self::guaranteed_rate)).
    #[inline(never)]
    fn guard_credit(&mut self, b: f64, rate_before: f64, credit_phase: f64) {
        // the stretch credited now was advanced at the previous tick's rate
        let gd = &mut self.guard;
        gd.credited += b;
        gd.weighted += rate_before
            * (gd.losses_at(&self.profile, credit_phase)
                - gd.losses_at(&self.profile, self.credit_phase));
    }

    /// Whether a tick reads the feedback it is given (an adaptation policy does; a plan at its
    /// nominal speed does not).
    pub fn reads_feedback(&self) -> bool {
        !matches!(self.adaptation, Adaptation::None)
    }

    /// One tick; writes into `out`. Allocates nothing.
    #[inline(always)]
    pub fn tick_into(&mut self, feedback: &SequenceFeedback<N>, out: &mut SequenceOutput<N>) {
        let previous_phase = if self.ticks == 0 { -1.0 } else { self.phase };
        let rate_before = self.rate;
        // Start at the rate the policy asks for now, without slew (a low tank starts slow).
        let (previous, period) = if self.ticks == 0 {
            (0.0, f64::INFINITY)
        } else {
            (self.rate, self.period)
        };
        self.rate = match self.adaptation {
            Adaptation::Guaranteed(g) => self.guaranteed_rate(&g, feedback, previous, period),
            ref a => a.rate(feedback, previous, period),
        };
        if self.ticks > 0 {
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
                // C(credit phase of the last tick) was computed then (`credit_cum`)
                let cum = self.profile.cumulative_at(credit_phase);
                let b = cum - self.credit_cum;
                self.credit_cum = cum;
                if let Adaptation::Guaranteed(_) = self.adaptation {
                    self.guard_credit(b, rate_before, credit_phase);
                }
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
