//! The plug-ins' tick allocates nothing: a counting global allocator sees zero allocations over
//! whole runs of the in-process host with the velocity/momentum stack and with a plant kind
//! chosen at run time ([`AnyPlant`]).
use easc_core::control::{ControlLaw, Pid, PidGains, VelocityLaw};
use easc_core::energy::EnergyTank;
use easc_core::layers::{LoopLayer, LoopParams, SequenceLayer};
use easc_core::plant::{
    FreeSpace, MassSpringDamperParams, PhysicalSystem, PlantKind, VelocitySourceParams,
};
use easc_core::sequence::{
    Adaptation, BudgetSource, EnergyEstimator, SequenceController, Trajectory,
};
use easc_core::{Position, System, TickRecord};

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

const T: f64 = 1e-3;

/// The paper's plan through any law on any plant of its port, the plant also the robot model.
fn host<L, P>(
    law: impl Fn(&str) -> L,
    plant: P,
    divider: u32,
) -> System<1, L, P, FreeSpace, EnergyEstimator<1, L, P, FreeSpace>>
where
    L: ControlLaw<1> + Sync,
    P: PhysicalSystem<1, Port = L::Port> + Sync,
{
    let estimator = EnergyEstimator::from_models(law("lc_model"), plant.clone(), FreeSpace);
    let trajectory = Trajectory::line([0.0], [1.0], 1.0).unwrap();
    let easc = SequenceController::new(
        trajectory,
        estimator,
        BudgetSource::Preview,
        Adaptation::None,
        T,
    )
    .unwrap();
    let lc = LoopLayer::new(
        law("controller"),
        LoopParams::new(T, [1.0]),
        plant.feedback(),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let sequence = SequenceLayer::new(easc, divider, Position([0.0]), 0.0).unwrap();
    System::from_layers(sequence, lc, plant, FreeSpace, 3001, 0.01).unwrap()
}

fn allocations_of_a_run<L, P>(
    mut sys: System<1, L, P, FreeSpace, EnergyEstimator<1, L, P, FreeSpace>>,
) -> (u64, u64)
where
    L: ControlLaw<1> + Sync,
    P: PhysicalSystem<1, Port = L::Port> + Sync,
{
    let mut rec = TickRecord::default();
    let ((), n) = easc_testing::allocations(|| {
        for _ in 0..sys.total_ticks() {
            sys.step(&mut rec).unwrap();
        }
    });
    (n, sys.ticks())
}

// One test function, so that no other test of this binary runs while it counts.
#[test]
fn plug_in_ticks_allocate_nothing() {
    let gains = PidGains::<1>::uniform(400.0, 0.0, 20.0);
    let vm_law = |n: &str| VelocityLaw::new(n, gains, T, Position([0.0])).unwrap();
    let source = PlantKind::VelocitySource(VelocitySourceParams::new([1.0], [1.0]))
        .build_velocity("plant", T)
        .unwrap();
    let pid = |n: &str| Pid::new(n, PidGains::uniform(400.0, 1000.0, 40.0), T).unwrap();
    let spring = PlantKind::MassSpringDamper(MassSpringDamperParams::new([1.0], [1.0], [30.0]))
        .build("plant", T)
        .unwrap();
    for divider in [1, 10] {
        assert_eq!(
            allocations_of_a_run(host(vm_law, source, divider)),
            (0, 3001)
        );
        assert_eq!(allocations_of_a_run(host(pid, spring, divider)), (0, 3001));
    }
    // the counter counts: one boxed value is one allocation
    easc_testing::assert_counts();
}
