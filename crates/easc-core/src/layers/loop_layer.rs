use super::passivity::{Limited, Passivity, PassivityParams};
use super::{Down, Up};
use crate::control::ControlLaw;
use crate::energy::tank::{finite, sat_add};
use crate::energy::{
    to_attojoules, to_joules, Battery, BatteryParams, EnergyObserver, EnergyTank, TankFault,
};
use crate::error::{check_signal, check_signal_range, positive, Error, Result};
use crate::limits::{Limit, FEEDBACK_MOMENTUM, FEEDBACK_POSITION};
use crate::policy::SafeBehaviour;
use crate::ports::{Causality, Position, Quantity};

type Steering<L, const N: usize> = <<L as ControlLaw<N>>::Port as Causality<N>>::Steering;
type Feedback<L, const N: usize> = <<L as ControlLaw<N>>::Port as Causality<N>>::Feedback;

/// Why the safe behaviour was latched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TripCause {
    /// No setpoint for longer than the watchdog time.
    Watchdog,
    /// The host woke the loop too late (a stall; see the real-time host).
    Stall,
    /// A deadline miss under the `safe_stop` policy.
    DeadlineMiss,
}

impl TripCause {
    /// Lower-case name.
    pub const fn name(self) -> &'static str {
        match self {
            TripCause::Watchdog => "watchdog",
            TripCause::Stall => "stall",
            TripCause::DeadlineMiss => "deadline_miss",
        }
    }
}

/// Settings of a [`LoopLayer`] besides its control law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopParams<const N: usize> {
    /// Loop period `T` [s].
    pub period: f64,
    /// Robot mass per DOF the layer estimates `E_kin` with (`kinetic_mass`) [kg].
    pub kinetic_mass: [f64; N],
    /// Watchdog: the longest run of loop ticks without a setpoint before the safe behaviour
    /// (`u64::MAX`: never).
    pub watchdog_ticks: u64,
    /// What the layer does once tripped.
    pub safe_behaviour: SafeBehaviour,
}

impl<const N: usize> LoopParams<N> {
    /// A layer at `period` with `kinetic_mass`, no watchdog, braking when tripped.
    pub fn new(period: f64, kinetic_mass: [f64; N]) -> Self {
        Self {
            period,
            kinetic_mass,
            watchdog_ticks: u64::MAX,
            safe_behaviour: SafeBehaviour::Brake,
        }
    }
}

/// What the loop layer counted over its run besides the tank's own ledger (Σ credited and
/// Σ debited are the tank's, exact: [`EnergyTank::credited`], [`EnergyTank::debited`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopCounters {
    /// Σ budget that arrived while the safe behaviour was active and was not booked [aJ].
    pub discarded_aj: i128,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks run without a setpoint for that tick (outside the safe behaviour).
    pub starved: u64,
    /// Ticks run in the safe behaviour.
    pub safe_ticks: u64,
    /// Tick and cause of the trip, if the safe behaviour was latched.
    pub tripped: Option<(u64, TripCause)>,
    /// Ticks whose steering the passivity limiter scaled down.
    pub limited: u64,
    /// Σ energy the passivity limiter withheld (the bound the law's steering asked for minus
    /// the bound of the steering held, [`Limited::withheld`]) [J].
    pub withheld: f64,
    /// Σ negative budget the passivity limiter refused to book because it would have taken
    /// the tank under its floor [aJ] (≥ 0).
    pub refused_aj: i128,
    /// Σ energy the passivity limiter withheld that the tank could not have paid [aJ] (≥ 0,
    /// exact over the ticks): at each tick after a limited one, how far under its floor the
    /// tank would be now had the law's steering been held unscaled over the interval, i.e.
    /// `max(0, withheld(k−1) − (E_tank(k) − floor))` with `withheld` the last tick's
    /// [`Limited::withheld`] in attojoules. Without the limiter the tank itself would show
    /// this deficit; with it the tank stays at its floor and this count carries it up
    /// ([`Up::e_balance`]) to the sequence layer's detector.
    pub unpaid_aj: i128,
}

/// The loop layer (paper Fig. 3): a control law, the energy observer on its power port (eq. 4)
/// with the tank (eq. 5), a watchdog and a safe behaviour. Generic over the control law and
/// so over the causality of its port (force/position, eq. 1, or velocity/momentum, eq. 2).
///
/// A host hands it every [`Down`] message as it arrives ([`offer`](Self::offer)) and calls
/// [`tick`](Self::tick) once per loop period with the feedback; the tick returns the steering
/// to hold and fills the [`Up`] message. Within tick `k`:
///
/// 1. the feedback `Fb(k)` is range-checked (refused: nothing changes);
/// 2. the watchdog: no setpoint for more than `watchdog_ticks` latches the safe behaviour;
/// 3. `ΔH_ex(k) = St(k−1)·(Fb(k) − Fb(k−1))` and `E_tank(k) = E_tank(k−1) + ΔH_budget(k) −
///    ΔH_ex(k)`, where `ΔH_budget(k)` is the exact sum of the budgets offered since the last
///    tick — one ledger operation per tick, whatever the transport;
/// 4. `St(k)` from the control law (or the safe behaviour), held until the next tick;
/// 5. `E_pot` from the law, `E_kin` estimated from the layer's own signals.
///
/// Budget offered while the safe behaviour is active is counted as discarded and never booked.
/// Before the first setpoint the law holds the robot where it is. Allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopLayer<L: ControlLaw<N>, const N: usize> {
    law: L,
    observer: EnergyObserver<L::Port, N>,
    held: Steering<L, N>,
    params: LoopParams<N>,
    inv_period: f64,
    setpoint: Position<N>,
    have_setpoint: bool,
    fresh: bool,
    pending_aj: i128,
    pending_j: f64,
    /// Loop tick of the last delivery (`NEVER` before the first).
    last_delivery: u64,
    /// Loop tick of the last tick run (`NEVER` before the first).
    last_tick: u64,
    safe: bool,
    hold: Option<Position<N>>,
    counters: LoopCounters,
    /// The passivity limiter, when on.
    passivity: Option<Passivity<N>>,
    /// The battery account, when kept.
    battery: Option<Battery>,
    /// `passivity` or `battery` is on (one test per tick and hook).
    guarded: bool,
    /// What the limiter did in the last tick, and the battery's charge after it [J] (both
    /// zero without them; read by hosts for their records).
    last: (Limited, f64),
}

/// "No tick yet" for the tick-valued fields.
const NEVER: u64 = u64::MAX;

fn feedback_limit(q: Quantity) -> &'static Limit {
    match q {
        Quantity::Momentum => &FEEDBACK_MOMENTUM,
        _ => &FEEDBACK_POSITION,
    }
}

impl<L: ControlLaw<N>, const N: usize> LoopLayer<L, N> {
    /// Build around `law`, with the robot's feedback at the start and the tank.
    pub fn new(
        law: L,
        params: LoopParams<N>,
        initial_feedback: Feedback<L, N>,
        tank: EnergyTank,
    ) -> Result<Self> {
        positive(
            || "rates.loop".into(),
            params.period,
            "a finite period > 0 [s]",
        )?;
        for (i, m) in params.kinetic_mass.iter().enumerate() {
            positive(
                || format!("loop_controller.kinetic_mass[{i}]"),
                *m,
                "a finite mass > 0 [kg]",
            )?;
        }
        crate::limits::KINETIC_MASS
            .check_all("loop_controller.kinetic_mass", &params.kinetic_mass)?;
        let fb = <L::Port as Causality<N>>::feedback(&initial_feedback);
        check_signal("loop layer", "initial feedback", fb).map_err(|_| {
            Error::InvalidParameter {
                name: "loop_controller.initial_feedback".into(),
                value: format!("{fb:?}"),
                expected: "finite feedback",
                param: None,
            }
        })?;
        Ok(Self {
            law,
            observer: EnergyObserver::new(initial_feedback, tank),
            held: Default::default(),
            params,
            inv_period: 1.0 / params.period,
            setpoint: Position::ZERO,
            have_setpoint: false,
            fresh: false,
            pending_aj: 0,
            pending_j: 0.0,
            last_delivery: NEVER,
            last_tick: NEVER,
            safe: false,
            hold: None,
            counters: LoopCounters::default(),
            passivity: None,
            battery: None,
            guarded: false,
            last: (Limited::default(), 0.0),
        })
    }

    /// The same layer with the passivity limiter of `p` (a no-op when `p.enabled` is false):
    /// `E_tank ≥ p.floor` at every tick, see [`PassivityParams`] and the `passivity` module.
    /// `velocity` is the robot's velocity at the start (the limiter's bounds start there).
    /// Refused (naming `loop_controller.passivity.floor`) when the floor is out of its range
    /// or above the tank's level now. Call before the first tick.
    pub fn with_passivity(mut self, p: &PassivityParams, velocity: [f64; N]) -> Result<Self> {
        if !p.enabled {
            self.passivity = None;
            self.guarded = self.battery.is_some();
            return Ok(self);
        }
        let key = crate::config::ParamKey::of(&crate::config::PASSIVITY_FLOOR);
        let limit = &crate::limits::PASSIVITY_FLOOR;
        if !limit.contains(p.floor) {
            return Err(key.out_of_range(p.floor, limit));
        }
        if to_attojoules(p.floor) > self.observer.tank.level_attojoules() {
            return Err(key.invalid(
                format!("{} J", p.floor),
                "a floor at most the tank's initial level (energy_tank.initial) [J]",
            ));
        }
        for (i, v) in velocity.iter().enumerate() {
            check_signal("loop layer", "initial velocity", &[*v]).map_err(|_| {
                Error::InvalidParameter {
                    name: format!("plant.velocity[{i}]"),
                    value: format!("{v}"),
                    expected: "a finite velocity [m/s]",
                    param: None,
                }
            })?;
        }
        self.passivity = Some(Passivity::new(
            p.floor,
            p.anti_windup,
            self.params.period,
            self.params.kinetic_mass,
            velocity,
        ));
        self.guarded = true;
        Ok(self)
    }

    /// The same layer keeping the battery account of `b` (a no-op when `b.enabled` is false);
    /// refused, naming the parameter, for a value out of range.
    pub fn with_battery(mut self, b: &BatteryParams) -> Result<Self> {
        self.battery = if b.enabled {
            Some(Battery::new(b)?)
        } else {
            None
        };
        self.last.1 = self.battery.map_or(0.0, |b| to_joules(b.charge_aj()));
        self.guarded = self.passivity.is_some() || self.battery.is_some();
        Ok(self)
    }

    /// The same layer with its watchdog (`watchdog_ticks`, see [`LoopParams`]) and safe
    /// behaviour set (a host's `runtime:` policy); call before the first tick.
    pub fn with_watchdog(mut self, watchdog_ticks: u64, safe_behaviour: SafeBehaviour) -> Self {
        self.params.watchdog_ticks = watchdog_ticks;
        self.params.safe_behaviour = safe_behaviour;
        self
    }

    /// Apply a host's runtime policy before the first tick: the watchdog, in loop ticks
    /// (`u64::MAX`: never), and the safe behaviour.
    pub fn set_policy(&mut self, watchdog_ticks: u64, safe_behaviour: SafeBehaviour) {
        self.params.watchdog_ticks = watchdog_ticks;
        self.params.safe_behaviour = safe_behaviour;
    }

    /// Leave the safe behaviour at tick `now`, for a host whose setpoint source has been
    /// re-established (over a network: a sequence session opened anew after the watchdog time
    /// of silence). Until the next setpoint the law holds the robot where it is; what was
    /// discarded stays discarded and the first trip stays in the counters. No effect when the
    /// layer is not tripped.
    pub fn resume(&mut self, now: u64) {
        if self.safe {
            self.safe = false;
            self.hold = None;
            self.have_setpoint = false;
            self.fresh = false;
            self.last_delivery = now;
        }
    }

    /// Take a down message that arrived at loop tick `now` (the host's clock, in loop ticks).
    /// Its setpoint is range-checked and its joule value must be finite (refused: nothing
    /// changes); its budget is booked with the
    /// next tick's exchange, exactly. While the safe behaviour is active the message is
    /// counted and its budget discarded.
    #[inline]
    pub fn offer(&mut self, down: &Down<N>, now: u64) -> Result<()> {
        check_signal_range("loop layer", "setpoint", &down.setpoint, &FEEDBACK_POSITION)?;
        if !finite(down.dh_budget) {
            // an estimator whose models diverged: refused like any non-finite quantum
            return Err(Error::NonFiniteEnergy {
                component: "energy tank",
                what: "dH_budget",
                value: down.dh_budget,
            });
        }
        self.last_delivery = now;
        if self.safe {
            self.counters.discarded_aj = sat_add(self.counters.discarded_aj, down.budget_aj);
            return Ok(());
        }
        self.pending_aj = sat_add(self.pending_aj, down.budget_aj);
        self.pending_j += down.dh_budget;
        self.setpoint = Position(down.setpoint);
        self.have_setpoint = true;
        self.fresh |= down.tick == now;
        Ok(())
    }

    /// Book budget without a setpoint (a budget the link released later, see easc-wire's
    /// ledger), with the next tick's exchange. Discarded in the safe behaviour.
    #[inline]
    pub fn credit(&mut self, budget_aj: i128) {
        if self.safe {
            self.counters.discarded_aj = sat_add(self.counters.discarded_aj, budget_aj);
        } else {
            self.pending_aj = sat_add(self.pending_aj, budget_aj);
            self.pending_j += crate::energy::to_joules(budget_aj);
        }
    }

    /// Latch the safe behaviour now (a host-side cause: a stall, a deadline policy). The
    /// position to hold is the one measured at the next tick.
    pub fn trip(&mut self, now: u64, cause: TripCause) {
        if !self.safe {
            self.safe = true;
            self.hold = None;
            self.counters.tripped = Some((now, cause));
            self.counters.discarded_aj = sat_add(self.counters.discarded_aj, self.pending_aj);
            self.pending_aj = 0;
            self.pending_j = 0.0;
        }
    }

    /// Choose what the layer does once tripped (a host applying its policy before the run;
    /// takes effect at the next trip, a latched one keeps its behaviour).
    pub fn set_safe_behaviour(&mut self, safe_behaviour: SafeBehaviour) {
        if !self.safe {
            self.params.safe_behaviour = safe_behaviour;
        }
    }

    /// Whether the watchdog would trip at tick `now` (no setpoint for longer than the
    /// watchdog time since the last delivery; never before the first one).
    #[inline]
    fn silent(&self, now: u64) -> bool {
        !self.fresh
            && self.last_delivery != NEVER
            && now.saturating_sub(self.last_delivery) > self.params.watchdog_ticks
    }

    /// Check a feedback as [`tick`](Self::tick) does first (finite, inside the run-time range
    /// of its quantity): a host that runs other parts of the stack before the loop layer calls
    /// this before any of them, so that a refused measurement changes no state anywhere.
    #[inline]
    pub fn check_feedback(&self, feedback: &Feedback<L, N>) -> Result<()> {
        let limit = feedback_limit(<L::Port as Causality<N>>::FEEDBACK);
        check_signal_range(
            "loop layer",
            limit.key,
            <L::Port as Causality<N>>::feedback(feedback),
            limit,
        )
    }

    /// One loop tick at tick `now` with the feedback `Fb(now)`; returns the steering to hold
    /// and fills `up`. A refused feedback (non-finite, out of range) or energy quantum leaves
    /// the layer exactly as it was.
    #[inline]
    pub fn tick(
        &mut self,
        now: u64,
        feedback: &Feedback<L, N>,
        up: &mut Up<N>,
    ) -> Result<Steering<L, N>> {
        self.check_feedback(feedback)?;
        if !self.safe && self.silent(now) {
            self.trip(now, TripCause::Watchdog);
        }
        if self.safe {
            // through a message of its own: a caller's `up` that lives in registers stays there
            let mut safe_up = Up::default();
            let steering = self.tick_safe(now, feedback, &mut safe_up)?;
            *up = safe_up;
            Ok(steering)
        } else {
            self.tick_as::<false>(now, feedback, up)
        }
    }

    /// [`tick`](Self::tick) in the safe behaviour (out of line: a tick outside it does not
    /// carry it).
    #[cold]
    #[inline(never)]
    fn tick_safe(
        &mut self,
        now: u64,
        feedback: &Feedback<L, N>,
        up: &mut Up<N>,
    ) -> Result<Steering<L, N>> {
        self.tick_as::<true>(now, feedback, up)
    }

    /// The tick after the feedback check and the watchdog, with `SAFE` the safe behaviour's
    /// state (which nothing in it changes).
    #[inline(always)]
    fn tick_as<const SAFE: bool>(
        &mut self,
        now: u64,
        feedback: &Feedback<L, N>,
        up: &mut Up<N>,
    ) -> Result<Steering<L, N>> {
        debug_assert_eq!(self.safe, SAFE);
        let fb = <L::Port as Causality<N>>::feedback(feedback);
        let previous = *self.observer.sampler.previous_feedback();
        // ΔH_ex and the tank first, then commit the sample: a refused quantum (an overflowed
        // exchange) leaves the layer as it was
        // (both 0 in the safe behaviour: the trip discards them, and `offer` and `credit` do
        // not add to them while it lasts)
        let (mut budget, mut budget_j) = (self.pending_aj, self.pending_j);
        let dh_ex = self.observer.sampler.exchanged(&self.held, feedback);
        if self.guarded {
            (budget, budget_j) = self.guard_exchange(budget, budget_j, dh_ex);
        }
        let e_tank = self.observer.tank.update_exact(budget, dh_ex)?;
        self.observer.sampler.advance(feedback);
        self.pending_aj = 0;
        self.pending_j = 0.0;
        let held_before = self.held;
        let setpoint;
        let steering = if SAFE {
            let s;
            (s, setpoint) = self.safe_steering(now, feedback, &previous);
            s
        } else {
            setpoint = if self.have_setpoint {
                self.setpoint
            } else {
                self.law.position(feedback)
            };
            self.law.steer(&setpoint, feedback)
        };
        let mut steering = steering;
        let mut e_balance = e_tank;
        if self.guarded {
            let prev = <L::Port as Causality<N>>::feedback(&previous);
            let gap = if self.last_tick == NEVER {
                1
            } else {
                now.saturating_sub(self.last_tick).max(1)
            };
            // the tank less what was withheld unpaid, as a host across a link computes it from
            // the two figures it carries (`E_tank` and the exact count): the same bits
            e_balance = e_tank - self.limit_steering(&mut steering, &held_before, (fb, prev), gap);
        }
        self.held = steering;
        let c = &mut self.counters;
        c.ticks += 1;
        if SAFE {
            c.safe_ticks += 1;
        } else if !self.fresh {
            c.starved += 1;
        }
        *up = Up {
            tick: now,
            feedback: *fb,
            position: self.law.position(feedback).0,
            steering: *<L::Port as Causality<N>>::steering(&steering),
            dh_ex,
            dh_budget: budget_j,
            budget_aj: budget,
            e_kin: self.law.kinetic_energy(
                &self.params.kinetic_mass,
                feedback,
                &previous,
                &held_before,
                self.inv_period,
            ),
            e_pot: self.law.potential_energy(),
            e_tank,
            setpoint: setpoint.0,
            fresh: self.fresh,
            safe: SAFE,
            e_balance,
        };
        self.fresh = false;
        self.last_tick = now;
        Ok(steering)
    }

    /// The steering of the safe behaviour and the setpoint it holds (out of line: a tick
    /// outside it does not carry it).
    #[cold]
    #[inline(never)]
    fn safe_steering(
        &mut self,
        now: u64,
        feedback: &Feedback<L, N>,
        previous: &Feedback<L, N>,
    ) -> (Steering<L, N>, Position<N>) {
        let hold = *self.hold.get_or_insert_with(|| self.law.position(feedback));
        match self.params.safe_behaviour {
            SafeBehaviour::HoldPosition => (self.law.steer(&hold, feedback), hold),
            SafeBehaviour::Brake => {
                // keep the law's state moving with the robot, then damp to rest over the
                // interval that really elapsed
                let setpoint = self.law.position(feedback);
                let _ = self.law.steer(&setpoint, feedback);
                let gap = if self.last_tick == NEVER {
                    1
                } else {
                    now.saturating_sub(self.last_tick).max(1)
                };
                let s = self
                    .law
                    .brake(feedback, previous, gap as f64 * self.params.period);
                (s, setpoint)
            }
        }
    }

    /// Before the tank books this tick (limiter or battery on; out of line, so that a layer
    /// without them does not pay for it): the part of a negative `budget` that keeps the tank
    /// at or above the passivity floor after the exchange `dh_ex` — (booked [aJ], booked [J]),
    /// the rest counted as refused — and the exchange booked in the battery account. A
    /// non-finite `dh_ex`, which the tank then refuses, changes nothing here either.
    #[cold]
    #[inline(never)]
    fn guard_exchange(&mut self, budget: i128, budget_j: f64, dh_ex: f64) -> (i128, f64) {
        if !dh_ex.is_finite() {
            return (budget, budget_j);
        }
        let dh_ex_aj = to_attojoules(dh_ex);
        if let Some(b) = &mut self.battery {
            b.book(dh_ex_aj);
            self.last.1 = to_joules(b.charge_aj());
        }
        let Some(p) = &self.passivity else {
            return (budget, budget_j);
        };
        let lowest = p
            .floor_aj
            .saturating_sub(self.observer.tank.level_attojoules())
            .saturating_add(dh_ex_aj)
            .min(0);
        if budget < lowest {
            let c = &mut self.counters;
            c.refused_aj = c.refused_aj.saturating_add(lowest - budget);
            (lowest, to_joules(lowest))
        } else {
            (budget, budget_j)
        }
    }

    /// Scale the steering for the next interval so that its debit fits the tank above the
    /// floor, and carry the limiter's velocity bounds (out of line, see above). Returns the
    /// energy withheld unpaid so far ([`LoopCounters::unpaid_aj`]) [J].
    #[cold]
    #[inline(never)]
    fn limit_steering(
        &mut self,
        steering: &mut Steering<L, N>,
        held_before: &Steering<L, N>,
        fb: (&[f64; N], &[f64; N]),
        gap: u64,
    ) -> f64 {
        let level = self.observer.tank.level_attojoules();
        let Some(p) = &mut self.passivity else {
            return 0.0;
        };
        let momentum = matches!(<L::Port as Causality<N>>::FEEDBACK, Quantity::Momentum);
        if momentum {
            // the robot's friction, from the impulse the drive gave over that interval
            let first = self.last_tick == NEVER;
            p.observe_drive(
                <L::Port as Causality<N>>::steering(held_before),
                fb,
                gap as f64,
                first,
            );
        } else {
            // the velocity bounds over the interval that really elapsed (`gap` periods)
            p.advance(<L::Port as Causality<N>>::steering(held_before), gap as f64);
        }
        // what the last tick withheld beyond what the tank holds now, after this tick's budget
        // and exchange: energy the robot asked for that no budget paid (see `unpaid_aj`)
        if self.last.0.active {
            let over = to_attojoules(self.last.0.withheld)
                .saturating_sub(level.saturating_sub(p.floor_aj));
            if over > 0 {
                let c = &mut self.counters;
                c.unpaid_aj = c.unpaid_aj.saturating_add(over);
            }
        }
        let commanded = *steering;
        let limited = p.limit(
            momentum,
            <L::Port as Causality<N>>::steering_mut(steering),
            <L::Port as Causality<N>>::steering(held_before),
            fb,
            level,
            gap as f64,
        );
        if limited.active {
            if p.anti_windup {
                self.law.limited(&commanded, steering);
            }
            self.counters.limited += 1;
            self.counters.withheld += limited.withheld;
        }
        self.last.0 = limited;
        to_joules(self.counters.unpaid_aj)
    }

    /// What the passivity limiter did in the last tick (nothing without the limiter).
    #[inline]
    pub fn last_limited(&self) -> Limited {
        self.last.0
    }

    /// The battery account's charge after the last tick [J] (0 without one).
    #[inline]
    pub fn battery_charge(&self) -> f64 {
        self.last.1
    }

    /// The setpoint in use (the last one offered) [m].
    pub fn setpoint(&self) -> &Position<N> {
        &self.setpoint
    }
    /// Whether a setpoint has arrived yet.
    pub fn has_setpoint(&self) -> bool {
        self.have_setpoint
    }
    /// The safe behaviour is active.
    pub fn is_safe(&self) -> bool {
        self.safe
    }
    /// The steering held now.
    pub fn held(&self) -> &Steering<L, N> {
        &self.held
    }
    /// The control law.
    pub fn law(&self) -> &L {
        &self.law
    }
    /// The tank.
    pub fn tank(&self) -> &EnergyTank {
        &self.observer.tank
    }
    /// The tank's latched fault (its `first_op` is the tick index).
    pub fn tank_fault(&self) -> Option<TankFault> {
        self.observer.tank.fault()
    }
    /// The energy observer.
    pub fn observer(&self) -> &EnergyObserver<L::Port, N> {
        &self.observer
    }
    /// What the layer counted.
    pub fn counters(&self) -> &LoopCounters {
        &self.counters
    }
    /// Its settings.
    pub fn params(&self) -> &LoopParams<N> {
        &self.params
    }
    /// Loop tick of the last delivery (`u64::MAX` before the first).
    pub fn last_delivery(&self) -> u64 {
        self.last_delivery
    }
    /// The passivity limiter's floor [J], when the limiter is on.
    pub fn passivity_floor(&self) -> Option<f64> {
        self.passivity.map(|p| to_joules(p.floor_aj))
    }
    /// The battery account, when kept.
    pub fn battery(&self) -> Option<&Battery> {
        self.battery.as_ref()
    }
    /// Budget offered and not booked yet [aJ].
    pub fn pending_aj(&self) -> i128 {
        self.pending_aj
    }
}
