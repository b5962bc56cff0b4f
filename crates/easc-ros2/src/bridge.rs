//! The bridge: a host of the core's layers whose messages go to and come from DDS.
//!
//! Threads:
//!
//! - the **loop thread** (the caller's) ticks at the model's loop period on an absolute
//!   schedule. In-process it steps `easc_core::System` (both layers and the simulated physical
//!   system); with `--loop-only` it runs easc-zenoh's [`LoopHost`] — the loop node's control
//!   path without its network, so every setpoint and budget goes through the same guards as on
//!   a Zenoh link (easc-wire's decoding, [`Limits`] and budget ledger, then the loop layer's own
//!   range check and watchdog). Per tick it writes fixed-size `Copy` records ([`Out`]) into a
//!   preallocated lock-free ring (rtrb) and reads the accepted setpoints from another one: it
//!   allocates nothing, takes no lock and does no I/O (a full ring drops the record and counts
//!   it, the tick goes on);
//! - the **publisher thread** takes the records, encodes them with the message tables
//!   ([`crate::msg`]) and writes them with rustdds (which allocates, in this thread and its own);
//! - with `--loop-only`, the **reader thread** takes `easc_msgs/SetpointBudget` samples from
//!   rustdds, decodes them by the table (a wrong number of setpoints, a malformed message: refused
//!   and counted here) and hands the wire bytes of each to the loop thread.

use crate::dds::{Cdr, Node, Reader, Writer};
use crate::msg::{self, join_aj, split_aj, SETPOINT_BUDGET};
use easc_core::control::ControlLaw;
use easc_core::energy::to_joules;
use easc_core::plant::WallContact;
use easc_core::stack::Stack;
use easc_core::system::TickRecord;
use easc_core::{with_stack, ScenarioConfig};
use easc_runtime::record::cdr::{self, MsgDef, Put};
use easc_wire::{BudgetSender, Down, Limits, PortKind, Up, MAX_MESSAGE_LEN};
use easc_zenoh::loop_node::{stack_loop_host, LoopHost};
use easc_zenoh::{Keys, LoopOptions};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// What the bridge does and where.
#[derive(Debug, Clone)]
pub struct Options {
    /// DDS domain id.
    pub domain: u16,
    /// ROS 2 namespace of the topics (without slashes at the ends).
    pub namespace: String,
    /// History depth of every writer and reader.
    pub depth: i32,
    /// Host only the loop layer; setpoints and budgets come from ROS 2.
    pub loop_only: bool,
    /// Loop-only: stop after this long (`None`: until a signal or the end of the plan).
    pub max_seconds: Option<f64>,
    /// Loop-only: stop after the followed sender ended its plan.
    pub exit_on_end: bool,
    /// Loop-only: the watchdog time [s] (else the model's `runtime.watchdog`).
    pub watchdog_s: Option<f64>,
    /// Before the first tick, wait until this many subscribers match the `energy` topic.
    pub wait_subscribers: usize,
    /// How long to wait for them [s].
    pub wait_timeout_s: f64,
    /// Capacity of each hand-over ring (records).
    pub ring: usize,
    /// Set from outside to stop.
    pub stop: Arc<AtomicBool>,
    /// No progress messages.
    pub quiet: bool,
}

/// A failure of the bridge, with what and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeError(pub String);

impl std::fmt::Display for BridgeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for BridgeError {}

impl From<crate::dds::DdsError> for BridgeError {
    fn from(e: crate::dds::DdsError) -> Self {
        Self(e.0)
    }
}
impl From<easc_zenoh::NetError> for BridgeError {
    fn from(e: easc_zenoh::NetError) -> Self {
        Self(e.to_string())
    }
}
impl From<easc_core::Error> for BridgeError {
    fn from(e: easc_core::Error) -> Self {
        Self(e.to_string())
    }
}
impl From<easc_wire::WireError> for BridgeError {
    fn from(e: easc_wire::WireError) -> Self {
        Self(e.to_string())
    }
}

/// One loop tick as the topics `joint_states` and `energy` carry it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOut<const N: usize> {
    /// UNIX time of the tick [ns].
    pub stamp_ns: u64,
    /// Loop tick.
    pub tick: u64,
    /// Nominal time k·T [s].
    pub t: f64,
    /// Robot position [m].
    pub position: [f64; N],
    /// Robot velocity [m/s].
    pub velocity: [f64; N],
    /// Steering held over the next interval (force [N] or velocity [m/s]).
    pub steering: [f64; N],
    /// ΔH_budget booked this tick [J].
    pub dh_budget: f64,
    /// ΔH_budget booked this tick, exactly [aJ].
    pub budget_aj: i128,
    /// ΔH_ex [J].
    pub dh_ex: f64,
    /// E_tank after the tick [J].
    pub e_tank: f64,
    /// E_kin [J].
    pub e_kin: f64,
    /// E_pot [J].
    pub e_pot: f64,
    /// The passivity limiter scaled the steering down.
    pub limited: bool,
    /// Energy it withheld [J].
    pub withheld: f64,
    /// Battery account [J].
    pub battery: f64,
    /// The loop port's feedback Fb(k) (position [m] on a force port, momentum on a velocity port).
    pub feedback: [f64; N],
}

/// One event (`easc_msgs/Event`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventOut {
    /// UNIX time [ns].
    pub stamp_ns: u64,
    /// Loop tick.
    pub tick: u64,
    /// Time since the start [s].
    pub t: f64,
    /// `loop` or `sequence`.
    pub layer: &'static str,
    /// What happened: the detector's `fault`/`contact`, or `watchdog`, `refused`.
    pub kind: &'static str,
    /// The detector's magnitude; the refused count; the silent ticks of a watchdog trip.
    pub value: f64,
}

/// A record for the publisher thread.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum Out<const N: usize> {
    /// `joint_states` and `energy`.
    Tick(TickOut<N>),
    /// `events`.
    Event(EventOut),
    /// `setpoint_budget` (the in-process sequence layer's, as a ROS 2 sender would send it).
    Setpoint(u64, Down<N>),
}

/// One accepted message for the loop thread: easc-wire bytes.
#[derive(Clone, Copy)]
pub struct InMsg {
    bytes: [u8; MAX_MESSAGE_LEN],
    len: usize,
}

/// UNIX time [ns] (the vDSO clock: no system call, no allocation).
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// Encode one record by its table (in the publisher thread).
pub fn encode<const N: usize>(out: &Out<N>, buf: &mut Vec<u8>) -> Vec<(&'static str, Cdr)> {
    let mut res = Vec::with_capacity(2);
    let mut put =
        |topic: &'static str, def: &'static MsgDef, values: &[(&str, Put)]| match cdr::encode(
            buf, def, values,
        ) {
            Ok(()) => res.push((topic, Cdr(buf.clone()))),
            Err(e) => eprintln!("easc-ros2: {topic}: {}", e.0),
        };
    match out {
        Out::Tick(r) => {
            put(
                "joint_states",
                &msg::JOINT_STATE,
                &[
                    ("header", Put::Header(r.stamp_ns)),
                    ("name", Put::Names("dof", N)),
                    ("position", Put::F64s(&r.position)),
                    ("velocity", Put::F64s(&r.velocity)),
                    ("effort", Put::F64s(&r.steering)),
                ],
            );
            let (hi, lo) = split_aj(r.budget_aj);
            put(
                "energy",
                &msg::ENERGY,
                &[
                    ("header", Put::Header(r.stamp_ns)),
                    ("tick", Put::U64(r.tick)),
                    ("t", Put::F64(r.t)),
                    ("dof", Put::U32(N as u32)),
                    ("dh_budget", Put::F64(r.dh_budget)),
                    ("dh_budget_aj_high", Put::I64(hi)),
                    ("dh_budget_aj_low", Put::U64(lo)),
                    ("dh_ex", Put::F64(r.dh_ex)),
                    ("e_tank", Put::F64(r.e_tank)),
                    ("e_kin", Put::F64(r.e_kin)),
                    ("e_pot", Put::F64(r.e_pot)),
                    ("limit_active", Put::Bool(r.limited)),
                    ("energy_withheld", Put::F64(r.withheld)),
                    ("battery", Put::F64(r.battery)),
                    ("feedback", Put::F64s(&r.feedback)),
                ],
            );
        }
        Out::Event(e) => put(
            "events",
            &msg::EVENT,
            &[
                ("header", Put::Header(e.stamp_ns)),
                ("tick", Put::U64(e.tick)),
                ("t", Put::F64(e.t)),
                ("layer", Put::Str(e.layer)),
                ("kind", Put::Str(e.kind)),
                ("value", Put::F64(e.value)),
            ],
        ),
        Out::Setpoint(stamp, d) => {
            let (ch, cl) = split_aj(d.credit_total_aj);
            let (dh, dl) = split_aj(d.debit_total_aj);
            put(
                "setpoint_budget",
                &SETPOINT_BUDGET,
                &[
                    ("header", Put::Header(*stamp)),
                    ("epoch", Put::U64(d.epoch)),
                    ("seq", Put::U64(d.seq)),
                    ("tick", Put::U64(d.tick)),
                    ("end", Put::Bool(d.end)),
                    ("in_window", Put::Bool(d.in_window)),
                    ("setpoint", Put::F64s(&d.setpoint)),
                    ("dh_budget", Put::F64(d.dh_budget)),
                    ("credit_total_aj_high", Put::I64(ch)),
                    ("credit_total_aj_low", Put::U64(cl)),
                    ("debit_total_aj_high", Put::I64(dh)),
                    ("debit_total_aj_low", Put::U64(dl)),
                ],
            )
        }
    }
    res
}

/// Decode an `easc_msgs/SetpointBudget` into easc-wire's down message for a loop of `N`
/// degrees of freedom on `port`. A message of another dimension or a malformed one is an
/// error naming the field and the offset; nothing else is checked here (the loop host does).
pub fn decode_setpoint<const N: usize>(bytes: &[u8], port: PortKind) -> Result<Down<N>, String> {
    let e = |e: cdr::CdrError| e.0;
    let m = cdr::decode(bytes, &SETPOINT_BUDGET).map_err(e)?;
    let sp = m.f64s("setpoint", &[N]).map_err(e)?;
    let mut setpoint = [0.0; N];
    setpoint.copy_from_slice(&sp);
    Ok(Down {
        epoch: m.u64("epoch").map_err(e)?,
        seq: m.u64("seq").map_err(e)?,
        tick: m.u64("tick").map_err(e)?,
        end: m.bool("end").map_err(e)?,
        in_window: m.bool("in_window").map_err(e)?,
        port,
        setpoint,
        dh_budget: m.f64("dh_budget").map_err(e)?,
        credit_total_aj: join_aj(
            m.i64("credit_total_aj_high").map_err(e)?,
            m.u64("credit_total_aj_low").map_err(e)?,
        ),
        debit_total_aj: join_aj(
            m.i64("debit_total_aj_high").map_err(e)?,
            m.u64("debit_total_aj_low").map_err(e)?,
        ),
    })
}

/// What the DDS threads counted.
#[derive(Debug, Default)]
pub struct Counters {
    /// Records published.
    pub published: AtomicU64,
    /// Records the loop thread could not hand over (ring full).
    pub dropped: AtomicU64,
    /// Incoming messages refused before the loop host (wrong dimension, malformed CDR).
    pub refused: AtomicU64,
    /// Incoming messages the ring to the loop thread could not take.
    pub in_dropped: AtomicU64,
    /// Incoming messages handed to the loop host.
    pub received: AtomicU64,
}

fn publisher_thread<const N: usize>(
    mut rx: rtrb::Consumer<Out<N>>,
    writers: Vec<(&'static str, Writer)>,
    done: Arc<AtomicBool>,
    counters: Arc<Counters>,
) {
    let mut buf = Vec::with_capacity(4096);
    loop {
        match rx.pop() {
            Ok(out) => {
                for (topic, cdr) in encode(&out, &mut buf) {
                    if let Some((_, w)) = writers.iter().find(|(t, _)| *t == topic) {
                        match w.write(cdr, None) {
                            Ok(()) => {
                                counters.published.fetch_add(1, Ordering::Relaxed);
                            }
                            Err(e) => eprintln!("easc-ros2: writing {topic}: {e:?}"),
                        }
                    }
                }
            }
            Err(_) if done.load(Ordering::Acquire) => break,
            Err(_) => std::thread::sleep(Duration::from_micros(200)),
        }
    }
    // reliable delivery of what was written before the process ends
    for (_, w) in &writers {
        let _ = w.wait_for_acknowledgments(Duration::from_secs(2));
    }
}

fn reader_thread<const N: usize>(
    mut reader: Reader,
    mut tx: rtrb::Producer<InMsg>,
    port: PortKind,
    done: Arc<AtomicBool>,
    counters: Arc<Counters>,
    quiet: bool,
) {
    while !done.load(Ordering::Acquire) {
        match reader.take_next_sample() {
            Ok(Some(s)) => {
                let cdr = s.into_value();
                let r = decode_setpoint::<N>(&cdr.0, port)
                    .and_then(|d| in_msg(&d).map_err(|e| e.to_string()));
                match r {
                    Ok(m) => {
                        counters.received.fetch_add(1, Ordering::Relaxed);
                        if tx.push(m).is_err() {
                            counters.in_dropped.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    Err(e) => {
                        let k = counters.refused.fetch_add(1, Ordering::Relaxed) + 1;
                        if !quiet {
                            eprintln!("easc-ros2: setpoint_budget refused ({k} so far): {e}");
                        }
                    }
                }
            }
            Ok(None) => std::thread::sleep(Duration::from_micros(200)),
            Err(e) => {
                let k = counters.refused.fetch_add(1, Ordering::Relaxed) + 1;
                if !quiet {
                    eprintln!("easc-ros2: setpoint_budget unreadable ({k} so far): {e:?}");
                }
            }
        }
    }
}

/// The loop thread's clock: ticks on an absolute schedule `start + k·T`.
struct Pace {
    start: Instant,
    period: Duration,
    late: u64,
}

impl Pace {
    fn new(period_s: f64) -> Self {
        Self {
            start: Instant::now(),
            period: Duration::from_secs_f64(period_s),
            late: 0,
        }
    }
    fn wait(&mut self, k: u64) {
        let ns = (self.period.as_nanos() * k as u128).min(u64::MAX as u128) as u64;
        let due = self.start + Duration::from_nanos(ns);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        } else if now - due > self.period {
            self.late += 1;
        }
    }
}

/// Run the bridge for `cfg` (its stack, `divider` loop ticks per sequence tick, the model's
/// runtime `policy` and link `limits`). Returns the report (JSON).
pub fn run<const N: usize>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    policy: &easc_core::policy::RuntimePolicy,
    limits: Limits,
    opt: &Options,
) -> Result<Value, BridgeError> {
    with_stack!(cfg, S => run_stack::<N, S>(cfg, divider, policy, limits, opt))
}

fn run_stack<const N: usize, S: Stack<N>>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    policy: &easc_core::policy::RuntimePolicy,
    limits: Limits,
    opt: &Options,
) -> Result<Value, BridgeError> {
    if opt.ring < 2 {
        return Err(BridgeError(format!(
            "--ring {}: at least 2 records",
            opt.ring
        )));
    }
    let port = PortKind::of::<<S::Law as ControlLaw<N>>::Port, N>();
    let node = Node::new(opt.domain, &opt.namespace, opt.depth)?;
    let mut writers = Vec::new();
    for (topic, def) in [
        ("joint_states", &msg::JOINT_STATE),
        ("energy", &msg::ENERGY),
        ("events", &msg::EVENT),
    ] {
        writers.push((topic, node.writer(topic, def)?));
    }
    let reader = if opt.loop_only {
        Some(node.reader("setpoint_budget", &SETPOINT_BUDGET)?)
    } else {
        writers.push((
            "setpoint_budget",
            node.writer("setpoint_budget", &SETPOINT_BUDGET)?,
        ));
        None
    };
    if opt.wait_subscribers > 0 {
        use rustdds::{DataWriterStatus, StatusEvented};
        let until = Instant::now() + Duration::from_secs_f64(opt.wait_timeout_s);
        let energy = &writers[1].1;
        let mut matched = 0usize;
        while matched < opt.wait_subscribers {
            while let Some(st) = energy.try_recv_status() {
                if let DataWriterStatus::PublicationMatched { current, .. } = st {
                    matched = current.count().max(0) as usize;
                }
            }
            if matched >= opt.wait_subscribers {
                break;
            }
            if Instant::now() > until || opt.stop.load(Ordering::Relaxed) {
                return Err(BridgeError(format!(
                    "--wait-subscribers {}: {matched} matched the topic {} within {} s",
                    opt.wait_subscribers,
                    crate::dds::topic_name(&opt.namespace, "energy"),
                    opt.wait_timeout_s
                )));
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        // matching is not a handshake: the writer has seen the reader, the reader may not
        // have seen the writer yet (its first samples would be lost); give it that time
        std::thread::sleep(Duration::from_millis(300));
    }
    let counters = Arc::new(Counters::default());
    let done = Arc::new(AtomicBool::new(false));
    let (tx, rx) = rtrb::RingBuffer::<Out<N>>::new(opt.ring);
    let publisher = {
        let (done, counters) = (done.clone(), counters.clone());
        std::thread::Builder::new()
            .name("easc-ros2-pub".into())
            .spawn(move || publisher_thread(rx, writers, done, counters))
            .map_err(|e| BridgeError(format!("starting the publisher thread: {e}")))?
    };
    let in_done = Arc::new(AtomicBool::new(false));
    let result = match reader {
        None => in_process::<N, S>(cfg, divider, opt, tx, &counters),
        Some(reader) => {
            let (in_tx, in_rx) = rtrb::RingBuffer::<InMsg>::new(opt.ring);
            let reader_handle = {
                let (d, c, q) = (in_done.clone(), counters.clone(), opt.quiet);
                std::thread::Builder::new()
                    .name("easc-ros2-sub".into())
                    .spawn(move || reader_thread::<N>(reader, in_tx, port, d, c, q))
                    .map_err(|e| BridgeError(format!("starting the reader thread: {e}")))?
            };
            let r = loop_only::<N, S>(cfg, divider, policy, limits, opt, tx, in_rx, &counters);
            in_done.store(true, Ordering::Release);
            let _ = reader_handle.join();
            r
        }
    };
    done.store(true, Ordering::Release);
    let _ = publisher.join();
    let mut rep = result?;
    let c = &counters;
    rep["bridge"] = json!({
        "domain": opt.domain,
        "namespace": opt.namespace,
        "published": c.published.load(Ordering::Relaxed),
        "dropped": c.dropped.load(Ordering::Relaxed),
        "received": c.received.load(Ordering::Relaxed),
        "refused": c.refused.load(Ordering::Relaxed),
        "in_dropped": c.in_dropped.load(Ordering::Relaxed),
    });
    Ok(rep)
}

fn push<const N: usize>(tx: &mut rtrb::Producer<Out<N>>, out: Out<N>, c: &Counters) {
    if tx.push(out).is_err() {
        c.dropped.fetch_add(1, Ordering::Relaxed);
    }
}

fn tick_out<const N: usize>(stamp_ns: u64, tick: u64, period: f64) -> TickOut<N> {
    TickOut {
        stamp_ns,
        tick,
        t: tick as f64 * period,
        position: [0.0; N],
        velocity: [0.0; N],
        steering: [0.0; N],
        dh_budget: 0.0,
        budget_aj: 0,
        dh_ex: 0.0,
        e_tank: 0.0,
        e_kin: 0.0,
        e_pot: 0.0,
        limited: false,
        withheld: 0.0,
        battery: 0.0,
        feedback: [0.0; N],
    }
}

/// Both layers in-process (`easc_core::System`): one tick at a time, its records into the ring.
pub struct InProcess<const N: usize, S: Stack<N>> {
    sys: easc_core::stack::StackSystem<N, S>,
    sender: BudgetSender,
    rec: TickRecord<N>,
    /// The last tick's two messages (the core's, not the wire's).
    down: easc_core::layers::Down<N>,
    up: easc_core::layers::Up<N>,
    events_seen: usize,
    port: PortKind,
}

impl<const N: usize, S: Stack<N>> InProcess<N, S> {
    /// The stack `S` of `cfg`, its sequence layer every `divider` loop ticks.
    pub fn new(cfg: &ScenarioConfig<N>, divider: u32) -> Result<Self, BridgeError> {
        Ok(Self {
            sys: easc_core::stack::system::<N, S>(cfg, divider)?,
            sender: BudgetSender::new(unix_ns().max(1)),
            rec: TickRecord::default(),
            down: Default::default(),
            up: Default::default(),
            events_seen: 0,
            port: PortKind::of::<<S::Law as ControlLaw<N>>::Port, N>(),
        })
    }

    /// Ticks of the model's duration.
    pub fn total_ticks(&self) -> u64 {
        self.sys.total_ticks()
    }

    /// One tick; its records go into `tx`. Allocates nothing.
    pub fn tick(
        &mut self,
        tx: &mut rtrb::Producer<Out<N>>,
        c: &Counters,
    ) -> Result<(), BridgeError> {
        let sys = &mut self.sys;
        let k = sys.ticks();
        let period = sys.period();
        let total = sys.total_ticks();
        sys.step_messages(&mut self.rec, &mut self.down, &mut self.up)?;
        let rec = &self.rec;
        let stamp = unix_ns();
        let up = &self.up;
        let mut t = tick_out::<N>(stamp, k, period);
        t.position = rec.x;
        t.feedback = up.feedback;
        t.velocity = rec.v;
        t.steering = rec.f;
        t.dh_budget = up.dh_budget;
        t.budget_aj = up.budget_aj;
        t.dh_ex = up.dh_ex;
        t.e_tank = up.e_tank;
        t.e_kin = up.e_kin;
        t.e_pot = up.e_pot;
        t.limited = rec.limited;
        t.withheld = rec.withheld;
        t.battery = rec.battery;
        push(tx, Out::Tick(t), c);
        let d = &self.down;
        let mut w = Down::<N> {
            tick: d.tick,
            end: k + 1 == total,
            in_window: d.in_window,
            port: self.port,
            setpoint: d.setpoint,
            dh_budget: d.dh_budget,
            ..Down::default()
        };
        self.sender.stamp_down(&mut w)?;
        push(tx, Out::Setpoint(stamp, w), c);
        let events = sys.sequence_layer().detector().events().as_slice();
        for e in &events[self.events_seen..] {
            let ev = EventOut {
                stamp_ns: stamp,
                tick: (e.t / period).round() as u64,
                t: e.t,
                layer: "sequence",
                kind: e.kind.name(),
                value: e.magnitude,
            };
            push(tx, Out::Event(ev), c);
        }
        self.events_seen = events.len();
        Ok(())
    }

    fn report(&self, interrupted: bool, late: u64) -> Value {
        let tank = self.sys.loop_layer().tank().snapshot();
        json!({
            "mode": "in_process",
            "ticks": self.sys.ticks(),
            "total_ticks": self.sys.total_ticks(),
            "interrupted": interrupted,
            "late_ticks": late,
            "e_tank": self.sys.loop_layer().tank().level(),
            "tank": {
                "initial_aj": tank.initial_aj.to_string(),
                "credited_aj": tank.credited_aj.to_string(),
                "debited_aj": tank.debited_aj.to_string(),
            },
            "sent_credit_aj": self.sender.credit_total_aj().to_string(),
            "sent_debit_aj": self.sender.debit_total_aj().to_string(),
            "events": self.events_seen,
        })
    }
}

fn in_process<const N: usize, S: Stack<N>>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    opt: &Options,
    mut tx: rtrb::Producer<Out<N>>,
    c: &Counters,
) -> Result<Value, BridgeError> {
    let mut b = InProcess::<N, S>::new(cfg, divider)?;
    let mut pace = Pace::new(cfg.rates.loop_period);
    let mut interrupted = false;
    for k in 0..b.total_ticks() {
        pace.wait(k);
        if opt.stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        b.tick(&mut tx, c)?;
    }
    Ok(b.report(interrupted, pace.late))
}

/// The loop layer alone, fed from ROS 2 through the loop host's guards: one tick at a time.
pub struct LoopOnly<const N: usize, S: Stack<N>> {
    host: LoopHost<N, S::Law, S::Plant, Option<WallContact<N>>>,
    buf: [u8; MAX_MESSAGE_LEN],
    up: Up<N>,
    port: PortKind,
    period: f64,
    refused_seen: u64,
    was_safe: bool,
}

impl<const N: usize, S: Stack<N>> LoopOnly<N, S> {
    /// The loop host of stack `S` of `cfg` with the link `limits`, the watchdog `watchdog_s`
    /// (else the model's `policy`), `divider` loop ticks per sequence tick.
    pub fn new(
        cfg: &ScenarioConfig<N>,
        divider: u32,
        policy: &easc_core::policy::RuntimePolicy,
        limits: Limits,
        watchdog_s: Option<f64>,
        exit_on_end: bool,
        quiet: bool,
    ) -> Result<Self, BridgeError> {
        let period = cfg.rates.loop_period;
        let watchdog_s = watchdog_s.unwrap_or(policy.watchdog_s);
        let ns = |s: f64| (s * 1e9).round() as u64;
        if !easc_core::limits::WATCHDOG.contains(watchdog_s)
            || !easc_core::policy::RuntimePolicy::watchdog_covers(
                ns(watchdog_s),
                ns(period),
                divider,
            )
        {
            return Err(BridgeError(format!(
                "watchdog {} ms (--watchdog-ms or runtime.watchdog): expected (0, 60000] ms and at least two sequence periods (divider x loop period)",
                watchdog_s * 1e3
            )));
        }
        let mut lopt = LoopOptions::new(Keys::new("easc/ros2")?);
        lopt.limits = limits;
        lopt.watchdog = Duration::from_secs_f64(watchdog_s);
        lopt.safe_behaviour = policy.safe_behaviour;
        lopt.sequence_divider = divider;
        lopt.exit_on_end = exit_on_end;
        lopt.quiet = quiet;
        Ok(Self {
            host: stack_loop_host::<N, S>(cfg, &lopt, unix_ns().max(1))?,
            buf: [0; MAX_MESSAGE_LEN],
            up: Up::default(),
            port: PortKind::of::<<S::Law as ControlLaw<N>>::Port, N>(),
            period,
            refused_seen: 0,
            was_safe: false,
        })
    }

    /// One tick: the messages that arrived (from `rx`) go to the loop host, the host ticks,
    /// its records go into `tx`. `true` once the followed sender's plan ended (with
    /// `exit_on_end`). Allocates nothing (a refused message is logged on stderr, as the
    /// Zenoh loop node does, unless quiet).
    pub fn tick(
        &mut self,
        tx: &mut rtrb::Producer<Out<N>>,
        rx: &mut rtrb::Consumer<InMsg>,
        c: &Counters,
    ) -> Result<bool, BridgeError> {
        let host = &mut self.host;
        while let Ok(m) = rx.pop() {
            host.accept(&m.bytes[..m.len]);
        }
        let before = host.loop_layer().tank().snapshot().credited_aj;
        let n = host.tick(&mut self.buf)?;
        let up = &mut self.up;
        up.decode_on(&self.buf[..n], self.port)?;
        let lc = host.loop_layer();
        let stamp = unix_ns();
        let period = self.period;
        let mut t = tick_out::<N>(stamp, up.tick, period);
        t.position = up.position;
        t.feedback = host.last_up().feedback;
        t.velocity = up.velocity;
        t.steering = up.steering;
        t.budget_aj = lc.tank().snapshot().credited_aj - before;
        t.dh_budget = to_joules(t.budget_aj);
        t.dh_ex = up.dh_ex;
        t.e_tank = up.e_tank;
        t.e_kin = up.e_kin;
        t.e_pot = up.e_pot;
        t.limited = lc.last_limited().active;
        t.withheld = lc.last_limited().withheld;
        t.battery = lc.battery_charge();
        push(tx, Out::Tick(t), c);
        let ev = |kind, value| {
            Out::Event(EventOut {
                stamp_ns: stamp,
                tick: up.tick,
                t: up.tick as f64 * period,
                layer: "loop",
                kind,
                value,
            })
        };
        if up.watchdog && !self.was_safe {
            let silent = up.tick.saturating_sub(lc.last_delivery());
            push(tx, ev("watchdog", silent as f64), c);
        }
        self.was_safe = up.watchdog;
        let refused = c.refused.load(Ordering::Relaxed) + host.ledger().stats().rejected();
        if refused != self.refused_seen {
            self.refused_seen = refused;
            push(tx, ev("refused", refused as f64), c);
        }
        Ok(host.finished())
    }

    /// The loop host's report with the tank's exact totals.
    pub fn report(&self) -> Value {
        let mut rep = self.host.report().to_json();
        let tank = self.host.loop_layer().tank().snapshot();
        rep["mode"] = json!("loop_only");
        rep["tank_credited_aj"] = json!(tank.credited_aj.to_string());
        rep["tank_debited_aj"] = json!(tank.debited_aj.to_string());
        rep
    }
}

/// Encode a down message into the fixed hand-over record.
pub fn in_msg<const N: usize>(d: &Down<N>) -> Result<InMsg, easc_wire::WireError> {
    let mut m = InMsg {
        bytes: [0; MAX_MESSAGE_LEN],
        len: 0,
    };
    m.len = d.encode(&mut m.bytes)?;
    Ok(m)
}

#[allow(clippy::too_many_arguments)]
fn loop_only<const N: usize, S: Stack<N>>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    policy: &easc_core::policy::RuntimePolicy,
    limits: Limits,
    opt: &Options,
    mut tx: rtrb::Producer<Out<N>>,
    mut rx: rtrb::Consumer<InMsg>,
    c: &Counters,
) -> Result<Value, BridgeError> {
    let mut b = LoopOnly::<N, S>::new(
        cfg,
        divider,
        policy,
        limits,
        opt.watchdog_s,
        opt.exit_on_end,
        opt.quiet,
    )?;
    let period = cfg.rates.loop_period;
    let mut pace = Pace::new(period);
    let max_ticks = opt
        .max_seconds
        .map_or(u64::MAX, |s| (s / period).ceil() as u64);
    let mut interrupted = false;
    let mut k = 0u64;
    while k < max_ticks {
        pace.wait(k);
        if opt.stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        k += 1;
        if b.tick(&mut tx, &mut rx, c)? {
            break;
        }
    }
    let mut rep = b.report();
    rep["interrupted"] = json!(interrupted);
    rep["bridge_late_ticks"] = json!(pace.late);
    Ok(rep)
}
