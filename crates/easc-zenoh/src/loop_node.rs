//! The loop node: loop controller (PID + energy observer + tank) and the simulated robot,
//! ticking at its own period, fed by setpoints and budgets from the network.
//!
//! Per tick `k` (clock trigger, absolute schedule `start + k·T`):
//!
//! 0. sleep until the tick's deadline; if the setpoint for this tick has not arrived, wait for
//!    it at most `grace` (default half a period), then go on with the one held;
//! 1. drain the down messages that arrived: decode (malformed → rejected, counted), range-check
//!    against the [`Limits`] (rejected, counted), offer to the [`BudgetLedger`] (stale session,
//!    duplicate, reordered, forged totals → nothing credited, counted); an accepted message is
//!    credited to the tank exactly ([`credit_exact`]) and its setpoint becomes the one held;
//! 2. watchdog: when no message has been accepted for `watchdog` while following a session, the
//!    node holds the position measured at that moment as setpoint and credits nothing more until
//!    a newer message of the followed (or a newer) session arrives;
//! 3. loop-controller tick with `x(k)` (`ΔH_ex(k)`, `E_tank(k)`, `F(k)`), up message with the
//!    state of tick `k`, then the plant integrates one period with `F(k)` held.
//!
//! Before the first accepted message the controller does not run: the robot rests, force 0,
//! and the node publishes its state every tick (a sequence node starts from it).
//!
//! Deadline misses: a tick that wakes more than a period late is counted and the schedule
//! restarts from that moment, instead of running the missed ticks back to back (which would
//! outrun the sequence node). The simulated robot's time is the tick count, so a stall of the
//! process pauses the simulated world rather than skipping any of its steps. Lost messages are never replaced: a tick without a
//! new setpoint holds the last one, and no budget is credited that was not received.

use crate::error::{NetError, Result};
use crate::net::{self, Keys, NetOptions, Role};
use easc_core::control::{LoopController, LoopOutput};
use easc_core::energy::{EnergyTank, TankSnapshot};
use easc_core::plant::{Environment, MassDamper, WallContact};
use easc_core::{Force, Position, ScenarioConfig};
use easc_wire::{credit_exact, BudgetLedger, Down, LedgerStats, Limits, Up, MAX_MESSAGE_LEN};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// What makes the loop tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Trigger {
    /// Its own period on an absolute schedule (a robot).
    #[default]
    Clock,
    /// Each down message, inside Zenoh's subscriber callback (latency benchmarks: no waiting
    /// for the next period, no hand-off to another thread); an idle tick when none arrived for
    /// the watchdog time.
    Message,
}

/// Options of the loop node.
#[derive(Debug, Clone)]
pub struct LoopOptions {
    /// Key expressions.
    pub keys: Keys,
    /// Endpoints and security.
    pub net: NetOptions,
    /// Range limits for what arrives.
    pub limits: Limits,
    /// Hold position when no setpoint was accepted for this long.
    pub watchdog: Duration,
    /// Stop after the followed session sent its end-of-plan message.
    pub exit_on_end: bool,
    /// Stop after this long in any case.
    pub max_duration: Option<Duration>,
    /// Tick source.
    pub trigger: Trigger,
    /// How long a tick waits for its setpoint when it has not arrived at the deadline.
    pub grace: Duration,
    /// Session id of this node (default: UNIX time in ns).
    pub session_id: Option<u64>,
    /// Clock trigger: busy-poll for a late setpoint during the grace time instead of sleeping
    /// in the channel. (The message trigger ticks inside Zenoh's subscriber callback.)
    pub spin: bool,
    /// Set from outside to stop the node (e.g. by SIGTERM/SIGINT); the report says so.
    pub stop: Option<Arc<AtomicBool>>,
    /// Give up with an error when no sequence session is followed for this long: at the start,
    /// and after the watchdog tripped (`None`: wait for ever).
    pub wait_timeout: Option<Duration>,
    /// No messages on stderr.
    pub quiet: bool,
}

impl LoopOptions {
    /// Defaults for a robot under `keys`: loopback endpoints, default limits, 50 ms watchdog.
    pub fn new(keys: Keys) -> Self {
        Self {
            keys,
            net: NetOptions::default(),
            limits: Limits::default(),
            watchdog: Duration::from_millis(50),
            exit_on_end: false,
            max_duration: None,
            trigger: Trigger::Clock,
            grace: Duration::ZERO,
            session_id: None,
            spin: false,
            stop: None,
            wait_timeout: None,
            quiet: false,
        }
    }
}

/// What the loop node did (written as `loop.json` by `launch`).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopReport {
    /// Session id of the node.
    pub session_id: u64,
    /// Ticks run (idle ones included).
    pub ticks: u64,
    /// Ticks with the controller running.
    pub active_ticks: u64,
    /// Times the watchdog tripped.
    pub watchdog_trips: u64,
    /// Ticks spent holding position after a trip.
    pub watchdog_ticks: u64,
    /// Ticks that woke more than one period late.
    pub late_ticks: u64,
    /// Largest wake-up lateness (s).
    pub max_lateness: f64,
    /// Ticks whose setpoint did not arrive within the grace time (held the previous one).
    pub grace_expired: u64,
    /// Down messages that did not decode.
    pub decode_rejected: u64,
    /// Down messages beyond the limits.
    pub range_rejected: u64,
    /// Ledger counters.
    pub ledger: LedgerStats,
    /// Session followed at the end.
    pub epoch: u64,
    /// Highest sequence number accepted in it.
    pub highest: Option<u64>,
    /// Positive budget credited from it (aJ).
    pub credited_aj: i128,
    /// Negative budget debited from it (aJ).
    pub debited_aj: i128,
    /// The tank's ledger.
    pub tank: TankSnapshot,
    /// Tank level at the end (J).
    pub e_tank: f64,
    /// Robot position at the end (m).
    pub position: Vec<f64>,
    /// The followed session ended its plan.
    pub ended: bool,
    /// Up messages published.
    pub up_sent: u64,
    /// Budget the followed session declared that the credit line withheld (aJ): (credit, debit).
    pub withheld_aj: (i128, i128),
    /// Stopped from outside (signal) before the plan ended.
    pub interrupted: bool,
    /// The tank's ledger saturated (see [`easc_core::energy::TankFault`]): from then on budget
    /// was dropped, never wrapped.
    pub tank_fault: Option<easc_core::energy::TankFault>,
}

impl LoopReport {
    /// As JSON (attojoule figures as strings: they exceed JSON's exact integer range).
    pub fn to_json(&self) -> Value {
        json!({
            "role": "loop",
            "session_id": self.session_id,
            "ticks": self.ticks,
            "active_ticks": self.active_ticks,
            "watchdog_trips": self.watchdog_trips,
            "watchdog_ticks": self.watchdog_ticks,
            "late_ticks": self.late_ticks,
            "max_lateness_s": self.max_lateness,
            "grace_expired": self.grace_expired,
            "rejected": {
                "decode": self.decode_rejected,
                "range": self.range_rejected,
                "session_busy": self.ledger.stale,
                "seq_jump": self.ledger.seq_jump,
                "total_backwards": self.ledger.total_backwards,
                "total_jump": self.ledger.total_jump,
                "total": self.ledger.rejected(),
            },
            "takeovers": self.ledger.takeovers,
            "clipped_by_credit_line": self.ledger.clipped,
            "withheld_credit_aj": self.withheld_aj.0.to_string(),
            "withheld_debit_aj": self.withheld_aj.1.to_string(),
            "interrupted": self.interrupted,
            "ignored_already_credited": self.ledger.ignored,
            "accepted": self.ledger.accepted,
            "skipped_sequence_numbers": self.ledger.skipped,
            "sessions_followed": self.ledger.epochs,
            "epoch": self.epoch,
            "highest_seq": self.highest,
            "credited_aj": self.credited_aj.to_string(),
            "debited_aj": self.debited_aj.to_string(),
            "lifetime_credit_aj": self.ledger.lifetime_credit_aj.to_string(),
            "lifetime_debit_aj": self.ledger.lifetime_debit_aj.to_string(),
            "tank": {
                "initial_aj": self.tank.initial_aj.to_string(),
                "credited_aj": self.tank.credited_aj.to_string(),
                "debited_aj": self.tank.debited_aj.to_string(),
                "level_J": self.e_tank,
                "fault": self.tank_fault.map(|f| json!({"first_op": f.first_op, "count": f.count})),
            },
            "position_m": self.position,
            "ended": self.ended,
            "up_sent": self.up_sent,
        })
    }
}

/// Rate-limited error log: the first 10 of a kind, then every 1000th.
pub(crate) fn log_reject(quiet: bool, count: u64, what: &str, e: &dyn std::fmt::Display) {
    if !quiet && (count <= 10 || count % 1000 == 0) {
        eprintln!("easc loop: rejected down message #{count} ({what}): {e}");
    }
}

/// Run the loop node until the plan ends (`exit_on_end`), `max_duration` passes or `stop` is
/// set.
pub fn run_loop<const N: usize>(cfg: &ScenarioConfig<N>, opt: &LoopOptions) -> Result<LoopReport> {
    opt.limits.validate().map_err(|e| NetError::InvalidOption {
        name: "limits",
        value: e.to_string(),
        expected: "finite limits > 0",
    })?;
    let period = cfg.rates.loop_period;
    let plant = MassDamper::new("plant", cfg.plant, period)?;
    let tank = EnergyTank::new(cfg.loop_controller.energy_tank.initial)?;
    let lc = LoopController::new(
        cfg.loop_controller.control_law,
        period,
        cfg.loop_controller.kinetic_mass,
        plant.position(),
        tank,
    )?;
    let session = net::open(Role::Loop, &opt.keys, &opt.net)?;
    let publisher = session
        .declare_publisher(opt.keys.up.clone())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| NetError::zenoh("declare publisher", e))?;
    let session_id = opt.session_id.unwrap_or_else(net::unix_nanos);
    let rep = LoopReport {
        session_id,
        ticks: 0,
        active_ticks: 0,
        watchdog_trips: 0,
        watchdog_ticks: 0,
        late_ticks: 0,
        max_lateness: 0.0,
        grace_expired: 0,
        decode_rejected: 0,
        range_rejected: 0,
        ledger: LedgerStats::default(),
        epoch: 0,
        highest: None,
        credited_aj: 0,
        debited_aj: 0,
        tank: lc.tank().snapshot(),
        e_tank: lc.tank().level(),
        position: plant.position().0.to_vec(),
        ended: false,
        up_sent: 0,
        withheld_aj: (0, 0),
        interrupted: false,
        tank_fault: None,
    };
    let node = Node {
        opt: opt.clone(),
        period,
        environment: cfg.environment,
        // another sequence session may take over only after the watchdog time of silence,
        // counted in this node's own ticks
        // (numbering may run ahead of this node's ticks by 100 ms of messages queued in the
        // link, e.g. a streaming sequence answering a backlog of state reports)
        ledger: BudgetLedger::new(
            opt.limits.max_budget_aj(),
            (opt.watchdog.as_secs_f64() / period).ceil().max(1.0) as u64,
        )
        .with_seq_slack((0.1 / period).ceil() as u64 + easc_wire::SEQ_SLACK),
        setpoint: plant.position(),
        plant,
        lc,
        publisher,
        rep,
        down: Down::default(),
        out: LoopOutput::default(),
        buf: [0u8; MAX_MESSAGE_LEN],
        following: false,
        tripped: false,
        accepted: 0,
        k: 0,
        last_message: Instant::now(),
        accepted_at: Instant::now(),
        done: false,
        error: None,
    };
    set_timer_slack();
    if !opt.quiet {
        eprintln!(
            "easc loop: waiting for setpoints on {} (listening on {}){}",
            opt.keys.down,
            net::listen_endpoints(Role::Loop, &opt.net).join(", "),
            opt.wait_timeout.map_or(String::new(), |t| format!(
                ", for at most {:.1} s",
                t.as_secs_f64()
            ))
        );
    }
    let rep = match opt.trigger {
        Trigger::Clock => run_clock(&session, node),
        Trigger::Message => run_on_message(&session, node),
    };
    // let the last state reach the subscribers before the session closes
    std::thread::sleep(Duration::from_millis(20));
    let _ = session.close().wait();
    rep
}

/// The state of a running loop node: what one tick reads and writes.
struct Node<const N: usize> {
    opt: LoopOptions,
    period: f64,
    plant: MassDamper<N>,
    lc: LoopController<N>,
    environment: Option<WallContact<N>>,
    publisher: zenoh::pubsub::Publisher<'static>,
    ledger: BudgetLedger,
    rep: LoopReport,
    down: Down<N>,
    out: LoopOutput<N>,
    buf: [u8; MAX_MESSAGE_LEN],
    setpoint: Position<N>,
    following: bool,
    tripped: bool,
    /// Messages accepted so far.
    accepted: u64,
    /// Next tick.
    k: u64,
    /// When the last down message arrived (message trigger: the watchdog's clock).
    last_message: Instant,
    /// When the last down message was accepted (or the node started).
    accepted_at: Instant,
    /// No more ticks (plan ended with `exit_on_end`, or an error).
    done: bool,
    /// The error that stopped a tick run in the subscriber callback.
    error: Option<NetError>,
}

impl<const N: usize> Node<N> {
    /// Step 1 for one message: decode, range check, ledger (at this node's tick), exact
    /// credit. `true` when the message was accepted.
    fn accept(&mut self, bytes: &[u8]) -> bool {
        let opt = &self.opt;
        let down = &mut self.down;
        let rep = &mut self.rep;
        let ledger = &mut self.ledger;
        if let Err(e) = down.decode_into(bytes) {
            rep.decode_rejected += 1;
            ledger.count_invalid();
            log_reject(opt.quiet, rep.decode_rejected, e.kind(), &e);
            return false;
        }
        if let Err(e) = opt.limits.check_down(down) {
            rep.range_rejected += 1;
            ledger.count_invalid();
            log_reject(opt.quiet, rep.range_rejected, e.kind(), &e);
            return false;
        }
        match ledger.offer_down(self.k, down) {
            Ok(c) => {
                // integer attojoules; cannot fail for a finite, range-checked quantum
                if let Err(e) = credit_exact(&mut self.lc, c.net_aj()) {
                    log_reject(opt.quiet, 1, "tank", &e);
                    return false;
                }
                self.setpoint = Position(down.setpoint);
                self.accepted_at = Instant::now();
                self.following = true;
                self.tripped = false;
                self.accepted += 1;
                if down.end {
                    rep.ended = true;
                }
                if c.new_epoch && !opt.quiet {
                    eprintln!(
                        "easc loop: following sequence session {}{}",
                        down.epoch,
                        if c.takeover {
                            " (the previous one fell silent)"
                        } else {
                            ""
                        }
                    );
                }
                true
            }
            Err(e) => {
                if e.kind() != "already_credited" {
                    log_reject(opt.quiet, ledger.stats().rejected(), e.kind(), &e);
                }
                false
            }
        }
    }

    /// Steps 2 and 3 of tick `k`: watchdog (`silent`: no setpoint for the watchdog time),
    /// control, state report, plant step.
    fn tick(&mut self, silent: bool) -> Result<()> {
        // budget declared earlier that the credit line withheld, as far as it allows now
        let owed = self.ledger.release(self.k);
        if owed.net_aj() != 0 {
            if let Err(e) = credit_exact(&mut self.lc, owed.net_aj()) {
                log_reject(self.opt.quiet, 1, "tank", &e);
            }
        }
        let finishing = self.finished();
        let plant = &mut self.plant;
        let lc = &mut self.lc;
        let rep = &mut self.rep;
        if self.following && !self.tripped && silent {
            self.tripped = true;
            rep.watchdog_trips += 1;
            self.setpoint = plant.position();
            if !self.opt.quiet {
                eprintln!(
                    "easc loop: watchdog: no setpoint for {:?}, holding position {:?}",
                    self.opt.watchdog, self.setpoint.0
                );
            }
        }
        let x = plant.position();
        let v = plant.velocity();
        let mut f = Force::<N>::ZERO;
        if finishing {
            // the plan is over and this node stops: report the final state without another
            // control tick (a one-process run ends with the plant step of the last tick)
            self.out = LoopOutput {
                force: *lc.held_force(),
                e_tank: lc.tank().level(),
                ..LoopOutput::default()
            };
        } else if self.following {
            lc.tick_into(&self.setpoint, 0.0, &x, &mut self.out)?;
            f = self.out.force;
            if let Some(env) = &self.environment {
                let fe = env.force(&x.0, &v.0);
                for (fi, e) in f.0.iter_mut().zip(fe) {
                    *fi += e;
                }
            }
            rep.active_ticks += 1;
            if self.tripped {
                rep.watchdog_ticks += 1;
            }
        } else {
            self.out = LoopOutput {
                e_tank: lc.tank().level(),
                ..LoopOutput::default()
            };
        }
        let ledger = &self.ledger;
        let st = ledger.stats();
        let out = &self.out;
        let up = Up::<N> {
            epoch: rep.session_id,
            seq: self.k,
            tick: self.k,
            watchdog: self.tripped,
            idle: !self.following,
            down_epoch: ledger.epoch(),
            applied_seq: ledger.highest(),
            position: x.0,
            velocity: v.0,
            force: out.force.0,
            e_kin: out.e_kin,
            e_pot: out.e_pot,
            e_tank: out.e_tank,
            dh_ex: out.dh_ex,
            credited_aj: ledger.credited_aj(),
            debited_aj: ledger.debited_aj(),
            rejected: st.rejected().min(u32::MAX as u64) as u32,
            ignored: st.ignored.min(u32::MAX as u64) as u32,
        };
        let n = up
            .encode(&mut self.buf)
            .expect("the loop's own state is finite");
        self.publisher
            .put(&self.buf[..n])
            .wait()
            .map_err(|e| NetError::zenoh("publish state", e))?;
        rep.up_sent += 1;
        plant.step_unchecked(&f);
        self.k += 1;
        rep.ticks = self.k;
        Ok(())
    }

    /// The followed session ended its plan and the node stops on it.
    fn finished(&self) -> bool {
        self.rep.ended && self.opt.exit_on_end
    }

    /// Asked to stop from outside, or out of time.
    fn stopped(&mut self, start: Instant) -> bool {
        let stop = self
            .opt
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed));
        if stop && !self.rep.ended {
            self.rep.interrupted = true;
        }
        stop || self.opt.max_duration.is_some_and(|d| start.elapsed() >= d)
    }

    /// No session followed (or the followed one silent) for longer than `wait_timeout` since
    /// the last accepted message (or the start): the error to stop with.
    fn waited_too_long(&self) -> Option<NetError> {
        let since = self.accepted_at;
        let t = self.opt.wait_timeout?;
        let waiting = !self.following || self.tripped;
        (waiting && since.elapsed() >= t).then(|| NetError::Timeout {
            what: if self.following {
                "setpoint from the followed sequence session after the watchdog tripped"
            } else {
                "setpoint from a sequence node"
            },
            waited_ms: since.elapsed().as_millis() as u64,
            timeout_ms: t.as_millis() as u64,
        })
    }

    /// The report at the end of the run.
    fn report(&self) -> LoopReport {
        let mut rep = self.rep.clone();
        rep.ledger = *self.ledger.stats();
        rep.epoch = self.ledger.epoch();
        rep.highest = self.ledger.highest();
        rep.credited_aj = self.ledger.credited_aj();
        rep.debited_aj = self.ledger.debited_aj();
        rep.withheld_aj = self.ledger.withheld_aj();
        rep.tank = self.lc.tank().snapshot();
        rep.e_tank = self.lc.tank().level();
        rep.tank_fault = self.lc.tank_fault();
        rep.position = self.plant.position().0.to_vec();
        rep
    }
}

/// Clock trigger: ticks on an absolute schedule at the period, setpoints from a FIFO channel.
fn run_clock<const N: usize>(session: &zenoh::Session, mut node: Node<N>) -> Result<LoopReport> {
    let opt = node.opt.clone();
    let subscriber = session
        .declare_subscriber(opt.keys.down.as_str())
        .with(zenoh::handlers::FifoChannel::new(4096))
        .wait()
        .map_err(|e| NetError::zenoh("declare subscriber", e))?;
    let period = node.period;
    let watchdog_s = opt.watchdog.as_secs_f64();
    let mut last_accept_tick: u64 = 0;
    let mut accepted_before: u64 = 0;
    let start = Instant::now();
    let mut anchor = start;
    let mut anchor_tick: u64 = 0;
    let grace = opt.grace;
    let t_period = Duration::from_secs_f64(period);
    loop {
        let k = node.k;
        // 0. wait for the tick
        let deadline = anchor + t_period.mul_f64((k - anchor_tick) as f64);
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let now = Instant::now();
        let late = now.saturating_duration_since(deadline).as_secs_f64();
        node.rep.max_lateness = node.rep.max_lateness.max(late);
        if late > period {
            // a deadline miss: counted, and the schedule restarts from now instead of
            // running the missed ticks back to back (the simulated robot's time is the
            // tick count, so nothing is skipped)
            node.rep.late_ticks += 1;
            anchor = now;
            anchor_tick = k;
        }
        // the setpoint of this tick is normally here already; give it `grace`
        if node.following && !node.tripped && node.accepted == accepted_before && !grace.is_zero() {
            let until = Instant::now() + grace;
            while node.accepted == accepted_before {
                match crate::recv_until(&subscriber, until, opt.spin) {
                    Ok(Some(s)) => {
                        node.accept(&s.payload().to_bytes());
                    }
                    Ok(None) => {
                        node.rep.grace_expired += 1;
                        break;
                    }
                    Err(e) => return Err(NetError::zenoh("receive", e)),
                }
            }
        }
        // 1. drain what arrived
        while let Ok(Some(s)) = subscriber.try_recv() {
            node.accept(&s.payload().to_bytes());
        }
        if node.accepted != accepted_before {
            last_accept_tick = k;
            accepted_before = node.accepted;
        }
        // 2., 3. watchdog, measured in ticks of this node, so a stall of the node itself
        // (during which no setpoint could have been asked for) does not trip it; control
        let silent = (k - last_accept_tick) as f64 * period > watchdog_s;
        node.tick(silent)?;
        if node.stopped(start) || node.finished() {
            break;
        }
        if let Some(e) = node.waited_too_long() {
            return Err(e);
        }
    }
    Ok(node.report())
}

/// Message trigger: the tick runs inside Zenoh's subscriber callback, on the thread that read
/// the setpoint from the socket, with no hand-off to another thread. This thread only runs the
/// watchdog (an idle tick with `silent` set when no message arrived for the watchdog time) and
/// waits for the end. The node is behind a mutex that only this thread contends for, once per
/// watchdog interval.
fn run_on_message<const N: usize>(session: &zenoh::Session, node: Node<N>) -> Result<LoopReport> {
    let opt = node.opt.clone();
    let node = Arc::new(Mutex::new(node));
    let (wake, woken) = std::sync::mpsc::sync_channel::<()>(1);
    let in_callback = node.clone();
    let subscriber = session
        .declare_subscriber(opt.keys.down.as_str())
        .callback(move |s: zenoh::sample::Sample| {
            let Ok(mut n) = in_callback.lock() else {
                return; // a tick panicked: nothing more runs
            };
            if n.done {
                return;
            }
            // only an accepted setpoint makes a tick (and resets the watchdog): a flood of
            // rejected messages neither runs the robot nor ages the followed session
            if !n.accept(&s.payload().to_bytes()) {
                return;
            }
            n.last_message = Instant::now();
            if let Err(e) = n.tick(false) {
                n.error = Some(e);
                n.done = true;
            }
            if n.finished() {
                n.done = true;
            }
            if n.done {
                let _ = wake.try_send(());
            }
        })
        .wait()
        .map_err(|e| NetError::zenoh("declare subscriber", e))?;
    let poisoned = || NetError::zenoh("setpoint callback", "a tick panicked");
    let start = Instant::now();
    loop {
        let until = {
            let mut n = node.lock().map_err(|_| poisoned())?;
            if n.done || n.stopped(start) {
                break;
            }
            if let Some(e) = n.waited_too_long() {
                n.done = true;
                return Err(e);
            }
            let due = n.last_message + opt.watchdog;
            let now = Instant::now();
            if now >= due {
                // no message for the watchdog time: an idle tick (watchdog trip when following)
                n.last_message = now;
                n.tick(true)?;
                continue;
            }
            // wake for the watchdog, the time limit, and to look at the stop flag
            let mut until = due.min(now + Duration::from_millis(50));
            if let Some(d) = opt.max_duration {
                until = until.min(start + d);
            }
            until
        };
        let _ = woken.recv_timeout(until.saturating_duration_since(Instant::now()));
    }
    subscriber
        .undeclare()
        .wait()
        .map_err(|e| NetError::zenoh("undeclare subscriber", e))?;
    let mut n = node.lock().map_err(|_| poisoned())?;
    match n.error.take() {
        Some(e) => Err(e),
        None => Ok(n.report()),
    }
}

/// Ask Linux for 1 ns timer slack on this thread (the default 50 µs would make every sleep of
/// a 10 kHz loop overshoot by up to half a period). Best effort: ignored where unsupported.
fn set_timer_slack() {
    #[cfg(target_os = "linux")]
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes plain integers and changes only this thread's
    // timer slack.
    unsafe {
        libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0);
    }
}
