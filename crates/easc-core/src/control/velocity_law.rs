//! A control law on a velocity/momentum port (paper eq. 2): velocity out, momentum in.

use super::{ControlLaw, PidGains};
use crate::error::{positive, Result};
use crate::ports::{Momentum, Position, Velocity, VelocityMomentum};

/// Position control of a velocity-source robot: the admittance form of a PID.
///
/// The law keeps its own estimate of the robot's position, `x̂`, integrated from the velocity it
/// commanded: `x̂(k) = x̂(k−1) + T·v(k−1)`, exact for an ideal velocity source (which moves at
/// the commanded velocity over the whole interval). With `e(k) = sp(k) − x̂(k)`:
///
/// `v(k) = v_ff(k) + sat(Kp·e(k) + Ki·I(k)) / Kd`, `I(k) = I(k−1) + T·e(k)`,
///
/// where `v_ff(k) = (sp(k) − sp(k−1))/T` is the setpoint's own velocity (zero at the first tick).
/// The gains keep their force/position meaning: `Kp` [N/m] is a virtual spring from the setpoint
/// to the robot, `Ki` [N/(m·s)] a slowly growing bias, and `Kd` [N·s/m] (> 0) the virtual damper
/// the spring's force drives — the law commands the velocity at which the spring force would
/// move that damper. `force_limit` saturates the spring force (with the PID's conditional
/// integration), so the correction is at most `force_limit/Kd`.
///
/// **E_pot** is the energy of that virtual spring, `½ Σ Kp e²` [J] (as for [`Pid`](super::Pid)).
/// **E_kin** is `½ m v_held²`, the velocity it held over the last interval (exact for a velocity
/// source). **brake** is zero velocity.
///
/// **Safe behaviours.** `brake` commands zero velocity and records that the loop layer holds it
/// instead of the law's own output, so `x̂` stays with the stopped robot. `hold_position` holds
/// the robot at `x̂` through the law itself; the switch from the plan's setpoint to the held one
/// is a setpoint step for the feed-forward (one tick at `(x_hold − sp(k−1))/T`, as a PID's
/// derivative kicks), after which the law settles at the held position.
///
/// The momentum feedback is not read by the law (a velocity source needs no position
/// measurement); the loop layer samples it for the energy observer. Allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityLaw<const N: usize> {
    gains: PidGains<N>,
    period: f64,
    inv_period: f64,
    x_hat: [f64; N],
    v_out: [f64; N],
    sp_prev: [f64; N],
    integral: [f64; N],
    error: [f64; N],
    started: bool,
    /// The layer holds [`brake`](ControlLaw::brake)'s zero velocity, not `v_out`: set by
    /// `brake`, read once by the next `steer`.
    braked: bool,
}

impl<const N: usize> VelocityLaw<N> {
    /// Build and validate; `prefix` names the component in errors. `initial_position` is where
    /// the robot starts [m] (the law's `x̂(0)`).
    pub fn new(
        prefix: &str,
        gains: PidGains<N>,
        period: f64,
        initial_position: Position<N>,
    ) -> Result<Self> {
        crate::limits::PERIOD.check(|| format!("{prefix}.period"), period)?;
        gains.validate(prefix)?;
        for i in 0..N {
            positive(
                || format!("{prefix}.kd[{i}]"),
                gains.kd[i],
                "a virtual damping > 0 [N*s/m] (a velocity law divides by it)",
            )?;
        }
        crate::limits::POSITION.check_all(&format!("{prefix}.position"), &initial_position.0)?;
        Ok(Self {
            gains,
            period,
            inv_period: 1.0 / period,
            x_hat: initial_position.0,
            v_out: [0.0; N],
            sp_prev: [0.0; N],
            integral: [0.0; N],
            error: [0.0; N],
            started: false,
            braked: false,
        })
    }

    /// `x̂` now: the last estimate moved on by one period at the velocity held then.
    #[inline]
    fn x_now(&self) -> [f64; N] {
        let mut x = self.x_hat;
        if !self.braked {
            for i in 0..N {
                x[i] += self.period * self.v_out[i];
            }
        }
        x
    }

    /// Tracking error of the last tick [m].
    pub fn error(&self) -> &[f64; N] {
        &self.error
    }
    /// The integral state [m·s].
    pub fn integral(&self) -> &[f64; N] {
        &self.integral
    }
    /// The gains.
    pub fn gains(&self) -> &PidGains<N> {
        &self.gains
    }
}

impl<const N: usize> ControlLaw<N> for VelocityLaw<N> {
    type Port = VelocityMomentum;

    #[inline]
    fn steer(&mut self, setpoint: &Position<N>, _feedback: &Momentum<N>) -> Velocity<N> {
        self.x_hat = self.x_now();
        self.braked = false;
        let g = &self.gains;
        let mut v = [0.0; N];
        for i in 0..N {
            let e = setpoint.0[i] - self.x_hat[i];
            let ff = if self.started {
                (setpoint.0[i] - self.sp_prev[i]) * self.inv_period
            } else {
                0.0
            };
            let integral = self.integral[i] + self.period * e;
            let u = g.kp[i] * e + g.ki[i] * integral;
            let lim = g.force_limit[i];
            let u = if u > lim {
                lim
            } else if u < -lim {
                -lim
            } else {
                self.integral[i] = integral;
                u
            };
            v[i] = ff + u / g.kd[i];
            self.sp_prev[i] = setpoint.0[i];
            self.error[i] = e;
        }
        self.v_out = v;
        self.started = true;
        Velocity(v)
    }

    #[inline]
    fn potential_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.gains.kp[i] * self.error[i] * self.error[i];
        }
        e
    }

    #[inline]
    fn position(&self, _feedback: &Momentum<N>) -> Position<N> {
        Position(self.x_now())
    }

    /// Zero velocity: a velocity source stops at once. Records that zero is what is held.
    #[inline]
    fn brake(&mut self, _feedback: &Momentum<N>, _previous: &Momentum<N>, _dt: f64) -> Velocity<N> {
        self.braked = true;
        Velocity::ZERO
    }

    /// `½ Σ m v_held²`: the velocity held over the interval that just ended.
    #[inline]
    fn kinetic_energy(
        &self,
        mass: &[f64; N],
        _feedback: &Momentum<N>,
        _previous: &Momentum<N>,
        held: &Velocity<N>,
        _inv_period: f64,
    ) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * mass[i] * held.0[i] * held.0[i];
        }
        e
    }

    fn damping_gain(&self) -> [f64; N] {
        self.gains.kd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_ticks() {
        let t = 0.01;
        let g = PidGains::<1>::uniform(400.0, 100.0, 40.0);
        let mut law = VelocityLaw::new("controller", g, t, Position([0.0])).unwrap();
        let p = Momentum([0.0]);
        // tick 0: e = 1, I = 0.01, v = (400 + 1)/40, no feed-forward
        let v0 = law.steer(&Position([1.0]), &p).0[0];
        assert!((v0 - 401.0 / 40.0).abs() < 1e-12);
        assert!((law.potential_energy() - 200.0).abs() < 1e-12);
        // tick 1: x̂ = 0.01·v0, sp = 1.5: ff = 50, e = 1.5 − x̂
        let x1 = t * v0;
        assert!((law.position(&p).0[0] - x1).abs() < 1e-15);
        let v1 = law.steer(&Position([1.5]), &p).0[0];
        let e1 = 1.5 - x1;
        let v1_ref = 50.0 + (400.0 * e1 + 100.0 * (0.01 + t * e1)) / 40.0;
        assert!((v1 - v1_ref).abs() < 1e-12, "{v1} vs {v1_ref}");
        // brake: zero velocity, and x̂ stays where it is
        let x = law.position(&p);
        assert_eq!(law.brake(&p, &p, t), Velocity([0.0]));
        assert_eq!(law.position(&p), Position([x1]));
        assert_ne!(x, Position([x1]));
        let _ = law.steer(&Position([x1]), &p);
        assert_eq!(law.clone(), law);
        let ek = law.kinetic_energy(&[2.0], &p, &p, &Velocity([3.0]), 1.0 / t);
        assert_eq!(ek, 9.0);
    }

    #[test]
    fn ramp_is_tracked_exactly_after_the_transient() {
        // with feed-forward, e(k+1) = (1 − T·Kp/Kd) e(k) + (one-tick lag of the start): → 0
        let t = 1e-3;
        let mut law = VelocityLaw::new(
            "c",
            PidGains::<1>::uniform(400.0, 0.0, 1.0),
            t,
            Position([0.0]),
        )
        .unwrap();
        for k in 0..2000 {
            law.steer(&Position([0.3 * k as f64 * t]), &Momentum([0.0]));
        }
        assert!(law.error()[0].abs() < 1e-12, "{}", law.error()[0]);
    }

    #[test]
    fn bad_gains_named() {
        let e = VelocityLaw::new(
            "controller",
            PidGains::<2>::uniform(1.0, 0.0, 0.0),
            1e-3,
            Position([0.0; 2]),
        )
        .unwrap_err();
        assert!(e.to_string().contains("controller.kd[0]"), "{e}");
        let mut g = PidGains::<1>::uniform(1.0, 0.0, 1.0);
        g.kp[0] = -1.0;
        let e = VelocityLaw::new("lc_model", g, 1e-3, Position([0.0])).unwrap_err();
        assert!(e.to_string().contains("lc_model.kp[0]"), "{e}");
    }
}
