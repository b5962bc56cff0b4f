use super::reaction::{Reacting, Reaction};
use super::{Detector, Down, Up};
use crate::energy::to_attojoules;
use crate::error::Result;
use crate::ports::{Force, Position};
use crate::sequence::{
    EnergyEstimator, Estimator, SequenceController, SequenceFeedback, SequenceOutput,
};

/// The sequence layer (paper Fig. 3/4, the EaSC): setpoint computing with adaptation and the
/// energy estimator, run every `divider` loop ticks.
///
/// At each of its ticks it reads the latest [`Up`] message and computes the [`Down`] messages
/// of the next `divider` loop ticks in one burst ([`burst`](Self::burst)), numbered with the
/// loop ticks they are for; `divider = 1` is one setpoint per loop tick. It never touches the
/// physical world. Allocates nothing per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceLayer<const N: usize, M: Estimator<N> = EnergyEstimator<N>> {
    easc: SequenceController<N, M>,
    feedback: SequenceFeedback<N>,
    /// `easc.reads_feedback()`, cached for the tick.
    reads_feedback: bool,
    divider: u32,
    next_tick: u64,
    sent_aj: i128,
    detector: Detector,
    /// The loop tick of the first down message outside the budget window (`u64::MAX` while
    /// the window is open).
    window_end: u64,
    /// What to do on a contact alarm, and the reaction under way (see the `reaction` module).
    reaction: Reaction,
    reacting: Option<Reacting<N>>,
}

impl<const N: usize, M: Estimator<N>> SequenceLayer<N, M> {
    /// The layer around an EaSC, at `divider` loop ticks per sequence tick, with the robot's
    /// position and the tank level at the start.
    pub fn new(
        easc: SequenceController<N, M>,
        divider: u32,
        initial_position: Position<N>,
        initial_tank: f64,
    ) -> Result<Self> {
        if !crate::limits::SEQUENCE_RATIO.contains(divider as f64) {
            return Err(
                crate::config::ParamKey::of(&crate::config::RATES_SEQUENCE).invalid(
                    format!("{divider} loop periods"),
                    "a whole multiple of the loop period, 1 to 100000",
                ),
            );
        }
        let detector = Self::plan_detector(&easc, &Default::default(), initial_tank);
        Ok(Self {
            reads_feedback: easc.reads_feedback(),
            easc,
            feedback: SequenceFeedback::initial(initial_position, initial_tank),
            divider,
            next_tick: 0,
            sent_aj: 0,
            detector,
            window_end: u64::MAX,
            reaction: Reaction::None,
            reacting: None,
        })
    }

    /// The same layer reacting to a `contact` alarm of its detector with `reaction` (refused
    /// with the parameter's name when its time is out of range).
    pub fn with_reaction(mut self, reaction: Reaction) -> Result<Self> {
        reaction.validate()?;
        self.reaction = reaction;
        Ok(self)
    }

    /// The reaction configured.
    pub fn reaction(&self) -> Reaction {
        self.reaction
    }

    /// Loop tick of the first down message of the reaction to a contact, once it has begun.
    pub fn reacted_at(&self) -> Option<u64> {
        self.reacting.map(|r| r.start)
    }

    /// The fault and contact detector with the model's thresholds (`easc.detector`; thresholds
    /// left at 0 derived from its uncertainty and this plan's budget and duration). The layer
    /// starts with the defaults of [`config::Detector`](crate::config::Detector).
    pub fn with_detector(mut self, cfg: &crate::config::Detector) -> Self {
        self.detector = Self::plan_detector(&self.easc, cfg, self.feedback.e_tank);
        self
    }

    fn plan_detector(
        easc: &SequenceController<N, M>,
        cfg: &crate::config::Detector,
        initial_tank: f64,
    ) -> Detector {
        let preview = easc.preview();
        Detector::new(
            cfg,
            preview.total(),
            easc.trajectory().duration(),
            preview.period,
            initial_tank,
        )
    }

    /// The fault and contact detector (its events so far).
    pub fn detector(&self) -> &Detector {
        &self.detector
    }

    /// Read an up message (the latest one wins; the EaSC acts on it at its next tick).
    #[inline]
    pub fn feedback(&mut self, up: &Up<N>) {
        // kept for the next tick's adaptation (a plan at nominal speed reads none of it)
        if self.reads_feedback {
            self.feedback = SequenceFeedback {
                position: Position(up.position),
                force: Force(up.steering),
                e_kin: up.e_kin,
                e_pot: up.e_pot,
                e_tank: up.e_tank,
            };
        }
        // The detector watches the budget window only: once an up message of a tick at or
        // after the window's end arrives, no later one can raise or change an event (their
        // ticks are later still), and its filters feed nothing but its alarms, so it is not fed
        // any more (this tick costs nothing for the rest of a run).
        // It watches the tank less the energy the loop's passivity limiter withheld unpaid
        // (`Up::e_balance`, the tank itself without a limiter).
        if up.tick < self.window_end {
            self.detector.observe(up.tick, up.e_balance, up.dh_ex, true);
        }
        if self.reaction != Reaction::None
            && self.reacting.is_none()
            && self.detector.contact_active()
        {
            self.react(up.position);
        }
    }

    /// Begin the reaction to the contact alarm the detector raised with `up`.
    #[cold]
    fn react(&mut self, position: [f64; N]) {
        let period = self.easc.preview().period;
        let tau = self.easc.phase() * period;
        let (to, ticks) = match self.reaction {
            Reaction::BackOff { time } => (
                self.easc.trajectory().evaluate(tau - time).0 .0,
                (time / period).round().max(1.0) as u64,
            ),
            _ => (position, 0),
        };
        self.reacting = Some(Reacting {
            start: self.next_tick,
            from: position,
            to,
            ticks,
            period,
            tau,
        });
    }

    /// One sequence tick: the down messages of the next `out.len()` loop ticks (normally
    /// [`divider`](Self::divider) of them), from the feedback read last.
    #[inline]
    pub fn burst(&mut self, out: &mut [Down<N>]) {
        for d in out.iter_mut() {
            self.next(d);
        }
    }

    /// The down message of the next loop tick.
    #[inline(always)]
    pub fn next(&mut self, d: &mut Down<N>) {
        if let Some(r) = &self.reacting {
            // the plan is abandoned: the reaction's setpoints, no budget, the window closed
            let (setpoint, setpoint_velocity) = r.setpoint(self.next_tick);
            *d = Down {
                tick: self.next_tick,
                setpoint,
                setpoint_velocity,
                budget_aj: 0,
                dh_budget: 0.0,
                x_model: setpoint,
                rate: 0.0,
                tau: r.tau,
                in_window: false,
            };
            self.window_end = self.window_end.min(self.next_tick);
            self.next_tick += 1;
            return;
        }
        let mut o = SequenceOutput::default();
        self.easc.tick_into(&self.feedback, &mut o);
        let budget_aj = to_attojoules(o.dh_budget);
        self.sent_aj = crate::energy::tank::sat_add(self.sent_aj, budget_aj);
        *d = Down {
            tick: self.next_tick,
            setpoint: o.setpoint.0,
            setpoint_velocity: o.setpoint_velocity.0,
            budget_aj,
            dh_budget: o.dh_budget,
            x_model: o.x_model.0,
            rate: o.rate,
            tau: o.tau,
            in_window: o.in_window,
        };
        if o.in_window {
            // the budget the adaptation's slowdown withholds from the motion (no contact)
            self.detector.sent(o.dh_budget, o.rate);
        } else if self.window_end == u64::MAX {
            self.window_end = self.next_tick;
        }
        self.next_tick += 1;
    }

    /// The host's clock has passed loop ticks this layer produced no setpoint for (it woke a
    /// whole sequence period late or more): number the next down message for loop tick `tick`.
    /// The plan does not advance over the gap; it resumes where it stopped. A `tick` at or
    /// before [`next_tick`](Self::next_tick) changes nothing.
    #[inline]
    pub fn resume_at(&mut self, tick: u64) {
        self.next_tick = self.next_tick.max(tick);
    }

    /// Loop ticks per sequence tick.
    pub fn divider(&self) -> u32 {
        self.divider
    }
    /// The loop tick the next down message is for.
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }
    /// Σ budget sent down so far [aJ].
    pub fn sent_aj(&self) -> i128 {
        self.sent_aj
    }
    /// The EaSC.
    pub fn controller(&self) -> &SequenceController<N, M> {
        &self.easc
    }
    /// Whether the budget window is open for the next tick.
    pub fn window_open(&self) -> bool {
        self.reacting.is_none() && self.easc.window_open()
    }
    /// The plan has reached its end (and its window closed).
    pub fn plan_done(&self) -> bool {
        !self.window_open()
    }
}
