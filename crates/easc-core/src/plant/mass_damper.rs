use crate::error::{check_signal, positive, Result};
use crate::ports::{Force, Momentum, Position, Velocity};

/// How a [`MassDamper`] advances one sample interval under a held force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Exact zero-order-hold discretisation of `m·v̇ = F − b·v` (the force is constant over the
    /// interval, as a ZOH actuator makes it). No discretisation error.
    #[default]
    ExactZoh,
    /// Semi-implicit (symplectic) Euler: `v⁺ = v + T(F − b v)/m`, `x⁺ = x + T v⁺`. A cheap model
    /// with O(T) error, for studies of model error.
    SemiImplicitEuler,
}

crate::named_enum!(Integrator, "integrator", {
    ExactZoh => "exact_zoh",
    SemiImplicitEuler => "semi_implicit_euler",
});

/// One DOF of a [`MassDamper`] over one sample interval: its coefficients.
/// [`advance`](Self::advance) is the one formula of a step, used by
/// [`MassDamper::step_unchecked`] and by the batch kernel (`crate::batch`), so that both
/// compute the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Interval {
    pub inv_mass: f64,
    pub decay: f64,
    pub phi1: f64,
    pub phi2: f64,
    pub vgain: f64,
}

impl Interval {
    /// `(x⁺, v⁺)` from `(x, v)` with `force` held: `a = F/m`, `x⁺ = x + (φ₁ v + φ₂ a)`,
    /// `v⁺ = decay·v + vgain·a`.
    #[inline(always)]
    pub fn advance(&self, x: f64, v: f64, force: f64) -> (f64, f64) {
        let acc = force * self.inv_mass;
        (
            x + (self.phi1 * v + self.phi2 * acc),
            self.decay * v + self.vgain * acc,
        )
    }
}

/// Parameters of an N-DOF decoupled mass–damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassDamperParams<const N: usize> {
    /// Mass per DOF [kg], > 0.
    pub mass: [f64; N],
    /// Viscous friction per DOF [N·s/m], ≥ 0.
    pub damping: [f64; N],
    /// Initial position [m].
    pub position: [f64; N],
    /// Initial velocity [m/s].
    pub velocity: [f64; N],
    /// Discretisation.
    pub integrator: Integrator,
}

impl<const N: usize> MassDamperParams<N> {
    /// A mass–damper at rest at the origin, exact ZOH.
    pub fn new(mass: [f64; N], damping: [f64; N]) -> Self {
        Self {
            mass,
            damping,
            position: [0.0; N],
            velocity: [0.0; N],
            integrator: Integrator::ExactZoh,
        }
    }
}

/// N-DOF decoupled mass–damper `m_i·v̇_i = F_i − b_i·v_i`, `ẋ_i = v_i`.
///
/// Ports: steering `F` [N] in; feedback `x` [m] (force/position causality) or `p = m·v`
/// [kg·m/s] out. Reports `E_kin = ½ Σ m_i v_i²` [J].
///
/// With [`Integrator::ExactZoh`] and `a = b/m`, `φ₁ = (1 − e^{−aT})/a`, `φ₂ = (T − φ₁)/a`:
/// `v⁺ = e^{−aT} v + φ₁ F/m`, `x⁺ = x + φ₁ v + φ₂ F/m` (series for small `aT`; `b = 0` gives
/// `φ₁ = T`, `φ₂ = T²/2`). The coefficients are computed once at construction; a step is a few
/// multiply-adds per DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassDamper<const N: usize> {
    params: MassDamperParams<N>,
    period: f64,
    inv_mass: [f64; N],
    decay: [f64; N],
    phi1: [f64; N],
    phi2: [f64; N],
    /// The force term's factor in the velocity update: `φ₁` (exact ZOH) or `T` (semi-implicit
    /// Euler), so that a step is one formula whatever the integrator (no branch per DOF).
    vgain: [f64; N],
    x: [f64; N],
    v: [f64; N],
}

impl<const N: usize> MassDamper<N> {
    /// Build and validate. `prefix` names the component in errors (e.g. `plant`).
    pub fn new(prefix: &str, params: MassDamperParams<N>, period: f64) -> Result<Self> {
        positive(
            || format!("{prefix}.period"),
            period,
            "a finite period > 0 [s]",
        )?;
        let mut s = Self {
            params,
            period,
            inv_mass: [0.0; N],
            decay: [0.0; N],
            phi1: [0.0; N],
            phi2: [0.0; N],
            vgain: [0.0; N],
            x: params.position,
            v: params.velocity,
        };
        crate::limits::check_body(
            prefix,
            &params.mass,
            &params.damping,
            &params.position,
            &params.velocity,
        )?;
        for i in 0..N {
            let (m, b) = (params.mass[i], params.damping[i]);
            s.inv_mass[i] = 1.0 / m;
            let a = b / m;
            let at = a * period;
            match params.integrator {
                Integrator::ExactZoh => {
                    s.decay[i] = (-at).exp();
                    if at < 1e-4 {
                        // Series: φ₁ = T(1 − aT/2 + (aT)²/6 − (aT)³/24), φ₂ = T²(1/2 − aT/6 + (aT)²/24 − (aT)³/120)
                        let t = period;
                        s.phi1[i] = t * (1.0 - at / 2.0 + at * at / 6.0 - at * at * at / 24.0);
                        s.phi2[i] =
                            t * t * (0.5 - at / 6.0 + at * at / 24.0 - at * at * at / 120.0);
                    } else {
                        let phi1 = -(-at).exp_m1() / a;
                        s.phi1[i] = phi1;
                        s.phi2[i] = (period - phi1) / a;
                    }
                }
                Integrator::SemiImplicitEuler => {
                    // v⁺ = (1 − aT) v + T F/m ; x⁺ = x + T v⁺ = x + T(1 − aT) v + T² F/m
                    s.decay[i] = 1.0 - at;
                    s.phi1[i] = period * (1.0 - at);
                    s.phi2[i] = period * period;
                }
            }
            s.vgain[i] = match params.integrator {
                Integrator::ExactZoh => s.phi1[i],
                Integrator::SemiImplicitEuler => period,
            };
        }
        Ok(s)
    }

    /// Advance one sample interval with `force` held. Returns the new position.
    #[inline]
    pub fn step(&mut self, force: &Force<N>) -> Result<Position<N>> {
        check_signal("mass-damper", "force", &force.0)?;
        Ok(self.step_unchecked(force))
    }

    /// [`step`](Self::step) without the finiteness check (the caller has checked).
    #[inline(always)]
    pub fn step_unchecked(&mut self, force: &Force<N>) -> Position<N> {
        for i in 0..N {
            (self.x[i], self.v[i]) = self.dof(i).advance(self.x[i], self.v[i], force.0[i]);
        }
        Position(self.x)
    }

    /// The discretisation of DOF `i`, the coefficients of its [`Interval::advance`].
    #[inline(always)]
    pub(crate) fn dof(&self, i: usize) -> Interval {
        Interval {
            inv_mass: self.inv_mass[i],
            decay: self.decay[i],
            phi1: self.phi1[i],
            phi2: self.phi2[i],
            vgain: self.vgain[i],
        }
    }

    /// Position feedback `x` [m].
    #[inline]
    pub fn position(&self) -> Position<N> {
        Position(self.x)
    }
    /// Velocity `v` [m/s].
    #[inline]
    pub fn velocity(&self) -> Velocity<N> {
        Velocity(self.v)
    }
    /// Momentum feedback `p = m v` [kg·m/s].
    pub fn momentum(&self) -> Momentum<N> {
        let mut p = [0.0; N];
        for (i, p) in p.iter_mut().enumerate() {
            *p = self.params.mass[i] * self.v[i];
        }
        Momentum(p)
    }
    /// Kinetic energy `½ Σ m v²` [J].
    #[inline]
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.params.mass[i] * self.v[i] * self.v[i];
        }
        e
    }
    /// The parameters this model was built with.
    pub fn params(&self) -> &MassDamperParams<N> {
        &self.params
    }
    /// Sample period [s].
    pub fn period(&self) -> f64 {
        self.period
    }
    /// Overwrite the state (position, velocity).
    pub fn set_state(&mut self, x: [f64; N], v: [f64; N]) {
        self.x = x;
        self.v = v;
    }
    /// Back to the initial state of the parameters.
    pub fn reset(&mut self) {
        self.x = self.params.position;
        self.v = self.params.velocity;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn closed_form(m: f64, b: f64, f: f64, v0: f64, t: f64) -> (f64, f64) {
        // v(t) = f/b + (v0 − f/b) e^{−bt/m};  x(t) = f t/b + (v0 − f/b)(m/b)(1 − e^{−bt/m})
        let a = b / m;
        let e = (-a * t).exp();
        (
            f * t / b + (v0 - f / b) * (1.0 - e) / a,
            f / b + (v0 - f / b) * e,
        )
    }

    #[test]
    fn zoh_matches_continuous_solution() {
        for &(m, b) in &[(1.0, 1.0), (1.0, 3.0), (2.5, 0.2), (0.3, 40.0)] {
            let t = 1e-3;
            let mut md = MassDamper::new("plant", MassDamperParams::new([m], [b]), t).unwrap();
            md.set_state([0.0], [0.7]);
            for _ in 0..1000 {
                md.step(&Force([2.0])).unwrap();
            }
            let (x, v) = closed_form(m, b, 2.0, 0.7, 1.0);
            assert!((md.position().0[0] - x).abs() < 1e-12, "{m} {b}");
            assert!((md.velocity().0[0] - v).abs() < 1e-12, "{m} {b}");
        }
    }

    #[test]
    fn frictionless_is_constant_acceleration() {
        let mut md =
            MassDamper::new("p", MassDamperParams::new([2.0, 4.0], [0.0, 0.0]), 0.01).unwrap();
        for _ in 0..100 {
            md.step(&Force([1.0, 2.0])).unwrap();
        }
        // x = ½ (F/m) t², v = (F/m) t at t = 1 s
        assert!((md.position().0[0] - 0.25).abs() < 1e-12);
        assert!((md.position().0[1] - 0.25).abs() < 1e-12);
        assert!((md.velocity().0[0] - 0.5).abs() < 1e-12);
        assert!((md.kinetic_energy() - (0.5 * 2.0 * 0.25 + 0.5 * 4.0 * 0.25)).abs() < 1e-12);
        assert!((md.momentum().0[1] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn small_damping_series_is_continuous() {
        // The series branch (aT < 1e-4) and the closed form agree where they meet.
        let t = 1e-3;
        let a = MassDamper::new("p", MassDamperParams::new([1.0], [0.099_999_99]), t).unwrap();
        let b = MassDamper::new("p", MassDamperParams::new([1.0], [0.100_000_01]), t).unwrap();
        assert!((a.phi1[0] - b.phi1[0]).abs() < 1e-12);
        assert!((a.phi2[0] - b.phi2[0]).abs() < 1e-13);
    }

    #[test]
    fn bad_parameters_are_named() {
        let e = MassDamper::new(
            "plant",
            MassDamperParams::new([1.0, -1.0], [1.0, 1.0]),
            1e-3,
        )
        .unwrap_err();
        assert!(e.to_string().contains("plant.mass[1]"), "{e}");
        let e =
            MassDamper::new("model", MassDamperParams::new([1.0], [f64::NAN]), 1e-3).unwrap_err();
        assert!(e.to_string().contains("model.damping[0]"), "{e}");
        let e = MassDamper::new("plant", MassDamperParams::new([1.0], [1.0]), 0.0).unwrap_err();
        assert!(e.to_string().contains("plant.period"), "{e}");
        let mut md = MassDamper::new("p", MassDamperParams::new([1.0], [1.0]), 1e-3).unwrap();
        let before = md;
        assert!(md.step(&Force([f64::NAN])).is_err());
        assert_eq!(md, before);
    }
}
