//! The fault and contact detector of the sequence layer (paper section 6.3: the energy
//! information tells when the robot does not behave as modelled).
//!
//! It reads the up messages the sequence layer reads: the tank level `E_tank(k)` and, from two
//! of them, its rate `(E_tank(k) − E_tank(j)) / ((k − j)·T)`, which by eq. 5 is the mean of
//! `(ΔH_budget − ΔH_ex)/T` over the ticks between them (so an up message a host skipped loses
//! nothing). The rate is low-pass filtered (time constant [`Detector::filter_time`]), and so
//! is the power the robot takes, `ΔH_ex/T` of the up messages read (an up message sent over a
//! link carries `ΔH_ex`, not the budget).
//!
//! Four alarms, each with its threshold from the model (`easc.detector`, see
//! [`config::Detector`](crate::config::Detector)):
//!
//! | kind | signal | raised when |
//! |---|---|---|
//! | `fault` (energy) | `E_tank − E_tank(0)` | below −`energy_threshold` J: the robot took more than the plan paid for (friction, a load, a leak) |
//! | `fault` (power) | filtered rate | below −(`power_threshold` + u·exchanged power) W |
//! | `contact` (energy) | `E_tank − E_tank(0)` | above +`energy_threshold` J: the robot took less than planned (blocked by something the model lacks) |
//! | `contact` (power) | filtered rate | above +(`power_threshold` + u·exchanged power) W |
//!
//! (u is the model's `uncertainty`: a flow of P watts is only modelled to ±u·P, so a mismatch
//! within that band is not an alarm.)
//!
//! **The adaptation's own slowdown is not a contact.** The budget credited for a stretch of the
//! plan pays for that stretch at the nominal speed; when the adaptation runs it at a rate
//! r < 1 the robot needs less (its losses and kinetic energy fall with the speed), so the tank
//! fills although nothing blocks the robot. The sequence layer tells the detector each
//! budget `b` it sends and the rate `r` it sent it at ([`Detector::sent`]); the part
//! `(1 − r)·b` (b > 0) is budget the slowdown withheld from the motion. The contact alarms
//! allow for it: the energy alarm above `energy_threshold` + Σ withheld, the power alarm above
//! its threshold + the withheld power (filtered like the tank's rate). At the nominal rate
//! nothing is withheld and the alarms are as in the table; the fault alarms never change.
//!
//! **With the loop layer's passivity limiter** the tank is held at its floor and no longer shows
//! a robot that asks for more than its budget; the sequence layer then hands the detector the
//! balance [`Up::e_balance`](super::Up::e_balance) (the tank less the energy the limiter
//! withheld that the tank could not have paid) as the tank's level, so the alarms above watch
//! the deficit the tank would show; without a limiter the balance is the tank, bit for bit.
//!
//! An alarm raises one [`Event`] when its signal crosses the threshold; while the alarm holds,
//! the event's magnitude follows the signal's largest excursion; it re-arms when the signal
//! falls below half the threshold. Only the budget window is watched: after the plan's end
//! the budget is zero and the energy the robot returns when it brakes is by design.
//!
//! Events go into a fixed array ([`Events`], [`EVENT_CAPACITY`] of them); more are counted,
//! not kept. Nothing is allocated per tick.

/// Events a run keeps (later ones are counted in [`Events::overflow`]).
pub const EVENT_CAPACITY: usize = 32;

/// What an [`Event`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// The tank fell by more than the energy threshold below its initial level [J].
    FaultEnergy,
    /// The tank drained faster than the power threshold [W].
    FaultPower,
    /// The tank rose by more than the energy threshold above its initial level [J].
    ContactEnergy,
    /// The tank filled faster than the power threshold [W].
    ContactPower,
}

impl EventKind {
    /// Every kind, in the order of the alarms.
    pub const ALL: [EventKind; 4] = [
        EventKind::FaultEnergy,
        EventKind::FaultPower,
        EventKind::ContactEnergy,
        EventKind::ContactPower,
    ];
    /// `fault` or `contact`.
    pub const fn name(self) -> &'static str {
        match self {
            EventKind::FaultEnergy | EventKind::FaultPower => "fault",
            EventKind::ContactEnergy | EventKind::ContactPower => "contact",
        }
    }
    /// The signal that raised it: `energy` or `power`.
    pub const fn signal(self) -> &'static str {
        match self {
            EventKind::FaultEnergy | EventKind::ContactEnergy => "energy",
            EventKind::FaultPower | EventKind::ContactPower => "power",
        }
    }
    /// The unit of the magnitude: `J` or `W`.
    pub const fn unit(self) -> &'static str {
        match self {
            EventKind::FaultEnergy | EventKind::ContactEnergy => "J",
            EventKind::FaultPower | EventKind::ContactPower => "W",
        }
    }
    const fn index(self) -> usize {
        self as usize
    }
}

/// One detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Time of the loop tick the alarm was raised at [s].
    pub t: f64,
    /// What was detected.
    pub kind: EventKind,
    /// The largest excursion of the signal while the alarm held (J or W, positive).
    pub magnitude: f64,
}

const NO_EVENT: Event = Event {
    t: 0.0,
    kind: EventKind::FaultEnergy,
    magnitude: 0.0,
};

/// The events of a run: a fixed array and a count of those that did not fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Events {
    buf: [Event; EVENT_CAPACITY],
    len: usize,
    /// Events raised after the array was full (not kept).
    pub overflow: u64,
}

impl Default for Events {
    fn default() -> Self {
        Self {
            buf: [NO_EVENT; EVENT_CAPACITY],
            len: 0,
            overflow: 0,
        }
    }
}

impl Events {
    /// The events kept, in time order.
    pub fn as_slice(&self) -> &[Event] {
        &self.buf[..self.len]
    }
    /// Whether no event was raised at all.
    pub fn is_empty(&self) -> bool {
        self.len == 0 && self.overflow == 0
    }
    /// The first event of a kind name (`fault` or `contact`).
    pub fn first(&self, name: &str) -> Option<&Event> {
        self.as_slice().iter().find(|e| e.kind.name() == name)
    }
    fn push(&mut self, e: Event) -> Option<usize> {
        if self.len < EVENT_CAPACITY {
            self.buf[self.len] = e;
            self.len += 1;
            Some(self.len - 1)
        } else {
            self.overflow += 1;
            None
        }
    }
}

/// A filter state below 1e-200 (W) is 0: once a run settles the low-pass states decay
/// geometrically into subnormal numbers, whose arithmetic costs about a hundred times a normal
/// one on x86 — every tick, for the rest of a long run. No threshold is that small.
#[inline(always)]
fn flush(x: f64) -> f64 {
    if x.abs() < 1e-200 {
        0.0
    } else {
        x
    }
}

/// The smallest thresholds a plan gets (a plan that needs no energy would otherwise alarm on
/// rounding): 1 mJ and 1 mW.
pub const MIN_ENERGY_THRESHOLD: f64 = 1e-3;
/// See [`MIN_ENERGY_THRESHOLD`].
pub const MIN_POWER_THRESHOLD: f64 = 1e-3;

/// The detector (see the module documentation). Allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Detector {
    period: f64,
    /// `1 / period`, and the filter's gain over one period (the common case of one up message
    /// per loop tick costs no division).
    inv_period: f64,
    gain_one: f64,
    /// Alarms active now (`active` slots that are `Some`).
    n_active: u8,
    energy_threshold: f64,
    power_threshold: f64,
    tau: f64,
    uncertainty: f64,
    exchanged_power: f64,
    e0: f64,
    last: Option<(u64, f64)>,
    rate: f64,
    /// Σ budget the adaptation's slowdown withheld from the motion so far [J], its value at
    /// the last up message read, and its filtered rate [W] ([`Detector::sent`]).
    withheld: f64,
    withheld_seen: f64,
    withheld_rate: f64,
    active: [Option<Option<usize>>; 4],
    events: Events,
}

impl Detector {
    /// A detector for a plan whose budget is `plan_budget` J over `plan_duration` s, at loop
    /// period `period` s, from the model's block `cfg`; the tank starts at `initial_tank` J.
    ///
    /// Thresholds the block leaves at 0 are derived from its `uncertainty` u: the energy
    /// threshold is `u·|plan_budget|`, the power threshold `u·|plan_budget|/plan_duration` (the
    /// plan's mean power), each at least [`MIN_ENERGY_THRESHOLD`] / [`MIN_POWER_THRESHOLD`]. A
    /// plan budget that is not finite (not computed) counts as 0.
    pub fn new(
        cfg: &crate::config::Detector,
        plan_budget: f64,
        plan_duration: f64,
        period: f64,
        initial_tank: f64,
    ) -> Self {
        let budget = if plan_budget.is_finite() {
            plan_budget.abs()
        } else {
            0.0
        };
        let mean_power = if plan_duration > 0.0 {
            budget / plan_duration
        } else {
            0.0
        };
        let pick = |given: f64, derived: f64, min: f64| {
            if given > 0.0 {
                given
            } else {
                (cfg.uncertainty * derived).max(min)
            }
        };
        let tau = Self::filter_time(period);
        Self {
            period,
            inv_period: 1.0 / period,
            gain_one: (period / tau).min(1.0),
            n_active: 0,
            energy_threshold: pick(cfg.energy_threshold, budget, MIN_ENERGY_THRESHOLD),
            power_threshold: pick(cfg.power_threshold, mean_power, MIN_POWER_THRESHOLD),
            tau,
            uncertainty: cfg.uncertainty,
            exchanged_power: 0.0,
            e0: initial_tank,
            last: None,
            rate: 0.0,
            withheld: 0.0,
            withheld_seen: 0.0,
            withheld_rate: 0.0,
            active: [None; 4],
            events: Events::default(),
        }
    }

    /// The rate filter's time constant at loop period `period`: 20 ms, or five periods if
    /// that is longer.
    pub fn filter_time(period: f64) -> f64 {
        (5.0 * period).max(0.02)
    }

    /// The energy threshold in use [J].
    pub fn energy_threshold(&self) -> f64 {
        self.energy_threshold
    }
    /// The power threshold in use [W].
    pub fn power_threshold(&self) -> f64 {
        self.power_threshold
    }
    /// The events so far.
    pub fn events(&self) -> &Events {
        &self.events
    }
    /// Whether a `contact` alarm (energy or power) holds now (whether or not its event fitted
    /// in [`Events`]).
    #[inline]
    pub fn contact_active(&self) -> bool {
        self.active[EventKind::ContactEnergy.index()].is_some()
            || self.active[EventKind::ContactPower.index()].is_some()
    }
    /// The filtered rate of the tank now [W].
    pub fn rate(&self) -> f64 {
        self.rate
    }
    /// Σ budget the adaptation's slowdown withheld from the motion so far [J].
    pub fn withheld(&self) -> f64 {
        self.withheld
    }

    /// The sequence layer sent a budget `dh_budget` [J] at time-scaling rate `rate` (1 =
    /// nominal): `(1 − rate)·dh_budget` of a positive budget is withheld from the motion by the
    /// slowdown, and the contact alarms allow for it. Values that are not finite are ignored.
    #[inline]
    pub fn sent(&mut self, dh_budget: f64, rate: f64) {
        let w = (1.0 - rate).max(0.0) * dh_budget.max(0.0);
        if w.is_finite() {
            self.withheld += w;
        }
    }

    /// How many of the kept events are final: those before the first whose alarm still
    /// holds (its magnitude may still grow). A recorder writes events up to here, in order.
    pub fn settled(&self) -> usize {
        self.active
            .iter()
            .filter_map(|a| a.flatten())
            .min()
            .unwrap_or(self.events.len)
    }

    /// Read the tank level `e_tank` [J] of loop tick `tick` (the balance
    /// [`Up::e_balance`](super::Up::e_balance), which is the tank's level without a passivity
    /// limiter) and the energy `dh_ex` [J] the robot took in it; `watch` is false outside the budget window (the signals are tracked, no
    /// alarm is raised). An up message older than the last one read is ignored; values that
    /// are not finite are ignored.
    #[inline]
    pub fn observe(&mut self, tick: u64, e_tank: f64, dh_ex: f64, watch: bool) {
        if !e_tank.is_finite() || !dh_ex.is_finite() {
            return;
        }
        if let Some((k0, e_prev)) = self.last {
            if tick <= k0 {
                return;
            }
            let (p, a) = if tick == k0 + 1 {
                ((e_tank - e_prev) * self.inv_period, self.gain_one)
            } else {
                let dt = (tick - k0) as f64 * self.period;
                ((e_tank - e_prev) / dt, (dt / self.tau).min(1.0))
            };
            self.rate = flush(self.rate + a * (p - self.rate));
            self.exchanged_power =
                flush(self.exchanged_power + a * (dh_ex * self.inv_period - self.exchanged_power));
            // the withheld budget's rate over the same interval, filtered alike
            let dw = self.withheld - self.withheld_seen;
            let pw = if tick == k0 + 1 {
                dw * self.inv_period
            } else {
                dw / ((tick - k0) as f64 * self.period)
            };
            self.withheld_rate = flush(self.withheld_rate + a * (pw - self.withheld_rate));
        }
        self.withheld_seen = self.withheld;
        self.last = Some((tick, e_tank));
        if !watch {
            return;
        }
        let d = e_tank - self.e0;
        let et = self.energy_threshold;
        let pt = self.power_threshold + self.uncertainty * self.exchanged_power.abs();
        let r = self.rate;
        // a surplus up to what the slowdown withheld is the adaptation's, not a contact
        let (d_c, r_c) = (d - self.withheld, r - self.withheld_rate);
        // nothing active and every signal within its threshold: no alarm can change (the
        // common tick, four comparisons)
        if self.n_active == 0 && -d <= et && d_c <= et && -r <= pt && r_c <= pt {
            return;
        }
        let t = tick as f64 * self.period;
        self.alarm(EventKind::FaultEnergy, t, -d, et);
        self.alarm(EventKind::FaultPower, t, -r, pt);
        self.alarm(EventKind::ContactEnergy, t, d_c, et);
        self.alarm(EventKind::ContactPower, t, r_c, pt);
    }

    #[inline]
    fn alarm(&mut self, kind: EventKind, t: f64, value: f64, threshold: f64) {
        let slot = &mut self.active[kind.index()];
        match *slot {
            None => {
                if value > threshold {
                    *slot = Some(self.events.push(Event {
                        t,
                        kind,
                        magnitude: value,
                    }));
                    self.n_active += 1;
                }
            }
            Some(idx) => {
                if let Some(i) = idx {
                    let m = &mut self.events.buf[i].magnitude;
                    *m = m.max(value);
                }
                if value < 0.5 * threshold {
                    *slot = None;
                    self.n_active -= 1;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Detector as Cfg;

    fn det(e: f64, p: f64) -> Detector {
        let cfg = Cfg {
            uncertainty: 0.2,
            energy_threshold: e,
            power_threshold: p,
            ..Cfg::default()
        };
        Detector::new(&cfg, 1.0, 1.0, 1e-3, 0.0)
    }

    #[test]
    fn derived_thresholds_are_the_uncertainty_of_the_plan() {
        let d = Detector::new(&Cfg::default(), 2.0, 4.0, 1e-3, 0.0);
        assert_eq!(d.energy_threshold(), 0.2 * 2.0);
        assert_eq!(d.power_threshold(), 0.2 * 2.0 / 4.0);
        let d = Detector::new(&Cfg::default(), f64::NAN, 4.0, 1e-3, 0.0);
        assert_eq!(d.energy_threshold(), MIN_ENERGY_THRESHOLD);
        assert_eq!(d.power_threshold(), MIN_POWER_THRESHOLD);
    }

    #[test]
    fn a_constant_drain_is_one_power_fault_then_one_energy_fault_at_the_closed_form_times() {
        // the tank drains at 2 W: the filtered rate is 2·(1 − e^{−t/τ}) (discrete: 1 − (1−a)^k)
        // and crosses 1 W at k with (1 − a)^k < 1/2; the level crosses 0.3 J at 0.15 s.
        let mut d = det(0.3, 1.0);
        let tau = Detector::filter_time(1e-3);
        let a = 1e-3 / tau;
        for k in 0..=1000u64 {
            d.observe(k, -2.0 * k as f64 * 1e-3, 0.0, true);
        }
        let ev = d.events().as_slice();
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert_eq!(ev[0].kind, EventKind::FaultPower);
        // first k ≥ 1 with 2(1 − (1−a)^k) > 1 (observations from tick 1 on)
        let k_p = (0.5f64.ln() / (1.0 - a).ln()).floor() as u64 + 1;
        assert!(
            (ev[0].t - k_p as f64 * 1e-3).abs() < 1.5e-3,
            "{} vs {k_p}",
            ev[0].t
        );
        assert!((ev[0].magnitude - 2.0).abs() < 1e-6, "{}", ev[0].magnitude);
        assert_eq!(ev[1].kind, EventKind::FaultEnergy);
        assert!((ev[1].t - 0.151).abs() < 1e-9, "{}", ev[1].t);
        assert!((ev[1].magnitude - 2.0).abs() < 1e-9);
    }

    #[test]
    fn a_level_tank_raises_nothing_and_outside_the_window_nothing_is_raised() {
        let mut d = det(0.0, 0.0);
        for k in 0..1000u64 {
            d.observe(k, 0.0, 0.0, true);
        }
        for k in 1000..2000u64 {
            d.observe(k, (k - 1000) as f64, 0.0, false);
        }
        assert!(d.events().is_empty());
    }

    #[test]
    fn a_filling_tank_is_contact_and_the_alarm_rearms_below_half() {
        let mut d = det(0.1, 1e9);
        let mut k = 0;
        let mut step = |d: &mut Detector, e: f64| {
            d.observe(k, e, 0.0, true);
            k += 1;
        };
        step(&mut d, 0.0);
        step(&mut d, 0.2); // contact
        step(&mut d, 0.06); // still above half: held
        step(&mut d, 0.2); // no new event
        step(&mut d, 0.04); // below half: re-armed
        step(&mut d, 0.3); // a second contact
        let ev = d.events().as_slice();
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert!(ev.iter().all(|e| e.kind == EventKind::ContactEnergy));
        assert_eq!(ev[0].magnitude, 0.2);
        assert_eq!(ev[1].magnitude, 0.3);
        assert_eq!(ev[1].t, 5e-3);
    }

    #[test]
    fn a_surplus_the_slowdown_withheld_is_no_contact_and_one_beyond_it_is() {
        // the sequence layer sends 2 mJ per tick at rate 0.25: 1.5 mJ of it is withheld from
        // the motion; a tank that fills by exactly that is the adaptation's, not a contact
        let run = |fill_per_tick: f64, rate: f64| {
            let mut d = det(0.05, 0.5);
            for k in 0..500u64 {
                d.sent(2e-3, rate);
                d.observe(k, fill_per_tick * k as f64, 0.0, true);
            }
            d
        };
        let slowed = run(1.5e-3, 0.25);
        assert!(slowed.events().is_empty(), "{:?}", slowed.events());
        assert!((slowed.withheld() - 500.0 * 1.5e-3).abs() < 1e-12);
        // the same fill at the nominal rate: contact (power first: 1.5 W > 0.5 W, then energy)
        let nominal = run(1.5e-3, 1.0);
        let ev = nominal.events().as_slice();
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert!(ev.iter().all(|e| e.kind.name() == "contact"));
        assert_eq!(nominal.withheld(), 0.0);
        // a fill beyond the withheld part by 1.5 W is a contact again, of that excess
        let blocked = run(3e-3, 0.25);
        let p = blocked
            .events()
            .as_slice()
            .iter()
            .find(|e| e.kind == EventKind::ContactPower);
        assert!(
            (p.unwrap().magnitude - 1.5).abs() < 1e-6,
            "{:?}",
            blocked.events()
        );
        // a drain is a fault whatever the rate: the slowdown widens no fault alarm
        let mut d = det(0.05, 0.5);
        for k in 0..500u64 {
            d.sent(2e-3, 0.25);
            d.observe(k, -1.5e-3 * k as f64, 0.0, true);
        }
        let ev = d.events().as_slice();
        assert!(
            !ev.is_empty() && ev.iter().all(|e| e.kind.name() == "fault"),
            "{ev:?}"
        );
        // a budget that is negative or not finite withholds nothing
        let mut d = det(0.05, 0.5);
        d.sent(-1.0, 0.0);
        d.sent(f64::NAN, 0.5);
        d.sent(1.0, f64::INFINITY);
        assert_eq!(d.withheld(), 0.0);
    }

    #[test]
    fn events_beyond_the_capacity_are_counted() {
        let mut d = det(0.1, 1e9);
        for k in 0..(4 * EVENT_CAPACITY as u64) {
            d.observe(k, if k % 2 == 1 { 1.0 } else { 0.0 }, 0.0, true);
        }
        assert_eq!(d.events().as_slice().len(), EVENT_CAPACITY);
        assert_eq!(d.events().overflow, EVENT_CAPACITY as u64);
        // skipped and stale up messages change nothing
        let before = d.clone();
        d.observe(3, 5.0, 0.0, true);
        d.observe(10_000, f64::NAN, 0.0, true);
        assert_eq!(d, before);
    }
}
