//! `easc run` and `easc paper`.

use super::scenario;
use crate::Outcome;
use clap::Args;
use easc_core::{with_scenario, AnyScenario, Summary, System};
use easc_report as output;
use std::path::{Path, PathBuf};

/// `easc run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Model file to run (YAML, see docs/model-language.md).
    #[arg(required_unless_present = "all", conflicts_with = "all")]
    pub model: Option<PathBuf>,
    /// Run the paper's three scenarios instead (same as `easc paper`).
    #[arg(long)]
    pub all: bool,
    /// Output folder (with --all, one subfolder per scenario).
    #[arg(long, short, default_value = "out")]
    pub out: PathBuf,
    /// Run against the wall clock: loop and sequence layers on their own threads and periods,
    /// with timing statistics and the watchdog (docs/realtime.md).
    #[arg(long, conflicts_with = "all")]
    pub realtime: bool,
    /// Real-time and recording options (`--record` also works without `--realtime`).
    #[command(flatten)]
    pub rt: easc_runtime::cli::RealtimeArgs,
}

/// `easc paper`.
#[derive(Debug, Args)]
pub struct PaperArgs {
    /// Output folder; one subfolder per scenario (ideal, friction, adapted).
    #[arg(long, short, default_value = "out")]
    pub out: PathBuf,
}

/// Simulate `any` with its sequence layer every `divider` loop ticks and write its outputs
/// into `dir`. Nothing is written if the run fails.
pub fn run_scenario(any: &AnyScenario, divider: u32, dir: &Path) -> Result<String, String> {
    with_scenario!(any, cfg => {
        let err = |e: easc_core::Error| format!("error[{}]: {e}", e.kind());
        let mut sys = System::multi_rate(cfg, divider).map_err(err)?;
        let trace = sys.run().map_err(err)?;
        let mut summary = Summary::from_trace(
            &trace,
            sys.goal(),
            sys.goal_tolerance(),
            sys.sequence_controller().preview().total(),
            sys.plant().kinetic_energy(),
        );
        summary.record_faults(&sys);
        output::write_run(dir, cfg, &trace, &summary)
            .map_err(|e| format!("error[io]: cannot write {}: {e}", dir.display()))?;
        Ok(format!(
            "{:<9} E_tank min/max in window {:+.4}/{:+.4} J, final {:+.4} J, returned after window {:+.4} J, goal {} -> {}",
            cfg.name,
            summary.e_tank_min_window,
            summary.e_tank_max_window,
            summary.e_tank_final,
            summary.energy_returned_after_window,
            summary.goal_reached.map_or("never reached".to_string(), |t| format!("reached at {t:.3} s")),
            dir.display()
        ))
    })
}

fn run_many(items: Vec<(String, AnyScenario)>, out: &Path) -> Outcome {
    let mut runs = Vec::new();
    for (name, any) in items {
        let dir = out.join(&name);
        match run_scenario(&any, 1, &dir) {
            Ok(line) => {
                println!("{line}");
                runs.push(dir);
            }
            Err(e) => {
                eprintln!("{name}: {e}");
                return Outcome::fail(1);
            }
        }
    }
    Outcome::ok(runs)
}

/// The paper's three scenarios.
pub fn paper(args: &PaperArgs) -> Outcome {
    let items = scenario::PAPER
        .iter()
        .map(|(n, _)| (n.to_string(), scenario::paper(n).expect("built in")))
        .collect();
    run_many(items, &args.out)
}

/// `easc run`.
pub fn run(args: &RunArgs) -> Outcome {
    if args.all {
        return paper(&PaperArgs {
            out: args.out.clone(),
        });
    }
    let path = args
        .model
        .as_ref()
        .expect("clap requires a model without --all");
    let (any, divider) = match scenario::load(path) {
        Ok(m) => (m.scenario, m.rates.ratio()),
        Err(diag) => {
            eprintln!("{diag}");
            return Outcome::fail(1);
        }
    };
    if args.realtime {
        return realtime(&any, divider, args);
    }
    if let Some(rec) = &args.rt.record {
        match easc_runtime::cli::record_simulation_any_rates(&any, divider, rec) {
            Ok((_, n)) => println!("recorded {n} messages to {}", rec.display()),
            Err(e) => {
                eprintln!("{}: error[{}]: {e}", rec.display(), e.kind());
                return Outcome::fail(2);
            }
        }
    }
    match run_scenario(&any, divider, &args.out) {
        Ok(line) => {
            println!("{line}");
            Outcome::ok(vec![args.out.clone()])
        }
        Err(e) => {
            eprintln!("{}: {e}", path.display());
            Outcome::fail(1)
        }
    }
}

/// `easc run --realtime`: the executor's report goes to stdout and `<out>/realtime.json`.
fn realtime(any: &AnyScenario, divider: u32, args: &RunArgs) -> Outcome {
    let report = match easc_runtime::cli::run_realtime_any_rates(any, Some(divider), &args.rt) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("easc: error[{}]: {e}", e.kind());
            return Outcome::fail(2);
        }
    };
    for (k, v) in report.rt.lines() {
        if matches!(v, easc_runtime::rt::Applied::Refused(_)) {
            eprintln!("easc: warning: {k}: {v}");
        }
    }
    if report.counters.records_dropped > 0 {
        eprintln!(
            "easc: warning: recording queue full: {} records dropped (the recording is incomplete)",
            report.counters.records_dropped
        );
    }
    let js = report.to_json();
    if args.rt.json {
        println!("{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        print!("{}", report.render());
    }
    let file = args.out.join("realtime.json");
    if let Err(e) = std::fs::create_dir_all(&args.out).and_then(|_| {
        std::fs::write(
            &file,
            serde_json::to_string_pretty(&js).expect("json") + "\n",
        )
    }) {
        eprintln!("error[io]: cannot write {}: {e}", file.display());
        return Outcome::fail(2);
    }
    easc_runtime::cli::warn_run_end(&report);
    let code = i32::from(
        report.counters.watchdog_tick.is_some()
            || report.counters.records_dropped > 0
            || report.interrupted.is_some()
            || report.recording_error.is_some(),
    );
    Outcome {
        code,
        runs: Vec::new(),
    }
}
