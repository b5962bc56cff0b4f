//! Command-line front ends: `serve sequence`, `serve loop` and `launch`, as clap `Args` plus one
//! function each, so `easc` wires them in one line (`easc serve …`, `easc launch …`), and the
//! `easc-zenoh` binary of this crate offers the same commands.

use crate::error::{NetError, Result};
use crate::loop_node::{run_loop, LoopOptions, Trigger};
use crate::net::{self, Credentials, Keys, NetOptions};
use crate::output;
use crate::sequence_node::{run_sequence, SequenceOptions};
use clap::{Args, Subcommand};
use easc_core::policy::{RuntimePolicy, SafeBehaviour};
use easc_core::{AnyScenario, PaperScenario, ScenarioConfig};
use easc_model::cli::Range;
use easc_wire::Limits;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// `--period`: the loop periods the nodes run (10 µs to 1 s).
pub const PERIOD_S: Range = Range::closed(1e-5, 1.0, "s");
/// `--duration`: more than nothing, at most a day.
pub const DURATION_S: Range = Range::above(0.0, 86_400.0, "s");
/// `--max-budget`: the largest budget quantum per tick a node accepts.
pub const MAX_BUDGET_J: Range = Range::above(0.0, 1e3, "J");
/// `--max-force`.
pub const MAX_FORCE_N: Range = Range::above(0.0, 1e6, "N");
/// `--max-velocity`: the largest steering velocity accepted on a velocity/momentum port.
pub const MAX_VELOCITY_M_S: Range = Range::above(0.0, 1e6, "m/s");
/// `--max-position`.
pub const MAX_POSITION_M: Range = Range::above(0.0, 1e4, "m");
/// `--watchdog-ms`.
pub const WATCHDOG_MS: Range = Range::above(0.0, 60_000.0, "ms");
/// `--safe brake|hold-position` (the spelling of `easc run --realtime --safe`).
fn safe_parser() -> impl clap::builder::TypedValueParser<Value = SafeBehaviour> {
    use clap::builder::PossibleValue;
    use clap::builder::TypedValueParser;
    let values = [
        PossibleValue::new("brake"),
        // the model file's spelling too, as `easc run --realtime --safe` accepts it
        PossibleValue::new("hold-position").alias("hold_position"),
    ];
    clap::builder::PossibleValuesParser::new(values).map(|s| {
        if s == "brake" {
            SafeBehaviour::Brake
        } else {
            SafeBehaviour::HoldPosition
        }
    })
}

/// The command-line spelling of a safe behaviour (`hold-position`), as [`safe_parser`] reads it.
fn safe_flag(s: SafeBehaviour) -> &'static str {
    match s {
        SafeBehaviour::Brake => "brake",
        SafeBehaviour::HoldPosition => "hold-position",
    }
}

/// `--grace-ms` (0: never wait).
pub const GRACE_MS: Range = Range::closed(0.0, 60_000.0, "ms");
/// `--max-seconds`: at most about 11.6 days.
pub const MAX_SECONDS: Range = Range::above(0.0, 1e6, "s");
/// `--wait-timeout-s` (0: wait for ever).
pub const WAIT_TIMEOUT_S: Range = Range::closed(0.0, 1e6, "s");
/// `--start-timeout-s`.
pub const START_TIMEOUT_S: Range = Range::above(0.0, 1e6, "s");

/// Which scenario to run: a model file, or a paper scenario by name.
#[derive(Debug, Clone, Args, Default)]
pub struct ScenarioArgs {
    /// Model file (YAML). Its `deployment:` section gives key prefix, endpoints, a Zenoh
    /// configuration file and limits.
    pub model: Option<PathBuf>,
    /// A paper scenario instead of a model file.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(PaperScenario::NAMES))]
    pub paper: Option<String>,
    /// Override the loop period (s).
    #[arg(long, allow_negative_numbers = true, value_parser = PERIOD_S.parser())]
    pub period: Option<f64>,
    /// Override the simulated duration (s).
    #[arg(long, allow_negative_numbers = true, value_parser = DURATION_S.parser())]
    pub duration: Option<f64>,
}

/// Network and safety options common to both nodes.
#[derive(Debug, Clone, Args, Default)]
pub struct NetArgs {
    /// Robot name: key prefix `easc/<robot>` (default: the model's `deployment.key_prefix`, or
    /// `easc/cart`).
    #[arg(long)]
    pub robot: Option<String>,
    /// Endpoint to listen on (repeatable), e.g. `tcp/127.0.0.1:7450`.
    #[arg(long = "listen")]
    pub listen: Vec<String>,
    /// Endpoint to connect to (repeatable).
    #[arg(long = "connect")]
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
    /// User name to authenticate as (enables user/password authentication and access control).
    #[arg(long, requires_all = ["password_file", "users_file"])]
    pub user: Option<String>,
    /// File whose first line is this node's password.
    #[arg(long)]
    pub password_file: Option<PathBuf>,
    /// File of `user:password` lines: the peers this node accepts.
    #[arg(long)]
    pub users_file: Option<PathBuf>,
    /// Authenticate but do not enable the access-control rules (diagnosis only).
    #[arg(long)]
    pub no_acl: bool,
    /// Accept unauthenticated peers on an endpoint that is not loopback (without it, a node
    /// refuses such an endpoint unless `--user` is given: see docs/distributed.md).
    #[arg(long)]
    pub insecure: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub tuning: TuningArgs,
    /// No progress or rejection messages on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Limits and operating-system tuning of a node (`launch` passes them to both).
#[derive(Debug, Clone, Args, Default)]
pub struct TuningArgs {
    /// Largest budget quantum accepted (J) (default: the model's `deployment.limits`, else twice
    /// the largest per-tick budget of the model's nominal run, at least 1 J).
    #[arg(long, allow_negative_numbers = true, value_parser = MAX_BUDGET_J.parser())]
    pub max_budget: Option<f64>,
    /// Largest force accepted (N) (default: the model's limit, or 10 kN).
    #[arg(long, allow_negative_numbers = true, value_parser = MAX_FORCE_N.parser())]
    pub max_force: Option<f64>,
    /// Largest steering velocity accepted on a velocity/momentum port (m/s) (default 1 km/s).
    #[arg(long, allow_negative_numbers = true, value_parser = MAX_VELOCITY_M_S.parser())]
    pub max_velocity: Option<f64>,
    /// Largest |setpoint| / |position| accepted (m) (default 1 km).
    #[arg(long, allow_negative_numbers = true, value_parser = MAX_POSITION_M.parser())]
    pub max_position: Option<f64>,
    /// Zenoh's low-latency transport (every peer, monitors included, must use it too).
    #[arg(long)]
    pub low_latency: bool,
    /// Busy-poll for messages instead of sleeping: the sequence node while it awaits each
    /// acknowledgement, the clock-triggered loop node while it waits for a late setpoint (not
    /// with `serve loop --on-message`, which ticks in Zenoh's callback and never polls;
    /// `launch --on-message` gives it to the sequence node only).
    #[arg(long)]
    pub spin: bool,
    /// Keep every CPU's wake-up latency at most this many µs while the node runs (Linux PM
    /// QoS, `/dev/cpu_dma_latency`; 0: idle CPUs poll instead of halting; needs root).
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1_000_000))]
    pub cpu_latency_us: Option<u32>,
    /// Run the node's threads (Zenoh's included) under SCHED_FIFO at this priority (1..=99;
    /// needs root).
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub realtime: Option<i32>,
    /// Run the node's threads (Zenoh's included) only on this CPU (repeatable). Both nodes on
    /// one CPU avoid cross-CPU wake-ups; not with `--spin --realtime` on a single CPU (the
    /// polling thread would starve the node's own receive thread).
    #[arg(long = "cpu", value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(0..1024))]
    pub cpus: Vec<usize>,
}

impl TuningArgs {
    /// The same flags as arguments of a child process.
    pub fn argv(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut opt = |name: &str, x: Option<String>| {
            if let Some(x) = x {
                v.push(format!("--{name}={x}"));
            }
        };
        // `--flag=value`: a value is never read as a flag
        opt("max-budget", self.max_budget.map(|x| x.to_string()));
        opt("max-force", self.max_force.map(|x| x.to_string()));
        opt("max-velocity", self.max_velocity.map(|x| x.to_string()));
        opt("max-position", self.max_position.map(|x| x.to_string()));
        opt("cpu-latency-us", self.cpu_latency_us.map(|x| x.to_string()));
        opt("realtime", self.realtime.map(|x| x.to_string()));
        for c in &self.cpus {
            v.extend(["--cpu".to_string(), c.to_string()]);
        }
        if self.low_latency {
            v.push("--low-latency".into());
        }
        if self.spin {
            v.push("--spin".into());
        }
        v
    }
}

/// `serve sequence`: the EaSC as its own process.
#[derive(Debug, Clone, Args)]
pub struct SequenceArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub net: NetArgs,
    /// Write `timeseries.csv` and `summary.json` here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write only the distributed-run figures (ledger, counters, round trips) as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Session id (default: UNIX time in ns).
    #[arg(long)]
    pub epoch: Option<u64>,
    /// Send one setpoint per this many microseconds at most (benchmarks).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub pace_us: Option<u64>,
    /// Streaming: answer every state report at once instead of waiting for the one that
    /// acknowledges the last setpoint.
    #[arg(long)]
    pub pipelined: bool,
    /// Give up when the loop is silent this long (ms).
    #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..=3_600_000))]
    pub silence_timeout_ms: u64,
    /// Give up when no state report of a loop node arrives this long after the start (s).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = START_TIMEOUT_S.parser())]
    pub start_timeout_s: f64,
}

/// `serve loop`: loop controller + simulated robot as its own process.
#[derive(Debug, Clone, Args)]
pub struct LoopArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub net: NetArgs,
    /// Watchdog: steer with the safe behaviour when no setpoint was accepted for this long (ms)
    /// (default: the model's `runtime.watchdog`, else 50; the flag overrides the model).
    #[arg(long, allow_negative_numbers = true, value_parser = WATCHDOG_MS.parser())]
    pub watchdog_ms: Option<f64>,
    /// Safe behaviour after a watchdog trip: brake (damp to rest with the control law's Kd) or
    /// hold-position (default: the model's `runtime.safe_behaviour`, else brake; the flag
    /// overrides the model).
    #[arg(long, value_parser = safe_parser())]
    pub safe: Option<SafeBehaviour>,
    /// How long a tick waits for its setpoint if it is not there at the deadline (ms)
    /// (default: half a period; 0: never wait).
    #[arg(long, allow_negative_numbers = true, value_parser = GRACE_MS.parser())]
    pub grace_ms: Option<f64>,
    /// Exit after the sequence's end-of-plan message.
    #[arg(long)]
    pub exit_on_end: bool,
    /// Exit after this many seconds in any case.
    #[arg(long, allow_negative_numbers = true, value_parser = MAX_SECONDS.parser())]
    pub max_seconds: Option<f64>,
    /// Write the loop's report (ledger, counters, timing) as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Tick on each setpoint instead of the clock (latency benchmarks); not with `--grace-ms`
    /// or `--spin`, which only a clock-triggered loop uses.
    #[arg(long, conflicts_with_all = ["grace_ms", "spin"])]
    pub on_message: bool,
    /// Give up with an error when no sequence node has sent a setpoint for this long: at the
    /// start, or after the watchdog tripped (s; 0: wait for ever).
    #[arg(long, default_value_t = 60.0, allow_negative_numbers = true, value_parser = WAIT_TIMEOUT_S.parser())]
    pub wait_timeout_s: f64,
}

/// `serve`: one of the two nodes.
#[derive(Debug, Clone, Args)]
pub struct ServeArgs {
    #[command(subcommand)]
    #[allow(missing_docs)]
    pub role: ServeRole,
}

/// The node to serve.
#[derive(Debug, Clone, Subcommand)]
pub enum ServeRole {
    /// The sequence controller (setpoints and budgets down, feedback up).
    Sequence(SequenceArgs),
    /// The loop controller and the simulated robot.
    Loop(LoopArgs),
}

/// `launch`: start both nodes as processes, wait for the run, stop both, write the outputs.
#[derive(Debug, Clone, Args)]
pub struct LaunchArgs {
    #[command(flatten)]
    #[allow(missing_docs)]
    pub scenario: ScenarioArgs,
    /// Output folder (`timeseries.csv`, `summary.json`, `loop.json`), written whole: into a
    /// temporary folder next to it, renamed into place when both nodes succeeded.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an output folder that holds an earlier easc run (replaced whole, never mixed).
    #[arg(long)]
    pub force: bool,
    /// Authenticate both nodes with fresh random passwords (written to `<out>/secrets/`, with a
    /// `monitor` user for observers) and enable access control.
    #[arg(long)]
    pub secure: bool,
    /// Robot name (key prefix `easc/<robot>`).
    #[arg(long)]
    pub robot: Option<String>,
    /// Ports: loop on this, sequence on this + 1 (default: two free ports).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=65534))]
    pub base_port: Option<u16>,
    /// Executable offering `serve sequence|loop` (default: this program).
    #[arg(long)]
    pub exe: Option<PathBuf>,
    /// Arguments before `serve` for `exe` (set by a host that runs easc inside an interpreter,
    /// e.g. `-m easc` under Python).
    #[arg(skip)]
    pub exe_args: Vec<String>,
    /// Watchdog of the loop node (ms) (default: the model's `runtime.watchdog`, else 200 — two
    /// processes on one machine; the flag overrides the model).
    #[arg(long, allow_negative_numbers = true, value_parser = WATCHDOG_MS.parser())]
    pub watchdog_ms: Option<f64>,
    /// Safe behaviour of the loop node after a watchdog trip: brake or hold-position (default:
    /// the model's `runtime.safe_behaviour`, else brake; the flag overrides the model).
    #[arg(long, value_parser = safe_parser())]
    pub safe: Option<SafeBehaviour>,
    /// How long a loop tick waits for its setpoint (ms). The default lets the simulated robot
    /// wait for the sequence node as a one-process run does; a tick whose setpoint takes longer
    /// holds the previous one (a one-tick communication delay, counted in `loop.json`).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = GRACE_MS.parser())]
    pub grace_ms: f64,
    /// Tick the loop on each setpoint instead of its clock (latency benchmarks); not with
    /// `--grace-ms`, which only a clock-triggered loop uses (`--spin` then reaches the
    /// sequence node only).
    #[arg(long, conflicts_with = "grace_ms")]
    pub on_message: bool,
    #[command(flatten)]
    #[allow(missing_docs)]
    pub tuning: TuningArgs,
    /// No progress messages.
    #[arg(long)]
    pub quiet: bool,
}

/// A loaded scenario with its deployment section.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The scenario.
    pub scenario: AnyScenario,
    /// The model's `deployment:` section, if any.
    pub deployment: Option<easc_model::Deployment>,
    /// Folder of the model file (relative paths of the deployment resolve against it).
    pub dir: Option<PathBuf>,
    /// Loop ticks per sequence tick (the model's `rates.sequence`; 1 for a paper scenario).
    pub sequence_divider: u32,
    /// The model's `runtime:` section as the loop node applies it (the default policy for a
    /// paper scenario).
    pub policy: RuntimePolicy,
    /// The model gives `runtime.watchdog` (else `policy.watchdog_s` is the default).
    pub watchdog_given: bool,
}

/// Load what `ScenarioArgs` names, with overrides applied.
pub fn load(args: &ScenarioArgs) -> Result<Loaded> {
    let mut loaded = match (&args.model, &args.paper) {
        (Some(_), Some(_)) | (None, None) => {
            return Err(NetError::InvalidOption {
                name: "model",
                value: format!("{:?} / --paper {:?}", args.model, args.paper),
                expected: "either a model file or --paper ideal|friction|adapted",
            })
        }
        (Some(path), None) => {
            let m = easc_model::load_path(path).map_err(|d| NetError::Model {
                path: path.clone(),
                message: d.to_string(),
            })?;
            Loaded {
                policy: easc_model::runtime_policy(&m),
                watchdog_given: m.runtime.is_some_and(|r| r.watchdog_timeout.is_some()),
                scenario: m.scenario,
                deployment: m.deployment,
                dir: m.dir,
                sequence_divider: m.rates.ratio(),
            }
        }
        (None, Some(name)) => Loaded {
            scenario: AnyScenario::D1(ScenarioConfig::paper(paper_by_name(name)?)),
            deployment: None,
            dir: None,
            sequence_divider: 1,
            policy: RuntimePolicy::default(),
            watchdog_given: false,
        },
    };
    easc_core::with_scenario!(&mut loaded.scenario, cfg => {
        if let Some(p) = args.period { cfg.rates.set_loop_period(p); }
        if let Some(d) = args.duration { cfg.duration = d; }
    });
    Ok(loaded)
}

/// A paper scenario by name.
pub fn paper_by_name(name: &str) -> Result<PaperScenario> {
    PaperScenario::parse(name).ok_or_else(|| NetError::InvalidOption {
        name: "paper",
        value: name.to_string(),
        expected: "ideal, friction or adapted",
    })
}

fn keys(net: &NetArgs, l: &Loaded) -> Result<Keys> {
    match (&net.robot, &l.deployment) {
        (Some(r), _) => Keys::new(&format!("easc/{r}")),
        (None, Some(d)) if !d.key_prefix.is_empty() => Keys::new(&d.key_prefix),
        _ => Keys::new("easc/cart"),
    }
}

/// The link's limits: a flag, else the model's `deployment.limits`, else the default; the
/// budget quantum's default follows from the model ([`model_max_budget`]).
fn limits(net: &NetArgs, l: &Loaded) -> Limits {
    let d = Limits::default();
    let model = l.deployment.as_ref().map(|d| d.limits);
    Limits {
        max_position: net.tuning.max_position.unwrap_or(d.max_position),
        max_budget: net
            .tuning
            .max_budget
            .or(model.as_ref().and_then(|m| m.max_budget_per_tick))
            .unwrap_or_else(|| model_max_budget(l).max(d.max_budget)),
        max_force: net
            .tuning
            .max_force
            .or(model.as_ref().and_then(|m| m.max_force))
            .unwrap_or(d.max_force),
        max_velocity: net.tuning.max_velocity.unwrap_or(d.max_velocity),
        max_unpaid: d.max_unpaid,
    }
}

/// The nominal runs of longer models are not simulated for the budget limit (0.2 s of
/// computing at ~20 ns per tick).
const MAX_BUDGET_RUN_TICKS: u64 = 10_000_000;

/// The largest budget quantum a link of this model must pass: twice the largest per-tick
/// budget of the model's nominal run (the in-process host of its stack at its sequence rate;
/// the robot of a real run deviates from the model, the margin covers that), 0 when the run
/// is longer than [`MAX_BUDGET_RUN_TICKS`] or cannot be built (the nodes then report the
/// model's error themselves). Both nodes compute the same figure from the same model.
fn model_max_budget(l: &Loaded) -> f64 {
    fn largest<const N: usize>(cfg: &easc_core::ScenarioConfig<N>, divider: u32) -> f64 {
        if (cfg.duration / cfg.rates.loop_period).round() >= MAX_BUDGET_RUN_TICKS as f64 {
            return 0.0;
        }
        let run = easc_mujoco::host_stack!(cfg, S => {
            easc_core::stack::system::<N, S>(cfg, divider).and_then(|mut sys| {
                let mut top = 0.0f64;
                sys.run_with(|r| {
                    top = top.max(r.dh_budget.abs());
                    std::ops::ControlFlow::Continue(())
                })
                .map(|_| top)
            })
        });
        run.map_or(0.0, |top: f64| 2.0 * top)
    }
    easc_core::with_scenario!(&l.scenario, cfg => largest(cfg, l.sequence_divider))
}

fn net_options(role: net::Role, net: &NetArgs, l: &Loaded) -> Result<NetOptions> {
    let credentials = match (&net.user, &net.password_file, &net.users_file) {
        (Some(user), Some(pw), Some(users)) => Some(Credentials {
            user: user.clone(),
            password: net::read_password(pw)?,
            users_file: users.clone(),
            acl: !net.no_acl,
        }),
        _ => None,
    };
    let mut o = NetOptions {
        listen: net.listen.clone(),
        connect: net.connect.clone(),
        zenoh_config: net.zenoh_config.clone(),
        credentials,
        low_latency: net.tuning.low_latency,
        insecure: net.insecure,
    };
    if let Some(d) = &l.deployment {
        // the deployment's endpoints are the loop node's: it listens there, the sequence
        // connects there
        let given = if role == net::Role::Loop {
            &mut o.listen
        } else {
            &mut o.connect
        };
        if given.is_empty() && !d.endpoints.is_empty() {
            *given = d.endpoints.clone();
        }
        if o.zenoh_config.is_none() {
            o.zenoh_config = d.config_file.as_ref().map(|p| match &l.dir {
                Some(dir) if p.is_relative() => dir.join(p),
                _ => p.clone(),
            });
        }
    }
    Ok(o)
}

/// Zenoh's receive runtime with one worker thread instead of two, unless `ZENOH_RUNTIME` is set:
/// a node has one link, and with two workers every message made Tokio wake the idle one to
/// steal work (several futex wake-ups per message; the median round trip of
/// `bench/net_latency.sh` went from about 220 µs to 75–145 µs under the same load). Called
/// before the first Zenoh session of the process exists, which reads the variable.
fn one_receive_thread() {
    if std::env::var_os(ZENOH_RUNTIME).is_none() {
        // the serve commands call this first, before any Zenoh thread is started
        std::env::set_var(ZENOH_RUNTIME, "(rx: (worker_threads: 1))");
    }
}

/// What a serve command sets up before its Zenoh session: one receive thread, and the opt-in
/// CPU affinity, CPU latency and real-time settings. The guard holds the CPU latency request.
fn tune(net: &NetArgs) -> Result<Option<crate::tuning::CpuLatencyGuard>> {
    // authentication options mean nothing without the user they authenticate
    if net.user.is_none() {
        let given = [
            (
                "password-file",
                net.password_file.as_ref().map(|p| p.display().to_string()),
            ),
            (
                "users-file",
                net.users_file.as_ref().map(|p| p.display().to_string()),
            ),
            ("no-acl", net.no_acl.then(|| "given".to_string())),
        ];
        if let Some((name, value)) = given.into_iter().find_map(|(n, v)| Some((n, v?))) {
            return Err(NetError::InvalidOption {
                name,
                value,
                expected: "--user <name> with --password-file and --users-file (authentication options are unused without --user)",
            });
        }
    }
    one_receive_thread();
    let net = &net.tuning;
    if net.spin && net.realtime.is_some() && net.cpus.len() == 1 {
        return Err(NetError::InvalidOption {
            name: "spin",
            value: format!("with --realtime on the single CPU {}", net.cpus[0]),
            expected: "--spin without --realtime, or more than one --cpu",
        });
    }
    if !net.cpus.is_empty() {
        crate::tuning::pin_to_cpus(&net.cpus)?;
    }
    if let Some(p) = net.realtime {
        crate::tuning::set_realtime(p)?;
    }
    net.cpu_latency_us
        .map(crate::tuning::hold_cpu_latency)
        .transpose()
}

const ZENOH_RUNTIME: &str = "ZENOH_RUNTIME";

fn report_error(e: &NetError) -> i32 {
    eprintln!("easc: error [{}]: {e}", e.kind());
    1
}

/// `serve` (either node).
pub fn serve(args: &ServeArgs) -> i32 {
    match &args.role {
        ServeRole::Sequence(a) => serve_sequence(a),
        ServeRole::Loop(a) => serve_loop(a),
    }
}

/// `serve sequence`: run the EaSC node to the end of the plan; exit code 0 on success.
pub fn serve_sequence(args: &SequenceArgs) -> i32 {
    match serve_sequence_impl(args) {
        Ok(()) => 0,
        Err(e) => report_error(&e),
    }
}

fn serve_sequence_impl(args: &SequenceArgs) -> Result<()> {
    let _tuning = tune(&args.net)?;
    let l = load(&args.scenario)?;
    // outputs that cannot be written are refused before the run, not after it
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out)
            .map_err(|e| NetError::io(format!("--out {}", out.display()), e))?;
    }
    report_folder(args.report.as_deref())?;
    let mut opt = SequenceOptions::new(keys(&args.net, &l)?);
    opt.net = net_options(net::Role::Sequence, &args.net, &l)?;
    opt.limits = limits(&args.net, &l);
    opt.epoch = args.epoch;
    opt.sequence_divider = l.sequence_divider;
    if !(args.start_timeout_s.is_finite() && args.start_timeout_s > 0.0) {
        return Err(NetError::InvalidOption {
            name: "start-timeout-s",
            value: args.start_timeout_s.to_string(),
            expected: "a time > 0 [s]",
        });
    }
    opt.start_timeout = Duration::from_secs_f64(args.start_timeout_s);
    opt.stop = Some(stop_on_signals()?);
    opt.pace = args.pace_us.map(Duration::from_micros);
    opt.pipelined = args.pipelined;
    opt.silence_timeout = Duration::from_millis(args.silence_timeout_ms);
    opt.quiet = args.net.quiet;
    opt.spin = args.net.tuning.spin;
    easc_core::with_scenario!(&l.scenario, cfg => {
        let rep = run_sequence(cfg, &opt)?;
        let mut rt: Vec<f64> = rep.round_trips.clone();
        rt.sort_by(f64::total_cmp);
        let q = |p: f64| rt.get(((rt.len() as f64 - 1.0) * p).round() as usize).copied().unwrap_or(0.0);
        let mut d = rep.to_json();
        d["round_trip_us"] = serde_json::json!({
            "p50": q(0.5) * 1e6, "p99": q(0.99) * 1e6, "p999": q(0.999) * 1e6,
            "max": q(1.0) * 1e6, "count": rt.len(),
        });
        if let Some(p) = &args.report {
            output::write_json(p, &d)?;
        }
        if let Some(out) = &args.out {
            std::fs::create_dir_all(out).map_err(|e| NetError::io(out, e))?;
            output::write_csv(&out.join("timeseries.csv"), &rep.trace)?;
            output::write_json(&out.join("summary.json"), &output::summary_json(cfg, &rep.summary, d))?;
        }
        if !opt.quiet {
            eprintln!(
                "easc sequence: {} ticks, budget sent {:.6} J, loop credited = sent: {}, late reports {}",
                rep.trace.len(),
                rep.summary.budget_sent,
                rep.loop_ledger.1 == rep.sent_credit_aj && rep.loop_ledger.2 == rep.sent_debit_aj,
                rep.late_reports
            );
        }
        if rep.interrupted {
            return Err(NetError::Interrupted {
                what: "sequence node",
                ticks: rep.trace.len() as u64,
            });
        }
    });
    Ok(())
}

/// Create the folder a `--report` file goes into, so a report that cannot be written is
/// refused before the run (the error names the path).
fn report_folder(report: Option<&Path>) -> Result<()> {
    let Some(p) = report else { return Ok(()) };
    match p.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .map_err(|e| NetError::io(format!("--report {}", p.display()), e)),
        _ => Ok(()),
    }
}

/// A flag that SIGTERM and SIGINT set (signal-hook's flag registration): the node stops at
/// its next tick and writes its report and outputs.
fn stop_on_signals() -> Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
        signal_hook::flag::register(sig, stop.clone())
            .map_err(|e| NetError::io("signal handler", e))?;
    }
    Ok(stop)
}

/// `serve loop`: run the loop node until the plan ends (`--exit-on-end`) or `--max-seconds`.
pub fn serve_loop(args: &LoopArgs) -> i32 {
    match serve_loop_impl(args) {
        Ok(()) => 0,
        Err(e) => report_error(&e),
    }
}

fn serve_loop_impl(args: &LoopArgs) -> Result<()> {
    let _tuning = tune(&args.net)?;
    let l = load(&args.scenario)?;
    report_folder(args.report.as_deref())?;
    let mut opt = LoopOptions::new(keys(&args.net, &l)?);
    opt.net = net_options(net::Role::Loop, &args.net, &l)?;
    opt.limits = limits(&args.net, &l);
    // the model's runtime section unless a flag overrides it
    let watchdog_s = args.watchdog_ms.map_or(l.policy.watchdog_s, |ms| ms / 1e3);
    let period = easc_core::with_scenario!(&l.scenario, cfg => cfg.rates.loop_period);
    // setpoints arrive once per sequence period (a burst of `sequence_divider`): at least two
    // of them, the executor's rule (RuntimePolicy::watchdog_covers), named by where the value
    // came from
    let ns = |s: f64| (s * 1e9).round() as u64;
    if !easc_core::limits::WATCHDOG.contains(watchdog_s)
        || !easc_core::policy::RuntimePolicy::watchdog_covers(
            ns(watchdog_s),
            ns(period),
            l.sequence_divider,
        )
    {
        return Err(NetError::InvalidOption {
            name: if args.watchdog_ms.is_some() {
                "watchdog-ms"
            } else {
                "runtime.watchdog"
            },
            value: format!("{} ms", watchdog_s * 1e3),
            expected:
                "a time in (0, 60000] ms and at least two sequence periods (divider x loop period)",
        });
    }
    opt.watchdog = Duration::from_secs_f64(watchdog_s);
    opt.safe_behaviour = args.safe.unwrap_or(l.policy.safe_behaviour);
    opt.sequence_divider = l.sequence_divider;
    let grace = args.grace_ms.map_or(period / 2.0, |g| g / 1e3);
    if !(grace.is_finite() && grace >= 0.0) {
        return Err(NetError::InvalidOption {
            name: "grace-ms",
            value: format!("{:?}", args.grace_ms),
            expected: "a time >= 0 [ms]",
        });
    }
    opt.grace = Duration::from_secs_f64(grace);
    opt.exit_on_end = args.exit_on_end;
    opt.max_duration = args.max_seconds.map(Duration::from_secs_f64); // in MAX_SECONDS
    opt.trigger = if args.on_message {
        Trigger::Message
    } else {
        Trigger::Clock
    };
    opt.quiet = args.net.quiet;
    opt.spin = args.net.tuning.spin;
    if !(args.wait_timeout_s.is_finite() && args.wait_timeout_s >= 0.0) {
        return Err(NetError::InvalidOption {
            name: "wait-timeout-s",
            value: args.wait_timeout_s.to_string(),
            expected: "a time >= 0 [s] (0: wait for ever)",
        });
    }
    opt.wait_timeout =
        (args.wait_timeout_s > 0.0).then(|| Duration::from_secs_f64(args.wait_timeout_s));
    opt.stop = Some(stop_on_signals()?);
    let rep = easc_core::with_scenario!(&l.scenario, cfg => run_loop(cfg, &opt)?);
    if let Some(p) = &args.report {
        output::write_json(p, &rep.to_json())?;
    }
    if !opt.quiet {
        eprintln!(
            "easc loop: {} ticks, {} accepted, {} rejected, {} ignored, watchdog trips {}, E_tank {:.6} J",
            rep.ticks,
            rep.ledger.accepted,
            rep.ledger.rejected(),
            rep.ledger.ignored,
            rep.watchdog_trips,
            rep.e_tank
        );
    }
    if rep.interrupted {
        return Err(NetError::Interrupted {
            what: "loop node",
            ticks: rep.ticks,
        });
    }
    Ok(())
}

/// Two free TCP ports on loopback (bound and released; a race with other programs is possible
/// but harmless on a test machine).
pub fn free_ports() -> Result<(u16, u16)> {
    let a =
        std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| NetError::io("127.0.0.1:0", e))?;
    let b =
        std::net::TcpListener::bind("127.0.0.1:0").map_err(|e| NetError::io("127.0.0.1:0", e))?;
    let pa = a.local_addr().map_err(|e| NetError::io("port", e))?.port();
    let pb = b.local_addr().map_err(|e| NetError::io("port", e))?.port();
    Ok((pa, pb))
}

/// Write `secrets/` with fresh passwords for `sequence`, `loop` and `monitor` and the users
/// file; returns the folder. Files are readable by the owner only.
pub fn write_secrets(dir: &Path) -> Result<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let s = dir.join("secrets");
    std::fs::create_dir_all(&s).map_err(|e| NetError::io(&s, e))?;
    let _ = std::fs::set_permissions(&s, std::fs::Permissions::from_mode(0o700));
    let mut users = String::new();
    for user in ["sequence", "loop", "monitor"] {
        let pw = net::random_secret()?;
        let p = s.join(format!("{user}.password"));
        std::fs::write(&p, format!("{pw}\n")).map_err(|e| NetError::io(&p, e))?;
        let _ = std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600));
        users.push_str(&format!("{user}:{pw}\n"));
    }
    let p = s.join("users.txt");
    std::fs::write(&p, users).map_err(|e| NetError::io(&p, e))?;
    let _ = std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600));
    Ok(s)
}

fn scenario_argv(s: &ScenarioArgs) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(m) = &s.model {
        v.push(m.display().to_string());
    }
    if let Some(p) = &s.paper {
        v.extend(["--paper".to_string(), p.clone()]);
    }
    // `--flag=value`: a value is never read as a flag
    if let Some(p) = s.period {
        v.push(format!("--period={p}"));
    }
    if let Some(d) = s.duration {
        v.push(format!("--duration={d}"));
    }
    v
}

fn wait_child(c: &mut Child, timeout: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(s)) = c.try_wait() {
            return Some(s);
        }
        if t0.elapsed() > timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Wait until `first` exits or `limit` passes, or `other` exits with an error first. Returns the
/// exit of `first` (None: still running) and that of `other` if it ended.
fn wait_first(
    first: &mut Child,
    other: &mut Child,
    limit: Duration,
) -> (
    Option<std::process::ExitStatus>,
    Option<std::process::ExitStatus>,
) {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(s)) = first.try_wait() {
            return (Some(s), None);
        }
        if let Ok(Some(o)) = other.try_wait() {
            if !o.success() {
                return (None, Some(o));
            }
        }
        if t0.elapsed() > limit {
            return (None, None);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The line `launch` prints on stdout for each node it starts (documented in
/// docs/distributed.md, "Monitoring"): a JSON object with `"easc_launch": "node"`, the `role`,
/// the endpoints it listens on (`listen`; the secured sequence node listens nowhere), its key
/// prefix, liveliness token (`alive`), status key, the keys of the state, setpoints and events,
/// and with `--secure` the monitor's `user` and `password_file` (else `null`).
pub fn endpoint_line(
    role: net::Role,
    listen: &[String],
    keys: &Keys,
    monitor_password: Option<&Path>,
) -> String {
    serde_json::json!({
        "easc_launch": "node",
        "role": role.user(),
        "listen": listen,
        "key_prefix": keys.prefix,
        "alive": keys.alive(role),
        "status": keys.status(role),
        "state": keys.up,
        "setpoints": keys.down,
        "events": keys.events,
        "user": monitor_password.map(|_| net::Role::Monitor.user()),
        "password_file": monitor_password.map(|p| p.display().to_string()),
    })
    .to_string()
}

/// `launch`: start `serve loop` and `serve sequence` as two processes on loopback, wait for the
/// plan to finish, stop both, and leave `timeseries.csv` + `summary.json` (as `easc run`
/// writes them) and `loop.json` in `--out`.
pub fn launch(args: &LaunchArgs) -> i32 {
    match launch_impl(args) {
        Ok(()) => 0,
        Err(e) => report_error(&e),
    }
}

/// The loop node's watchdog under `launch` when neither `--watchdog-ms` nor the model gives one
/// [ms]: two processes on one (possibly loaded) machine need more slack than one.
pub const LAUNCH_WATCHDOG_MS: f64 = 200.0;

fn launch_impl(args: &LaunchArgs) -> Result<()> {
    let l = load(&args.scenario)?; // fail early, before any process starts
    let duration = easc_core::with_scenario!(&l.scenario, cfg => cfg.duration);
    // how long the run may take: 4 x the plan + a minute (bounded: a model's duration is)
    let limit = Duration::try_from_secs_f64(duration * 4.0 + 60.0)
        .ok()
        .filter(|d| MAX_SECONDS.contains(d.as_secs_f64()))
        .ok_or(NetError::InvalidOption {
            name: "duration",
            value: duration.to_string(),
            expected: "a duration in (0, 86400] s",
        })?;
    let dir = output::begin(&args.out, args.force)?;
    let out = dir.path().to_path_buf();
    let exe = match &args.exe {
        Some(e) => e.clone(),
        None => std::env::current_exe().map_err(|e| NetError::io("current executable", e))?,
    };
    let (pl, ps) = match args.base_port {
        Some(p) => (
            p,
            p.checked_add(1).ok_or(NetError::InvalidOption {
                name: "base-port",
                value: p.to_string(),
                expected: "a port in 1..=65534 (the sequence node takes base-port + 1)",
            })?,
        ),
        None => free_ports()?,
    };
    let ep = |p: u16| format!("tcp/127.0.0.1:{p}");
    let mut common = Vec::new();
    if let Some(r) = &args.robot {
        common.extend(["--robot".to_string(), r.clone()]);
    }
    if args.quiet {
        common.push("--quiet".to_string());
    }
    let tuning = args.tuning.argv();
    let secrets = if args.secure {
        let s = write_secrets(&out)?;
        // a monitor needs its password while the run goes, before the folder is moved into place
        eprintln!(
            "easc launch: credentials in {} (moved to {} when the run ends)",
            s.display(),
            args.out.join("secrets").display()
        );
        Some(s)
    } else {
        None
    };
    let creds = |user: &str| -> Vec<String> {
        match &secrets {
            None => vec![],
            Some(s) => vec![
                "--user".into(),
                user.into(),
                "--password-file".into(),
                s.join(format!("{user}.password")).display().to_string(),
                "--users-file".into(),
                s.join("users.txt").display().to_string(),
            ],
        }
    };
    let spawn = |role: &'static str, extra: Vec<String>| -> Result<Child> {
        let mut c = Command::new(&exe);
        c.args(&args.exe_args)
            .arg("serve")
            .arg(role)
            .args(scenario_argv(&args.scenario))
            .args(&common)
            .args(
                tuning
                    .iter()
                    // `--on-message` loops never poll: `--spin` is the sequence node's then
                    .filter(|a| role == "sequence" || !args.on_message || *a != "--spin"),
            )
            .args(extra);
        c.stdin(Stdio::null());
        c.spawn().map_err(|e| NetError::Child {
            role,
            message: format!("cannot start {}: {e}", exe.display()),
        })
    };
    let mut lp = spawn(
        "loop",
        [
            vec![
                "--listen".into(),
                ep(pl),
                "--exit-on-end".into(),
                format!("--max-seconds={}", limit.as_secs_f64()),
                "--wait-timeout-s=30".into(),
                "--report".into(),
                out.join("loop.json").display().to_string(),
            ],
            // without the flags the loop node reads the model's runtime section itself (its
            // errors then name `runtime.watchdog`); launch's own default watchdog applies only
            // where neither the flag nor the model gives one
            match (args.watchdog_ms, l.watchdog_given) {
                (Some(ms), _) => vec![format!("--watchdog-ms={ms}")],
                (None, true) => vec![],
                (None, false) => vec![format!("--watchdog-ms={LAUNCH_WATCHDOG_MS}")],
            },
            args.safe
                .map(|b| vec![format!("--safe={}", safe_flag(b))])
                .unwrap_or_default(),
            if args.on_message {
                vec!["--on-message".into()]
            } else {
                vec![format!("--grace-ms={}", args.grace_ms)]
            },
            creds("loop"),
        ]
        .concat(),
    )?;
    let mut sp = match spawn(
        "sequence",
        [
            // with credentials the sequence node listens nowhere (see `net::config_json`)
            if args.secure {
                vec![]
            } else {
                vec!["--listen".into(), ep(ps)]
            },
            vec![
                "--connect".into(),
                ep(pl),
                "--out".into(),
                out.display().to_string(),
            ],
            creds("sequence"),
        ]
        .concat(),
    ) {
        Ok(c) => c,
        Err(e) => {
            let _ = lp.kill();
            let _ = lp.wait();
            return Err(e);
        }
    };
    // where a monitor connects, and what it finds there: one JSON line per node on stdout
    let keys = keys(
        &NetArgs {
            robot: args.robot.clone(),
            ..NetArgs::default()
        },
        &l,
    )?;
    let monitor_password = secrets.as_ref().map(|s| s.join("monitor.password"));
    for (role, listen) in [
        (net::Role::Loop, vec![ep(pl)]),
        (
            net::Role::Sequence,
            if args.secure { vec![] } else { vec![ep(ps)] },
        ),
    ] {
        println!(
            "{}",
            endpoint_line(role, &listen, &keys, monitor_password.as_deref())
        );
    }
    let _ = std::io::Write::flush(&mut std::io::stdout());
    // wait for the sequence; a loop that fails first stops the run at once
    let (seq_status, loop_early) = wait_first(&mut sp, &mut lp, limit);
    if seq_status.is_none() {
        let _ = sp.kill();
        let _ = sp.wait();
    }
    // the loop exits on the end-of-plan message; stop it if it does not (at once when the
    // sequence failed: no end of plan comes)
    let loop_status = match loop_early {
        Some(s) => Some(s),
        None => {
            let grace = if seq_status.is_some_and(|s| s.success()) {
                Duration::from_secs(10)
            } else {
                Duration::ZERO
            };
            wait_child(&mut lp, grace)
        }
    };
    if loop_status.is_none() {
        let _ = lp.kill();
        let _ = lp.wait();
    }
    match (seq_status, loop_status) {
        (Some(s), Some(l)) if s.success() && l.success() => {
            output::commit(dir)?;
            if !args.quiet {
                eprintln!("easc launch: outputs in {}", args.out.display());
            }
            Ok(())
        }
        (s, l) => Err(NetError::Child {
            // the child that failed (its own error is on stderr above)
            role: match (s, l) {
                (Some(s), _) if !s.success() => "sequence",
                (_, Some(l)) if !l.success() => "loop",
                (None, _) => "sequence",
                _ => "loop",
            },
            message: format!(
                "sequence exit {s:?}, loop exit {l:?} (None: stopped, after its time limit or because the other node failed)"
            ),
        }),
    }
}
