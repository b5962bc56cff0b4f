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
use easc_core::sequence::{
    EnergyEstimator, SequenceController, SequenceFeedback, SequenceOutput, Trajectory,
};
use easc_core::{Force, Position, ScenarioConfig, Summary, TickRecord};
use easc_wire::{BudgetSender, Down, Limits, Up, MAX_MESSAGE_LEN};
use serde_json::{json, Value};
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
            "lost_reports": self.lost_reports,
            "loop_rejected": self.loop_rejected,
        })
    }
}

struct Link<'a, const N: usize> {
    sub: &'a zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    limits: Limits,
    up: Up<N>,
    last_loop: Option<(u64, u64)>,
    reports: u64,
    rejected: u64,
    lost: u64,
    quiet: bool,
    spin: bool,
    counting: bool,
}

impl<const N: usize> Link<'_, N> {
    /// Next valid report, or `None` after `timeout`.
    fn next(&mut self, timeout: Duration) -> Result<Option<&Up<N>>> {
        let deadline = Instant::now() + timeout;
        loop {
            let s = match crate::recv_until(self.sub, deadline, self.spin) {
                Ok(Some(s)) => s,
                Ok(None) => return Ok(None),
                Err(e) => return Err(NetError::zenoh("receive", e)),
            };
            let bytes = s.payload().to_bytes();
            if let Err(e) = self
                .up
                .decode_into(&bytes)
                .and_then(|()| self.limits.check_up(&self.up))
            {
                self.rejected += 1;
                if !self.quiet && (self.rejected <= 10 || self.rejected % 1000 == 0) {
                    eprintln!(
                        "easc sequence: rejected state report #{}: {e}",
                        self.rejected
                    );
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
    let trajectory = Trajectory::new(cfg.start, &cfg.waypoints, cfg.profile)?;
    let estimator =
        EnergyEstimator::new(cfg.lc_model, cfg.model, cfg.model_environment, cfg.period)?;
    Ok(SequenceController::new(
        trajectory,
        estimator,
        cfg.budget,
        cfg.adaptation,
        cfg.period,
    )?)
}

/// Run the sequence node to the end of the scenario.
pub fn run_sequence<const N: usize>(
    cfg: &ScenarioConfig<N>,
    opt: &SequenceOptions,
) -> Result<SequenceReport<N>> {
    // validates the whole scenario the way a one-process run does
    easc_core::System::new(cfg)?;
    let mut easc = sequence_controller(cfg)?;
    let plant = MassDamper::new("plant", cfg.plant, cfg.period)?;
    let total =
        ((cfg.duration / cfg.period).round() as u64 + 1).min(opt.max_ticks.unwrap_or(u64::MAX));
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
        limits: opt.limits,
        up: Up::default(),
        last_loop: None,
        reports: 0,
        rejected: 0,
        lost: 0,
        quiet: opt.quiet,
        spin: opt.spin,
        counting: false,
    };
    let mut trace = vec![TickRecord::<N>::default(); total as usize];
    let mut round_trips = Vec::with_capacity(total as usize);
    let mut late_reports = 0u64;
    let mut loop_ledger;
    let mut loop_rejected;

    // the first report: where the robot is and what the tank holds. While the subscription
    // is still being set up along the route (the first ~30 ms after the link opens), Zenoh may
    // deliver reports and then miss a few; the plan starts 200 ms after the first report and
    // after 20 consecutive ones, and lost reports are counted from then on.
    let start_timeout = NetError::Timeout {
        what: "state report from the loop",
        waited_ms: opt.start_timeout.as_millis() as u64,
        timeout_ms: opt.start_timeout.as_millis() as u64,
    };
    let mut first = *link.next(opt.start_timeout)?.ok_or(start_timeout)?;
    let settled_at = Instant::now() + Duration::from_millis(200);
    let give_up = Instant::now() + Duration::from_secs(2);
    let mut in_a_row = 0;
    while (in_a_row < 20 || Instant::now() < settled_at) && Instant::now() < give_up {
        let Some(up) = link.next(opt.silence_timeout)? else {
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
    let mut last_velocity;
    let mut j = 0u64;
    loop {
        let end = j == total;
        if !end {
            easc.tick_into(&fb, &mut so);
            let r = &mut trace[j as usize];
            r.t = j as f64 * cfg.period;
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
            let Some(up) = link.next(opt.silence_timeout)? else {
                return Err(NetError::Timeout {
                    what: "acknowledging state report from the loop",
                    waited_ms: opt.silence_timeout.as_millis() as u64,
                    timeout_ms: opt.silence_timeout.as_millis() as u64,
                });
            };
            if up.down_epoch == epoch {
                sender.verify(up.applied_seq, up.credited_aj, up.debited_aj)?;
                if up.applied_seq >= Some(d.seq) {
                    break *up;
                }
            }
            if opt.pipelined && !end {
                // streaming: every report is the next tick's feedback, acknowledged or not
                break *up;
            }
            late_reports += 1;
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
        cfg.goal_tolerance,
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
        rejected_reports: link.rejected,
        lost_reports: link.lost,
        round_trips,
        loop_rejected,
    })
}
