//! Recording overhead on the real-time thread, and the recorder's own cost.
//!
//! - `loop_record_push`: what recording adds to one loop tick — building the tick's
//!   `LoopRecord<1>` and pushing it into the bounded SPSC queue while a recorder thread drains
//!   the queue into a real MCAP file concurrently (per record, measured over blocks of 1000
//!   pushes; the queue never fills, so every push is a real one).
//! - `mcap_write_loop_tick`: the recorder thread's cost per loop tick (four CDR messages into a
//!   zstd-chunked MCAP file); must stay far below the 100 µs tick of a 10 kHz loop.

use criterion::{criterion_group, criterion_main, Criterion};
use easc_runtime::record::{LoopRecord, McapSink, Record, RunInfo};
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

fn info() -> RunInfo {
    RunInfo {
        scenario: "bench".into(),
        dof: 1,
        mode: "simulation",
        loop_period: 1e-4,
        divider: 100,
        tank_initial: 0.0,
        initial_feedback: vec![0.0],
        hardware: "bench".into(),
        start_unix_ns: 0,
        settings: serde_json::Value::Null,
    }
}

#[inline(always)]
fn make(k: u64) -> LoopRecord<1> {
    let x = k as f64 * 1e-6;
    LoopRecord {
        tick: k,
        t: k as f64 * 1e-4,
        feedback_stamp_ns: k * 100_000,
        steering_stamp_ns: k * 100_000 + 300,
        feedback: [x],
        steering: [0.5 - x],
        setpoint: [x + 1e-3],
        setpoint_velocity: [1.0],
        x_model: [x],
        rate: 1.0,
        tau: k as f64 * 1e-4,
        dh_budget: 1e-5,
        dh_ex: 1e-5 - 1e-9,
        e_tank: 1e-3,
        e_kin: 0.4,
        e_pot: 0.01,
        wake_latency_ns: 2_000,
        compute_ns: 400,
        ..LoopRecord::default()
    }
}

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("easc-rt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();

    // --- producer side, with a live recorder thread ---
    let (mut tx, mut rx) = rtrb::RingBuffer::<Record<1>>::new(1 << 15);
    let done = Arc::new(AtomicBool::new(false));
    let d2 = done.clone();
    let path = dir.join("push.mcap");
    let recorder = std::thread::spawn(move || {
        let mut sink = McapSink::<1>::create(&path, &info()).unwrap();
        let mut n = 0u64;
        loop {
            let mut got = false;
            while let Ok(Record::Loop(r)) = rx.pop() {
                sink.write_loop(&r).unwrap();
                n += 1;
                got = true;
            }
            if !got {
                if d2.load(Ordering::Acquire) && rx.is_empty() {
                    break;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        sink.finish(&serde_json::json!({}), 0, &[]).unwrap();
        n
    });
    let mut k = 0u64;
    c.bench_function("loop_record_push", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters;
            while left > 0 {
                let block = left.min(1000);
                while tx.slots() < tx.buffer().capacity() {
                    std::thread::yield_now(); // let the recorder drain (not timed)
                }
                let t = Instant::now();
                for _ in 0..block {
                    let r = make(black_box(k));
                    if tx.push(Record::Loop(r)).is_err() {
                        panic!("queue full: the benchmark must not drop");
                    }
                    k += 1;
                }
                total += t.elapsed();
                left -= block;
            }
            total
        })
    });
    done.store(true, Ordering::Release);
    let written = recorder.join().unwrap();
    assert_eq!(written, k);

    // --- consumer side: MCAP serialisation per loop tick ---
    let mut sink = McapSink::<1>::create(&dir.join("write.mcap"), &info()).unwrap();
    let mut k = 0u64;
    c.bench_function("mcap_write_loop_tick", |b| {
        b.iter(|| {
            sink.write_loop(&make(black_box(k))).unwrap();
            k += 1;
        })
    });
    sink.finish(&serde_json::json!({}), 0, &[]).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
