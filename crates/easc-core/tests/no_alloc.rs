//! The per-tick path allocates nothing: a counting global allocator sees zero allocations over
//! many ticks of every per-tick entry point (and of the error paths).
use easc_core::batch::Batch;
use easc_core::control::{LoopController, LoopOutput, PidGains};
use easc_core::energy::EnergyTank;
use easc_core::plant::PlantKind;
use easc_core::sequence::BudgetSource;
use easc_core::{PaperScenario, Position, ScenarioConfig, System, TickRecord};

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

/// Allocations and bytes of `f` on this thread.
fn allocations_during(f: impl FnOnce()) -> (u64, u64) {
    let ((), c) = easc_testing::count(f);
    (c.allocations, c.bytes)
}

// One test function so no other test thread allocates while we count.
#[test]
fn per_tick_paths_allocate_nothing() {
    // The counter works (a check that could not fail would prove nothing).
    let (n, _) = allocations_during(|| {
        let v: Vec<u64> = Vec::with_capacity(16);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);

    // the other stacks (velocity source, spring; both budget sources), built as every host
    // builds them: with_stack! from the configuration's kinds
    for (kind, budget) in [
        ("velocity_source", BudgetSource::Lockstep),
        ("velocity_source", BudgetSource::Preview),
        ("mass_spring_damper", BudgetSource::Lockstep),
        ("mass_spring_damper", BudgetSource::Preview),
    ] {
        let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
        cfg.duration = 50.0;
        cfg.plant = cfg.plant.with_type(kind).unwrap();
        if let PlantKind::MassSpringDamper(p) = &mut cfg.plant {
            p.stiffness = [30.0];
        }
        cfg.easc.energy_estimator.robot_model = cfg.plant;
        cfg.easc.energy_estimator.budget = budget;
        let n = easc_core::with_stack!(&cfg, S => {
            let mut sys = easc_core::stack::system::<1, S>(&cfg, 1).unwrap();
            let mut rec = TickRecord::default();
            let (n, bytes) = allocations_during(|| {
                for _ in 0..50_000 {
                    sys.step(&mut rec).unwrap();
                }
            });
            assert!(rec.dh_ex != 0.0 || rec.e_tank != 0.0, "{kind}: the stack ran");
            easc_core::Result::<(u64, u64)>::Ok((n, bytes))
        })
        .unwrap();
        assert_eq!(n, (0, 0), "{kind} {budget:?}: allocations per 50,000 ticks");
    }

    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let mut cfg = ScenarioConfig::paper(which);
        cfg.duration = 200.0;
        let mut sys = System::new(&cfg).unwrap();
        let mut rec = TickRecord::default();
        let (n, bytes) = allocations_during(|| {
            for _ in 0..200_000 {
                sys.step(&mut rec).unwrap();
            }
        });
        assert_eq!(
            (n, bytes),
            (0, 0),
            "{which:?}: {n} allocations, {bytes} bytes"
        );
    }

    // The guaranteed adaptation (3× friction, sequence at 1/10 of the loop rate) likewise.
    let mut cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    cfg.easc.setpoint_computing.adaptation =
        easc_core::sequence::Adaptation::Guaranteed(Default::default());
    cfg.rates.sequence_period = 10.0 * cfg.rates.loop_period;
    cfg.duration = 200.0;
    let mut sys = System::new(&cfg).unwrap();
    let mut rec = TickRecord::default();
    let (n, bytes) = allocations_during(|| {
        for _ in 0..200_000 {
            sys.step(&mut rec).unwrap();
        }
    });
    assert_eq!(
        (n, bytes),
        (0, 0),
        "guaranteed: {n} allocations, {bytes} bytes"
    );

    // The host path that hands out the two messages (Python's controller, the ROS 2 bridge),
    // with the sequence layer every 5 loop ticks (a burst of down messages).
    let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
    cfg.rates.sequence_period = 5.0 * cfg.rates.loop_period;
    cfg.duration = 200.0;
    let mut sys = System::new(&cfg).unwrap();
    let (mut rec, mut down, mut up) = (
        TickRecord::default(),
        Default::default(),
        Default::default(),
    );
    let (n, bytes) = allocations_during(|| {
        for _ in 0..200_000 {
            sys.step_messages(&mut rec, &mut down, &mut up).unwrap();
        }
    });
    assert_eq!(
        (n, bytes),
        (0, 0),
        "step_messages: {n} allocations, {bytes} bytes"
    );
    assert_eq!(up.e_tank, rec.e_tank, "the up message is the tick's");
    assert_eq!(down.setpoint, rec.sp, "the down message is the tick's");

    // Error path: rejecting a NaN allocates nothing either.
    let mut lc = LoopController::<3>::new(
        PidGains::uniform(100.0, 10.0, 5.0),
        1e-3,
        [1.0; 3],
        Position([0.0; 3]),
        EnergyTank::new(0.0).unwrap(),
    )
    .unwrap();
    let mut out = LoopOutput::default();
    let (n, _) = allocations_during(|| {
        for k in 0..10_000 {
            let x = if k % 7 == 0 {
                f64::NAN
            } else {
                k as f64 * 1e-6
            };
            let r = lc.tick_into(
                &Position([1.0; 3]),
                1e-4,
                &Position([x, 0.0, 0.0]),
                &mut out,
            );
            assert_eq!(r.is_err(), k % 7 == 0);
            if let Err(e) = r {
                std::hint::black_box(e.kind());
            }
        }
    });
    assert_eq!(n, 0);

    // The batch kernel allocates nothing while it runs (results are preallocated).
    let cfgs: Vec<_> = (0..64)
        .map(|i| {
            let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
            *c.plant.damping_mut() = [0.5 + 0.1 * i as f64];
            c
        })
        .collect();
    let mut batch = Batch::new(&cfgs).unwrap();
    let (n, _) = allocations_during(|| {
        std::hint::black_box(batch.run());
    });
    assert_eq!(n, 0);
}
