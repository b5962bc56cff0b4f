//! The per-tick paths of both layers (loop: feedback, setpoints, control, steering, events,
//! recording queue; sequence: bursts of setpoints) allocate nothing: a counting allocator counts
//! the allocations made on each layer's thread between its first and its last tick, for the
//! paper's stack and for the other hosted physical systems (the core's velocity stack on a
//! simulated velocity source, the paper's layers on a simulated mass-spring-damper).

mod common;

use easc_core::plant::{
    FreeSpace, MassSpringDamper, MassSpringDamperParams, VelocitySource, VelocitySourceParams,
};
use easc_core::{PaperScenario, ScenarioConfig};
use easc_runtime::executor::build;
use easc_runtime::{
    run_layers, run_scenario, ExecutorConfig, FaultPlan, RunReport, SimulatedPlant, ThreadHooks,
    VelocitySourcePlant,
};
use std::sync::atomic::{AtomicU64, Ordering};

#[global_allocator]
static A: easc_testing::CountingAllocator = easc_testing::CountingAllocator;

/// Per test: how many layer threads started ticking, and the allocations they made between
/// their first and last tick (each thread adds its own count when its last tick is done).
struct Count {
    threads: AtomicU64,
    allocs: AtomicU64,
}

impl Count {
    const fn new() -> Self {
        Self {
            threads: AtomicU64::new(0),
            allocs: AtomicU64::new(0),
        }
    }
    fn start(&self) {
        self.threads.fetch_add(1, Ordering::SeqCst);
        easc_testing::start();
    }
    fn end(&self) {
        easc_testing::stop();
        self.allocs
            .fetch_add(easc_testing::this_thread(), Ordering::SeqCst);
    }
    /// Both layers' threads ticked, and allocated nothing while they did.
    fn assert_none(&self, what: &str) {
        assert_eq!(
            self.threads.swap(0, Ordering::SeqCst),
            2,
            "{what}: both hooks ran"
        );
        assert_eq!(
            self.allocs.swap(0, Ordering::SeqCst),
            0,
            "{what}: allocations during ticks"
        );
    }
}

/// One set of hooks per test (hooks are plain functions), so parallel tests count apart.
macro_rules! hooks {
    ($count:ident) => {{
        static $count: Count = Count::new();
        fn start(_: &'static str) {
            $count.start()
        }
        fn end(_: &'static str) {
            $count.end()
        }
        (&$count, ThreadHooks { start, end })
    }};
}

/// Faults that exercise the skip policy (a 3 ms overrun at loop tick `overrun_at`),
/// starvation, the watchdog and the brake (the sequence layer stalls for good at its tick
/// `stall_at`).
fn faults(overrun_at: u64, stall_at: u64) -> FaultPlan {
    FaultPlan {
        loop_overruns: vec![(overrun_at, 3_000_000)],
        sequence_stall: Some((stall_at, u64::MAX)),
        recorder_stall_ns: None,
    }
}

/// Every release was run or skipped, the injected overrun skipped some, and the watchdog
/// tripped on the stalled sequence layer (its path ran too).
fn assert_fault_paths_ran(r: &RunReport) {
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert!(r.loop_stats.ticks_run > 0);
    assert!(
        r.loop_stats.ticks_skipped > 0,
        "the injected overrun skips releases"
    );
    assert!(
        r.counters.watchdog_tick.is_some(),
        "the watchdog did not trip on the stalled sequence layer: {r:?}"
    );
}

#[test]
fn no_allocation_per_tick_in_either_layer() {
    easc_testing::assert_counts();
    let (count, thread_hooks) = hooks!(PAPER);
    let dir = std::env::temp_dir().join(format!("easc-noalloc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    let ex = ExecutorConfig {
        loop_period_ns: 500_000,
        divider: 10,
        duration_s: 0.4,
        record: Some(dir.join("noalloc.mcap")), // the recording queue is on the hot path too
        watchdog_timeout_ns: 20_000_000,
        stall_limit_ns: None,
        // the sequence layer stalls at 25 ms, the watchdog trips 20 ms of ticks later: 355 ms
        // of margin before the run ends
        faults: faults(100, 5),
        thread_hooks: Some(thread_hooks),
        ..ExecutorConfig::default()
    };
    let (r, _) = run_scenario(&cfg, &ex).unwrap();
    assert_fault_paths_ran(&r);
    count.assert_none("paper");
}

/// The loop's paths of `deadline_miss: safe_stop` (latch, hold position) and `abort` (stop,
/// safe steering) allocate nothing either.
#[test]
fn deadline_policies_allocate_nothing_per_tick() {
    use easc_runtime::executor::{DeadlineMiss, SafeBehaviour};
    let (count, thread_hooks) = hooks!(POLICY);
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    for policy in [DeadlineMiss::SafeStop, DeadlineMiss::Abort] {
        let ex = ExecutorConfig {
            duration_s: 0.3,
            stall_limit_ns: None,
            deadline_miss: policy,
            safe_behaviour: SafeBehaviour::HoldPosition,
            faults: FaultPlan {
                loop_overruns: vec![(100, 3_000_000)],
                ..FaultPlan::default()
            },
            thread_hooks: Some(thread_hooks),
            ..ExecutorConfig::default()
        };
        let (r, _) = run_scenario(&cfg, &ex).unwrap();
        let d = r.deadline_stop.expect("the injected overrun is a miss");
        assert_eq!(d.policy, policy);
        count.assert_none(&format!("{policy}"));
    }
}

fn velocity_ex(thread_hooks: ThreadHooks) -> ExecutorConfig {
    ExecutorConfig {
        loop_period_ns: 1_000_000,
        divider: 10,
        duration_s: 0.3,
        watchdog_timeout_ns: 20_000_000,
        stall_limit_ns: None,
        // the sequence layer stalls at 50 ms: 230 ms of margin for the watchdog
        faults: faults(60, 5),
        thread_hooks: Some(thread_hooks),
        ..ExecutorConfig::default()
    }
}

#[test]
fn no_allocation_per_tick_on_a_velocity_momentum_port() {
    // the generic host (run_layers) with a velocity law on an ideal velocity source, through
    // the same fault paths: skipped releases, starvation, the watchdog and the brake
    let (count, thread_hooks) = hooks!(VELOCITY);
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let ex = velocity_ex(thread_hooks);
    let mut robot = VelocitySourcePlant::new([2.0]).unwrap();
    let r = run_layers(&mut robot, &ex, "velocity source", |p0| {
        common::velocity_layers(&cfg, &ex, 2.0, p0)
    })
    .unwrap();
    assert_fault_paths_ran(&r);
    count.assert_none("velocity law");
}

#[test]
fn no_allocation_per_tick_with_the_cores_velocity_stack_on_a_simulated_source() {
    // the core's VelocityLaw and its estimator over a sub-stepped VelocitySource
    let (count, thread_hooks) = hooks!(VELOCITY_STACK);
    let ex = velocity_ex(thread_hooks);
    let params = VelocitySourceParams::new([2.0], [1.0]);
    let mut robot = SimulatedPlant::with(
        "simulated velocity source",
        |dt| VelocitySource::new("plant", params, dt),
        FreeSpace,
        100_000,
    )
    .unwrap();
    let r = run_layers(&mut robot, &ex, "velocity stack", |p0| {
        common::velocity_stack(&ex, 2.0, 1.0, 0.3, p0)
    })
    .unwrap();
    assert_fault_paths_ran(&r);
    count.assert_none("velocity stack");
}

#[test]
fn no_allocation_per_tick_on_a_simulated_spring() {
    // the paper's layers over a sub-stepped mass-spring-damper in the paper's (optional) wall
    let (count, thread_hooks) = hooks!(SPRING);
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let ex = velocity_ex(thread_hooks);
    let params = MassSpringDamperParams::new(*cfg.plant.mass(), *cfg.plant.damping(), [20.0]);
    let mut robot = SimulatedPlant::with(
        "simulated mass-spring-damper",
        |dt| MassSpringDamper::new("plant", params, dt),
        cfg.environment,
        100_000,
    )
    .unwrap();
    let r = run_layers(&mut robot, &ex, "spring", |x0| build(&cfg, &ex, *x0)).unwrap();
    assert_fault_paths_ran(&r);
    count.assert_none("spring");
}
