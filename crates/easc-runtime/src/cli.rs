//! Command-line front ends (clap `Args` structs and functions) for the lead's `easc` command:
//!
//! | command                                   | Args             | function            |
//! |-------------------------------------------|------------------|---------------------|
//! | `easc run --realtime <model> [...]`       | [`RealtimeArgs`] | [`realtime_rates`] / [`run_realtime_any_rates`] |
//! | `easc run <model> --record run.mcap`      | —                | [`record_simulation_any_rates`] |
//! | `easc log summary <file.mcap> [--json]`   | [`LogArgs`]      | [`log`] ([`log_summary`]) |
//! | `easc log export <file.mcap> --csv <out>` | [`LogArgs`]      | [`log`] ([`log_export`]) |
//! | `easc replay <file.mcap> [--json]`        | [`ReplayArgs`]   | [`replay`]          |
//!
//! Exit codes: 0 success; 1 the run/replay worked but found a problem (watchdog tripped,
//! records dropped, replay not bit-exact); 2 bad input (settings, file).

use crate::error::{Result, RuntimeError};
use crate::executor::{run_scenario, ExecutorConfig, RunReport, SafeBehaviour};
use crate::record::export::{render_summary, summary_json, write_csv};
use crate::record::read_recording;
use crate::rt::RtSettings;
use clap::{Args, Subcommand, ValueEnum};
use easc_core::AnyScenario;
use easc_model::cli::Range;
use std::path::{Path, PathBuf};

/// Safe behaviour after a watchdog trip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SafeArg {
    /// Damp the robot to rest with the controller's derivative gain.
    Brake,
    /// Hold the position measured at the trip.
    HoldPosition,
}

/// Options of `easc run --realtime` (the scenario/model itself is loaded by the caller).
#[derive(Debug, Clone, Args)]
pub struct RealtimeArgs {
    /// Loop-controller rate (Hz) (e.g. 1000 or 10000; default: the model's loop period).
    #[arg(long, allow_negative_numbers = true, value_parser = LOOP_HZ.parser())]
    pub loop_hz: Option<f64>,
    /// Sequence-controller period in loop ticks (10 at 1 kHz = a 100 Hz EaSC; default: the
    /// model's rates, or 10).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub divider: Option<u32>,
    /// Run length (s) (default: the scenario's duration).
    #[arg(long, allow_negative_numbers = true, value_parser = DURATION_S.parser())]
    pub duration: Option<f64>,
    /// Write an MCAP recording.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Watchdog timeout (ms): longest time without setpoints before the safe behaviour.
    #[arg(long, default_value_t = 50.0, allow_negative_numbers = true, value_parser = WATCHDOG_MS.parser())]
    pub watchdog_ms: f64,
    /// Stall limit (ms): a loop wake-up later than this latches the safe behaviour (0 = never).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = STALL_LIMIT_MS.parser())]
    pub stall_limit_ms: f64,
    /// Safe behaviour after a watchdog trip or a stall.
    #[arg(long, value_enum, default_value_t = SafeArg::Brake)]
    pub safe: SafeArg,
    /// SCHED_FIFO priority of the loop thread (1-99; the sequence thread gets one less).
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub fifo: Option<i32>,
    /// Lock memory (mlockall).
    #[arg(long)]
    pub mlockall: bool,
    /// Pin the loop thread to this CPU.
    #[arg(long, value_parser = cpu_index())]
    pub loop_cpu: Option<usize>,
    /// Pin the sequence thread to this CPU.
    #[arg(long, value_parser = cpu_index())]
    pub sequence_cpu: Option<usize>,
    /// Capacity of the recording queue (records; with --record).
    #[arg(long, default_value_t = 1 << 15, requires = "record",
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(16..=1 << 20))]
    pub record_queue: usize,
    /// Simulated-plant sub-steps per loop period.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub substeps: u32,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write the report (timing statistics, counters, rt outcome) as JSON to this file.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `--loop-hz`: the rates the executor runs.
pub const LOOP_HZ: Range = Range::closed(1.0, 100_000.0, "Hz");
/// `--duration`: the longest run the executor accepts (one day).
pub const DURATION_S: Range = Range::above(0.0, 86_400.0, "s");
/// `--watchdog-ms`: more than nothing, at most a minute.
pub const WATCHDOG_MS: Range = Range::above(0.0, 60_000.0, "ms");
/// `--stall-limit-ms`: 0 (none) to a minute.
pub const STALL_LIMIT_MS: Range = Range::closed(0.0, 60_000.0, "ms");

/// `--loop-cpu`, `--sequence-cpu`: an index a CPU set can hold (`0..CPU_SETSIZE`).
fn cpu_index() -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(0..libc::CPU_SETSIZE as u64)
}

impl RealtimeArgs {
    /// The executor settings these options describe, for a scenario with sample period
    /// `model_period` (s) and duration `model_duration` (s), whose model asks for a sequence
    /// layer every `model_divider` loop ticks (options given on the command line win).
    pub fn executor_config(
        &self,
        model_period: f64,
        model_duration: f64,
        model_divider: Option<u32>,
    ) -> Result<ExecutorConfig> {
        let hz = self.loop_hz.unwrap_or(1.0 / model_period);
        if !LOOP_HZ.contains(hz) {
            return Err(RuntimeError::InvalidSetting {
                name: "--loop-hz",
                value: format!("{hz}"),
                expected: "a rate in [1, 100000] Hz",
            });
        }
        let period_ns = (1e9 / hz).round() as u64;
        if !STALL_LIMIT_MS.contains(self.stall_limit_ms) {
            return Err(RuntimeError::InvalidSetting {
                name: "--stall-limit-ms",
                value: format!("{}", self.stall_limit_ms),
                expected: "a finite limit in [0, 60000] ms (0 = none)",
            });
        }
        if !WATCHDOG_MS.contains(self.watchdog_ms) {
            return Err(RuntimeError::InvalidSetting {
                name: "--watchdog-ms",
                value: format!("{}", self.watchdog_ms),
                expected: "a finite timeout in (0, 60000] ms",
            });
        }
        Ok(ExecutorConfig {
            loop_period_ns: period_ns,
            divider: self.divider.or(model_divider).unwrap_or(10),
            duration_s: self.duration.unwrap_or(model_duration),
            watchdog_timeout_ns: (self.watchdog_ms * 1e6) as u64,
            stall_limit_ns: if self.stall_limit_ms == 0.0 {
                None
            } else {
                Some((self.stall_limit_ms * 1e6) as u64)
            },
            safe_behaviour: match self.safe {
                SafeArg::Brake => SafeBehaviour::Brake,
                SafeArg::HoldPosition => SafeBehaviour::HoldPosition,
            },
            rt: RtSettings {
                fifo_priority: self.fifo,
                mlockall: self.mlockall,
                loop_cpu: self.loop_cpu,
                sequence_cpu: self.sequence_cpu,
            },
            record: self.record.clone(),
            record_queue: self.record_queue,
            plant_substeps: self.substeps,
            ..ExecutorConfig::default()
        })
    }
}

/// Run a scenario of any dimension in real time against its simulated plant (loop period: the
/// scenario's unless `--loop-hz`; sequence every `--divider` loop ticks, default 10).
pub fn run_realtime_any(scenario: &AnyScenario, args: &RealtimeArgs) -> Result<RunReport> {
    run_realtime_any_rates(scenario, None, args)
}

/// [`run_realtime_any`] with the model's sequence rate (`divider` loop ticks per sequence tick)
/// as the default for `--divider`.
pub fn run_realtime_any_rates(
    scenario: &AnyScenario,
    divider: Option<u32>,
    args: &RealtimeArgs,
) -> Result<RunReport> {
    easc_core::with_scenario!(scenario, cfg => {
        let ex = args.executor_config(cfg.period, cfg.duration, divider)?;
        run_scenario(cfg, &ex).map(|(r, _)| r)
    })
}

fn fail(e: &RuntimeError) -> i32 {
    eprintln!("easc: error [{}]: {e}", e.kind());
    match e {
        RuntimeError::Hardware { .. } | RuntimeError::Control { .. } => 1,
        _ => 2,
    }
}

/// `easc run --realtime`: run, print the report (text or JSON) on stdout, warnings on stderr.
/// Exit code 0, or 1 if the watchdog tripped, a stall latched the safe behaviour or records were
/// dropped, 2 on bad input.
pub fn realtime(scenario: &AnyScenario, args: &RealtimeArgs) -> i32 {
    realtime_rates(scenario, None, args)
}

/// [`realtime`] with the model's sequence rate as the default for `--divider`.
pub fn realtime_rates(scenario: &AnyScenario, divider: Option<u32>, args: &RealtimeArgs) -> i32 {
    match run_realtime_any_rates(scenario, divider, args) {
        Ok(r) => {
            for (k, v) in r.rt.lines() {
                if matches!(v, crate::rt::Applied::Refused(_)) {
                    eprintln!("easc: warning: {k}: {v}");
                }
            }
            if r.counters.records_dropped > 0 {
                eprintln!(
                    "easc: warning: recording queue full: {} records dropped (the recording is incomplete)",
                    r.counters.records_dropped
                );
            }
            let json = serde_json::to_string_pretty(&r.to_json()).expect("json");
            if args.json {
                println!("{json}");
            } else {
                print!("{}", r.render());
            }
            if let Some(p) = &args.report {
                if let Err(e) = std::fs::write(p, json + "\n") {
                    return fail(&RuntimeError::io("write report", p, e));
                }
            }
            if r.counters.watchdog_tick.is_some()
                || r.counters.stall_tick.is_some()
                || r.counters.records_dropped > 0
            {
                1
            } else {
                0
            }
        }
        Err(e) => fail(&e),
    }
}

/// `easc run <model> --record <file>` (no `--realtime`): simulate and record. Returns the
/// simulation summary and the messages written.
pub fn record_simulation_any(
    scenario: &AnyScenario,
    path: &Path,
) -> Result<(easc_core::Summary, u64)> {
    record_simulation_any_rates(scenario, 1, path)
}

/// [`record_simulation_any`] of the multi-rate system (sequence layer every `divider` loop
/// ticks, as `easc_core::System::multi_rate`).
pub fn record_simulation_any_rates(
    scenario: &AnyScenario,
    divider: u32,
    path: &Path,
) -> Result<(easc_core::Summary, u64)> {
    easc_core::with_scenario!(scenario, cfg => {
        crate::simulation::record_simulation_multi_rate(cfg, divider, path).map(|(_, s, n)| (s, n))
    })
}

/// `easc log ...`.
#[derive(Debug, Clone, Args)]
pub struct LogArgs {
    /// What to do with the recording.
    #[command(subcommand)]
    pub command: LogCommand,
}

/// Sub-commands of `easc log`.
#[derive(Debug, Clone, Subcommand)]
pub enum LogCommand {
    /// Summarise a recording: run info, topics, energy, timing, events.
    Summary(LogSummaryArgs),
    /// Export a recording's per-tick data as CSV.
    Export(LogExportArgs),
}

/// `easc log summary <file.mcap>`.
#[derive(Debug, Clone, Args)]
pub struct LogSummaryArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `easc log export <file.mcap> --csv <out>`.
#[derive(Debug, Clone, Args)]
pub struct LogExportArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Output CSV file (default: the recording's name with `.csv`).
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// `easc replay <file.mcap>`.
#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Dispatch `easc log`.
pub fn log(args: &LogArgs) -> i32 {
    match &args.command {
        LogCommand::Summary(a) => log_summary(a),
        LogCommand::Export(a) => log_export(a),
    }
}

/// `easc log summary`: exit 0, or 2 if the file is not a readable easc recording.
pub fn log_summary(args: &LogSummaryArgs) -> i32 {
    match read_recording(&args.file) {
        Ok(rec) => {
            let v = summary_json(&rec);
            if args.json {
                println!("{}", serde_json::to_string_pretty(&v).expect("json"));
            } else {
                print!("{}", render_summary(&args.file, &v));
            }
            0
        }
        Err(e) => fail(&e),
    }
}

/// `easc log export --csv`: exit 0, or 2 on a bad file.
pub fn log_export(args: &LogExportArgs) -> i32 {
    let out = args
        .csv
        .clone()
        .unwrap_or_else(|| args.file.with_extension("csv"));
    match read_recording(&args.file).and_then(|rec| write_csv(&rec, &out)) {
        Ok(n) => {
            println!("wrote {} ({n} rows)", out.display());
            0
        }
        Err(e) => fail(&e),
    }
}

/// `easc replay`: exit 0 if E_tank and ΔH_ex are reproduced bit for bit over a complete
/// recording, 1 if not (or if records were dropped), 2 on a bad file.
pub fn replay(args: &ReplayArgs) -> i32 {
    match crate::replay::replay(&args.file) {
        Ok(r) => {
            if args.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&r.to_json()).expect("json")
                );
            } else {
                println!(
                    "replayed {} ticks of {}: E_tank bit-exact on {} ticks, ΔH_ex on {}; final E_tank recorded {} J, replayed {} J{}",
                    r.ticks,
                    args.file.display(),
                    r.e_tank_matches,
                    r.dh_ex_matches,
                    r.e_tank_recorded,
                    r.e_tank_replayed,
                    match r.first_mismatch {
                        None => " — EXACT".to_string(),
                        Some((k, a, b)) => format!(" — first mismatch at tick {k}: {a} vs {b}"),
                    }
                );
            }
            if !r.complete() {
                eprintln!(
                    "easc: warning: the recording is incomplete ({} of {} ticks recorded, {} records dropped): only the recorded prefix was replayed",
                    r.ticks,
                    r.ticks_in_run.map(|n| n.to_string()).unwrap_or_else(|| "?".into()),
                    r.records_dropped
                );
            }
            if r.exact() && r.complete() {
                0
            } else {
                1
            }
        }
        Err(e) => fail(&e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, Parser};

    #[derive(Debug, Parser)]
    #[command(name = "easc")]
    struct Top {
        #[command(subcommand)]
        cmd: Cmd,
    }
    #[derive(Debug, clap::Subcommand)]
    enum Cmd {
        Run {
            model: PathBuf,
            #[arg(long)]
            realtime: bool,
            #[arg(long)]
            out: Option<PathBuf>,
            #[command(flatten)]
            rt: RealtimeArgs,
        },
        Log(LogArgs),
        Replay(ReplayArgs),
    }

    #[test]
    fn args_parse_and_help_renders() {
        Top::command().debug_assert(); // no conflicting names, valid definitions
        let t = Top::try_parse_from([
            "easc",
            "run",
            "m.yaml",
            "--realtime",
            "--loop-hz",
            "10000",
            "--divider",
            "100",
            "--fifo",
            "80",
            "--mlockall",
            "--record",
            "r.mcap",
            "--safe",
            "hold-position",
            "--stall-limit-ms",
            "0",
        ])
        .unwrap();
        let Cmd::Run { rt, realtime, .. } = t.cmd else {
            panic!()
        };
        assert!(realtime);
        let ex = rt.executor_config(1e-3, 3.0, Some(10)).unwrap();
        assert_eq!(ex.loop_period_ns, 100_000);
        assert_eq!(ex.divider, 100);
        assert_eq!(ex.rt.fifo_priority, Some(80));
        assert!(ex.rt.mlockall);
        assert_eq!(ex.safe_behaviour, SafeBehaviour::HoldPosition);
        assert_eq!(ex.stall_limit_ns, None);
        assert_eq!(ex.duration_s, 3.0);
        let t = Top::try_parse_from(["easc", "log", "export", "r.mcap", "--csv", "o.csv"]).unwrap();
        assert!(
            matches!(t.cmd, Cmd::Log(LogArgs { command: LogCommand::Export(ref a) }) if a.csv.as_deref() == Some(Path::new("o.csv")))
        );
        for sub in [
            &["easc", "run", "--help"][..],
            &["easc", "log", "summary", "--help"],
            &["easc", "replay", "--help"],
        ] {
            let e = Top::try_parse_from(sub).unwrap_err();
            assert_eq!(e.kind(), clap::error::ErrorKind::DisplayHelp);
            assert!(e.to_string().contains("Usage"), "{e}");
        }
        // bad values are clap errors, not panics
        assert!(Top::try_parse_from(["easc", "run", "m", "--safe", "explode"]).is_err());
        // out-of-range numbers are refused at parse time, naming the flag, value and range
        for (flag, value, range) in [
            ("--loop-hz", "-5", "[1, 100000] Hz"),
            ("--loop-hz", "nan", "[1, 100000] Hz"),
            ("--duration", "0", "(0, 86400] s"),
            ("--duration", "inf", "(0, 86400] s"),
            ("--watchdog-ms", "1e300", "(0, 60000] ms"),
            ("--stall-limit-ms", "-1", "[0, 60000] ms"),
        ] {
            let e = Top::try_parse_from(["easc", "run", "m", flag, value]).unwrap_err();
            assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{e}");
            let msg = e.to_string();
            assert!(
                msg.contains(flag) && msg.contains(&format!("'{value}'")) && msg.contains(range),
                "{msg}"
            );
        }
        for args in [
            &["--fifo", "100"][..],
            &["--fifo", "0"],
            &["--divider", "0"],
            &["--substeps", "0"],
            &["--loop-cpu", "1024"],
            &["--record", "r.mcap", "--record-queue", "100000000000"],
        ] {
            let e = Top::try_parse_from([&["easc", "run", "m"][..], args].concat()).unwrap_err();
            assert_eq!(
                e.kind(),
                clap::error::ErrorKind::ValueValidation,
                "{args:?}: {e}"
            );
            assert!(e.to_string().contains(args[args.len() - 2]), "{e}");
        }
        // the recording queue is only used with a recording
        let e = Top::try_parse_from(["easc", "run", "m", "--record-queue", "64"]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::MissingRequiredArgument);
        assert!(e.to_string().contains("--record <RECORD>"), "{e}");
        // struct-literal settings are checked again when the executor is configured
        let t = Top::try_parse_from(["easc", "run", "m"]).unwrap();
        let Cmd::Run { mut rt, .. } = t.cmd else {
            panic!()
        };
        rt.loop_hz = Some(-5.0);
        let e = rt.executor_config(1e-3, 1.0, None).unwrap_err();
        assert!(e.to_string().contains("--loop-hz"), "{e}");
    }
}
