//! What the Zenoh host tests share: one loop tick and one delivery over the wire format, and
//! the layers of other physical systems than the paper's (a velocity source, a spring).
#![allow(dead_code)]

use easc_core::control::{ControlLaw, Pid, PidGains, VelocityLaw};
use easc_core::energy::EnergyTank;
use easc_core::layers::{LoopLayer, LoopParams, SequenceLayer};
use easc_core::plant::{
    Environment, FreeSpace, MassSpringDamper, MassSpringDamperParams, PhysicalSystem,
    VelocitySource, VelocitySourceParams,
};
use easc_core::sequence::{
    Adaptation, BudgetSource, EnergyEstimator, Estimator, SequenceController, Trajectory,
};
use easc_core::Position;
use easc_wire::{Up, MAX_MESSAGE_LEN};
use easc_zenoh::loop_node::LoopHost;
use easc_zenoh::sequence_node::SequenceHost;

/// One loop tick: its state report, decoded as the sequence node decodes it.
pub fn tick<const N: usize, L, P, E>(
    lp: &mut LoopHost<N, L, P, E>,
    buf: &mut [u8; MAX_MESSAGE_LEN],
) -> Up<N>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    let n = lp.tick(buf).unwrap();
    Up::<N>::decode(&buf[..n]).unwrap()
}

/// Send the current burst (or end message) of `sq` to `lp`, as the network would.
pub fn deliver<const N: usize, M: Estimator<N>, L, P, E>(
    sq: &SequenceHost<N, M>,
    lp: &mut LoopHost<N, L, P, E>,
    buf: &mut [u8; MAX_MESSAGE_LEN],
) where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    for d in sq.messages() {
        let n = d.encode(buf).unwrap();
        assert!(lp.accept(&buf[..n]), "message {} refused", d.seq);
    }
}

pub const T: f64 = 1e-3;
pub const MASS: f64 = 1.5;
/// 2.5 s of plan at 1 kHz, tick 0 included.
pub const TICKS: u64 = 2501;

/// The two layers of a plan from the origin to 0.8 m in 1 s, the law `law` (built twice:
/// controller and the estimator's model of it) on physical systems `robot` (the plant, and
/// the estimator's model with friction `model_b`), lockstep budget, tank 0.
#[allow(clippy::type_complexity)]
pub fn layers<L, P>(
    law: impl Fn(&str) -> L,
    robot: impl Fn(&str, f64) -> P,
    real_b: f64,
    model_b: f64,
    divider: u32,
) -> (
    SequenceLayer<1, EnergyEstimator<1, L, P, FreeSpace>>,
    LoopLayer<L, 1>,
    P,
)
where
    L: ControlLaw<1> + Sync,
    P: PhysicalSystem<1, Port = L::Port> + Sync,
{
    let plant = robot("plant", real_b);
    let estimator =
        EnergyEstimator::from_models(law("lc_model"), robot("model", model_b), FreeSpace);
    let trajectory = Trajectory::line([0.0], [0.8], 1.0).unwrap();
    let easc = SequenceController::new(
        trajectory,
        estimator,
        BudgetSource::Lockstep,
        Adaptation::None,
        T,
    )
    .unwrap();
    let lc = LoopLayer::new(
        law("controller"),
        LoopParams::new(T, [MASS]),
        plant.feedback(),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let sequence = SequenceLayer::new(easc, divider, Position([0.0]), 0.0).unwrap();
    (sequence, lc, plant)
}

pub fn velocity_law(name: &str) -> VelocityLaw<1> {
    VelocityLaw::new(
        name,
        PidGains::uniform(400.0, 0.0, 20.0),
        T,
        Position([0.0]),
    )
    .unwrap()
}
pub fn velocity_source(name: &str, b: f64) -> VelocitySource<1> {
    VelocitySource::new(name, VelocitySourceParams::new([MASS], [b]), T).unwrap()
}
pub fn pid(name: &str) -> Pid<1> {
    Pid::new(name, PidGains::uniform(300.0, 0.0, 40.0), T).unwrap()
}
pub const K: f64 = 50.0;
pub fn spring(name: &str, b: f64) -> MassSpringDamper<1> {
    MassSpringDamper::new(name, MassSpringDamperParams::new([MASS], [b], [K]), T).unwrap()
}
