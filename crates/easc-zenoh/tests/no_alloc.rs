//! The two nodes' per-message and per-tick paths allocate nothing: a counting global allocator
//! sees zero allocations while [`LoopHost`] and [`SequenceHost`] run a paper scenario over the
//! wire format (encode, decode, ledger, queue, loop layer, physical system, sequence layer,
//! records), at the loop's rate and at a lower sequence rate, watchdog trip included.
use easc_core::policy::SafeBehaviour;
use easc_core::{PaperScenario, ScenarioConfig};
use easc_wire::{Up, MAX_MESSAGE_LEN};
use easc_zenoh::loop_node::LoopHost;
use easc_zenoh::sequence_node::SequenceHost;
use easc_zenoh::{Keys, LoopOptions};
use std::time::Duration;

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

/// Allocations of `f` on this thread.
fn allocations_during(f: impl FnOnce()) -> u64 {
    easc_testing::allocations(f).1
}

// One test function so no other test thread allocates while we count.
#[test]
fn node_control_paths_allocate_nothing_per_message_or_tick() {
    // the counter works (a check that could not fail would prove nothing)
    assert_eq!(
        allocations_during(|| {
            std::hint::black_box(Vec::<u64>::with_capacity(16));
        }),
        1
    );
    for which in [PaperScenario::Ideal, PaperScenario::Adapted] {
        for divider in [1u32, 10] {
            let mut cfg = ScenarioConfig::paper(which);
            cfg.duration = 20.0;
            let mut opt = LoopOptions::new(Keys::new("easc/test").unwrap());
            opt.sequence_divider = divider;
            opt.watchdog = Duration::from_millis(20);
            opt.safe_behaviour = SafeBehaviour::HoldPosition;
            opt.quiet = true;
            let mut lp = LoopHost::new(&cfg, &opt, 7).unwrap();
            let mut sq = SequenceHost::new(&cfg, divider, 9, None).unwrap();
            let mut buf = [0u8; MAX_MESSAGE_LEN];
            let step = |lp: &mut LoopHost<1>, buf: &mut [u8; MAX_MESSAGE_LEN]| {
                let n = lp.tick(buf).unwrap();
                Up::<1>::decode(&buf[..n]).unwrap()
            };
            let up = step(&mut lp, &mut buf);
            sq.start(&up);
            let mut run = |bursts: usize, lp: &mut LoopHost<1>, sq: &mut SequenceHost<1>| {
                for _ in 0..bursts {
                    sq.next_burst(sq.loop_tick().unwrap()).unwrap();
                    for d in sq.messages() {
                        let n = d.encode(&mut buf).unwrap();
                        assert!(lp.accept(&buf[..n]));
                    }
                    while !sq.burst_done() {
                        let up = step(lp, &mut buf);
                        sq.report(&up, false);
                    }
                }
            };
            // warm up, then count over thousands of ticks of the plan
            run(10, &mut lp, &mut sq);
            let bursts = 15_000 / divider as usize;
            let n = allocations_during(|| run(bursts, &mut lp, &mut sq));
            assert_eq!(n, 0, "{which:?}, divider {divider}: {n} allocations");
            assert!(sq.trace().len() >= 15_000);
            // silence: the watchdog trips and the safe behaviour runs, still without allocating
            let n = allocations_during(|| {
                for _ in 0..100 {
                    let up = step(&mut lp, &mut buf);
                    std::hint::black_box(up);
                }
            });
            assert_eq!(n, 0, "{which:?}, divider {divider}: safe behaviour");
            assert!(lp.loop_layer().is_safe());
        }
    }
}
