//! Print the summaries of the paper's three scenarios: `cargo run -p easc-core --example paper_summary`.
use easc_core::{simulate, PaperScenario, ScenarioConfig};

fn main() {
    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let cfg = ScenarioConfig::paper(which);
        let (_, s) = simulate(&cfg).expect("paper scenario runs");
        println!("== {}", cfg.name);
        for (k, v) in s.fields() {
            println!("  {k:32} {v:?}");
        }
    }
}
