//! Real-time timing figures on this machine, as one JSON object on stdout.
//!
//! `cargo run --release -p easc-runtime --example rt_bench -- [--hz 1000] [--seconds 10]
//!  [--divider 10] [--fifo 80] [--mlockall] [--record out.mcap] [--loop-cpu 1]`
//!
//! Runs the paper's adapted scenario (its plan repeats from t = 0; after the plan the loop holds
//! the goal) against the simulated plant and prints the executor's timing statistics. Used by
//! `bench/rt_jitter.sh`.

use easc_core::{PaperScenario, ScenarioConfig};
use easc_runtime::{run_scenario, ExecutorConfig, RtSettings};

fn main() {
    let mut hz = 1000.0;
    let mut seconds = 10.0;
    let mut divider = 10;
    let mut rt = RtSettings::default();
    let mut record = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--hz" => hz = val().parse().expect("--hz"),
            "--seconds" => seconds = val().parse().expect("--seconds"),
            "--divider" => divider = val().parse().expect("--divider"),
            "--fifo" => rt.fifo_priority = Some(val().parse().expect("--fifo")),
            "--loop-cpu" => rt.loop_cpu = Some(val().parse().expect("--loop-cpu")),
            "--mlockall" => rt.mlockall = true,
            "--record" => record = Some(std::path::PathBuf::from(val())),
            other => panic!("unknown argument {other}"),
        }
    }
    let mut cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    cfg.duration = seconds;
    let ex = ExecutorConfig {
        loop_period_ns: (1e9 / hz) as u64,
        divider,
        duration_s: seconds,
        rt,
        record,
        record_queue: 1 << 17,
        ..ExecutorConfig::default()
    };
    let (r, _) = run_scenario(&cfg, &ex).expect("run");
    eprint!("{}", r.render());
    let l = &r.loop_stats;
    let s = &r.sequence_stats;
    let v = serde_json::json!({
        "loop_hz": hz,
        "seconds": seconds,
        "divider": divider,
        "fifo": ex.rt.fifo_priority,
        "recording": ex.record.is_some(),
        "rt": r.rt.to_json(),
        "ticks_total": r.ticks_total,
        "loop_ticks_run": l.ticks_run,
        "loop_ticks_skipped": l.ticks_skipped,
        "loop_deadline_misses": l.deadline_misses,
        "loop_wake_latency_us": {
            "p50": l.wake_latency.quantile(0.5) as f64 / 1e3,
            "p99": l.wake_latency.quantile(0.99) as f64 / 1e3,
            "p999": l.wake_latency.quantile(0.999) as f64 / 1e3,
            "max": l.wake_latency.max() as f64 / 1e3,
        },
        "loop_compute_us": {
            "mean": l.compute.mean() / 1e3,
            "p50": l.compute.quantile(0.5) as f64 / 1e3,
            "p99": l.compute.quantile(0.99) as f64 / 1e3,
            "p999": l.compute.quantile(0.999) as f64 / 1e3,
            "max": l.compute.max() as f64 / 1e3,
        },
        "sequence_ticks_run": s.ticks_run,
        "sequence_ticks_skipped": s.ticks_skipped,
        "sequence_deadline_misses": s.deadline_misses,
        "sequence_wake_latency_us": {
            "p50": s.wake_latency.quantile(0.5) as f64 / 1e3,
            "p99": s.wake_latency.quantile(0.99) as f64 / 1e3,
            "max": s.wake_latency.max() as f64 / 1e3,
        },
        "sequence_compute_us": {
            "p50": s.compute.quantile(0.5) as f64 / 1e3,
            "p99": s.compute.quantile(0.99) as f64 / 1e3,
            "max": s.compute.max() as f64 / 1e3,
        },
        "records_dropped": r.counters.records_dropped,
        "watchdog_tick": r.counters.watchdog_tick,
        "stall_tick": r.counters.stall_tick,
    });
    println!("{v}");
}
