use super::{Pid, PidGains};
use crate::energy::{EnergyObserver, EnergyTank, ObserverOutput, TankFault};
use crate::error::{check_signal, check_signal_range, positive, Error, Result};
use crate::limits::FEEDBACK_POSITION;
use crate::ports::{Force, ForcePosition, Position};

/// Everything the loop controller outputs in one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopOutput<const N: usize> {
    /// Steering `St_LC(k)`: force to apply over the next interval [N].
    pub force: Force<N>,
    /// `ΔH_ex(k)` [J] (eq. 4) for the interval that just ended.
    pub dh_ex: f64,
    /// `ΔH_budget(k)` [J] credited this tick.
    pub dh_budget: f64,
    /// `E_tank(k)` [J] (eq. 5).
    pub e_tank: f64,
    /// `E_pot` [J]: energy stored in the control law (see [`Pid`]).
    pub e_pot: f64,
    /// `E_kin` [J]: kinetic energy of the robot, estimated (see [`LoopController`]).
    pub e_kin: f64,
}

impl<const N: usize> Default for LoopOutput<N> {
    fn default() -> Self {
        Self {
            force: Force::ZERO,
            dh_ex: 0.0,
            dh_budget: 0.0,
            e_tank: 0.0,
            e_pot: 0.0,
            e_kin: 0.0,
        }
    }
}

/// Loop controller (paper Fig. 3/4/7): PID control law (force out, position in) plus an energy
/// observer on the control-law/robot power port.
///
/// Per tick `k`, with inputs setpoint `sp(k)` [m], budget `ΔH_budget(k)` [J] and position
/// feedback `x(k)` [m]:
///
/// 1. `ΔH_ex(k) = F(k−1)·(x(k) − x(k−1))` — the work the held force did over the interval just
///    ended (eq. 4; `F(k−1)` is `St_LC` for that interval) and `E_tank(k)` (eq. 5);
/// 2. `F(k) = PID(sp(k), x(k))`, held until the next tick;
/// 3. `E_pot = ½ Kp e²`, `E_kin = ½ m ((x(k) − x(k−1))/T)²` — kinetic energy estimated from the
///    position feedback with the robot mass `m` of the model (what a controller with encoder
///    feedback only can know).
///
/// Steering and feedback are taken in the same tick. Errors: a non-finite setpoint, feedback or
/// budget, and a setpoint or position feedback outside
/// [`FEEDBACK_POSITION`](crate::limits::FEEDBACK_POSITION) (±10⁶ m: a runaway plant or a
/// forged measurement), are rejected and the controller's state is left unchanged. A ledger
/// result out of range saturates the tank and latches its fault ([`tank_fault`](Self::tank_fault)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopController<const N: usize> {
    pid: Pid<N>,
    observer: EnergyObserver<ForcePosition, N>,
    held: Force<N>,
    mass: [f64; N],
    inv_period: f64,
}

impl<const N: usize> LoopController<N> {
    /// Build: gains, sample period [s], robot mass used for `E_kin` [kg], robot's initial
    /// position [m], tank.
    pub fn new(
        gains: PidGains<N>,
        period: f64,
        mass: [f64; N],
        initial_position: Position<N>,
        tank: EnergyTank,
    ) -> Result<Self> {
        let pid = Pid::new("controller", gains, period)?;
        for (i, m) in mass.iter().enumerate() {
            positive(
                || format!("controller.mass[{i}]"),
                *m,
                "a finite mass > 0 [kg]",
            )?;
        }
        crate::limits::KINETIC_MASS.check_all("controller.mass", &mass)?;
        check_signal("loop controller", "initial position", &initial_position.0).map_err(|_| {
            Error::InvalidParameter {
                name: "controller.initial_position".into(),
                value: format!("{:?}", initial_position.0),
                expected: "finite positions [m]",
                param: None,
            }
        })?;
        Ok(Self {
            pid,
            observer: EnergyObserver::new(initial_position, tank),
            held: Force::ZERO,
            mass,
            inv_period: 1.0 / period,
        })
    }

    /// One tick; writes the result into `out`.
    #[inline]
    pub fn tick_into(
        &mut self,
        setpoint: &Position<N>,
        dh_budget: f64,
        feedback: &Position<N>,
        out: &mut LoopOutput<N>,
    ) -> Result<()> {
        check_signal_range(
            "loop controller",
            "setpoint",
            &setpoint.0,
            &FEEDBACK_POSITION,
        )?;
        check_signal_range(
            "loop controller",
            "position feedback",
            &feedback.0,
            &FEEDBACK_POSITION,
        )?;
        let prev = *self.observer.sampler.previous_feedback();
        let ObserverOutput { dh_ex, e_tank, .. } =
            self.observer.observe(&self.held, feedback, dh_budget)?;
        let force = self.pid.step(setpoint, feedback);
        self.held = force;
        let mut e_kin = 0.0;
        for i in 0..N {
            let v = (feedback.0[i] - prev.0[i]) * self.inv_period;
            e_kin += 0.5 * self.mass[i] * v * v;
        }
        *out = LoopOutput {
            force,
            dh_ex,
            dh_budget,
            e_tank,
            e_pot: self.pid.potential_energy(),
            e_kin,
        };
        Ok(())
    }

    /// One tick, returning the output.
    #[inline]
    pub fn tick(
        &mut self,
        setpoint: &Position<N>,
        dh_budget: f64,
        feedback: &Position<N>,
    ) -> Result<LoopOutput<N>> {
        let mut out = LoopOutput::default();
        self.tick_into(setpoint, dh_budget, feedback, &mut out)?;
        Ok(out)
    }

    /// Credit budget without a control step (e.g. the distributed runtime, where budget quanta
    /// may arrive separately from setpoints).
    pub fn credit(&mut self, dh_budget: f64) -> Result<f64> {
        self.observer.tank.credit(dh_budget)
    }

    /// The tank's latched fault, if a ledger result ever left its range.
    #[inline]
    pub fn tank_fault(&self) -> Option<TankFault> {
        self.observer.tank.fault()
    }

    /// The force currently held [N].
    pub fn held_force(&self) -> &Force<N> {
        &self.held
    }
    /// The energy tank.
    pub fn tank(&self) -> &EnergyTank {
        &self.observer.tank
    }
    /// The energy observer.
    pub fn observer(&self) -> &EnergyObserver<ForcePosition, N> {
        &self.observer
    }
    /// The control law.
    pub fn control_law(&self) -> &Pid<N> {
        &self.pid
    }
    /// Hold a given force (e.g. a safe behaviour: zero force, or a brake).
    pub fn set_held_force(&mut self, f: Force<N>) {
        self.held = f;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_with_held_force_then_steers() {
        let mut lc = LoopController::<1>::new(
            PidGains::uniform(10.0, 0.0, 0.0),
            0.1,
            [2.0],
            Position([0.0]),
            EnergyTank::new(1.0).unwrap(),
        )
        .unwrap();
        let o = lc.tick(&Position([1.0]), 0.0, &Position([0.0])).unwrap();
        assert_eq!(o.dh_ex, 0.0); // no force was held before the first tick
        assert_eq!(o.force.0[0], 10.0);
        assert_eq!(o.e_pot, 5.0);
        let o = lc.tick(&Position([1.0]), 0.25, &Position([0.1])).unwrap();
        assert!((o.dh_ex - 10.0 * 0.1).abs() < 1e-15); // held F(k−1) = 10 N over Δx = 0.1 m
        assert!((o.e_tank - (1.0 + 0.25 - 1.0)).abs() < 1e-15);
        assert!((o.e_kin - 0.5 * 2.0 * 1.0).abs() < 1e-12); // v ≈ 0.1/0.1
        assert!((o.force.0[0] - 9.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_input_without_state_change() {
        let mut lc = LoopController::<2>::new(
            PidGains::uniform(10.0, 1.0, 1.0),
            0.01,
            [1.0, 1.0],
            Position([0.0, 0.0]),
            EnergyTank::new(0.0).unwrap(),
        )
        .unwrap();
        lc.tick(&Position([1.0, 1.0]), 0.1, &Position([0.0, 0.0]))
            .unwrap();
        let before = lc;
        assert!(lc
            .tick(&Position([f64::NAN, 1.0]), 0.1, &Position([0.0, 0.0]))
            .is_err());
        assert!(lc
            .tick(&Position([1.0, 1.0]), f64::INFINITY, &Position([0.0, 0.0]))
            .is_err());
        assert!(lc
            .tick(&Position([1.0, 1.0]), 0.0, &Position([0.0, f64::NAN]))
            .is_err());
        assert_eq!(lc, before);
    }
}
