//! The passivity (energy-safety) limiter of the loop layer: the tank-based approach of the
//! paper's references [3, 6] (Franken et al., two-layer passivity), on the layer's own sampled
//! observer.
//!
//! **What the observer debits.** At tick `k` the layer computes a steering `S` and holds it over
//! `(kT, (k+1)T]`; at tick `k+1` the observer debits `ΔH_ex(k+1) = S·(Fb(k+1) − Fb(k))` (eq. 4,
//! the convention of [`EnergySampler`](crate::energy::EnergySampler)). So the steering chosen
//! *now* decides the *next* debit, and the next feedback is not known yet. The limiter therefore
//! bounds the debit from above, `ΔH_ex(k+1) ≤ D(S)`, and scales the law's steering by the
//! largest `α ∈ [0, 1]` with `D(α·S) ≤ E_tank(k) − floor`. `α = 0` (no steering) debits exactly
//! nothing whatever the robot does, so such an `α` always exists.
//!
//! **The bound, force/position port.** For a robot of mass `m_i ≥ kinetic_mass_i` per DOF, under
//! the held force and any friction that opposes its velocity (viscous, Coulomb, any mix, time
//! varying), the velocity over an interval satisfies `u(t) ≤ max(0, u⁺ + S t/m)` and
//! `u(t) ≥ min(0, u⁻ + S t/m)` where `u⁻ ≤ u(0) ≤ u⁺` (friction can only bring the robot
//! towards rest, never push it on). Hence
//!
//! `S_i·Δx_i ≤ max(0, S_i·w_i)·T + S_i²·T²/(2 m_i)`, `w_i = u⁺_i if S_i > 0 else u⁻_i`,
//!
//! and the bounds `u±` are carried from tick to tick with the steering actually held over the
//! interval that really elapsed, `g·T` for a tick `g` periods after the last one
//! (`u⁺ ← max(0, u⁺ + S g T/m)`, `u⁻ ← min(0, u⁻ + S g T/m)`), from the robot's velocity at
//! the start. `D(α S) = a α² + b α` with `a = Σ S_i² T²/(2 m_i)` and `b = Σ max(0, S_i w_i) T`.
//!
//! **The bound, velocity/momentum port.** A velocity source of mass `m_i ≤ kinetic_mass_i`
//! changes its momentum by `m (V − V_held)` when commanded `V`, and then holds `V` against the
//! robot's friction: with viscous friction `c_i` it delivers the impulse `c_i V T` more, so
//! `D(αV) = a α² + b α` with `a = Σ (m_i + c_i T) V_i²`, `b = −Σ m_i V_i V_held,i`. The layer
//! measures `c_i` itself, from the interval that just ended: the drive's impulse
//! `Δp = m (V_held − V⁻) + c V_held g T` (`V⁻` the steering held before it, `g` its length in
//! periods) gives `c = (Δp − m (V_held − V⁻)) / (V_held g T)`, taken when it is positive and
//! finite and `V_held ≠ 0` (else the last estimate stays; 0 at the start). So friction the
//! model does not know is bounded too, exactly for a known mass and viscous friction, from the
//! second interval on (the first, before any measurement, takes `c V(0)² T` beyond the bound).
//!
//! **Residual.** The bound holds exactly (to the rounding margin below) for the models above,
//! over one period. A host that runs the next tick `g > 1` periods late (a skipped release, a
//! stall) lets the held steering act for `g·T`: up to `max(0, S w) (g−1) T + S² (g²−1) T²/2m`
//! more than the bound, which the layer only sees afterwards.
//! Forces the layer cannot see break it by at most what they do over one interval: an external
//! force `G_i` along the steering (a compressed wall pushing back, gravity) adds at most
//! `|S_i| |G_i| T²/(2 m_i)` per tick and makes the carried velocity bounds too small; a robot
//! lighter than `kinetic_mass` adds `S_i² T²/2 · (1/m_true − 1/m)`; on a velocity/momentum port
//! a friction that changes from one interval to the next (Coulomb friction near a reversal)
//! and environment impulses add `T Σ (Δc_i V_i² − V_i G_i)`, and a mass other than
//! `kinetic_mass` mis-measures `c` by `(m_true − m)(V_held − V⁻)/(V_held g T)`. None of these
//! can be bounded from the layer's own signals; `docs/energy-safety.md` states them.
//!
//! **Budget.** A negative budget (the plan expecting energy back) is booked only down to the
//! floor: the part that would take the tank under it is refused (counted, never booked), so
//! `E_tank ≥ floor` whatever the planner sends or the network delivers.
//!
//! Allocates nothing; a handful of multiply-adds per DOF and tick.

use crate::energy::to_joules;

/// Settings of the passivity limiter (`loop_controller.passivity` in a model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassivityParams {
    /// The limiter is on.
    pub enabled: bool,
    /// `floor`: the tank level the limiter keeps `E_tank` at or above [J].
    pub floor: f64,
    /// In a tick the limiter scales, the control law stops winding up its integrator against
    /// the limit ([`ControlLaw::limited`](crate::control::ControlLaw::limited), the PID's
    /// conditional integration [`Pid::hold_integral`](crate::control::Pid::hold_integral)),
    /// so that once the limit releases the robot does not overshoot by what the integral
    /// gathered while it was held back. Default `true`.
    pub anti_windup: bool,
}

impl Default for PassivityParams {
    fn default() -> Self {
        Self {
            enabled: false,
            floor: 0.0,
            anti_windup: true,
        }
    }
}

/// Relative rounding margin of the bound (the debit is computed in `f64` from positions that
/// carry their own rounding): the bound is raised by this share of `Σ |S_i| (|Fb_i| + |w_i| T)`.
const ROUNDING: f64 = 64.0 * f64::EPSILON;

/// What the limiter did in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limited {
    /// The law's steering was scaled down.
    pub active: bool,
    /// Energy withheld over the next interval [J] (0 when not active): what the law's steering
    /// `S` would draw minus what the steering held `αS` draws, both estimated with the mean
    /// velocity measured over the last interval `v̂ = (Fb(k) − Fb(j))/((k − j)·T)` (j the tick
    /// before) and the robot's mass `m` (`kinetic_mass`): force port
    /// `Σ (1−α) S v̂ T + (1−α²) S² T²/2m` (the work of a force held over `T` on a mass moving at
    /// `v̂`), velocity port `D(S) − D(αS)` (exact there). Signed: negative where the robot moves
    /// against the steering, whose scaling then gives back less energy than `S` would have.
    pub withheld: f64,
}

/// The limiter's state inside a [`LoopLayer`](super::LoopLayer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Passivity<const N: usize> {
    pub(crate) floor_aj: i128,
    /// [`PassivityParams::anti_windup`].
    pub(crate) anti_windup: bool,
    period: f64,
    mass: [f64; N],
    /// Upper bound of each DOF's velocity (≥ 0) [m/s].
    hi: [f64; N],
    /// Lower bound of each DOF's velocity (≤ 0) [m/s].
    lo: [f64; N],
    /// Velocity/momentum port: the steering held before the interval that just ended (the
    /// robot's velocity at the start, before the first) [m/s].
    before: [f64; N],
    /// Velocity/momentum port: the friction per DOF measured over the last interval (≥ 0)
    /// [N·s/m].
    drag: [f64; N],
}

impl<const N: usize> Passivity<N> {
    pub(crate) fn new(
        floor: f64,
        anti_windup: bool,
        period: f64,
        mass: [f64; N],
        velocity: [f64; N],
    ) -> Self {
        let mut hi = [0.0; N];
        let mut lo = [0.0; N];
        for i in 0..N {
            hi[i] = velocity[i].max(0.0);
            lo[i] = velocity[i].min(0.0);
        }
        Self {
            floor_aj: crate::energy::to_attojoules(floor),
            anti_windup,
            period,
            mass,
            hi,
            lo,
            before: velocity,
            drag: [0.0; N],
        }
    }

    /// Velocity/momentum port: measure the friction per DOF over the interval that just ended
    /// (`held` held over `gap` periods, the momentum going from `prev` to `fb`), see the module
    /// documentation. `first`: no interval has elapsed yet (the first tick), nothing to measure.
    #[inline]
    pub(crate) fn observe_drive(
        &mut self,
        held: &[f64; N],
        (fb, prev): (&[f64; N], &[f64; N]),
        gap: f64,
        first: bool,
    ) {
        if !first {
            let t = gap * self.period;
            for i in 0..N {
                let (v, m) = (held[i], self.mass[i]);
                if v == 0.0 {
                    // at rest the impulse says nothing about the friction: keep the estimate
                    continue;
                }
                let c = (fb[i] - prev[i] - m * (v - self.before[i])) / (v * t);
                if c.is_finite() {
                    self.drag[i] = c.max(0.0);
                }
            }
        }
        self.before = *held;
    }

    /// `a`, `b` of `D(αS) = a α² + b α` and the rounding margin, for the steering `st`.
    #[inline]
    fn coefficients(
        &self,
        momentum: bool,
        st: &[f64; N],
        held: &[f64; N],
        fb: &[f64; N],
    ) -> (f64, f64, f64) {
        let t = self.period;
        let (mut a, mut b, mut scale) = (0.0, 0.0, 0.0);
        for i in 0..N {
            let (s, m) = (st[i], self.mass[i]);
            if momentum {
                a += (m + self.drag[i] * t) * s * s;
                b -= m * s * held[i];
                scale += s.abs()
                    * (fb[i].abs() + m * (s.abs() + held[i].abs()) + self.drag[i] * t * s.abs());
            } else {
                let w = if s > 0.0 { self.hi[i] } else { self.lo[i] };
                a += s * s * t * t / (2.0 * m);
                b += (s * w).max(0.0) * t;
                scale += s.abs() * (fb[i].abs() + w.abs() * t + s.abs() * t * t / m);
            }
        }
        (a, b, scale * ROUNDING)
    }

    /// Scale `st` (the law's steering for the next interval) so that its debit bound fits what
    /// the tank holds above the floor at `level_aj`. `held` is the steering held over the
    /// interval that just ended (`gap` loop periods long), `fb` the feedback now and `prev`
    /// the one before.
    #[inline]
    pub(crate) fn limit(
        &self,
        momentum: bool,
        st: &mut [f64; N],
        held: &[f64; N],
        (fb, prev): (&[f64; N], &[f64; N]),
        level_aj: i128,
        gap: f64,
    ) -> Limited {
        let (a, b, margin) = self.coefficients(momentum, st, held, fb);
        // what may be drawn, less the rounding of the debit (≤ ½ aJ) and of the positions
        let room = to_joules(level_aj.saturating_sub(self.floor_aj).saturating_sub(2)) - margin;
        let full = a + b;
        // a steering that draws nothing, or no more than there is, passes unchanged
        if full <= room || full <= 0.0 {
            return Limited::default();
        }
        let alpha = largest_fraction(a, b, room);
        let t = self.period;
        let mut withheld = 0.0;
        for i in 0..N {
            let s = st[i];
            withheld += if momentum {
                (1.0 - alpha * alpha) * (self.mass[i] + self.drag[i] * t) * s * s
                    - (1.0 - alpha) * self.mass[i] * s * held[i]
            } else {
                // v̂·T = the displacement over the last interval, per period
                (1.0 - alpha) * s * (fb[i] - prev[i]) / gap
                    + (1.0 - alpha * alpha) * s * s * t * t / (2.0 * self.mass[i])
            };
            st[i] = s * alpha;
        }
        Limited {
            active: alpha < 1.0,
            withheld: if alpha < 1.0 { withheld } else { 0.0 },
        }
    }

    /// Carry the velocity bounds over an interval of `periods` loop periods for which the
    /// steering `st` was held (force port).
    #[inline]
    pub(crate) fn advance(&mut self, st: &[f64; N], periods: f64) {
        for i in 0..N {
            let dv = st[i] * periods * self.period / self.mass[i];
            self.hi[i] = (self.hi[i] + dv).max(0.0);
            self.lo[i] = (self.lo[i] + dv).min(0.0);
        }
    }

    /// The carried bounds on each DOF's velocity (lower, upper) [m/s].
    #[cfg(test)]
    pub(crate) fn velocity_bounds(&self) -> ([f64; N], [f64; N]) {
        (self.lo, self.hi)
    }
}

/// The largest `α ∈ [0, 1]` with `a α² + b α ≤ room` (`a ≥ 0`); when no `α` satisfies it
/// (`room < 0`), the one that draws least.
#[inline]
fn largest_fraction(a: f64, b: f64, room: f64) -> f64 {
    let alpha = if a <= 0.0 {
        if b > 0.0 {
            room / b
        } else {
            1.0
        }
    } else {
        let disc = b * b + 4.0 * a * room;
        if disc < 0.0 {
            -b / (2.0 * a)
        } else if b >= 0.0 {
            // the cancellation-free form of (−b + √disc) / 2a
            2.0 * room / (b + disc.sqrt())
        } else {
            (-b + disc.sqrt()) / (2.0 * a)
        }
    };
    if alpha.is_finite() {
        alpha.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_fraction_meets_the_room() {
        for &(a, b, room) in &[
            (1.0, 0.0, 0.25),
            (2.0, 3.0, 1.0),
            (0.0, 4.0, 1.0),
            (1.0, -1.0, 0.0),
            (1.0, -2.0, -0.5),
            (1e-9, 1e3, 1e-6),
        ] {
            let alpha = largest_fraction(a, b, room);
            assert!((0.0..=1.0).contains(&alpha));
            let d = (a * alpha + b) * alpha;
            assert!(
                d <= room + 1e-15 * (1.0 + room.abs()),
                "{a} {b} {room}: {d}"
            );
            // and no larger fraction would do (the root, unless clamped at 1)
            if alpha < 1.0 && room >= 0.0 {
                let more = alpha * (1.0 + 1e-9) + 1e-12;
                assert!((a * more + b) * more > room, "{a} {b} {room}");
            }
        }
        // a*α² + b*α = room has the closed-form root α = 1/2 for a = 1, b = 0, room = 1/4
        assert_eq!(largest_fraction(1.0, 0.0, 0.25), 0.5);
        // nothing to draw: no steering
        assert_eq!(largest_fraction(1.0, 1.0, 0.0), 0.0);
        // returning energy is allowed below the floor: the most returning fraction
        assert_eq!(largest_fraction(1.0, -2.0, -2.0), 1.0);
    }

    #[test]
    fn velocity_bounds_follow_the_frictionless_motion() {
        // 2 kg, 1 ms, 4 N for 10 ticks: u⁺ = 10·4·1e-3/2 = 0.02 m/s, then −4 N for 15 ticks
        let mut p = Passivity::<1>::new(0.0, true, 1e-3, [2.0], [0.0]);
        for _ in 0..10 {
            p.advance(&[4.0], 1.0);
        }
        let (lo, hi) = p.velocity_bounds();
        assert!((hi[0] - 0.02).abs() < 1e-15 && lo[0] == 0.0);
        for _ in 0..15 {
            p.advance(&[-4.0], 1.0);
        }
        let (lo, hi) = p.velocity_bounds();
        // friction may have stopped the robot at any time: the lower bound is the full
        // 15 ticks of −4 N from rest, −0.03 m/s
        assert_eq!(hi[0], 0.0);
        assert!((lo[0] + 0.03).abs() < 1e-15, "{}", lo[0]);
    }
}
