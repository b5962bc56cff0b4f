use super::{EnergySampler, EnergyTank};
use crate::error::Result;
use crate::ports::Causality;

/// What the energy observer reports each tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObserverOutput {
    /// `ΔH_ex(k)` [J]: energy sent to the robot over the last interval (eq. 4).
    pub dh_ex: f64,
    /// `ΔH_budget(k)` [J] credited this tick.
    pub dh_budget: f64,
    /// `E_tank(k)` [J] after this tick (eq. 5).
    pub e_tank: f64,
}

/// Energy observer of the loop controller (paper Fig. 3/4): energy sampling on the
/// control-law/robot port plus an energy tank.
///
/// Per tick: `ΔH_ex(k) = St_LC(k)·(Fb_rbt(k) − Fb_rbt(k−1))` (eq. 4, with the index convention of
/// [`EnergySampler`]), then `E_tank(k) = E_tank(k−1) + ΔH_budget(k) − ΔH_ex(k)` (eq. 5).
/// All-or-nothing: if the sample or the budget is rejected, neither sampler nor tank changes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyObserver<C: Causality<N>, const N: usize> {
    /// Energy sampling on the LC/robot power port.
    pub sampler: EnergySampler<C, N>,
    /// The tank.
    pub tank: EnergyTank,
}

impl<C: Causality<N>, const N: usize> EnergyObserver<C, N> {
    /// An observer with the robot's initial feedback and the tank's initial level.
    pub fn new(initial_feedback: C::Feedback, tank: EnergyTank) -> Self {
        Self {
            sampler: EnergySampler::new(initial_feedback),
            tank,
        }
    }

    /// One tick. `held_steering` is the steering held over the interval that ends now.
    #[inline]
    pub fn observe(
        &mut self,
        held_steering: &C::Steering,
        feedback: &C::Feedback,
        dh_budget: f64,
    ) -> Result<ObserverOutput> {
        let saved = self.sampler;
        let dh_ex = self.sampler.sample(held_steering, feedback)?;
        match self.tank.update(dh_budget, dh_ex) {
            Ok(e_tank) => Ok(ObserverOutput {
                dh_ex,
                dh_budget,
                e_tank,
            }),
            Err(e) => {
                self.sampler = saved;
                Err(e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ports::*;

    #[test]
    fn observer_is_all_or_nothing() {
        let mut o =
            EnergyObserver::<ForcePosition, 1>::new(Position([0.0]), EnergyTank::new(0.0).unwrap());
        let out = o.observe(&Force([2.0]), &Position([0.5]), 1.5).unwrap();
        assert_eq!(out.dh_ex, 1.0);
        assert_eq!(out.e_tank, 0.5);
        let before = o;
        assert!(o
            .observe(&Force([2.0]), &Position([0.7]), f64::NAN)
            .is_err());
        assert_eq!(o, before);
        assert!(o
            .observe(&Force([f64::NAN]), &Position([0.7]), 0.0)
            .is_err());
        assert_eq!(o, before);
    }
}

#[cfg(test)]
mod velocity_momentum_tests {
    use super::*;
    use crate::ports::*;

    #[test]
    fn velocity_momentum_observer_closed_form() {
        // Velocity out / momentum in (eq. 2): an ideal velocity source drives a frictionless
        // 3 kg mass, so p(k) = m·v(k). Budget = the kinetic-energy change the plan asks for;
        // the exchange exceeds it by ½ m Σ (Δv)², which is what the tank loses.
        let m = 3.0;
        let mut o = EnergyObserver::<VelocityMomentum, 1>::new(
            Momentum([0.0]),
            EnergyTank::new(0.0).unwrap(),
        );
        let (mut v_prev, mut loss) = (0.0f64, 0.0);
        for k in 1..=50 {
            let v = 0.02 * k as f64;
            let budget = 0.5 * m * (v * v - v_prev * v_prev);
            let out = o
                .observe(&Velocity([v]), &Momentum([m * v]), budget)
                .unwrap();
            loss += 0.5 * m * (v - v_prev).powi(2);
            assert!(
                (out.e_tank + loss).abs() < 1e-12,
                "{} vs {}",
                out.e_tank,
                -loss
            );
            v_prev = v;
        }
    }
}
