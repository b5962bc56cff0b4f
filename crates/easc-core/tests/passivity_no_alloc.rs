//! The loop layer's tick with the passivity limiter and the battery account on allocates
//! nothing: a counting global allocator sees zero allocations over the friction run.
use easc_core::config::PaperScenario;
use easc_core::energy::BatteryParams;
use easc_core::layers::PassivityParams;
use easc_core::{ScenarioConfig, System, TickRecord};
use std::alloc::{GlobalAlloc, Layout, System as SysAlloc};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { SysAlloc.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { SysAlloc.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn limited_ticks_allocate_nothing() {
    let mut cfg = ScenarioConfig::<1>::paper(PaperScenario::Friction);
    cfg.loop_controller.passivity = PassivityParams {
        enabled: true,
        floor: 0.0,
    };
    cfg.loop_controller.battery = BatteryParams {
        enabled: true,
        capacity: 10.0,
        initial: 5.0,
        efficiency: 0.9,
    };
    for divider in [1, 10] {
        let mut sys = System::multi_rate(&cfg, divider).unwrap();
        let mut rec = TickRecord::default();
        let before = ALLOCS.load(Ordering::SeqCst);
        COUNTING.with(|c| c.set(true));
        for _ in 0..sys.total_ticks() {
            sys.step(&mut rec).unwrap();
        }
        COUNTING.with(|c| c.set(false));
        assert_eq!(ALLOCS.load(Ordering::SeqCst) - before, 0);
        // the run did limit (so the limiter's path was the one counted)
        assert!(sys.loop_layer().counters().limited > 100);
    }
    // the counter counts: one boxed value is one allocation
    COUNTING.with(|c| c.set(true));
    let before = ALLOCS.load(Ordering::SeqCst);
    let b = std::hint::black_box(Box::new(7u64));
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCS.load(Ordering::SeqCst) - before, 1);
    assert_eq!(*b, 7);
}
