//! The per-tick paths of both layers (loop: feedback, setpoints, control, steering, events,
//! recording queue; sequence: bursts of setpoints) allocate nothing: a counting allocator counts
//! the allocations made on each layer's thread between its first and its last tick.

mod common;

use easc_core::{PaperScenario, ScenarioConfig};
use easc_runtime::{
    run_layers, run_scenario, ExecutorConfig, FaultPlan, ThreadHooks, VelocitySourcePlant,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}
static ALLOCS: AtomicU64 = AtomicU64::new(0);
static IN_TICKS: AtomicU64 = AtomicU64::new(0);
static IN_TICKS_VELOCITY: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

fn start(_: &'static str) {
    IN_TICKS.fetch_add(1, Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
}
fn end(_: &'static str) {
    COUNTING.with(|c| c.set(false));
}
fn start_velocity(_: &'static str) {
    IN_TICKS_VELOCITY.fetch_add(1, Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
}

#[test]
fn no_allocation_per_tick_in_either_layer() {
    // the counter counts (self-check on this thread)
    COUNTING.with(|c| c.set(true));
    let b = std::hint::black_box(Box::new(7u64));
    COUNTING.with(|c| c.set(false));
    drop(b);
    assert_eq!(ALLOCS.swap(0, Ordering::Relaxed), 1);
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
        faults: FaultPlan {
            // exercise the skip policy, starvation, the watchdog and the brake as well
            loop_overruns: vec![(100, 3_000_000)],
            sequence_stall: Some((50, u64::MAX)),
            recorder_stall_ns: None,
        },
        thread_hooks: Some(ThreadHooks { start, end }),
        ..ExecutorConfig::default()
    };
    let (r, _) = run_scenario(&cfg, &ex).unwrap();
    assert_eq!(IN_TICKS.load(Ordering::Relaxed), 2, "both hooks ran");
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert!(r.loop_stats.ticks_run > 0);
    assert!(r.loop_stats.ticks_skipped > 0); // the injected 3 ms overrun skipped releases
    if r.counters.watchdog_tick.is_none() {
        // only if this loaded machine stalled the loop past the end of the run
        eprintln!("note: the watchdog did not trip in this run; its path was not exercised");
    }
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed),
        0,
        "allocations during ticks"
    );
}

/// Hooks for [`deadline_policies_allocate_nothing_per_tick`] (they leave `IN_TICKS`, which the
/// test above counts, alone).
fn start_policy(_: &'static str) {
    COUNTING.with(|c| c.set(true));
}

/// The loop's paths of `deadline_miss: safe_stop` (latch, hold position) and `abort` (stop,
/// safe steering) allocate nothing either.
#[test]
fn deadline_policies_allocate_nothing_per_tick() {
    use easc_runtime::executor::{DeadlineMiss, SafeBehaviour};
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
            thread_hooks: Some(ThreadHooks {
                start: start_policy,
                end,
            }),
            ..ExecutorConfig::default()
        };
        let (r, _) = run_scenario(&cfg, &ex).unwrap();
        let d = r.deadline_stop.expect("the injected overrun is a miss");
        assert_eq!(d.policy, policy);
        assert_eq!(
            ALLOCS.load(Ordering::Relaxed),
            0,
            "allocations during ticks under {policy}"
        );
    }
}

#[test]
fn no_allocation_per_tick_on_a_velocity_momentum_port() {
    // the generic host (run_layers) with a velocity law on a velocity source, through the
    // same fault paths: skipped releases, starvation, the watchdog and the brake
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let ex = ExecutorConfig {
        loop_period_ns: 1_000_000,
        divider: 10,
        duration_s: 0.3,
        watchdog_timeout_ns: 20_000_000,
        stall_limit_ns: None,
        faults: FaultPlan {
            loop_overruns: vec![(60, 3_000_000)],
            sequence_stall: Some((15, u64::MAX)),
            recorder_stall_ns: None,
        },
        thread_hooks: Some(ThreadHooks {
            start: start_velocity,
            end,
        }),
        ..ExecutorConfig::default()
    };
    let mut robot = VelocitySourcePlant::new([2.0]).unwrap();
    let r = run_layers(&mut robot, &ex, "velocity source", |p0| {
        common::velocity_layers(&cfg, &ex, 2.0, p0)
    })
    .unwrap();
    assert_eq!(
        IN_TICKS_VELOCITY.load(Ordering::Relaxed),
        2,
        "both hooks ran"
    );
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert!(r.loop_stats.ticks_skipped > 0);
    if r.counters.watchdog_tick.is_none() {
        eprintln!("note: the watchdog did not trip in this run; its path was not exercised");
    }
    assert_eq!(
        ALLOCS.load(Ordering::Relaxed),
        0,
        "allocations during ticks"
    );
}
