//! `easc bench`: size a real-time budget on this machine.
//!
//! Prints JSON: `ns_per_tick` (median over repeats of one full closed-loop tick of the
//! scenario: EaSC + estimator + loop controller + observer + plant), its spread, and
//! `batch_scenario_ticks_per_s` (10,000 variants of the scenario, real friction spread over
//! 0.5–5 N·s/m, stepped by the batch kernel on one thread, and on all cores).

use super::scenario;
use crate::Outcome;
use clap::Args;
use easc_core::batch::Batch;
use easc_core::sequence::{Adaptation, BudgetSource};
use easc_core::{with_scenario, AnyScenario, ScenarioConfig, System, TickRecord};
use serde_json::json;
use std::hint::black_box;
use std::time::Instant;

/// `easc bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Model file, or the name of a paper scenario (ideal, friction, adapted).
    #[arg(default_value = "ideal")]
    pub scenario: String,
    /// Repeats for the median (1 to 1000).
    #[arg(long, default_value_t = 21, allow_negative_numbers = true, value_parser = count::<usize>(MAX_REPEATS))]
    pub repeats: usize,
    /// Ticks per repeat (1 to 1,000,000).
    #[arg(long, default_value_t = 200_000, allow_negative_numbers = true, value_parser = count::<u64>(MAX_TICKS))]
    pub ticks: u64,
    /// Scenarios in the batch measurement (at least 1; a batch that does not fit in the memory
    /// available is refused before anything runs).
    #[arg(long, default_value_t = 10_000, allow_negative_numbers = true, value_parser = count::<usize>(MAX_BATCH))]
    pub batch: usize,
}

/// Largest `--repeats`.
pub const MAX_REPEATS: u64 = 1000;
/// Largest `--ticks`: with [`MAX_REPEATS`], 1e9 ticks, within the 1e10 a system runs (a model
/// whose duration limit the product still exceeds is refused naming both flags).
pub const MAX_TICKS: u64 = 1_000_000;
/// Largest `--batch` the parser takes (the memory check refuses what does not fit).
pub const MAX_BATCH: u64 = u32::MAX as u64;

/// The clap value parser of a count in `1..=max`: anything else (0, too large, not a whole
/// number such as `1e12`) is refused at parse time, naming the flag, the value and the range.
fn count<T>(max: u64) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: TryFrom<u64> + Clone + Send + Sync + 'static,
{
    use clap::builder::TypedValueParser;
    clap::builder::StringValueParser::new().try_map(move |text| {
        text.trim()
            .parse::<u64>()
            .ok()
            .filter(|n| (1..=max).contains(n))
            .and_then(|n| T::try_from(n).ok())
            .ok_or_else(|| format!("expected a whole number in [1, {max}]"))
    })
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn ns_per_tick<const N: usize>(
    cfg: &ScenarioConfig<N>,
    repeats: usize,
    ticks: u64,
) -> Result<Vec<f64>, String> {
    let mut long = cfg.clone();
    long.duration = cfg.rates.loop_period * (ticks as f64 * repeats as f64 + 10.0);
    let mut sys = System::new(&long).map_err(|e| {
        format!(
            "--repeats {repeats} x --ticks {ticks} ({} s of the scenario at its period {} s): {e}",
            long.duration, cfg.rates.loop_period
        )
    })?;
    let mut rec = TickRecord::default();
    let mut out = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let t0 = Instant::now();
        for _ in 0..ticks {
            sys.step(black_box(&mut rec)).map_err(|e| e.to_string())?;
        }
        out.push(t0.elapsed().as_nanos() as f64 / ticks as f64);
    }
    Ok(out)
}

/// The batch measurement's scenarios: the 1-DOF scenario made batchable (lockstep budget,
/// no adaptation) with the real friction spread over 0.5–5 N·s/m.
fn batch_configs(cfg: &ScenarioConfig<1>, n: usize) -> Result<Vec<ScenarioConfig<1>>, String> {
    let mut v =
        easc_core::memory::try_vec(n as u64, || format!("--batch {n}: the batch's scenarios"))
            .map_err(|e| e.to_string())?;
    v.extend((0..n).map(|i| {
        let mut c = cfg.clone();
        c.easc.energy_estimator.budget = BudgetSource::Lockstep;
        c.easc.setpoint_computing.adaptation = Adaptation::None;
        c.environment = None;
        c.easc.energy_estimator.environment_model = None;
        c.easc.setpoint_computing.waypoints.truncate(1);
        *c.plant.damping_mut() = [0.5 + 4.5 * i as f64 / (n.max(2) - 1) as f64];
        c
    }));
    Ok(v)
}

/// Bytes one scenario of the batch measurement takes at its peak: its configuration (with its
/// name and waypoint on the heap), the kernel's parameters and results, and their copies in
/// the per-thread parts.
fn batch_bytes_per_scenario(cfg: &ScenarioConfig<1>) -> u64 {
    let heap = cfg.name.len() + std::mem::size_of::<easc_core::sequence::Segment<1>>() + 32;
    (std::mem::size_of::<ScenarioConfig<1>>() + heap + 2 * easc_core::batch::BYTES_PER_LANE) as u64
}

/// Refuse a batch that would not fit in the memory available, before building it.
fn check_batch_fits(cfg: &ScenarioConfig<1>, n: usize) -> Result<(), String> {
    let estimate = easc_core::memory::bytes_for(n as u64, batch_bytes_per_scenario(cfg) as usize);
    easc_core::memory::check_fits(
        || format!("--batch {n} (scenarios of the batch measurement)"),
        estimate,
    )
    .map_err(|e| e.to_string())
}

fn batch_throughput(cfg: &ScenarioConfig<1>, n: usize, threads: usize) -> Result<f64, String> {
    let batch = Batch::new(&batch_configs(cfg, n)?).map_err(|e| e.to_string())?;
    let mut best = 0.0f64;
    for _ in 0..3 {
        let mut parts = batch.split(threads);
        let t0 = Instant::now();
        std::thread::scope(|s| {
            for p in parts.iter_mut() {
                s.spawn(move || {
                    black_box(p.run());
                });
            }
        });
        let dt = t0.elapsed().as_secs_f64();
        best = best.max(batch.len() as f64 * batch.ticks() as f64 / dt);
    }
    Ok(best)
}

/// Run the benchmark and print JSON.
pub fn bench(args: &BenchArgs) -> Outcome {
    let any: AnyScenario = match scenario::paper(&args.scenario) {
        Some(a) => a,
        None => match scenario::load(std::path::Path::new(&args.scenario)) {
            Ok(m) => m.scenario,
            Err(e) => {
                eprintln!("{e}");
                return Outcome::fail(1);
            }
        },
    };
    if let AnyScenario::D1(cfg) = &any {
        // refused up front, before the tick measurement runs
        if let Err(e) = check_batch_fits(cfg, args.batch) {
            eprintln!("error: {e}");
            return Outcome::fail(2);
        }
    }
    let samples = match with_scenario!(&any, cfg => ns_per_tick(cfg, args.repeats, args.ticks)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Outcome::fail(1);
        }
    };
    let mut sorted = samples.clone();
    let med = median(&mut sorted);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (single, all, note) = match &any {
        AnyScenario::D1(cfg) => match (
            batch_throughput(cfg, args.batch, 1),
            batch_throughput(cfg, args.batch, threads),
        ) {
            (Ok(a), Ok(b)) => (
                Some(a),
                Some(b),
                "lockstep variants of the scenario, real friction 0.5-5 N*s/m",
            ),
            (Err(e), _) | (_, Err(e)) => {
                eprintln!("error: batch: {e}");
                return Outcome::fail(1);
            }
        },
        _ => (None, None, "the batch kernel is 1-DOF only"),
    };
    let js = json!({
        "scenario": any.name(),
        "dimension": any.dimension(),
        "ns_per_tick": med,
        "ns_per_tick_min": sorted[0],
        "ns_per_tick_max": sorted[sorted.len() - 1],
        "repeats": args.repeats,
        "ticks_per_repeat": args.ticks,
        "batch_scenarios": args.batch,
        "batch_scenario_ticks_per_s": single,
        "batch_scenario_ticks_per_s_all_cores": all,
        "batch_threads": threads,
        "batch_note": note,
    });
    println!("{}", serde_json::to_string_pretty(&js).expect("json"));
    Outcome::ok(Vec::new())
}
