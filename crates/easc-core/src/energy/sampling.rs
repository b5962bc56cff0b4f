use crate::error::{check_signal, Result};
use crate::ports::{dot, Causality};
use core::marker::PhantomData;

/// Energy sampling on one power port (paper eq. 1–4).
///
/// `ΔH(k) = St(k) · (Fb(k) − Fb(k−1))`
///
/// **Index convention.** `St(k)` is the steering value that was *held* (zero-order hold) over
/// the sample interval `((k−1)T, kT]` whose end is the feedback sample `Fb(k)`. With a held force
/// `F` and a position change `Δx`, `F·Δx` is then exactly the work done on the robot over the
/// interval (`∫F dx` with `F` constant), and with a held velocity `v` and a momentum change
/// `Δp`, `v·Δp` is exactly `∫v dp`. This is the sampled-data convention of Stramigioli et al.
/// (2005), the paper's reference [25]; a loop controller therefore samples with the steering it
/// output at the previous tick, before it computes the new one — both signals of the pair are
/// taken in the same tick.
///
/// | port      | steering `St`      | feedback `Fb`          | `ΔH`   |
/// |-----------|--------------------|------------------------|--------|
/// | input     | force / velocity   | position / momentum    | J      |
///
/// The sampler borrows both signals immutably: sampling cannot alter them (enforced by the
/// signature, and tested). A non-finite signal is rejected with
/// [`Error::NonFiniteSignal`](crate::Error::NonFiniteSignal) and the stored feedback is left
/// unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergySampler<C: Causality<N>, const N: usize> {
    previous: C::Feedback,
    _c: PhantomData<C>,
}

impl<C: Causality<N>, const N: usize> EnergySampler<C, N> {
    /// A sampler whose `Fb(−1)` is `initial_feedback` (the robot's state before the first tick).
    pub fn new(initial_feedback: C::Feedback) -> Self {
        Self {
            previous: initial_feedback,
            _c: PhantomData,
        }
    }

    /// The feedback sample of the previous tick, `Fb(k−1)`.
    pub fn previous_feedback(&self) -> &C::Feedback {
        &self.previous
    }

    /// Reset `Fb(k−1)` (e.g. after a controller restart).
    pub fn reset(&mut self, feedback: C::Feedback) {
        self.previous = feedback;
    }

    /// Sample one tick: returns `ΔH(k)` in joules and stores `Fb(k)` for the next tick.
    #[inline]
    pub fn sample(&mut self, held_steering: &C::Steering, feedback: &C::Feedback) -> Result<f64> {
        let st = C::steering(held_steering);
        let fb = C::feedback(feedback);
        check_signal("energy sampling", "steering", st)?;
        check_signal("energy sampling", "feedback", fb)?;
        Ok(self.sample_unchecked(held_steering, feedback))
    }

    /// `ΔH(k)` [J] for the held steering and the feedback `Fb(k)`, without storing `Fb(k)`:
    /// a caller that may still refuse the tick calls [`advance`](Self::advance) once it has
    /// accepted it (so a refused tick leaves the sampler as it was, with nothing to undo).
    #[inline]
    pub fn exchanged(&self, held_steering: &C::Steering, feedback: &C::Feedback) -> f64 {
        let (st, fb) = (C::steering(held_steering), C::feedback(feedback));
        quantum(st, fb, C::feedback(&self.previous))
    }

    /// Store `Fb(k)` as the previous sample (after [`exchanged`](Self::exchanged)).
    #[inline]
    pub fn advance(&mut self, feedback: &C::Feedback) {
        self.previous = *feedback;
    }

    /// [`sample`](Self::sample) for signals the caller knows to be finite (e.g. computed by
    /// models whose inputs were checked).
    #[inline]
    pub fn sample_unchecked(&mut self, held_steering: &C::Steering, feedback: &C::Feedback) -> f64 {
        let (st, fb) = (C::steering(held_steering), C::feedback(feedback));
        let dh = quantum(st, fb, C::feedback(&self.previous));
        self.previous = *feedback;
        dh
    }
}

/// `ΔH = St · (Fb − Fb_prev)` [J]: the one formula of a sampled power quantum, used by the
/// sampler (the energy observer and the estimator) and by the batch kernel (`crate::batch`).
#[inline(always)]
pub(crate) fn quantum<const N: usize>(st: &[f64; N], fb: &[f64; N], prev: &[f64; N]) -> f64 {
    let mut delta = [0.0; N];
    for i in 0..N {
        delta[i] = fb[i] - prev[i];
    }
    dot(st, &delta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ports::*;

    #[test]
    fn force_position_closed_form() {
        let mut s = EnergySampler::<ForcePosition, 2>::new(Position([1.0, -1.0]));
        let f = Force([2.0, 3.0]);
        let x = Position([1.5, -0.5]);
        let dh = s.sample(&f, &x).unwrap();
        assert_eq!(dh, 2.0 * 0.5 + 3.0 * 0.5);
        assert_eq!(*s.previous_feedback(), x);
        // signals are untouched (they are borrowed immutably; check values anyway)
        assert_eq!(f, Force([2.0, 3.0]));
        assert_eq!(x, Position([1.5, -0.5]));
    }

    #[test]
    fn velocity_momentum_closed_form() {
        // An ideal velocity source driving a frictionless 2 kg mass: p(k) = m·v(k).
        // eq. 2 gives ΔH = v(k)(p(k) − p(k−1)) = m v_k (v_k − v_{k−1}), which exceeds the
        // kinetic-energy change ½m(v_k² − v_{k−1}²) by exactly ½m(v_k − v_{k−1})² ≥ 0.
        let m = 2.0;
        let mut s = EnergySampler::<VelocityMomentum, 1>::new(Momentum([0.0]));
        let mut v_prev = 0.0;
        let mut total = 0.0;
        let mut excess = 0.0;
        for k in 1..=100 {
            let v = (k as f64 * 0.01).min(0.5);
            let dh = s.sample(&Velocity([v]), &Momentum([m * v])).unwrap();
            let dke = 0.5 * m * (v * v - v_prev * v_prev);
            let ex = 0.5 * m * (v - v_prev) * (v - v_prev);
            assert!((dh - (dke + ex)).abs() < 1e-15);
            total += dh;
            excess += ex;
            v_prev = v;
        }
        assert!((total - (0.5 * m * 0.25 + excess)).abs() < 1e-12);
    }

    #[test]
    fn non_finite_rejected_without_state_change() {
        let mut s = EnergySampler::<ForcePosition, 2>::new(Position([0.0, 0.0]));
        let before = s;
        let e = s
            .sample(&Force([1.0, f64::NAN]), &Position([1.0, 1.0]))
            .unwrap_err();
        assert_eq!(e.kind(), "non_finite_signal");
        assert_eq!(s, before);
        let e = s
            .sample(&Force([1.0, 1.0]), &Position([f64::INFINITY, 1.0]))
            .unwrap_err();
        assert!(matches!(
            e,
            crate::Error::NonFiniteSignal {
                signal: "feedback",
                dof: 0,
                ..
            }
        ));
        assert_eq!(s, before);
    }
}
