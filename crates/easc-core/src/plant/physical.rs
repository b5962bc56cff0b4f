//! The physical-system slot (paper Fig. 3, 7): the robot and what it touches, as a simulation
//! host steps it. A real robot is a hardware interface in the real-time host instead; the
//! loop layer sees only its port (steering out, feedback in) either way.

use super::{Environment, MassDamper};
use crate::ports::{Causality, Force, ForcePosition, Position, Velocity};

/// A simulated robot behind one power port.
///
/// [`advance`](Self::advance) is called once per loop tick and must not allocate, lock or do
/// I/O; the caller has checked the steering (finite, from the loop layer).
pub trait PhysicalSystem<const N: usize>: Clone + std::fmt::Debug + Send + 'static {
    /// The port the robot is driven through.
    type Port: Causality<N>;

    /// What the robot's sensors give the loop layer now (`Fb(k)`).
    fn feedback(&self) -> <Self::Port as Causality<N>>::Feedback;

    /// Advance one sample interval with `steering` held and `environment` [N] (the force of
    /// the environment on the robot, evaluated at the start of the interval) added.
    fn advance(
        &mut self,
        steering: &<Self::Port as Causality<N>>::Steering,
        environment: &[f64; N],
    );

    /// Position [m].
    fn position(&self) -> Position<N>;

    /// Velocity [m/s].
    fn velocity(&self) -> Velocity<N>;

    /// Kinetic energy [J].
    fn kinetic_energy(&self) -> f64;

    /// The kinetic energy this robot would have moving at `velocity` [J], or `None` if it
    /// cannot tell (the [`Guaranteed`](crate::sequence::Guaranteed) adaptation then takes the
    /// model's own kinetic energy along the plan as its kinetic reference). Default: `None`.
    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        let _ = velocity;
        None
    }

    /// Energy stored otherwise (springs, gravity) [J]; zero by default.
    fn potential_energy(&self) -> f64 {
        0.0
    }
}

impl<const N: usize> PhysicalSystem<N> for MassDamper<N> {
    type Port = ForcePosition;

    #[inline(always)]
    fn feedback(&self) -> Position<N> {
        self.position()
    }

    #[inline(always)]
    fn advance(&mut self, force: &Force<N>, environment: &[f64; N]) {
        let mut f = *force;
        for i in 0..N {
            f.0[i] += environment[i];
        }
        self.step_unchecked(&f);
    }

    #[inline(always)]
    fn position(&self) -> Position<N> {
        MassDamper::position(self)
    }

    #[inline(always)]
    fn velocity(&self) -> Velocity<N> {
        MassDamper::velocity(self)
    }

    #[inline]
    fn kinetic_energy(&self) -> f64 {
        MassDamper::kinetic_energy(self)
    }
    fn kinetic_energy_at(&self, velocity: &Velocity<N>) -> Option<f64> {
        Some(half_mv2(&self.params().mass, velocity))
    }
}

/// No environment: the robot moves in free space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FreeSpace;

impl<const N: usize> Environment<N> for FreeSpace {
    #[inline(always)]
    fn force(&self, _x: &[f64; N], _v: &[f64; N]) -> [f64; N] {
        [0.0; N]
    }
}

/// An optional environment (`None`: free space).
impl<const N: usize, E: Environment<N>> Environment<N> for Option<E> {
    #[inline(always)]
    fn force(&self, x: &[f64; N], v: &[f64; N]) -> [f64; N] {
        match self {
            Some(e) => e.force(x, v),
            None => [0.0; N],
        }
    }
}

/// `½ Σ m_i v_i²` [J]: the kinetic energy of masses `mass` [kg] moving at `velocity`.
pub(crate) fn half_mv2<const N: usize>(mass: &[f64; N], velocity: &Velocity<N>) -> f64 {
    let mut e = 0.0;
    for i in 0..N {
        e += 0.5 * mass[i] * velocity.0[i] * velocity.0[i];
    }
    e
}
