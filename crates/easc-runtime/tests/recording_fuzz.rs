//! Hostile bytes: thousands of bit flips, forged length fields and truncations of a real
//! recording, read back under a memory limit with an allocator that records the largest single
//! request. Every case must end in a recording or a `malformed_recording` error: no panic, no
//! abort, no allocation driven by a forged length.

use easc_core::{PaperScenario, ScenarioConfig};
use easc_runtime::record::export::summary_json;
use easc_runtime::record::{read_recording_bytes, ReadLimits};
use easc_runtime::record_simulation;
use easc_runtime::replay::replay_recording;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static LARGEST: AtomicUsize = AtomicUsize::new(0);
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        let now = LIVE.fetch_add(l.size(), Ordering::Relaxed) + l.size();
        PEAK.fetch_max(now, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Ordering::Relaxed);
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LARGEST.fetch_max(new, Ordering::Relaxed);
        if new > l.size() {
            let now = LIVE.fetch_add(new - l.size(), Ordering::Relaxed) + new - l.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        } else {
            LIVE.fetch_sub(l.size() - new, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static A: Counting = Counting;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn flipped_forged_and_truncated_recordings_never_panic_or_allocate_hugely() {
    // a memory limit for the whole process: a huge allocation would abort the test
    let lim = libc::rlimit {
        rlim_cur: 3 << 30,
        rlim_max: 3 << 30,
    };
    // SAFETY: plain setrlimit on this process.
    assert_eq!(unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) }, 0);

    let dir = std::env::temp_dir().join(format!("easc-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("real.mcap");
    record_simulation(&ScenarioConfig::paper(PaperScenario::Ideal), &path).unwrap();
    let good = std::fs::read(&path).unwrap();
    let limits = ReadLimits::default();
    let name = Path::new("fuzzed.mcap");
    LARGEST.store(0, Ordering::Relaxed);
    let base = read_recording_bytes(name, &good, &limits).unwrap();
    assert!(base.integrity.complete && base.integrity.chunks >= 2);
    let before = LARGEST.load(Ordering::Relaxed);

    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut ok, mut err, mut flips_rejected) = (0u32, 0u32, 0u32);
    const CASES: u32 = 3000;
    for case in 0..CASES {
        let mut b = good.clone();
        let kind = case % 5;
        match kind {
            // one bit: a complete file is covered by CRCs everywhere, so this must be refused
            0 => {
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
            // several random bytes
            1 => {
                for _ in 0..1 + rng.below(8) {
                    let i = rng.below(b.len());
                    b[i] = rng.next() as u8;
                }
            }
            // truncation anywhere
            2 => b.truncate(rng.below(b.len())),
            // a forged 64-bit value (a length field, a size) at a random place
            3 => {
                let i = rng.below(b.len() - 8);
                let v = match rng.below(3) {
                    0 => rng.next(),
                    1 => u64::MAX - rng.below(16) as u64,
                    _ => b.len() as u64 + rng.below(1 << 20) as u64,
                };
                b[i..i + 8].copy_from_slice(&v.to_le_bytes());
            }
            // truncated, then flipped
            _ => {
                b.truncate(8 + rng.below(b.len() - 8));
                let i = rng.below(b.len());
                b[i] ^= 1 << rng.below(8);
            }
        }
        let r = std::panic::catch_unwind(|| {
            read_recording_bytes(name, &b, &limits).map(|rec| {
                let _ = summary_json(&rec);
                let _ = replay_recording(&rec, name).map(|r| r.verdict());
                (rec.rows.len(), rec.integrity.complete)
            })
        });
        match r {
            Err(_) => panic!("case {case} (kind {kind}) panicked"),
            Ok(Ok((rows, complete))) => {
                ok += 1;
                assert!(kind != 0, "case {case}: a flipped bit was accepted");
                if kind == 2 {
                    // a truncation recovers a prefix, never more than the file had
                    assert!(!complete && rows <= base.rows.len(), "case {case}");
                }
            }
            Ok(Err(e)) => {
                err += 1;
                flips_rejected += (kind == 0) as u32;
                assert_eq!(e.kind(), "malformed_recording", "case {case}: {e}");
                assert!(e.to_string().contains("fuzzed.mcap"), "{e}");
            }
        }
    }
    assert_eq!(flips_rejected, CASES / 5);
    assert!(ok > 0 && err > 0, "ok {ok}, err {err}");
    let largest = LARGEST.load(Ordering::Relaxed);
    let peak = PEAK.load(Ordering::Relaxed);
    // nothing larger than the biggest buffer a good read needs (2× for vector growth)
    assert!(
        largest <= 2 * before.max(good.len()),
        "largest allocation {largest} B (a good read: {before} B)"
    );
    assert!(peak < 512 << 20, "peak live heap {peak} B");
    println!(
        "{CASES} cases on a {} B recording: {ok} read, {err} refused; largest allocation {largest} B, peak heap {peak} B",
        good.len()
    );
    std::fs::remove_dir_all(&dir).ok();
}
