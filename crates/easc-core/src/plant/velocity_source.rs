//! A velocity-source robot: the physical system of a velocity/momentum port (paper eq. 2).

use super::PhysicalSystem;
use crate::error::Result;
use crate::ports::{Momentum, Position, Velocity, VelocityMomentum};

/// Parameters of an N-DOF velocity-source robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocitySourceParams<const N: usize> {
    /// Moving mass per DOF [kg], in the table's range ([`MASS`](crate::limits::MASS)).
    pub mass: [f64; N],
    /// Viscous friction per DOF [N·s/m] ([`DAMPING`](crate::limits::DAMPING)).
    pub damping: [f64; N],
    /// Initial position [m] ([`POSITION`](crate::limits::POSITION)).
    pub position: [f64; N],
    /// Initial velocity [m/s] ([`VELOCITY`](crate::limits::VELOCITY)).
    pub velocity: [f64; N],
}

impl<const N: usize> VelocitySourceParams<N> {
    /// At rest at the origin.
    pub fn new(mass: [f64; N], damping: [f64; N]) -> Self {
        Self {
            mass,
            damping,
            position: [0.0; N],
            velocity: [0.0; N],
        }
    }
}

/// An ideal velocity drive on a mass `m` with viscous friction `b`, per DOF: it imposes the
/// commanded velocity, held over the sample interval, whatever the force this takes.
///
/// **Port** (velocity/momentum, eq. 2): steering `v(k)` [m/s] in; feedback `p(k)` [N·s] out,
/// the momentum the drive has put into the robot: `p(k) = m·v(0) + ∫₀^{kT} F_drive dt`, the
/// impulse it delivered (plus the body's momentum at the start, so that without friction and
/// environment `p = m·v`). Then `ΔH_ex(k+1) = v(k)·(p(k+1) − p(k))` is *exactly* the work the
/// drive does over the interval, as follows.
///
/// **One interval** `(kT, (k+1)T]` with `v(k)` commanded, the velocity before it `v⁻`, and the
/// environment's force `F_env` (held over the interval, see [`PhysicalSystem::advance`]):
///
/// 1. at `t = kT⁺` the velocity jumps from `v⁻` to `v(k)`: an ideal jump takes the impulse
///    `J = m (v(k) − v⁻)` (a force impulse of zero duration);
/// 2. over the rest of the interval `v̇ = 0`, so `m v̇ = F_drive − b v + F_env` gives the constant
///    drive force `F_drive = b v(k) − F_env`, an impulse `(b v(k) − F_env)·T`.
///
/// So `p(k+1) − p(k) = m (v(k) − v⁻) + (b v(k) − F_env) T`, `x(k+1) = x(k) + v(k)·T`, and the
/// port's sample is
///
/// `v(k)·Δp = ½ m (v(k)² − v⁻²) + ½ m (v(k) − v⁻)² + b v(k)² T − F_env v(k) T`:
///
/// the change of kinetic energy, **the jump loss `½ m Δv²`**, the friction dissipation and the
/// work against the environment. The jump loss is not an artefact of sampling: the source
/// delivers the impulse `J` while it moves at `v(k)`, so it pays `v(k)·J`, more than the `ΔE_kin`
/// the mass gains; the difference is what an ideal jump costs (the energy a stiff coupling
/// between source and mass dissipates while the mass catches up, in the limit of an infinitely
/// stiff, damped coupling). A steady velocity costs no jump loss; a ramp of `n` steps of `Δv`
/// costs `n·½ m Δv²`, which vanishes as the steps get finer.
///
/// With friction or an environment, `p` keeps growing while the robot moves (it counts every
/// impulse the drive ever gave): `Δp` is then a difference of growing numbers, good to
/// `ε·|p|` (1 kg at 1 m/s against 3 N·s/m for 10⁶ s: `|p|` = 3·10⁶ N·s, so a tick's `Δp` of
/// 3·10⁻³ N·s at T = 1 ms carries a relative error of ~2·10⁻⁷). The loop layer refuses `|p|` beyond
/// [`FEEDBACK_MOMENTUM`](crate::limits::FEEDBACK_MOMENTUM) (10¹² N·s).
///
/// Allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocitySource<const N: usize> {
    params: VelocitySourceParams<N>,
    period: f64,
    x: [f64; N],
    v: [f64; N],
    p: [f64; N],
}

impl<const N: usize> VelocitySource<N> {
    /// Build and validate against the one table of ranges; errors name `prefix.mass[i]`, …
    pub fn new(prefix: &str, params: VelocitySourceParams<N>, period: f64) -> Result<Self> {
        crate::limits::PERIOD.check(|| format!("{prefix}.period"), period)?;
        let q = &params;
        crate::limits::check_body(prefix, &q.mass, &q.damping, &q.position, &q.velocity)?;
        let mut p = [0.0; N];
        for i in 0..N {
            p[i] = params.mass[i] * params.velocity[i];
        }
        Ok(Self {
            params,
            period,
            x: params.position,
            v: params.velocity,
            p,
        })
    }

    /// Momentum feedback `p` [N·s]: `m·v(0)` plus the impulse the drive has delivered.
    #[inline]
    pub fn momentum(&self) -> Momentum<N> {
        Momentum(self.p)
    }
    /// The parameters.
    pub fn params(&self) -> &VelocitySourceParams<N> {
        &self.params
    }
    /// Sample period [s].
    pub fn period(&self) -> f64 {
        self.period
    }
}

impl<const N: usize> PhysicalSystem<N> for VelocitySource<N> {
    type Port = VelocityMomentum;

    #[inline(always)]
    fn feedback(&self) -> Momentum<N> {
        Momentum(self.p)
    }

    #[inline]
    fn advance(&mut self, velocity: &Velocity<N>, environment: &[f64; N]) {
        let t = self.period;
        for i in 0..N {
            let (m, b) = (self.params.mass[i], self.params.damping[i]);
            let v = velocity.0[i];
            self.p[i] += m * (v - self.v[i]) + (b * v - environment[i]) * t;
            self.x[i] += v * t;
            self.v[i] = v;
        }
    }

    #[inline(always)]
    fn position(&self) -> Position<N> {
        Position(self.x)
    }

    #[inline(always)]
    fn velocity(&self) -> Velocity<N> {
        Velocity(self.v)
    }

    #[inline]
    fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.params.mass[i] * self.v[i] * self.v[i];
        }
        e
    }

    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        Some(super::physical::half_mv2(&self.params.mass, velocity))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_step_impulse_and_work() {
        // m = 2, b = 3, from v = 0.5 to v = 1.5 over T = 0.1 with F_env = −1:
        // Δp = 2·1 + (3·1.5 + 1)·0.1 = 2.55; Δx = 0.15
        let mut vs = VelocitySource::new(
            "plant",
            VelocitySourceParams {
                velocity: [0.5],
                ..VelocitySourceParams::new([2.0], [3.0])
            },
            0.1,
        )
        .unwrap();
        assert_eq!(vs.feedback().0, [1.0]);
        vs.advance(&Velocity([1.5]), &[-1.0]);
        assert!((vs.feedback().0[0] - 3.55).abs() < 1e-15);
        assert!((vs.position().0[0] - 0.15).abs() < 1e-15);
        // v·Δp = ΔE_kin + ½ m Δv² + b v² T − F_env v T
        let work = 1.5 * 2.55;
        let parts = 0.5 * 2.0 * (1.5f64.powi(2) - 0.25) + 0.5 * 2.0 * 1.0 + 3.0 * 2.25 * 0.1 + 0.15;
        assert!((work - parts).abs() < 1e-14, "{work} vs {parts}");
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = VelocitySource::new(
            "plant",
            VelocitySourceParams::new([1.0, 0.0], [1.0; 2]),
            1e-3,
        )
        .unwrap_err();
        assert!(e.to_string().contains("plant.mass[1]"), "{e}");
        let e = VelocitySource::new("model", VelocitySourceParams::new([1.0], [f64::NAN]), 1e-3)
            .unwrap_err();
        assert!(e.to_string().contains("model.damping[0]"), "{e}");
        let e =
            VelocitySource::new("plant", VelocitySourceParams::new([1.0], [1.0]), 0.0).unwrap_err();
        assert!(e.to_string().contains("plant.period"), "{e}");
    }
}
