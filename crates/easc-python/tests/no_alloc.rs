//! The Python host's per-tick path (`Controller.step` is `Stack::step`) allocates nothing: a
//! counting global allocator sees zero allocations over whole runs, at one and at ten loop
//! ticks per sequence tick, on the refused-measurement paths and for the safe behaviour; and
//! the run it computes is the in-process host's (`simulate_summary`).
use _easc::run::Stack;
use easc_core::layers::TripCause;
use easc_core::policy::SafeBehaviour;
use easc_core::{Force, PaperScenario, ScenarioConfig, System};

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

/// Allocations of `f` on this thread.
fn allocations_during(f: impl FnOnce()) -> u64 {
    easc_testing::allocations(f).1
}

// One test function so no other test thread allocates while we count.
#[test]
fn python_stack_step_allocates_nothing_and_is_the_in_process_run() {
    // The counter works (a check that could not fail would prove nothing).
    let n = allocations_during(|| {
        std::hint::black_box(Vec::<u64>::with_capacity(16));
    });
    assert_eq!(n, 1);

    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        for divider in [1, 10] {
            let cfg = ScenarioConfig::paper(which);
            let mut stack = Stack::<1>::new(&cfg, divider, SafeBehaviour::Brake).unwrap();
            let mut plant = <easc_core::stack::PaperStack as easc_core::stack::Stack<1>>::plant(
                &cfg,
                cfg.rates.loop_period,
            )
            .unwrap();
            let ticks = stack.system().total_ticks();
            let n = allocations_during(|| {
                for _ in 0..ticks {
                    let x = plant.position().0;
                    // refused measurements (non-finite, out of range) on the way
                    assert!(stack.step(&[f64::NAN], None).is_err());
                    assert!(stack.step(&[2e6], None).is_err());
                    assert!(stack.step(&x, Some(&[f64::INFINITY])).is_err());
                    let f = stack.step(&x, Some(&plant.velocity().0)).unwrap();
                    plant.step_unchecked(&Force(f));
                }
            });
            assert_eq!(n, 0, "{which:?} divider {divider}: {n} allocations");
            // the same run as the in-process host (the refused calls changed nothing)
            let mut sys = System::multi_rate(&cfg, divider).unwrap();
            let mut b = sys.summary_builder();
            sys.run_with(|r| {
                b.push(r);
                std::ops::ControlFlow::Continue(())
            })
            .unwrap();
            let s = stack.summary(Some(&plant.velocity().0)).unwrap();
            assert_eq!(s, sys.finish_summary(b), "{which:?} {divider}");
        }
    }

    // the safe behaviour (hold position), tripped by the host, allocates nothing either; the
    // PID settles the robot on the held position (its integral mode decays as e^(-t Ki/Kp))
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let mut stack = Stack::<1>::new(&cfg, 1, SafeBehaviour::HoldPosition).unwrap();
    let mut plant = <easc_core::stack::PaperStack as easc_core::stack::Stack<1>>::plant(
        &cfg,
        cfg.rates.loop_period,
    )
    .unwrap();
    for _ in 0..400 {
        let f = stack.step(&plant.position().0, None).unwrap();
        plant.step_unchecked(&Force(f));
    }
    let n = allocations_during(|| {
        stack.trip(TripCause::Stall);
        for _ in 0..5000 {
            let f = stack.step(&plant.position().0, None).unwrap();
            plant.step_unchecked(&Force(f));
        }
    });
    assert_eq!(n, 0);
    assert!(stack.system().loop_layer().is_safe());
    assert!(plant.velocity().0[0].abs() < 1e-6);
    // held where the robot was measured at the first safe tick
    let held = stack.system().last_up().setpoint[0];
    assert!((plant.position().0[0] - held).abs() < 1e-6);
}
