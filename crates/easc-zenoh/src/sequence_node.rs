//! The sequence node: the EaSC (setpoint computing + energy estimator) of a scenario, driven by
//! the loop's state reports.
//!
//! The node starts from the first state report it receives (position and tank level; force and
//! energies are 0 while the loop is idle, exactly the feedback a one-process run starts from).
//! Then, for each of its ticks `j`: compute `sp(j)` and `ΔH_budget(j)` from the feedback, stamp
//! them in its [`BudgetSender`] (sequence number, running totals), publish them for the loop
//! tick after the report, and wait for the report that acknowledges them (`applied_seq`);
//! that report is the feedback of tick `j + 1`. If a setpoint misses its loop tick, the loop
//! holds the previous one for a tick and the plan runs one tick later (the communication
//! delay); reports that do not acknowledge the latest setpoint are counted as `late_reports`.
//!
//! Every report of the loop is checked against this node's own accounting
//! ([`BudgetSender::verify`]): the loop never credited more than was sent, and exactly the
//! totals through the sequence number it acknowledges. After the last tick an end-of-plan
//! message (budget 0) is sent and the run's time series and summary are returned.

use crate::error::{NetError, Result};
use crate::net::{self, Keys, NetOptions, Role};
use easc_core::plant::MassDamper;
use easc_core::sequence::{SequenceController, SequenceFeedback, SequenceOutput};
use easc_core::{Force, Position, ScenarioConfig, Summary, TickRecord};
use easc_wire::{BudgetSender, Down, Limits, ReportGuard, ReportStats, Up, MAX_MESSAGE_LEN};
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
    /// Stop after this many ticks (`None`: the scenario's duration).
    pub max_ticks: Option<u64>,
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
    /// One row per sequence tick, as in a one-process run.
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
    /// Round trips setpoint → loop → acknowledging report (s), one per tick.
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
            let verdict = match self.up.decode_into(&bytes) {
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

/// Build the EaSC of a scenario exactly as [`easc_core::System::new`] does.
pub fn sequence_controller<const N: usize>(
    cfg: &ScenarioConfig<N>,
) -> Result<SequenceController<N>> {
    Ok(cfg.easc.sequence_controller(cfg.rates.loop_period)?)
}

/// Run the sequence node to the end of the scenario.
pub fn run_sequence<const N: usize>(
    cfg: &ScenarioConfig<N>,
    opt: &SequenceOptions,
) -> Result<SequenceReport<N>> {
    // validates the whole scenario the way a one-process run does
    easc_core::System::new(cfg)?;
    let mut easc = sequence_controller(cfg)?;
    let plant = MassDamper::new("plant", cfg.plant, cfg.rates.loop_period)?;
    let total = ((cfg.duration / cfg.rates.loop_period).round() as u64 + 1)
        .min(opt.max_ticks.unwrap_or(u64::MAX));
    let epoch = opt.epoch.unwrap_or_else(net::unix_nanos);
    let mut sender = BudgetSender::new(epoch);
    let session = net::open(Role::Sequence, &opt.keys, &opt.net)?;
    let sub = session
        .declare_subscriber(opt.keys.up.as_str())
        .with(zenoh::handlers::FifoChannel::new(4096))
        .wait()
        .map_err(|e| NetError::zenoh("declare subscriber", e))?;
    let publisher = session
        .declare_publisher(opt.keys.down.as_str())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| NetError::zenoh("declare publisher", e))?;
    let mut link = Link::<N> {
        sub: &sub,
        // report numbers may run ahead of this node's clock by the delivery jitter of the
        // link: up to 100 ms of queued reports
        guard: ReportGuard::new(
            opt.limits,
            (opt.takeover.as_secs_f64() / cfg.rates.loop_period)
                .ceil()
                .max(1.0) as u64,
        )
        .with_seq_slack((0.1 / cfg.rates.loop_period).ceil() as u64 + easc_wire::SEQ_SLACK),
        up: Up::default(),
        last_loop: None,
        reports: 0,
        lost: 0,
        quiet: opt.quiet,
        spin: opt.spin,
        counting: false,
        start: Instant::now(),
        period: cfg.rates.loop_period,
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
    let mut trace = vec![TickRecord::<N>::default(); total as usize];
    let mut round_trips = Vec::with_capacity(total as usize);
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
    let first = link.next(opt.start_timeout, &sender)?.copied();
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
        let Some(up) = link.next(opt.silence_timeout, &sender)? else {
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
    let mut fb = SequenceFeedback {
        position: Position(first.position),
        force: Force(first.force),
        e_kin: first.e_kin,
        e_pot: first.e_pot,
        e_tank: first.e_tank,
    };
    let mut loop_tick = first.tick;
    let mut so = SequenceOutput::<N>::default();
    let mut buf = [0u8; MAX_MESSAGE_LEN];
    let mut next_send = Instant::now();
    let mut last_velocity = first.velocity;
    let mut j = 0u64;
    let mut interrupted = false;
    loop {
        if !interrupted && link.stopped() {
            // asked to stop: end the plan here (the loop is told, the trace is what ran)
            interrupted = true;
            trace.truncate(j as usize);
            if !opt.quiet {
                eprintln!("easc sequence: interrupted after {j} ticks; ending the plan");
            }
        }
        let end = j == total || interrupted;
        if !end {
            easc.tick_into(&fb, &mut so);
            let r = &mut trace[j as usize];
            r.t = j as f64 * cfg.rates.loop_period;
            r.sp = so.setpoint.0;
            r.x_model = so.x_model.0;
            r.dh_budget = so.dh_budget;
            r.rate = so.rate;
            r.in_window = so.in_window;
        }
        let mut d = Down::<N> {
            epoch,
            seq: 0,
            tick: loop_tick + 1,
            end,
            in_window: !end && so.in_window,
            setpoint: so.setpoint.0,
            dh_budget: if end { 0.0 } else { so.dh_budget },
            credit_total_aj: 0,
            debit_total_aj: 0,
        };
        sender.stamp_down(&mut d)?;
        let n = d.encode(&mut buf).map_err(|e| NetError::InvalidOption {
            name: "setpoint",
            value: e.to_string(),
            expected: "finite setpoints and budgets",
        })?;
        if let Some(p) = opt.pace {
            let now = Instant::now();
            if let Some(w) = next_send.checked_duration_since(now) {
                std::thread::sleep(w);
            }
            next_send = next_send.max(now) + p;
        }
        let sent_at = Instant::now();
        publisher
            .put(&buf[..n])
            .wait()
            .map_err(|e| NetError::zenoh("publish setpoint", e))?;
        // wait for the report acknowledging this message
        let up = loop {
            let Some(up) = link.next(opt.silence_timeout, &sender)? else {
                if link.stopped() && end {
                    break None; // interrupted while waiting for the end's acknowledgement
                }
                if link.stopped() {
                    break Some(None);
                }
                return Err(NetError::Timeout {
                    what: "acknowledging state report from the loop",
                    waited_ms: opt.silence_timeout.as_millis() as u64,
                    timeout_ms: opt.silence_timeout.as_millis() as u64,
                });
            };
            // (the gate has checked the report's ledger against this sender's own)
            if up.down_epoch == epoch && up.applied_seq >= Some(d.seq) {
                break Some(Some(*up));
            }
            if opt.pipelined && !end {
                // streaming: every report is the next tick's feedback, acknowledged or not
                break Some(Some(*up));
            }
            late_reports += 1;
        };
        let up = match up {
            Some(Some(up)) => up,
            // interrupted: go round once more to send the end of the plan
            Some(None) => continue,
            None => break,
        };
        round_trips.push(sent_at.elapsed().as_secs_f64());
        loop_ledger = (up.applied_seq, up.credited_aj, up.debited_aj);
        loop_rejected = up.rejected;
        loop_tick = up.tick;
        last_velocity = up.velocity;
        if end {
            break;
        }
        let r = &mut trace[j as usize];
        r.x = up.position;
        r.v = up.velocity;
        r.f = up.force;
        r.dh_ex = up.dh_ex;
        r.e_tank = up.e_tank;
        r.e_kin = up.e_kin;
        r.e_pot = up.e_pot;
        fb = SequenceFeedback {
            position: Position(up.position),
            force: Force(up.force),
            e_kin: up.e_kin,
            e_pot: up.e_pot,
            e_tank: up.e_tank,
        };
        j += 1;
    }
    let _ = session.close().wait();
    let mut ke = 0.0;
    for (m, v) in plant.params().mass.iter().zip(last_velocity) {
        ke += 0.5 * m * v * v;
    }
    let summary = Summary::from_trace(
        &trace,
        easc.trajectory().goal(),
        cfg.easc.setpoint_computing.goal_tolerance,
        easc.preview().total(),
        ke,
    );
    Ok(SequenceReport {
        epoch,
        trace,
        summary,
        sent_credit_aj: sender.credit_total_aj(),
        sent_debit_aj: sender.debit_total_aj(),
        loop_ledger,
        reports: link.reports,
        late_reports,
        rejected_reports: link.guard.stats().rejected(),
        lost_reports: link.lost,
        round_trips,
        loop_rejected,
        report_stats: *link.guard.stats(),
        interrupted,
    })
}
