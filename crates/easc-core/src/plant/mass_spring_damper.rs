//! A mass–spring–damper per DOF: a force/position physical system with stored spring energy.

use super::PhysicalSystem;
use crate::error::{Error, Result};
use crate::limits::{REST_POSITION, SPRING_STIFFNESS};
use crate::ports::{Force, ForcePosition, Position, Velocity};

/// Parameters of an N-DOF decoupled mass–spring–damper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassSpringDamperParams<const N: usize> {
    /// Mass per DOF [kg] ([`MASS`](crate::limits::MASS)).
    pub mass: [f64; N],
    /// Viscous friction per DOF [N·s/m] ([`DAMPING`](crate::limits::DAMPING)).
    pub damping: [f64; N],
    /// Spring stiffness per DOF [N/m] ([`SPRING_STIFFNESS`]).
    pub stiffness: [f64; N],
    /// Where the spring is relaxed [m] ([`REST_POSITION`]).
    pub rest_position: [f64; N],
    /// Initial position [m] ([`POSITION`](crate::limits::POSITION)).
    pub position: [f64; N],
    /// Initial velocity [m/s] ([`VELOCITY`](crate::limits::VELOCITY)).
    pub velocity: [f64; N],
}

impl<const N: usize> MassSpringDamperParams<N> {
    /// At rest at the origin, spring relaxed at the origin.
    pub fn new(mass: [f64; N], damping: [f64; N], stiffness: [f64; N]) -> Self {
        Self {
            mass,
            damping,
            stiffness,
            rest_position: [0.0; N],
            position: [0.0; N],
            velocity: [0.0; N],
        }
    }
}

/// N-DOF decoupled mass–spring–damper, `m ẍ = F − b ẋ − k (x − x_rest)` per DOF, driven through
/// a force/position port (eq. 1): steering `F` [N] in, feedback `x` [m] out.
///
/// **Discretisation: exact zero-order hold.** With the state `z = (x − x_rest, v)`, the force
/// held over the interval and `A = [[0, 1], [−k/m, −b/m]]`, `B = (0, 1/m)`:
/// `z⁺ = Φ z + Γ F`, `Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{As} ds · B`. Both come out of one matrix
/// exponential of the augmented 3×3 matrix `[[A, B], [0, 0]]·T` (no inverse of `A`, so `k = 0`
/// and critical damping need no special case; in balanced coordinates `(√(k/m)·y, v)`), computed
/// once at construction by scaling and squaring with a Taylor series to machine precision. A step is four multiply-adds per DOF.
///
/// **Energy**: `E_kin = ½ Σ m v²`, and the spring's [`potential_energy`](PhysicalSystem::potential_energy)
/// `½ Σ k (x − x_rest)²`. The work the held force does over an interval, `F·Δx`, equals the
/// change of `E_kin + E_spring` plus the energy the damper dissipates, `∫ b v² dt` (see
/// `tests/plugins_spring.rs`). Allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassSpringDamper<const N: usize> {
    params: MassSpringDamperParams<N>,
    period: f64,
    /// Φ = [[phi[0], phi[1]], [phi[2], phi[3]]] and Γ = (gamma[0], gamma[1]) per DOF.
    phi: [[f64; 4]; N],
    gamma: [[f64; 2]; N],
    y: [f64; N],
    v: [f64; N],
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                c[i][j] += a[i][k] * b[k][j];
            }
        }
    }
    c
}

/// `e^M` for a 3×3 matrix: scale by `2^-s` until the norm is at most 1/2, sum the Taylor series
/// until its terms no longer change the sum, square `s` times.
fn expm3(m: &M3) -> M3 {
    let norm = m
        .iter()
        .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as i32
    } else {
        0
    };
    let scale = 0.5f64.powi(s);
    let mut a = *m;
    for r in a.iter_mut() {
        for x in r.iter_mut() {
            *x *= scale;
        }
    }
    let mut sum: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut term = sum;
    for n in 1..40 {
        term = mul(&term, &a);
        let inv = 1.0 / n as f64;
        let mut small = true;
        for i in 0..3 {
            for j in 0..3 {
                term[i][j] *= inv;
                let before = sum[i][j];
                sum[i][j] += term[i][j];
                small &= sum[i][j] == before;
            }
        }
        if small {
            break;
        }
    }
    for _ in 0..s {
        sum = mul(&sum, &sum);
    }
    sum
}

impl<const N: usize> MassSpringDamper<N> {
    /// Build and validate against the one table of ranges; errors name `prefix.stiffness[i]`, …
    pub fn new(prefix: &str, params: MassSpringDamperParams<N>, period: f64) -> Result<Self> {
        crate::limits::PERIOD.check(|| format!("{prefix}.period"), period)?;
        let p = &params;
        crate::limits::check_body(prefix, &p.mass, &p.damping, &p.position, &p.velocity)?;
        SPRING_STIFFNESS.check_all(&format!("{prefix}.stiffness"), &params.stiffness)?;
        REST_POSITION.check_all(&format!("{prefix}.rest_position"), &params.rest_position)?;
        let mut s = Self {
            params,
            period,
            phi: [[0.0; 4]; N],
            gamma: [[0.0; 2]; N],
            y: [0.0; N],
            v: params.velocity,
        };
        for i in 0..N {
            let (m, b, k) = (params.mass[i], params.damping[i], params.stiffness[i]);
            let t = period;
            let omega_t = (k / m).sqrt() * t;
            if omega_t > crate::limits::SPRING_OMEGA_T_MAX {
                return Err(Error::InvalidParameter {
                    name: format!("{prefix}.stiffness[{i}]"),
                    value: format!("{k} N/m with mass {m} kg at period {t} s (sqrt(k/m)*T = {omega_t:.4e} rad)"),
                    expected: "sqrt(k/m)*T <= 1000 rad: a softer spring, a heavier mass or a shorter period",
                    param: crate::config::physical_param(prefix, "stiffness")
                        .map(|p| crate::config::ParamKey::of(p).at(i)),
                });
            }
            // balanced coordinates u = (c·y, v), c = √(k/m) (1 without a spring), and the
            // acceleration F/m as the input, so that the matrix's norm is about ωT and bT/m
            let c = if k > 0.0 { (k / m).sqrt() } else { 1.0 };
            let aug = [
                [0.0, c * t, 0.0],
                [-k / m / c * t, -b / m * t, t],
                [0.0, 0.0, 0.0],
            ];
            let e = expm3(&aug);
            s.phi[i] = [e[0][0], e[0][1] / c, e[1][0] * c, e[1][1]];
            s.gamma[i] = [e[0][2] / (c * m), e[1][2] / m];
            s.y[i] = params.position[i] - params.rest_position[i];
        }
        Ok(s)
    }

    /// The parameters.
    pub fn params(&self) -> &MassSpringDamperParams<N> {
        &self.params
    }
    /// Sample period [s].
    pub fn period(&self) -> f64 {
        self.period
    }
    /// Spring energy `½ Σ k (x − x_rest)²` [J].
    #[inline]
    pub fn spring_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..N {
            e += 0.5 * self.params.stiffness[i] * self.y[i] * self.y[i];
        }
        e
    }
}

impl<const N: usize> PhysicalSystem<N> for MassSpringDamper<N> {
    type Port = ForcePosition;

    #[inline(always)]
    fn feedback(&self) -> Position<N> {
        PhysicalSystem::position(self)
    }

    #[inline]
    fn advance(&mut self, force: &Force<N>, environment: &[f64; N]) {
        for i in 0..N {
            let f = force.0[i] + environment[i];
            let (p, g) = (&self.phi[i], &self.gamma[i]);
            let (y, v) = (self.y[i], self.v[i]);
            self.y[i] = p[0] * y + p[1] * v + g[0] * f;
            self.v[i] = p[2] * y + p[3] * v + g[1] * f;
        }
    }

    #[inline]
    fn position(&self) -> Position<N> {
        let mut x = self.y;
        for i in 0..N {
            x[i] += self.params.rest_position[i];
        }
        Position(x)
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

    #[inline]
    fn potential_energy(&self) -> f64 {
        self.spring_energy()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_of_a_rotation() {
        // e^{[[0, θ], [−θ, 0]]} = [[cos θ, sin θ], [−sin θ, cos θ]], here for θ = 7 (scaled)
        let th = 7.0;
        let e = expm3(&[[0.0, th, 0.0], [-th, 0.0, 0.0], [0.0, 0.0, 0.0]]);
        assert!((e[0][0] - th.cos()).abs() < 1e-13, "{}", e[0][0]);
        assert!((e[0][1] - th.sin()).abs() < 1e-13);
        assert!((e[1][0] + th.sin()).abs() < 1e-13);
        assert_eq!(e[2][2], 1.0);
    }

    #[test]
    fn corners_of_the_table_give_finite_exact_steps() {
        // extreme mass, damping, stiffness and period (within ωT <= 1000): finite coefficients,
        // and without a spring the closed form of the mass-damper (φ₁ = (1 − e^{−aT})/a)
        for &(m, b, k, t) in &[
            (1e-6, 1e9, 0.0, 10.0),
            (1e-6, 1e9, 1e-3, 10.0),
            (1e6, 0.0, 1e9, 1e-6),
            (1e6, 1e9, 1e9, 10.0),
            (1.0, 1e-9, 0.0, 1e-6),
        ] {
            let p = MassSpringDamperParams::new([m], [b], [k]);
            let s = MassSpringDamper::new("plant", p, t).unwrap();
            for c in s.phi[0].iter().chain(&s.gamma[0]) {
                assert!(c.is_finite(), "{m} {b} {k} {t}: {:?} {:?}", s.phi, s.gamma);
            }
            if k == 0.0 {
                let a = b / m;
                let phi1 = -(-a * t).exp_m1() / a;
                assert!(
                    (s.phi[0][1] - phi1).abs() <= 1e-12 * phi1,
                    "{m} {b} {t}: {:?}",
                    s.phi
                );
                assert!((s.phi[0][3] - (-a * t).exp()).abs() <= 1e-12, "{:?}", s.phi);
            }
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = MassSpringDamperParams::new([1.0, 1.0], [1.0; 2], [1.0; 2]);
        p.stiffness[1] = -3.0;
        let e = MassSpringDamper::new("plant", p, 1e-3).unwrap_err();
        assert!(e.to_string().contains("plant.stiffness[1]"), "{e}");
        let mut p = MassSpringDamperParams::new([1.0], [1.0], [1.0]);
        p.rest_position[0] = f64::NAN;
        let e = MassSpringDamper::new("model", p, 1e-3).unwrap_err();
        assert!(e.to_string().contains("model.rest_position[0]"), "{e}");
        let p = MassSpringDamperParams::new([0.0], [1.0], [1.0]);
        let e = MassSpringDamper::new("plant", p, 1e-3).unwrap_err();
        assert!(e.to_string().contains("plant.mass[0]"), "{e}");
    }
}
