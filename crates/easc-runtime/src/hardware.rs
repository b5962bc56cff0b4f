//! The physical side: the [`HardwareInterface`] a robot driver implements, and simulated plants
//! that implement it in real time.
//!
//! The executor calls, once per loop tick and in this order:
//!
//! 1. [`read_feedback`](HardwareInterface::read_feedback) — the feedback sample `Fb_rbt(k)`
//!    with the time it was taken;
//! 2. (the loop controller computes `ΔH_ex(k)` with the steering held since the last write,
//!    then the new steering);
//! 3. [`write_steering`](HardwareInterface::write_steering) — `St_LC(k)`, to be held until the
//!    next write.
//!
//! Both signals of a power pair therefore belong to the same tick (paper section 4). The trait is
//! generic over the computation [`Causality`]: force/position (steering force, feedback position)
//! and velocity/momentum (steering velocity, feedback momentum) drivers implement the same trait.
//! A user's driver implements only this trait; nothing else in the executor changes.

use crate::error::HardwareError;
use easc_core::plant::{Environment, MassDamper, MassDamperParams, PhysicalSystem, WallContact};
use easc_core::ports::{Causality, Momentum, Velocity};
use easc_core::VelocityMomentum;

/// A value with the time it was sampled or applied, in nanoseconds on the executor's clock
/// ([`monotonic_ns`](crate::clock::monotonic_ns)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped<T> {
    /// The value.
    pub value: T,
    /// When it was sampled (feedback) or applied (steering) [ns, `CLOCK_MONOTONIC`].
    pub stamp_ns: u64,
}

/// The physical side of a power port, as seen by the loop controller.
///
/// Contract (what the executor relies on):
/// - `read_feedback(now)` returns the feedback sample taken at or just before `now`; two calls
///   return samples in time order.
/// - `write_steering(st, now)` applies `st` from `now` on and holds it (zero-order hold) until
///   the next write; it returns the time at which it took effect.
/// - Neither call may block for longer than a fraction of the loop period, allocate or lock in
///   a way that can wait on a non-real-time thread.
/// - A fault is reported as a [`HardwareError`]; the executor then writes
///   [`safe_steering`](Self::safe_steering) once and stops the run.
pub trait HardwareInterface<C: Causality<N>, const N: usize> {
    /// A short name for messages and recordings.
    fn name(&self) -> &'static str;
    /// The feedback before the first tick (e.g. the encoder reading at start-up). The executor
    /// uses it as `Fb_rbt(−1)` of the energy observer.
    fn initial_feedback(&mut self, now_ns: u64) -> Result<C::Feedback, HardwareError>;
    /// Read the feedback sample of this tick.
    fn read_feedback(&mut self, now_ns: u64) -> Result<Stamped<C::Feedback>, HardwareError>;
    /// Apply a steering value and hold it. Returns when it took effect \[ns\].
    fn write_steering(&mut self, steering: &C::Steering, now_ns: u64)
        -> Result<u64, HardwareError>;
    /// The steering to apply when the run stops or faults (default: zero force / velocity).
    fn safe_steering(&self) -> C::Steering {
        C::Steering::default()
    }
    /// The robot velocity at the last feedback sample \[m/s\], for the recording (default:
    /// `None`, not measured).
    fn velocity(&self) -> Option<[f64; N]> {
        None
    }
}

fn check<const N: usize>(
    device: &'static str,
    signal: &'static str,
    v: &[f64; N],
) -> Result<(), HardwareError> {
    for (dof, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(HardwareError::NonFinite {
                device,
                signal,
                dof,
            });
        }
    }
    Ok(())
}

/// A simulated physical system — any easc-core [`PhysicalSystem`] `P` (the paper's
/// [`MassDamper`] by default) in an [`Environment`] `E` (an optional [`WallContact`] by
/// default) — running against the wall clock, on `P`'s port (either causality).
///
/// **Time.** The plant's own time starts at the first `initial_feedback`/`read_feedback` call
/// and advances in fixed sub-steps of `substep_ns`: a read at `now` integrates all sub-steps
/// whose end is ≤ `now` with the steering held (so a late tick sees a robot that moved on for
/// the whole late interval, exactly like a real one). The environment's force is evaluated at
/// the start of each sub-step and held over it, as [`System`](easc_core::System) does per
/// period. The feedback stamp is the end of the last sub-step integrated.
///
/// **Steering.** The plant is advanced lazily at reads, so a steering value written at a tick
/// acts from that tick's feedback instant on (zero transport delay: the sampled-data
/// idealisation the energy observer's `ΔH_ex = St(k−1)·(Fb(k) − Fb(k−1))` assumes). Under this
/// model `ΔH_ex` is the exact actuator work over every interval;
/// [`actuator_work`](Self::actuator_work) is the plant's own ledger of it (`Σ St·ΔFb` over
/// sub-steps: `F·Δx` on a force/position port, `v·Δp` on a velocity/momentum one), for tests.
#[derive(Debug, Clone)]
pub struct SimulatedPlant<
    const N: usize,
    P: PhysicalSystem<N> = MassDamper<N>,
    E: Environment<N> = Option<WallContact<N>>,
> {
    name: &'static str,
    plant: P,
    environment: E,
    substep_ns: u64,
    origin_ns: Option<u64>,
    steps: u64,
    steering: Steering<P, N>,
    work: f64,
}

type Steering<P, const N: usize> = <<P as PhysicalSystem<N>>::Port as Causality<N>>::Steering;
type Feedback<P, const N: usize> = <<P as PhysicalSystem<N>>::Port as Causality<N>>::Feedback;

impl<const N: usize> SimulatedPlant<N> {
    /// The paper's plant: a mass–damper with an optional wall, integrated in sub-steps of
    /// `substep_ns` nanoseconds (e.g. a tenth of the loop period).
    pub fn new(
        params: MassDamperParams<N>,
        environment: Option<WallContact<N>>,
        substep_ns: u64,
    ) -> Result<Self, easc_core::Error> {
        Self::with(
            "simulated mass-damper",
            |dt| MassDamper::new("plant", params, dt),
            environment,
            substep_ns,
        )
    }

    /// The underlying mass–damper (position, velocity, kinetic energy).
    pub fn mass_damper(&self) -> &MassDamper<N> {
        &self.plant
    }
}

impl<const N: usize, P: PhysicalSystem<N>, E: Environment<N>> SimulatedPlant<N, P, E> {
    /// Any physical system in any environment, integrated in sub-steps of `substep_ns`
    /// nanoseconds: `build` makes the physical system for a sample interval of that many
    /// seconds (its errors name the parameter). `name` names it in messages and recordings.
    pub fn with(
        name: &'static str,
        build: impl FnOnce(f64) -> Result<P, easc_core::Error>,
        environment: E,
        substep_ns: u64,
    ) -> Result<Self, easc_core::Error> {
        if substep_ns == 0 {
            return Err(easc_core::Error::InvalidParameter {
                name: "plant.substep_ns".into(),
                value: "0".into(),
                expected: "a sub-step > 0 [ns]",
                param: None,
            });
        }
        let plant = build(substep_ns as f64 * 1e-9)?;
        Ok(Self {
            name,
            plant,
            environment,
            substep_ns,
            origin_ns: None,
            steps: 0,
            steering: Default::default(),
            work: 0.0,
        })
    }

    fn advance_to(&mut self, now_ns: u64) -> u64 {
        let origin = *self.origin_ns.get_or_insert(now_ns);
        let target = now_ns.saturating_sub(origin) / self.substep_ns;
        while self.steps < target {
            let fb0 = self.plant.feedback();
            let fe = self
                .environment
                .force(&self.plant.position().0, &self.plant.velocity().0);
            self.plant.advance(&self.steering, &fe);
            let fb1 = self.plant.feedback();
            let (st, fb0, fb1) = (
                P::Port::steering(&self.steering),
                P::Port::feedback(&fb0),
                P::Port::feedback(&fb1),
            );
            for i in 0..N {
                self.work += st[i] * (fb1[i] - fb0[i]);
            }
            self.steps += 1;
        }
        origin + self.steps * self.substep_ns
    }

    /// Σ St·ΔFb done by the actuator so far \[J\] (the plant's own ledger).
    pub fn actuator_work(&self) -> f64 {
        self.work
    }
    /// The simulated physical system (position, velocity, stored energy).
    pub fn physical_system(&self) -> &P {
        &self.plant
    }
    /// Its environment.
    pub fn environment(&self) -> &E {
        &self.environment
    }
    /// Sub-steps integrated so far.
    pub fn substeps(&self) -> u64 {
        self.steps
    }
}

impl<const N: usize, P, E> HardwareInterface<P::Port, N> for SimulatedPlant<N, P, E>
where
    P: PhysicalSystem<N>,
    E: Environment<N>,
{
    fn name(&self) -> &'static str {
        self.name
    }
    fn initial_feedback(&mut self, now_ns: u64) -> Result<Feedback<P, N>, HardwareError> {
        self.advance_to(now_ns);
        Ok(self.plant.feedback())
    }
    fn velocity(&self) -> Option<[f64; N]> {
        Some(self.plant.velocity().0)
    }
    #[inline]
    fn read_feedback(&mut self, now_ns: u64) -> Result<Stamped<Feedback<P, N>>, HardwareError> {
        let stamp_ns = self.advance_to(now_ns);
        Ok(Stamped {
            value: self.plant.feedback(),
            stamp_ns,
        })
    }
    #[inline]
    fn write_steering(
        &mut self,
        steering: &Steering<P, N>,
        now_ns: u64,
    ) -> Result<u64, HardwareError> {
        check(self.name, "steering", P::Port::steering(steering))?;
        self.steering = *steering;
        Ok(now_ns)
    }
}

/// A simulated velocity-steered robot (velocity/momentum causality): an ideal velocity source
/// driving a mass `m`, so the momentum feedback after a write of `v` is `p = m·v`. Shows that a
/// velocity/momentum driver plugs into the same [`HardwareInterface`]; with it, the energy
/// observer's eq. 2 `ΔH = v(k)·(p(k) − p(k−1))` is checked against the closed form in the tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocitySourcePlant<const N: usize> {
    mass: [f64; N],
    velocity: Velocity<N>,
}

impl<const N: usize> VelocitySourcePlant<N> {
    /// A mass per DOF \[kg\] at rest.
    pub fn new(mass: [f64; N]) -> Result<Self, easc_core::Error> {
        for (i, m) in mass.iter().enumerate() {
            if !(m.is_finite() && *m > 0.0) {
                return Err(easc_core::Error::InvalidParameter {
                    name: format!("plant.mass[{i}]"),
                    value: format!("{m}"),
                    expected: "a finite mass > 0 [kg]",
                    param: easc_core::config::param(easc_core::config::Block::Plant, "mass")
                        .map(|p| easc_core::config::ParamKey::of(p).at(i)),
                });
            }
        }
        Ok(Self {
            mass,
            velocity: Velocity::ZERO,
        })
    }
    /// Kinetic energy ½ Σ m v² \[J\].
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.mass[i] * self.velocity.0[i] * self.velocity.0[i];
        }
        e
    }
    fn momentum(&self) -> Momentum<N> {
        let mut p = [0.0; N];
        for (i, p) in p.iter_mut().enumerate() {
            *p = self.mass[i] * self.velocity.0[i];
        }
        Momentum(p)
    }
}

impl<const N: usize> HardwareInterface<VelocityMomentum, N> for VelocitySourcePlant<N> {
    fn name(&self) -> &'static str {
        "simulated velocity source"
    }
    fn initial_feedback(&mut self, _now_ns: u64) -> Result<Momentum<N>, HardwareError> {
        Ok(self.momentum())
    }
    fn read_feedback(&mut self, now_ns: u64) -> Result<Stamped<Momentum<N>>, HardwareError> {
        Ok(Stamped {
            value: self.momentum(),
            stamp_ns: now_ns,
        })
    }
    fn write_steering(
        &mut self,
        steering: &Velocity<N>,
        now_ns: u64,
    ) -> Result<u64, HardwareError> {
        check("simulated velocity source", "steering", &steering.0)?;
        self.velocity = *steering;
        Ok(now_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use easc_core::energy::{EnergyObserver, EnergyTank};
    use easc_core::plant::{
        FreeSpace, MassSpringDamper, MassSpringDamperParams, VelocitySource, VelocitySourceParams,
    };
    use easc_core::ports::{Force, ForcePosition, Position};

    #[test]
    fn late_read_integrates_the_whole_interval() {
        // 1 kg, no friction, 1 N held: x(t) = t²/2, independent of how often we read.
        let mut p =
            SimulatedPlant::new(MassDamperParams::new([1.0], [0.0]), None, 100_000).unwrap();
        let t0 = 1_000_000_000;
        assert_eq!(p.initial_feedback(t0).unwrap(), Position([0.0]));
        p.write_steering(&Force([1.0]), t0).unwrap();
        let a = p.read_feedback(t0 + 10_000_000).unwrap(); // 10 ms
        assert_eq!(a.stamp_ns, t0 + 10_000_000);
        assert!((a.value.0[0] - 0.5 * 0.01f64.powi(2)).abs() < 1e-15);
        // a read 50 µs into a sub-step returns the state at the last whole sub-step
        let b = p.read_feedback(t0 + 30_050_000).unwrap();
        assert_eq!(b.stamp_ns, t0 + 30_000_000);
        assert!((b.value.0[0] - 0.5 * 0.03f64.powi(2)).abs() < 1e-14);
        // actuator work = F Δx = ΔE_kin for a frictionless mass
        assert!((p.actuator_work() - p.mass_damper().kinetic_energy()).abs() < 1e-15);
    }

    #[test]
    fn rejects_non_finite_steering_without_change() {
        let mut p =
            SimulatedPlant::new(MassDamperParams::new([1.0, 1.0], [1.0, 1.0]), None, 1000).unwrap();
        p.write_steering(&Force([1.0, 2.0]), 0).unwrap();
        let e = p.write_steering(&Force([1.0, f64::NAN]), 0).unwrap_err();
        assert_eq!(e.kind(), "hardware_non_finite");
        assert!(matches!(e, HardwareError::NonFinite { dof: 1, .. }));
        assert_eq!(p.steering, Force([1.0, 2.0]));
        assert!(SimulatedPlant::<1>::new(MassDamperParams::new([1.0], [1.0]), None, 0).is_err());
    }

    /// Generic driver code: the same function serves both causalities.
    fn run_observer<C: Causality<N>, H: HardwareInterface<C, N>, const N: usize>(
        hw: &mut H,
        steering: impl Fn(usize) -> C::Steering,
        ticks: usize,
    ) -> f64 {
        let fb0 = hw.initial_feedback(0).unwrap();
        let mut obs = EnergyObserver::<C, N>::new(fb0, EnergyTank::new(0.0).unwrap());
        let mut held = C::Steering::default();
        let mut e = 0.0;
        for k in 0..ticks {
            let fb = hw.read_feedback(k as u64 * 1000).unwrap();
            e = obs.observe(&held, &fb.value, 0.0).unwrap().e_tank;
            held = steering(k);
            hw.write_steering(&held, k as u64 * 1000).unwrap();
        }
        -e
    }

    #[test]
    fn velocity_momentum_driver_fits_the_trait() {
        // ideal velocity source on 2 kg: Σ ΔH = ΔKE + Σ ½ m Δv² (closed form, see easc-core)
        let m = 2.0;
        let mut hw = VelocitySourcePlant::new([m]).unwrap();
        let v = |k: usize| (k as f64 * 0.01).min(0.5);
        let spent = run_observer::<VelocityMomentum, _, 1>(&mut hw, |k| Velocity([v(k)]), 101);
        let mut excess = 0.0;
        for k in 1..100 {
            excess += 0.5 * m * (v(k) - v(k - 1)).powi(2);
        }
        // the last write (v(100)) is not yet sampled: energy up to v(99)
        let expect = 0.5 * m * v(99).powi(2) + excess;
        assert!((spent - expect).abs() < 1e-12, "{spent} vs {expect}");
        // and the force/position plant through the very same generic code
        let mut fp = SimulatedPlant::new(MassDamperParams::new([1.0], [0.0]), None, 100).unwrap();
        let spent = run_observer::<ForcePosition, _, 1>(&mut fp, |_| Force([1.0]), 11);
        assert!((spent - fp.mass_damper().kinetic_energy()).abs() < 1e-15);
    }

    #[test]
    fn a_velocity_source_plant_does_the_closed_form_work() {
        // 2 kg, 0.5 N*s/m, stepped from rest to 1 m/s and held for 10 ms in 100 µs sub-steps:
        // the drive pays the jump ½ m v² + ½ m v² (ΔE_kin and the jump loss, see
        // VelocitySource) and the friction b v² t
        let (m, b, v, t) = (2.0, 0.5, 1.0, 0.01);
        let params = VelocitySourceParams::new([m], [b]);
        let mut p = SimulatedPlant::with(
            "velocity source",
            |dt| VelocitySource::new("plant", params, dt),
            FreeSpace,
            100_000,
        )
        .unwrap();
        let t0 = 5_000;
        let p0 = p.initial_feedback(t0).unwrap();
        assert_eq!(p0, Momentum([0.0]));
        p.write_steering(&Velocity([v]), t0).unwrap();
        let fb = p.read_feedback(t0 + 10_000_000).unwrap();
        assert_eq!(p.substeps(), 100);
        let expect = m * v * v + b * v * v * t;
        assert!(
            (p.actuator_work() - expect).abs() < 1e-12,
            "{}",
            p.actuator_work()
        );
        // the feedback is the impulse delivered: m v + b v t
        assert!((fb.value.0[0] - (m * v + b * v * t)).abs() < 1e-12);
        assert!((PhysicalSystem::position(p.physical_system()).0[0] - v * t).abs() < 1e-12);
        assert_eq!(p.name(), "velocity source");
        let e = p
            .write_steering(&Velocity([f64::INFINITY]), t0)
            .unwrap_err();
        assert!(e.to_string().contains("velocity source"), "{e}");
    }

    #[test]
    fn a_spring_plant_stores_the_work_it_is_given() {
        // undamped 1 kg on 100 N/m, pushed by 1 N: actuator work = E_kin + ½ k x² (to the
        // integrator's accuracy at 10 µs sub-steps over 0.2 s)
        let params = MassSpringDamperParams::new([1.0], [0.0], [100.0]);
        let mut p = SimulatedPlant::with(
            "spring",
            |dt| MassSpringDamper::new("plant", params, dt),
            None::<WallContact<1>>,
            10_000,
        )
        .unwrap();
        p.initial_feedback(0).unwrap();
        p.write_steering(&Force([1.0]), 0).unwrap();
        p.read_feedback(200_000_000).unwrap();
        let s = p.physical_system();
        let stored = s.kinetic_energy() + s.potential_energy();
        assert!(stored > 1e-3, "{stored}");
        assert!(
            (p.actuator_work() - stored).abs() < 1e-6 * stored.max(1e-3),
            "{} vs {stored}",
            p.actuator_work()
        );
    }

    #[test]
    fn the_paper_plant_steps_as_the_mass_damper_it_hosts_bit_for_bit() {
        // the default SimulatedPlant (mass-damper in a wall) read at uneven times against the
        // core's MassDamper stepped by hand at the sub-step, with the wall's force added as
        // System adds it: the same positions to the bit, tick after tick
        let params = MassDamperParams::new([2.0, 1.0], [3.0, 0.5]);
        let wall = WallContact::new([0.004, 1.0], [5e4, 1e3], [10.0, 0.0]).unwrap();
        let sub = 100_000;
        let mut p = SimulatedPlant::new(params, Some(wall), sub).unwrap();
        let mut md = MassDamper::new("plant", params, sub as f64 * 1e-9).unwrap();
        let t0 = 7_000_000;
        p.initial_feedback(t0).unwrap();
        let mut held = Force([0.0, 0.0]);
        let mut touched = false;
        let mut steps = 0u64;
        for k in 1..400u64 {
            // late and early reads: 1 ms ± up to 0.35 ms
            let now = t0 + k * 1_000_000 + (k * 7919 % 700_000) - 350_000;
            let fb = p.read_feedback(now).unwrap();
            while t0 + (steps + 1) * sub <= now {
                let x = md.position();
                let fe = wall.force(&x.0, &md.velocity().0);
                PhysicalSystem::advance(&mut md, &held, &fe);
                steps += 1;
            }
            assert_eq!(fb.stamp_ns, t0 + steps * sub);
            assert_eq!(
                format!("{:?}", fb.value),
                format!("{:?}", md.position()),
                "tick {k}"
            );
            held = Force([10.0 + (k as f64 * 0.1).sin() * 40.0, 2.0]);
            touched |= md.position().0[0] > 0.004;
            p.write_steering(&held, now).unwrap();
        }
        assert!(touched, "the wall was touched");
    }
}
