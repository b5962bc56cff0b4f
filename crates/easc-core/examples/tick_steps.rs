//! Step one paper scenario `N` times (for `bench/tick_instructions.sh`, which counts the
//! instructions of a tick under callgrind: a figure the machine's load does not change).
//!
//! `cargo run --release -p easc-core --example tick_steps -- friction 200000`
use easc_core::{PaperScenario, ScenarioConfig, System, TickRecord};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let which = args
        .get(1)
        .and_then(|s| PaperScenario::parse(s))
        .unwrap_or(PaperScenario::Friction);
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let mut cfg = ScenarioConfig::paper(which);
    cfg.duration = 1e6; // as benches/tick.rs: never run out of ticks
    let mut sys = System::new(&cfg).expect("the paper scenario is valid");
    let mut rec = TickRecord::default();
    for _ in 0..n {
        sys.step(std::hint::black_box(&mut rec)).expect("in range");
    }
    println!("{}", rec.e_tank);
}
