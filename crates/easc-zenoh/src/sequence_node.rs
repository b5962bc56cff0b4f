//! The sequence node: the core's sequence layer (the EaSC: setpoint computing + energy
//! estimator + adaptation) of a scenario, at the model's sequence rate, driven by the loop's
//! state reports ([`SequenceHost`] is that control path without the network).
//!
//! The node starts from the first state report it receives (position and tank level; force and
//! energies are 0 while the loop is idle, exactly the feedback a one-process run starts from).
//! Then, for each of its ticks (one every `divider` loop ticks, the model's `rates.sequence`):
//! the layer computes the setpoints and budgets of the next `divider` loop ticks in one burst,
//! stamped in its [`BudgetSender`] (sequence number, running totals) and published for the
//! loop ticks after the report; the node waits for the reports that acknowledge them
//! (`applied_seq`, at or after each message's tick), one record per loop tick; the report of
//! the burst's last tick is the feedback of the next burst. If a setpoint misses its loop
//! tick, the loop holds the previous one for a tick and the plan runs one tick later (the
//! communication delay); reports that acknowledge nothing new are counted as `late_reports`.
//!
//! Every report of the loop is checked against this node's own accounting
//! ([`BudgetSender::verify`]): the loop never credited more than was sent, and exactly the
//! totals through the sequence number it acknowledges. After the last tick an end-of-plan
//! message (budget 0) is sent and the run's time series and summary (the core's
//! [`SummaryBuilder`]) are returned.

use crate::error::{NetError, Result};
use crate::net::{self, Keys, NetOptions, Role};
use crate::status::{event_json, EventList, NodeInfo, NodeState, Status, StatusCell};
use easc_core::control::ControlLaw;
use easc_core::layers::{Down as CoreDown, SequenceLayer, Up as CoreUp};
use easc_core::sequence::{EnergyEstimator, Estimator};
use easc_core::stack::{PaperStack, Stack, StackEstimator};
use easc_core::system::Components;
use easc_core::{ScenarioConfig, Summary, SummaryBuilder, TickRecord};
use easc_wire::{
    BudgetSender, Down, Limits, PortKind, ReportGuard, ReportStats, Up, MAX_MESSAGE_LEN,
};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// Options of the sequence node.
#[derive(Debug, Clone)]
pub struct SequenceOptions {
    /// Key expressions.
    pub keys: Keys,
    /// Endpoints and security.
    pub net: NetOptions,
    /// Range limits for what the loop reports.
    pub limits: Limits,
    /// Session id (default: UNIX time in ns, so a restarted node has a larger one).
    pub epoch: Option<u64>,
    /// Give up when the loop has been silent this long.
    pub silence_timeout: Duration,
    /// How long to wait for the first report.
    pub start_timeout: Duration,
    /// Send at most one setpoint per this interval (latency benchmarks; `None`: as soon as the
    /// acknowledgement arrives).
    pub pace: Option<Duration>,
    /// Streaming: tick on every state report without waiting for the one that acknowledges
    /// the last setpoint (the loop never waits; the communication delay is then whatever the
    /// round trip takes, in ticks).
    pub pipelined: bool,
    /// Stop after this many loop ticks (`None`: the scenario's duration).
    pub max_ticks: Option<u64>,
    /// Loop ticks per sequence tick (the model's `rates.sequence`): a burst of that many
    /// setpoints per sequence tick.
    pub sequence_divider: u32,
    /// Busy-poll for reports instead of sleeping in the channel.
    pub spin: bool,
    /// Another loop session's reports are accepted only after the followed one has been silent
    /// this long.
    pub takeover: Duration,
    /// Set from outside to stop the node (e.g. by SIGTERM/SIGINT): it sends the end of the plan
    /// and returns what it ran.
    pub stop: Option<Arc<AtomicBool>>,
    /// No messages on stderr.
    pub quiet: bool,
}

impl SequenceOptions {
    /// Defaults for a robot under `keys`.
    pub fn new(keys: Keys) -> Self {
        Self {
            keys,
            net: NetOptions::default(),
            limits: Limits::default(),
            epoch: None,
            silence_timeout: Duration::from_secs(5),
            start_timeout: Duration::from_secs(20),
            pace: None,
            max_ticks: None,
            sequence_divider: 1,
            pipelined: false,
            spin: false,
            takeover: Duration::from_millis(200),
            stop: None,
            quiet: false,
        }
    }
}

/// What the sequence node did.
#[derive(Debug, Clone)]
pub struct SequenceReport<const N: usize> {
    /// Session id.
    pub epoch: u64,
    /// One row per loop tick of the plan, as in a one-process run.
    pub trace: Vec<TickRecord<N>>,
    /// Figures of merit computed from `trace`.
    pub summary: Summary,
    /// Σ positive quanta sent (aJ).
    pub sent_credit_aj: i128,
    /// Σ |negative quanta| sent (aJ).
    pub sent_debit_aj: i128,
    /// What the loop reported last for this session: (highest seq, credited, debited) (aJ).
    pub loop_ledger: (Option<u64>, i128, i128),
    /// Loop reports received.
    pub reports: u64,
    /// Reports that did not yet acknowledge the latest setpoint (one-tick delays).
    pub late_reports: u64,
    /// Reports rejected (decode or range).
    pub rejected_reports: u64,
    /// Gaps in the loop's report numbering (lost up messages).
    pub lost_reports: u64,
    /// Round trips burst of setpoints → loop → report acknowledging its last (s), one per
    /// sequence tick.
    pub round_trips: Vec<f64>,
    /// Rejections the loop reported (its counter at the end).
    pub loop_rejected: u32,
    /// The report gate's counters, by kind.
    pub report_stats: ReportStats,
    /// Stopped from outside before the end of the plan.
    pub interrupted: bool,
}

impl<const N: usize> SequenceReport<N> {
    /// The distributed-run figures as JSON (attojoules as strings).
    pub fn to_json(&self) -> Value {
        json!({
            "role": "sequence",
            "epoch": self.epoch,
            "ticks": self.trace.len(),
            "sent_credit_aj": self.sent_credit_aj.to_string(),
            "sent_debit_aj": self.sent_debit_aj.to_string(),
            "loop_highest_seq": self.loop_ledger.0,
            "loop_credited_aj": self.loop_ledger.1.to_string(),
            "loop_debited_aj": self.loop_ledger.2.to_string(),
            "credited_equals_sent": self.loop_ledger.1 == self.sent_credit_aj && self.loop_ledger.2 == self.sent_debit_aj,
            "reports": self.reports,
            "late_reports": self.late_reports,
            "rejected_reports": self.rejected_reports,
            "rejected_reports_by_kind": {
                "decode": self.report_stats.decode,
                "range": self.report_stats.range,
                "session_busy": self.report_stats.session_busy,
                "seq_jump": self.report_stats.seq_jump,
                "ledger": self.report_stats.ledger,
            },
            "ignored_reports": self.report_stats.ignored,
            "loop_sessions_followed": self.report_stats.sessions,
            "interrupted": self.interrupted,
            "lost_reports": self.lost_reports,
            "loop_rejected": self.loop_rejected,
        })
    }
}

struct Link<'a, const N: usize> {
    sub: &'a zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    port: PortKind,
    guard: ReportGuard,
    up: Up<N>,
    last_loop: Option<(u64, u64)>,
    reports: u64,
    lost: u64,
    quiet: bool,
    spin: bool,
    counting: bool,
    start: Instant,
    period: f64,
    stop: Option<Arc<AtomicBool>>,
}

impl<const N: usize> Link<'_, N> {
    /// This node's clock for the report gate: loop periods elapsed plus setpoints sent (a loop
    /// ticks at most once per period on its clock, or once per setpoint on messages).
    fn now(&self, sender: &BudgetSender) -> u64 {
        (self.start.elapsed().as_secs_f64() / self.period) as u64 + sender.sent_messages()
    }

    fn stopped(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Next report that passes the gate, or `None` after `timeout` or when stopped.
    fn next(&mut self, timeout: Duration, sender: &BudgetSender) -> Result<Option<&Up<N>>> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.stopped() {
                return Ok(None);
            }
            // wake at least every 100 ms to look at the stop flag
            let until = deadline.min(Instant::now() + Duration::from_millis(100));
            let s = match crate::recv_until(self.sub, until, self.spin) {
                Ok(Some(s)) => s,
                Ok(None) if Instant::now() >= deadline => return Ok(None),
                Ok(None) => continue,
                Err(e) => return Err(NetError::zenoh("receive", e)),
            };
            let bytes = s.payload().to_bytes();
            let verdict = match self.up.decode_on(&bytes, self.port) {
                Err(e) => {
                    self.guard.count_invalid();
                    Err(e.to_string())
                }
                Ok(()) => {
                    let now = self.now(sender);
                    self.guard
                        .offer(now, &self.up, sender)
                        .map_err(|e| format!("{} ({})", e, e.kind()))
                }
            };
            if let Err(e) = verdict {
                let n = self.guard.stats().rejected() + self.guard.stats().ignored;
                if !self.quiet && (n <= 10 || n % 1000 == 0) {
                    eprintln!("easc sequence: state report #{n} not used: {e}");
                }
                continue;
            }
            self.reports += 1;
            match self.last_loop {
                Some((ep, seq))
                    if self.counting && ep == self.up.epoch && self.up.seq > seq + 1 =>
                {
                    self.lost += self.up.seq - seq - 1;
                    if !self.quiet {
                        eprintln!(
                            "easc sequence: state reports {}..{} of loop session {ep} missing",
                            seq + 1,
                            self.up.seq - 1
                        );
                    }
                }
                _ => {}
            }
            self.last_loop = Some((self.up.epoch, self.up.seq));
            return Ok(Some(&self.up));
        }
    }
}

/// The sequence node's control path without the network: the core's [`SequenceLayer`] (the
/// EaSC at the model's sequence rate), the link's [`BudgetSender`], and the run's records
/// and summary (the core's [`SummaryBuilder`]).
///
/// Every `divider` loop ticks the layer computes the setpoints and budgets of the next
/// `divider` loop ticks in one burst ([`next_burst`](Self::next_burst)), each a wire message
/// for its loop tick; the loop's state reports complete one record per message
/// ([`report`](Self::report)), and the report of the burst's last tick is the feedback of
/// the next burst — the order of [`easc_core::System::multi_rate`], so a run whose every
/// setpoint reached its tick is identical to the one-process run. Allocates nothing per
/// message or report (the records are reserved once, fallibly).
///
/// Generic over the energy estimator `M` (its robot model of either causality); the port it
/// runs is stamped on every message and required of every report, so a loop node of the
/// other causality is refused. The summary's final kinetic energy is the loop's report of its
/// robot's own (`robot_e_kin`), as [`easc_core::System`] takes it from its physical system.
pub struct SequenceHost<const N: usize, M: Estimator<N> = EnergyEstimator<N>> {
    layer: SequenceLayer<N, M>,
    sender: BudgetSender,
    port: PortKind,
    period: f64,
    total: u64,
    burst: Vec<(Down<N>, TickRecord<N>)>,
    filled: usize,
    trace: Vec<TickRecord<N>>,
    summary: SummaryBuilder<N>,
    down: CoreDown<N>,
    last: Option<Up<N>>,
    /// Watchdog trips of the loop seen in its reports.
    trips_seen: u64,
    /// The status a monitor queries, written on every report used.
    status: Arc<StatusCell>,
}

impl<const N: usize> SequenceHost<N> {
    /// The control path of `cfg` with a sequence tick every `divider` loop ticks, for session
    /// `epoch`, over the whole plan or its first `max_ticks` loop ticks; the scenario is
    /// validated (and the layers built) by [`Components`].
    pub fn new(
        cfg: &ScenarioConfig<N>,
        divider: u32,
        epoch: u64,
        max_ticks: Option<u64>,
    ) -> Result<Self> {
        stack_sequence_host::<N, PaperStack>(cfg, divider, epoch, max_ticks)
    }
}

/// The sequence host of stack `S` of `cfg` (its estimator, on the port of its law), built and
/// validated by [`Components`]; see [`SequenceHost::new`].
pub fn stack_sequence_host<const N: usize, S: Stack<N>>(
    cfg: &ScenarioConfig<N>,
    divider: u32,
    epoch: u64,
    max_ticks: Option<u64>,
) -> Result<SequenceHost<N, StackEstimator<N, S>>> {
    let c = Components::<N, S>::build(cfg)?;
    let layer = c.sequence_layer(cfg, divider)?;
    let total = (c.ticks as u64 + 1).min(max_ticks.unwrap_or(u64::MAX));
    SequenceHost::from_layer(
        layer,
        PortKind::of::<<S::Law as ControlLaw<N>>::Port, N>(),
        c.period,
        total,
        cfg.easc.setpoint_computing.goal_tolerance,
        epoch,
    )
}

impl<const N: usize, M: Estimator<N>> SequenceHost<N, M> {
    /// The control path of a sequence layer (built and validated by the caller at the loop
    /// period `period` [s]) whose estimator models a loop on `port`, over `total` loop ticks
    /// (tick 0 included) towards its plan's goal within `goal_tolerance` [m], for session
    /// `epoch`.
    pub fn from_layer(
        layer: SequenceLayer<N, M>,
        port: PortKind,
        period: f64,
        total: u64,
        goal_tolerance: f64,
        epoch: u64,
    ) -> Result<Self> {
        if epoch == 0 {
            return Err(NetError::InvalidOption {
                name: "epoch",
                value: "0".into(),
                expected: "a session id > 0",
            });
        }
        let divider = layer.divider();
        let trace = easc_core::memory::try_vec(total, || {
            format!("the sequence node's records of {total} ticks ({N} DOF)")
        })?;
        let mut burst = easc_core::memory::try_vec(divider as u64, || {
            format!("the sequence burst of {divider} setpoints")
        })?;
        burst.clear();
        let goal = *layer.controller().trajectory().goal();
        Ok(Self {
            layer,
            sender: BudgetSender::new(epoch),
            port,
            period,
            total,
            burst,
            filled: 0,
            trace,
            summary: SummaryBuilder::new(&goal, goal_tolerance),
            down: CoreDown::default(),
            last: None,
            trips_seen: 0,
            status: Arc::new(StatusCell::new()),
        })
    }

    /// Start from the loop's state (its report before the plan).
    pub fn start(&mut self, first: &Up<N>) {
        self.feedback(first, 0);
    }

    /// The layer's feedback: `up`, numbered `tick` on the layer's own clock (the plan's loop
    /// ticks from 0, as its down messages and the records are; the loop's clock ran before the
    /// plan began), so that the detector's window and its events' times are the plan's, as in
    /// a one-process run.
    fn feedback(&mut self, up: &Up<N>, tick: u64) {
        if up.watchdog && !self.last.is_some_and(|l| l.watchdog) {
            self.trips_seen += 1;
        }
        self.layer.feedback(&CoreUp {
            tick,
            feedback: up.law_position,
            position: up.law_position,
            steering: up.steering,
            dh_ex: up.dh_ex,
            e_kin: up.e_kin,
            e_pot: up.e_pot,
            e_tank: up.e_tank,
            // the tank less the energy the loop's limiter withheld unpaid, as the loop layer
            // computes it (the tank itself, bit for bit, when nothing was)
            e_balance: up.e_tank - easc_core::energy::to_joules(up.unpaid_aj),
            ..CoreUp::default()
        });
        self.last = Some(*up);
        let status = Status {
            state: if self.done() {
                NodeState::Finished
            } else {
                NodeState::Running
            },
            tick: up.tick,
            e_tank: up.e_tank,
            e_kin: up.e_kin,
            e_pot: up.e_pot,
            battery: None,
            limiter: None,
            watchdog_trips: self.trips_seen,
            credit_aj: self.sender.credit_total_aj(),
            debit_aj: self.sender.debit_total_aj(),
            events: EventList::from(self.layer.detector().events()),
        };
        self.status.write(&status);
    }

    /// The status a monitor sees (written on every report used), shared with the node's
    /// status queryable.
    pub fn status_cell(&self) -> Arc<StatusCell> {
        self.status.clone()
    }

    /// What does not change while the node runs, for its status document.
    pub fn node_info(&self, keys: &Keys) -> NodeInfo {
        NodeInfo {
            role: "sequence",
            session_id: self.sender.epoch(),
            key_prefix: keys.prefix.clone(),
            dof: N,
            port: self.port,
            period: self.period,
            passivity_floor: None,
        }
    }

    /// Every loop tick of the plan has its record.
    pub fn done(&self) -> bool {
        self.trace.len() as u64 == self.total
    }
    /// Every message of the current burst has its report.
    pub fn burst_done(&self) -> bool {
        self.filled == self.burst.len()
    }
    /// The messages of the current burst.
    pub fn messages(&self) -> impl Iterator<Item = &Down<N>> {
        self.burst.iter().map(|(d, _)| d)
    }
    /// Loop tick of the last report used (the next burst is for the ticks after it).
    pub fn loop_tick(&self) -> Option<u64> {
        self.last.map(|u| u.tick)
    }

    /// One sequence tick: the messages of the next `divider` loop ticks (fewer at the end of
    /// the plan), for the loop ticks after `loop_tick`, stamped by the sender. Returns how
    /// many.
    pub fn next_burst(&mut self, loop_tick: u64) -> Result<usize> {
        let n = (self.layer.divider() as u64).min(self.total - self.trace.len() as u64);
        self.burst.clear();
        self.filled = 0;
        for m in 0..n {
            self.layer.next(&mut self.down);
            let cd = &self.down;
            let mut d = Down::<N> {
                epoch: self.sender.epoch(),
                seq: 0,
                tick: loop_tick + 1 + m,
                end: false,
                in_window: cd.in_window,
                port: self.port,
                setpoint: cd.setpoint,
                // the EaSC's joules, which the sender rounds to `budget_aj` exactly
                dh_budget: cd.dh_budget,
                credit_total_aj: 0,
                debit_total_aj: 0,
            };
            self.sender.stamp_down(&mut d)?;
            let r = TickRecord {
                t: (self.trace.len() as u64 + m) as f64 * self.period,
                sp: cd.setpoint,
                x_model: cd.x_model,
                dh_budget: cd.dh_budget,
                rate: cd.rate,
                in_window: cd.in_window,
                ..TickRecord::default()
            };
            self.burst.push((d, r));
        }
        Ok(n as usize)
    }

    /// The end-of-plan message (budget 0, the last setpoint) for the loop tick after
    /// `loop_tick`.
    pub fn end_message(&mut self, loop_tick: u64) -> Result<Down<N>> {
        let mut d = Down::<N> {
            epoch: self.sender.epoch(),
            tick: loop_tick + 1,
            end: true,
            in_window: false,
            port: self.port,
            setpoint: self.down.setpoint,
            dh_budget: 0.0,
            ..Down::default()
        };
        self.sender.stamp_down(&mut d)?;
        self.burst.clear();
        self.filled = 0;
        self.burst.push((d, TickRecord::default()));
        Ok(d)
    }

    /// A state report (already through the report gate): it completes the records of the
    /// burst's messages it acknowledges (`pipelined`: the next one, acknowledged or not) and
    /// is the layer's feedback. Returns how many records it completed (0: a late report).
    pub fn report(&mut self, up: &Up<N>, pipelined: bool) -> usize {
        let mut used = 0;
        let epoch = self.sender.epoch();
        while self.filled < self.burst.len() {
            let (d, r) = &mut self.burst[self.filled];
            let end = d.end;
            // streaming: every report completes the next record, acknowledged or not
            let streamed = pipelined && !end;
            if !(streamed || acknowledges(epoch, up, d)) {
                break;
            }
            self.filled += 1;
            used += 1;
            if !end {
                r.x = up.position;
                r.v = up.velocity;
                r.f = up.steering;
                r.dh_ex = up.dh_ex;
                r.e_tank = up.e_tank;
                r.e_kin = up.e_kin;
                r.e_pot = up.e_pot;
                self.summary.push(r);
                self.trace.push(*r);
            }
            if pipelined {
                break;
            }
        }
        if used > 0 {
            // the plan's tick of the last record this report completed
            let tick = (self.trace.len() as u64).saturating_sub(1);
            self.feedback(up, tick);
        }
        used
    }

    /// The sender's ledger.
    pub fn sender(&self) -> &BudgetSender {
        &self.sender
    }
    /// The sequence layer.
    pub fn sequence_layer(&self) -> &SequenceLayer<N, M> {
        &self.layer
    }
    /// The records so far.
    pub fn trace(&self) -> &[TickRecord<N>] {
        &self.trace
    }

    /// The power port this node runs.
    pub fn port(&self) -> PortKind {
        self.port
    }
    /// The loop period [s].
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The records and their summary (the core's [`SummaryBuilder::finish`], with the plan's
    /// preview and the robot's kinetic energy at its last reported state).
    pub fn finish(self) -> (Vec<TickRecord<N>>, Summary) {
        let preview = self.layer.controller().preview().total();
        let e_kin = self.last.map_or(0.0, |u| u.robot_e_kin);
        let mut summary = self.summary.finish(preview, e_kin);
        summary.events = *self.layer.detector().events();
        (self.trace, summary)
    }
}

/// Whether report `up` acknowledges message `d` of session `epoch`: the loop follows the
/// session, has accepted the message, and reports a tick at or after the one it was for.
fn acknowledges<const N: usize>(epoch: u64, up: &Up<N>, d: &Down<N>) -> bool {
    up.down_epoch == epoch && up.applied_seq >= Some(d.seq) && up.tick >= d.tick
}

/// Run the sequence node to the end of the scenario.
pub fn run_sequence<const N: usize>(
    cfg: &ScenarioConfig<N>,
    opt: &SequenceOptions,
) -> Result<SequenceReport<N>> {
    let epoch = opt.epoch.unwrap_or_else(net::unix_nanos);
    // the stack the configuration names (plant and robot model kinds, so causality)
    easc_mujoco::host_stack!(cfg, S => {
        let host = stack_sequence_host::<N, S>(cfg, opt.sequence_divider, epoch, opt.max_ticks)?;
        run_sequence_host(host, opt)
    })
}

/// Run a sequence host (any estimator; its session id, divider and plan length are its own)
/// to the end of its plan.
pub fn run_sequence_host<const N: usize, M: Estimator<N>>(
    mut host: SequenceHost<N, M>,
    opt: &SequenceOptions,
) -> Result<SequenceReport<N>> {
    let epoch = host.sender.epoch();
    let period = host.period;
    let session = net::open(Role::Sequence, &opt.keys, &opt.net)?;
    let sub = session
        .declare_subscriber(opt.keys.up.as_str())
        .with(zenoh::handlers::FifoChannel::new(4096))
        .wait()
        .map_err(|e| NetError::zenoh("declare subscriber", e))?;
    let publisher = session
        .declare_publisher(opt.keys.down.as_str())
        .encoding(net::down_encoding())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| NetError::zenoh("declare publisher", e))?;
    let events = session
        .declare_publisher(opt.keys.events.as_str())
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(|e| NetError::zenoh("declare events publisher", e))?;
    let presence = crate::status::declare_presence(
        &session,
        &opt.keys.alive(Role::Sequence),
        &opt.keys.status(Role::Sequence),
        host.node_info(&opt.keys),
        host.status_cell(),
    )?;
    // events published so far (each once, when the detector raises it)
    let mut events_sent = 0usize;
    let divider = host.layer.divider() as u64;
    let mut link = Link::<N> {
        sub: &sub,
        port: host.port,
        // report numbers may run ahead of this node's clock by the delivery jitter of the
        // link: up to 100 ms of queued reports (and a burst's reports)
        guard: ReportGuard::new(
            opt.limits,
            (opt.takeover.as_secs_f64() / period).ceil().max(1.0) as u64,
        )
        .with_seq_slack((0.1 / period).ceil() as u64 + easc_wire::SEQ_SLACK + divider),
        up: Up::default(),
        last_loop: None,
        reports: 0,
        lost: 0,
        quiet: opt.quiet,
        spin: opt.spin,
        counting: false,
        start: Instant::now(),
        period,
        stop: opt.stop.clone(),
    };
    if !opt.quiet {
        eprintln!(
            "easc sequence: waiting for the loop's state on {} (connecting to {}), for at most {:.1} s",
            opt.keys.up,
            net::connect_endpoints(Role::Sequence, &opt.net).join(", "),
            opt.start_timeout.as_secs_f64()
        );
    }
    let mut round_trips = easc_core::memory::try_vec(host.total.div_ceil(divider) + 1, || {
        "the sequence node's round-trip times".to_string()
    })?;
    let mut late_reports = 0u64;
    let mut loop_ledger = (None, 0, 0);
    let mut loop_rejected = 0;

    // the first report: where the robot is and what the tank holds. While the subscription
    // is still being set up along the route (the first ~30 ms after the link opens), Zenoh may
    // deliver reports and then miss a few; the plan starts 200 ms after the first report and
    // after 20 consecutive ones, and lost reports are counted from then on.
    let start_timeout = NetError::Timeout {
        what: "state report from the loop",
        waited_ms: opt.start_timeout.as_millis() as u64,
        timeout_ms: opt.start_timeout.as_millis() as u64,
    };
    let first = link.next(opt.start_timeout, &host.sender)?.copied();
    if first.is_none() && link.stopped() {
        return Err(NetError::Interrupted {
            what: "sequence node (waiting for the loop's first state report)",
            ticks: 0,
        });
    }
    let mut first = first.ok_or(start_timeout)?;
    let settled_at = Instant::now() + Duration::from_millis(200);
    let give_up = Instant::now() + Duration::from_secs(2);
    let mut in_a_row = 0;
    while (in_a_row < 20 || Instant::now() < settled_at) && Instant::now() < give_up {
        let Some(up) = link.next(opt.silence_timeout, &host.sender)? else {
            break;
        };
        in_a_row = if up.epoch == first.epoch && up.seq == first.seq + 1 {
            in_a_row + 1
        } else {
            0
        };
        first = *up;
    }
    link.counting = true;
    host.start(&first);
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let mut next_send = Instant::now();
    let mut interrupted = false;
    loop {
        if !interrupted && link.stopped() {
            // asked to stop: end the plan here (the loop is told, the trace is what ran)
            interrupted = true;
            if !opt.quiet {
                eprintln!(
                    "easc sequence: interrupted after {} ticks; ending the plan",
                    host.trace.len()
                );
            }
        }
        let end = host.done() || interrupted;
        let loop_tick = host.loop_tick().unwrap_or(first.tick);
        if end {
            host.end_message(loop_tick)?;
        } else {
            host.next_burst(loop_tick)?;
        }
        if let Some(p) = opt.pace {
            let now = Instant::now();
            if let Some(w) = next_send.checked_duration_since(now) {
                std::thread::sleep(w);
            }
            next_send = next_send.max(now) + p;
        }
        let sent_at = Instant::now();
        for d in host.messages() {
            let n = d.encode(&mut buf).map_err(|e| NetError::InvalidOption {
                name: "setpoint",
                value: e.to_string(),
                expected: "finite setpoints and budgets",
            })?;
            publisher
                .put(&buf[..n])
                .wait()
                .map_err(|e| NetError::zenoh("publish setpoint", e))?;
        }
        // wait for the reports acknowledging the burst
        let mut stopped_waiting = false;
        while !host.burst_done() {
            let Some(up) = link.next(opt.silence_timeout, &host.sender)?.copied() else {
                if link.stopped() {
                    stopped_waiting = true;
                    break;
                }
                return Err(NetError::Timeout {
                    what: "acknowledging state report from the loop",
                    waited_ms: opt.silence_timeout.as_millis() as u64,
                    timeout_ms: opt.silence_timeout.as_millis() as u64,
                });
            };
            // (the gate has checked the report's ledger against this sender's own)
            if host.report(&up, opt.pipelined) == 0 {
                late_reports += 1;
                continue;
            }
            loop_ledger = (up.applied_seq, up.credited_aj, up.debited_aj);
            loop_rejected = up.rejected;
            // an event raised by this report goes out at once (rare: JSON only then)
            let raised = host.layer.detector().events().as_slice();
            while events_sent < raised.len() {
                let doc = event_json(events_sent, &raised[events_sent]).to_string();
                events
                    .put(doc)
                    .wait()
                    .map_err(|e| NetError::zenoh("publish event", e))?;
                events_sent += 1;
            }
        }
        if stopped_waiting {
            if end {
                break; // interrupted while waiting for the end's acknowledgement
            }
            continue; // interrupted: go round once more to send the end of the plan
        }
        round_trips.push(sent_at.elapsed().as_secs_f64());
        if end {
            break;
        }
    }
    drop(presence);
    let _ = session.close().wait();
    let reports = link.reports;
    let lost_reports = link.lost;
    let report_stats = *link.guard.stats();
    let sent_credit_aj = host.sender.credit_total_aj();
    let sent_debit_aj = host.sender.debit_total_aj();
    let (trace, summary) = host.finish();
    Ok(SequenceReport {
        epoch,
        trace,
        summary,
        sent_credit_aj,
        sent_debit_aj,
        loop_ledger,
        reports,
        late_reports,
        rejected_reports: report_stats.rejected(),
        lost_reports,
        round_trips,
        loop_rejected,
        report_stats,
        interrupted,
    })
}
