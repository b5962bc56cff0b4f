//! A position sensor with Gaussian noise around a physical system (for detection sweeps:
//! `easc detect-sweep`, docs/detection.md).

use super::PhysicalSystem;
use crate::ports::{Force, ForcePosition, Position, Velocity};

/// A physical system whose position feedback `Fb(k)` carries zero-mean Gaussian noise of
/// standard deviation `sigma` [m], independent per tick and per degree of freedom, the same
/// sequence for the same `seed`. Only the measurement is noisy: the physics, the environment
/// and the records see the true state. Allocates nothing.
#[derive(Debug, Clone)]
pub struct NoisySensor<P> {
    inner: P,
    sigma: f64,
    seed: u64,
    tick: u64,
}

impl<P> NoisySensor<P> {
    /// `inner` measured with noise `sigma` [m] (a finite value ≥ 0), drawn from `seed`.
    pub fn new(inner: P, sigma: f64, seed: u64) -> crate::Result<Self> {
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(crate::Error::InvalidParameter {
                name: "sensor noise".into(),
                value: format!("{sigma}"),
                expected: "a finite standard deviation >= 0 [m]",
                param: None,
            });
        }
        Ok(Self {
            inner,
            sigma,
            seed,
            tick: 0,
        })
    }
    /// The system measured.
    pub fn inner(&self) -> &P {
        &self.inner
    }
}

/// SplitMix64: a counter-based generator (state `x`), enough for test noise.
fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A standard normal sample from two uniform draws (Box–Muller).
pub fn gaussian(seed: u64, index: u64) -> f64 {
    let a = splitmix(seed ^ splitmix(2 * index));
    let b = splitmix(seed ^ splitmix(2 * index + 1));
    // (0, 1]: never ln(0)
    let u1 = ((a >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let u2 = (b >> 11) as f64 / (1u64 << 53) as f64;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl<const N: usize, P: PhysicalSystem<N, Port = ForcePosition>> PhysicalSystem<N>
    for NoisySensor<P>
{
    type Port = ForcePosition;

    #[inline]
    fn feedback(&self) -> Position<N> {
        let mut x = self.inner.feedback();
        if self.sigma > 0.0 {
            for (i, xi) in x.0.iter_mut().enumerate() {
                *xi += self.sigma * gaussian(self.seed, self.tick * N as u64 + i as u64);
            }
        }
        x
    }
    #[inline]
    fn advance(&mut self, force: &Force<N>, environment: &[f64; N]) {
        self.inner.advance(force, environment);
        self.tick += 1;
    }
    fn position(&self) -> Position<N> {
        self.inner.position()
    }
    fn velocity(&self) -> Velocity<N> {
        self.inner.velocity()
    }
    fn kinetic_energy(&self) -> f64 {
        self.inner.kinetic_energy()
    }
    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        self.inner.kinetic_energy_at(velocity)
    }
    fn potential_energy(&self) -> f64 {
        self.inner.potential_energy()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_has_the_standard_deviation_asked_for_and_repeats_with_its_seed() {
        let n = 200_000u64;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let g = gaussian(7, k);
            s1 += g;
            s2 += g * g;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // mean within 5 standard errors of 0, variance within 5 of 1 (se of var ≈ √(2/n))
        assert!(mean.abs() < 5.0 / (n as f64).sqrt(), "{mean}");
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt(), "{var}");
        assert_eq!(gaussian(7, 123), gaussian(7, 123));
        assert_ne!(gaussian(7, 123), gaussian(8, 123));
    }

    #[test]
    fn only_the_measurement_is_noisy() {
        let p = super::super::MassDamper::<1>::new(
            "plant",
            super::super::MassDamperParams::new([1.0], [1.0]),
            1e-3,
        )
        .unwrap();
        let mut s = NoisySensor::new(p, 1e-3, 1).unwrap();
        let mut q = p;
        for _ in 0..10 {
            s.advance(&Force([1.0]), &[0.0]);
            PhysicalSystem::advance(&mut q, &Force([1.0]), &[0.0]);
        }
        assert_eq!(s.position(), PhysicalSystem::position(&q));
        let d = s.feedback().0[0] - q.position().0[0];
        assert!(d != 0.0 && d.abs() < 6e-3, "{d}");
        assert!(NoisySensor::new(q, f64::NAN, 0).is_err());
    }
}
