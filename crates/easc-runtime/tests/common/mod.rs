//! What the executor tests share: a velocity/momentum control law and its layers.

use easc_core::control::ControlLaw;
use easc_core::energy::EnergyTank;
use easc_core::layers::{LoopLayer, LoopParams, SequenceLayer};
use easc_core::system::Components;
use easc_core::{Momentum, Position, ScenarioConfig, Velocity, VelocityMomentum};
use easc_runtime::{ExecutorConfig, SafeBehaviour};

/// A velocity law for a velocity-source robot (paper eq. 2: steering velocity, feedback
/// momentum): `v = kp·(sp − x̂)`, with `x̂` the position it integrates from its own steering.
#[derive(Debug, Clone)]
pub struct VelocityP {
    kp: f64,
    period: f64,
    x: f64,
    v: f64,
}

impl ControlLaw<1> for VelocityP {
    type Port = VelocityMomentum;
    fn steer(&mut self, sp: &Position<1>, _p: &Momentum<1>) -> Velocity<1> {
        self.x += self.v * self.period;
        self.v = self.kp * (sp.0[0] - self.x);
        Velocity([self.v])
    }
    fn potential_energy(&self) -> f64 {
        0.0
    }
    fn position(&self, _p: &Momentum<1>) -> Position<1> {
        Position([self.x])
    }
    fn brake(&mut self, _p: &Momentum<1>, _prev: &Momentum<1>, _dt: f64) -> Velocity<1> {
        Velocity([0.0])
    }
    fn kinetic_energy(
        &self,
        mass: &[f64; 1],
        p: &Momentum<1>,
        _prev: &Momentum<1>,
        _held: &Velocity<1>,
        _inv_period: f64,
    ) -> f64 {
        p.0[0] * p.0[0] / (2.0 * mass[0])
    }
    fn damping_gain(&self) -> [f64; 1] {
        [0.0]
    }
}

/// The paper's plan of `cfg` (its sequence layer) over a [`VelocityP`] loop layer (kp = 20 /s)
/// for a robot of mass `m` whose momentum at start-up is `p0`, at the executor's rates.
pub fn velocity_layers(
    cfg: &ScenarioConfig<1>,
    ex: &ExecutorConfig,
    m: f64,
    p0: &Momentum<1>,
) -> easc_runtime::Result<(SequenceLayer<1>, LoopLayer<VelocityP, 1>)> {
    let c = Components::new(cfg)?;
    let sequence = c.sequence_layer(cfg, ex.divider)?;
    let law = VelocityP {
        kp: 20.0,
        period: cfg.rates.loop_period,
        x: 0.0,
        v: 0.0,
    };
    let tank = EnergyTank::new(cfg.loop_controller.energy_tank.initial)?;
    let mut lc = LoopLayer::new(law, LoopParams::new(cfg.rates.loop_period, [m]), *p0, tank)?;
    lc.set_policy(ex.watchdog_ticks(), SafeBehaviour::Brake);
    Ok((sequence, lc))
}

/// The core's velocity/momentum stack (paper eq. 2): a [`VelocityLaw`] on a velocity-source
/// robot of mass `m` and friction `b`, its sequence layer with the same law and robot as the
/// estimator's models (lockstep budget), a plan from the origin to `goal` in 0.4 s, at the
/// executor's rates; `p0` is the robot's momentum at start-up.
///
/// [`VelocityLaw`]: easc_core::control::VelocityLaw
#[allow(clippy::type_complexity)]
pub fn velocity_stack(
    ex: &ExecutorConfig,
    m: f64,
    b: f64,
    goal: f64,
    p0: &Momentum<1>,
) -> easc_runtime::Result<(
    SequenceLayer<
        1,
        easc_core::sequence::EnergyEstimator<
            1,
            easc_core::control::VelocityLaw<1>,
            easc_core::plant::VelocitySource<1>,
            easc_core::plant::FreeSpace,
        >,
    >,
    LoopLayer<easc_core::control::VelocityLaw<1>, 1>,
)> {
    use easc_core::control::{PidGains, VelocityLaw};
    use easc_core::plant::{FreeSpace, VelocitySource, VelocitySourceParams};
    use easc_core::sequence::{
        Adaptation, BudgetSource, EnergyEstimator, SequenceController, Trajectory,
    };
    let t = ex.period_s();
    let x0 = Position([0.0]);
    let law = |name| VelocityLaw::new(name, PidGains::uniform(400.0, 0.0, 20.0), t, x0);
    let model = VelocitySource::new("model", VelocitySourceParams::new([m], [b]), t)?;
    let estimator = EnergyEstimator::from_models(law("lc_model")?, model, FreeSpace);
    let easc = SequenceController::new(
        Trajectory::line([0.0], [goal], 0.4)?,
        estimator,
        BudgetSource::Lockstep,
        Adaptation::None,
        t,
    )?;
    let mut lc = LoopLayer::new(
        law("controller")?,
        LoopParams::new(t, [m]),
        *p0,
        EnergyTank::new(0.0)?,
    )?;
    lc.set_policy(ex.watchdog_ticks(), SafeBehaviour::Brake);
    Ok((SequenceLayer::new(easc, ex.divider, x0, 0.0)?, lc))
}
