//! Zero allocations per tick through the C ABI: a counting global allocator around the tick
//! loop of a C-style host (the extern functions called with raw pointers), on success and on a
//! refused tick. (examples/cpp counts the same from C++ with a malloc hook.)

use easc_capi::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ptr;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

/// Run `ticks` ticks of the model `name` (a paper configuration or a model file's text) with a
/// plant held at the setpoint of the tick before (a stand-in robot), counting allocations.
fn count(model: *const EascModel, ticks: u64) -> u64 {
    unsafe {
        let mut i = std::mem::zeroed();
        assert_eq!(easc_model_info(model, &mut i), EascStatus::Ok);
        let (mut lc, mut seq) = (ptr::null_mut(), ptr::null_mut());
        assert_eq!(
            easc_loop_new(model, ptr::null(), 0, &mut lc),
            EascStatus::Ok
        );
        assert_eq!(
            easc_sequence_new(model, ptr::null(), 0, &mut seq),
            EascStatus::Ok
        );
        let dof = i.dof as usize;
        let mut burst = vec![std::mem::zeroed::<EascDown>(); i.divider as usize];
        let mut up: EascUp = std::mem::zeroed();
        let mut x = [0.0f64; EASC_MAX_DOF];
        let nan = [f64::NAN; EASC_MAX_DOF];
        let mut state = std::mem::zeroed();
        let before = allocations();
        for k in 0..ticks {
            let slot = (k % burst.len() as u64) as usize;
            if slot == 0 {
                assert_eq!(
                    easc_sequence_burst(seq, burst.as_mut_ptr(), burst.len()),
                    EascStatus::Ok
                );
            }
            assert_eq!(easc_loop_offer(lc, &burst[slot], k), EascStatus::Ok);
            // a refused tick (NaN feedback) on the way: an error code, no allocation either
            assert_eq!(
                easc_loop_tick(lc, k, nan.as_ptr(), dof, &mut up),
                EascStatus::InvalidSignal
            );
            assert_eq!(
                easc_loop_tick(lc, k, x.as_ptr(), dof + 1, &mut up),
                EascStatus::WrongDof
            );
            assert_eq!(
                easc_loop_tick(lc, k, x.as_ptr(), dof, &mut up),
                EascStatus::Ok
            );
            assert_eq!(easc_sequence_feedback(seq, &up), EascStatus::Ok);
            assert_eq!(easc_loop_state(lc, &mut state), EascStatus::Ok);
            x[..dof].copy_from_slice(&burst[slot].setpoint[..dof]);
        }
        let n = allocations() - before;
        assert_eq!(state.ticks, ticks);
        easc_loop_free(lc);
        easc_sequence_free(seq);
        n
    }
}

#[test]
fn no_allocation_per_tick_through_the_abi() {
    // the counter sees allocations on this thread (else a zero below would prove nothing)
    let before = allocations();
    let v = std::hint::black_box(vec![1u8; 64]);
    assert_eq!(allocations(), before + 1);
    drop(v);
    let mut cases = Vec::new();
    for name in ["ideal", "adapted"] {
        let c = std::ffi::CString::new(name).unwrap();
        let mut m = ptr::null_mut();
        assert_eq!(
            unsafe { easc_model_paper(c.as_ptr(), &mut m) },
            EascStatus::Ok
        );
        cases.push((name.to_string(), m));
    }
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/point-mass-7dof.yaml"
    ))
    .unwrap()
    .replace("sequence: 1 ms", "sequence: 4 ms");
    let (s, f) = (
        std::ffi::CString::new(src).unwrap(),
        std::ffi::CString::new("7dof.yaml").unwrap(),
    );
    let mut m = ptr::null_mut();
    assert_eq!(
        unsafe { easc_model_from_str(s.as_ptr(), f.as_ptr(), &mut m) },
        EascStatus::Ok
    );
    cases.push(("7 DOF, bursts of 4".into(), m));
    for (name, m) in cases {
        assert_eq!(count(m, 3001), 0, "{name}: allocations in 3001 ticks");
        unsafe { easc_model_free(m) };
    }
}
