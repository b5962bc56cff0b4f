//! Run `L` lanes of the batch kernel over the paper's friction scenario made batchable (lockstep
//! budget, real friction spread over 0.5–5 N·s/m, as `easc bench`), for
//! `bench/batch_instructions.sh`, which counts the kernel's instructions per lane-tick under
//! callgrind (a figure the machine's load does not change).
//!
//! `cargo run --release -p easc-core --example batch_steps -- 800`
use easc_core::batch::Batch;
use easc_core::sequence::{Adaptation, BudgetSource};
use easc_core::{PaperScenario, ScenarioConfig};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(800);
    let cfgs: Vec<_> = (0..n)
        .map(|i| {
            let mut c = ScenarioConfig::paper(PaperScenario::Friction);
            c.easc.energy_estimator.budget = BudgetSource::Lockstep;
            c.easc.setpoint_computing.adaptation = Adaptation::None;
            *c.plant.damping_mut() = [0.5 + 4.5 * i as f64 / (n.max(2) - 1) as f64];
            c
        })
        .collect();
    let mut b = Batch::new(&cfgs).expect("the paper scenario is batchable");
    let ticks = b.ticks();
    let r = b.run();
    println!(
        "{n} lanes x {ticks} ticks: e_tank_final[0] = {}",
        r[0].e_tank_final
    );
}
