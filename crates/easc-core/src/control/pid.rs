use crate::error::{non_negative, positive, Result};
use crate::ports::{Force, Position};

/// Gains of a discrete PID, per DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains<const N: usize> {
    /// Proportional gain [N/m], ≥ 0.
    pub kp: [f64; N],
    /// Integral gain [N/(m·s)], ≥ 0.
    pub ki: [f64; N],
    /// Derivative gain [N·s/m], ≥ 0.
    pub kd: [f64; N],
    /// Symmetric force limit [N], > 0 (`f64::INFINITY` for none).
    pub force_limit: [f64; N],
}

impl<const N: usize> PidGains<N> {
    /// Same gains on every DOF, no force limit.
    pub fn uniform(kp: f64, ki: f64, kd: f64) -> Self {
        Self {
            kp: [kp; N],
            ki: [ki; N],
            kd: [kd; N],
            force_limit: [f64::INFINITY; N],
        }
    }

    pub(crate) fn validate(&self, prefix: &str) -> Result<()> {
        for i in 0..N {
            non_negative(
                || format!("{prefix}.kp[{i}]"),
                self.kp[i],
                "a gain >= 0 [N/m]",
            )?;
            non_negative(
                || format!("{prefix}.ki[{i}]"),
                self.ki[i],
                "a gain >= 0 [N/(m*s)]",
            )?;
            non_negative(
                || format!("{prefix}.kd[{i}]"),
                self.kd[i],
                "a gain >= 0 [N*s/m]",
            )?;
            let l = self.force_limit[i];
            if l.is_nan() || l <= 0.0 {
                positive(
                    || format!("{prefix}.force_limit[{i}]"),
                    l,
                    "a force limit > 0 [N] (or infinite)",
                )?;
            }
        }
        // and the one table of ranges
        crate::limits::check_gains(prefix, self)
    }
}

/// One DOF of a [`Pid`]: the terms of its law. [`force`](Self::force) is the one formula of a
/// PID step, used by [`Pid::step`] and by the batch kernel (`crate::batch`), so that both
/// compute the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct PidDof {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub limit: f64,
    pub period: f64,
    pub inv_period: f64,
}

impl PidDof {
    /// The force `F = sat(Kp·e + Ki·I' + Kd·(e − e_prev)/T)` for the error `e` and the previous
    /// one, with `I' = I + T·e` (derivative 0 before the first step); the integral `I` becomes
    /// `I'` unless the output saturates (a NaN output takes `I'`).
    #[inline(always)]
    pub fn force(&self, e: f64, prev_error: f64, integral: &mut f64, started: bool) -> f64 {
        let d = if started {
            (e - prev_error) * self.inv_period
        } else {
            0.0
        };
        let next = *integral + self.period * e;
        let u = self.kp * e + self.ki * next + self.kd * d;
        let lim = self.limit;
        if u > lim {
            lim
        } else if u < -lim {
            -lim
        } else {
            *integral = next;
            u
        }
    }
}

/// Discrete PID control law, force out / position in (paper Fig. 7).
///
/// With error `e(k) = sp(k) − x(k)`:
///
/// `F(k) = sat( Kp·e(k) + Ki·I(k) + Kd·(e(k) − e(k−1))/T )`, `I(k) = I(k−1) + T·e(k)`
///
/// (rectangular integration, backward-difference derivative; at the first tick the derivative
/// term is zero). When the output saturates at `force_limit`, the integral is not advanced
/// (conditional-integration anti-windup).
///
/// **E_pot** (energy stored in the control law) is the energy of the virtual spring the
/// proportional action realises between setpoint and robot, `E_pot = ½ Σ Kp_i e_i²` [J]. The
/// derivative action is a virtual damper and stores nothing; the integral action is a slowly
/// moving force bias, not a storage in the port variables, so it is not counted. This is the
/// usual port-based reading of a PD(+I) controller as spring + damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid<const N: usize> {
    gains: PidGains<N>,
    period: f64,
    inv_period: f64,
    integral: [f64; N],
    prev_error: [f64; N],
    error: [f64; N],
    started: bool,
}

impl<const N: usize> Pid<N> {
    /// Build and validate; `prefix` names the component in errors.
    pub fn new(prefix: &str, gains: PidGains<N>, period: f64) -> Result<Self> {
        positive(
            || format!("{prefix}.period"),
            period,
            "a finite period > 0 [s]",
        )?;
        crate::limits::PERIOD.check(|| format!("{prefix}.period"), period)?;
        gains.validate(prefix)?;
        Ok(Self {
            gains,
            period,
            inv_period: 1.0 / period,
            integral: [0.0; N],
            prev_error: [0.0; N],
            error: [0.0; N],
            started: false,
        })
    }

    /// One tick: force from setpoint and position feedback. Inputs are assumed finite (the
    /// loop controller checks them before calling).
    #[inline]
    pub fn step(&mut self, setpoint: &Position<N>, feedback: &Position<N>) -> Force<N> {
        let mut f = [0.0; N];
        for i in 0..N {
            let e = setpoint.0[i] - feedback.0[i];
            f[i] = self
                .dof(i)
                .force(e, self.prev_error[i], &mut self.integral[i], self.started);
            self.prev_error[i] = e;
            self.error[i] = e;
        }
        self.started = true;
        Force(f)
    }

    /// The gains and period of DOF `i`, the terms of its [`PidDof::force`].
    #[inline(always)]
    pub(crate) fn dof(&self, i: usize) -> PidDof {
        let g = &self.gains;
        PidDof {
            kp: g.kp[i],
            ki: g.ki[i],
            kd: g.kd[i],
            limit: g.force_limit[i],
            period: self.period,
            inv_period: self.inv_period,
        }
    }

    /// `E_pot = ½ Σ Kp e²` [J] at the last tick.
    #[inline]
    pub fn potential_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.gains.kp[i] * self.error[i] * self.error[i];
        }
        e
    }

    /// Anti-windup under a limit outside the law (the loop layer's passivity limiter): the
    /// steering `commanded` of the last [`step`](Self::step) was scaled down to `applied`. On
    /// each DOF it scaled (`applied ≠ commanded`) whose error pushes the integral further in
    /// the direction being held back (`e·commanded > 0`), that step's integration is undone,
    /// `I ← I − T·e` (conditional integration: the integral stays at its value from before the
    /// limit; to the rounding of one subtraction); an error of the other sign, which unwinds
    /// the integral, keeps integrating. A DOF whose output saturated at `force_limit`
    /// (`|commanded| ≥ force_limit`) did not integrate in that step and is left as it is.
    #[inline]
    pub fn hold_integral(&mut self, commanded: &[f64; N], applied: &[f64; N]) {
        for i in 0..N {
            let (c, e) = (commanded[i], self.error[i]);
            if applied[i] != c && e * c > 0.0 && c.abs() < self.gains.force_limit[i] {
                self.integral[i] -= self.period * e;
            }
        }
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
    /// Clear integral and derivative memory.
    pub fn reset(&mut self) {
        self.integral = [0.0; N];
        self.prev_error = [0.0; N];
        self.error = [0.0; N];
        self.started = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_sequence() {
        let t = 0.01;
        let mut pid = Pid::new("pid", PidGains::<1>::uniform(10.0, 2.0, 0.5), t).unwrap();
        // tick 0: e = 1 → F = 10·1 + 2·(0.01·1) + 0
        let f0 = pid.step(&Position([1.0]), &Position([0.0])).0[0];
        assert!((f0 - (10.0 + 0.02)).abs() < 1e-12);
        assert!((pid.potential_energy() - 5.0).abs() < 1e-12);
        // tick 1: e = 0.5 → I = 0.015, D = (0.5 − 1)/0.01 = −50
        let f1 = pid.step(&Position([1.0]), &Position([0.5])).0[0];
        assert!((f1 - (5.0 + 2.0 * 0.015 + 0.5 * -50.0)).abs() < 1e-12);
    }

    #[test]
    fn saturation_stops_integration() {
        let mut g = PidGains::<1>::uniform(100.0, 10.0, 0.0);
        g.force_limit = [5.0];
        let mut pid = Pid::new("pid", g, 0.01).unwrap();
        for _ in 0..100 {
            assert_eq!(pid.step(&Position([1.0]), &Position([0.0])).0[0], 5.0);
        }
        assert_eq!(pid.integral()[0], 0.0);
        let f = pid.step(&Position([-1.0]), &Position([0.0])).0[0];
        assert_eq!(f, -5.0);
    }

    #[test]
    fn bad_gains_named() {
        let mut g = PidGains::<2>::uniform(1.0, 1.0, 1.0);
        g.kd[1] = -1.0;
        let e = Pid::new("controller", g, 0.001).unwrap_err();
        assert!(e.to_string().contains("controller.kd[1]"), "{e}");
        let mut g = PidGains::<1>::uniform(1.0, 1.0, 1.0);
        g.force_limit = [0.0];
        assert!(Pid::new("c", g, 0.001).is_err());
        g.force_limit = [f64::NAN];
        assert!(Pid::new("c", g, 0.001).is_err());
    }
}
