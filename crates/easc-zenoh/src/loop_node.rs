//! The loop node: the core's loop layer ([`LoopLayer`]: control law, energy observer and
//! tank, watchdog, safe behaviour) and the simulated physical system, ticking at its own
//! period, fed by setpoints and budgets from the network ([`LoopHost`] is that control path
//! without the network).
//!
//! Per tick `k` (clock trigger, absolute schedule `start + k·T`):
//!
//! 0. sleep until the tick's deadline; if the setpoint for this tick has not arrived (nor is
//!    queued from a burst), wait for it at most `grace` (default half a period), then go on
//!    with the one held;
//! 1. drain the down messages that arrived: decode (malformed → rejected, counted), range-check
//!    against the [`Limits`] (rejected, counted), offer to the [`BudgetLedger`] (stale session,
//!    duplicate, reordered, forged totals → nothing credited, counted); an accepted message
//!    becomes a core [`CoreDown`] whose budget is the ledger's net credit for it, offered to
//!    the loop layer at the tick it is for (budget the credit line withheld and releases later
//!    goes to [`LoopLayer::credit`]);
//! 2. the loop layer's tick: its watchdog (no setpoint for the watchdog time, counted in this
//!    node's ticks, latches its safe behaviour — brake or hold position — and books no more
//!    budget, until the ledger opens a newer session: [`LoopLayer::resume`]), `ΔH_ex(k)`,
//!    `E_tank(k)` with the budget of the tick booked exactly, `F(k)`;
//! 3. the up message of tick `k` from the core's up message, then the physical system
//!    integrates one period with `F(k)` and the environment's force held.
//!
//! Before the first accepted message the loop layer does not run: the robot rests, force 0,
//! and the node publishes its state every tick (a sequence node starts from it).
//!
//! Deadline misses: a tick that wakes more than a period late is counted and the schedule
//! restarts from that moment, instead of running the missed ticks back to back (which would
//! outrun the sequence node). The simulated robot's time is the tick count, so a stall of the
//! process pauses the simulated world rather than skipping any of its steps. Lost messages are
//! never replaced: a tick without a new setpoint holds the last one, and no budget is credited
//! that was not received.

use crate::error::{NetError, Result};
use crate::net::{self, Keys, NetOptions, Role};
use crate::status::{EventList, LimiterStatus, NodeInfo, NodeState, Status, StatusCell};
use easc_core::control::{ControlLaw, Pid};
use easc_core::energy::TankSnapshot;
use easc_core::layers::{Down as CoreDown, LoopLayer, TripCause, Up as CoreUp};
use easc_core::plant::{Environment, MassDamper, PhysicalSystem, WallContact};
use easc_core::policy::{RuntimePolicy, SafeBehaviour};
use easc_core::ports::Causality;
use easc_core::stack::{PaperStack, Stack};
use easc_core::system::Components;
use easc_core::ScenarioConfig;
use easc_wire::{BudgetLedger, Down, LedgerStats, Limits, PortKind, Up, MAX_MESSAGE_LEN};
use serde_json::{json, Value};
use std::collections::VecDeque;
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
    /// The loop layer's watchdog: its safe behaviour when no setpoint was accepted for this
    /// long (counted in loop ticks).
    pub watchdog: Duration,
    /// What the loop layer does once its watchdog tripped.
    pub safe_behaviour: SafeBehaviour,
    /// Loop ticks per sequence tick (the model's `rates.sequence`): the sequence node sends
    /// the setpoints of that many ticks at once; they wait for their ticks here.
    pub sequence_divider: u32,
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
    /// Defaults for a robot under `keys`: loopback endpoints, default limits, the default
    /// [`RuntimePolicy`] (50 ms watchdog, brake).
    pub fn new(keys: Keys) -> Self {
        let policy = RuntimePolicy::default();
        Self {
            keys,
            net: NetOptions::default(),
            limits: Limits::default(),
            watchdog: Duration::from_secs_f64(policy.watchdog_s),
            safe_behaviour: policy.safe_behaviour,
            sequence_divider: 1,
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

/// A watchdog trip of the loop node.
#[derive(Debug, Clone, PartialEq)]
pub struct Trip {
    /// The node's tick.
    pub tick: u64,
    /// How long no setpoint had been accepted, as the node measured it (s).
    pub silence_s: f64,
    /// The robot's position then (m).
    pub position: Vec<f64>,
    /// The robot's velocity then (m/s).
    pub velocity: Vec<f64>,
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
    /// Ticks spent in the safe behaviour after a trip.
    pub watchdog_ticks: u64,
    /// The first watchdog trip.
    pub first_trip: Option<Trip>,
    /// The watchdog time the node ran with (s).
    pub watchdog_s: f64,
    /// The safe behaviour it ran with.
    pub safe_behaviour: SafeBehaviour,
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
    /// Robot velocity at the end (m/s).
    pub velocity: Vec<f64>,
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
            "watchdog_s": self.watchdog_s,
            "safe_behaviour": self.safe_behaviour.name(),
            "first_trip": self.first_trip.as_ref().map(|t| json!({
                "tick": t.tick, "silence_s": t.silence_s, "position_m": t.position,
                "velocity_m_s": t.velocity,
            })),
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
            "velocity_m_s": self.velocity,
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

/// A down message the ledger accepted, as the core's [`CoreDown`] (its budget the ledger's net
/// credit for it), waiting for the loop tick it is for.
#[derive(Debug, Clone, Copy)]
struct Due<const N: usize> {
    down: CoreDown<N>,
    /// The end-of-plan message.
    end: bool,
}

/// The loop node's control path without the network: the link's guard (decode, range check,
/// [`BudgetLedger`]), the core's [`LoopLayer`] (control law, energy observer and tank,
/// watchdog, safe behaviour) and the simulated physical system with its environment, stepped
/// as [`easc_core::System`] steps them. A transport hands it the bytes of each down message
/// ([`accept`](Self::accept)) and asks for one tick per loop period
/// ([`tick`](Self::tick)), which returns the encoded up message. Allocates nothing per
/// message or tick.
///
/// What the ledger accepts is offered to the loop layer at the loop tick the message is for
/// (a sequence layer at a lower rate sends the setpoints of several ticks at once; they wait
/// in a queue sized once, for a burst of `sequence_divider` messages plus the link's numbering
/// slack); a message for a tick already past is offered at once. Budget the credit line
/// withheld and released later goes to [`LoopLayer::credit`]. When the ledger opens a new
/// session after the watchdog tripped (a restarted sequence), the layer
/// [resumes](LoopLayer::resume).
///
/// Generic over the control law `L` (so over the causality of its port), the simulated
/// physical system `P` on that port and its environment `E`; the paper's are the defaults
/// ([`LoopHost::new`]), any others come through [`LoopHost::from_parts`]. Messages of a
/// sequence node of the other causality are refused (counted as rejected, named in the log).
pub struct LoopHost<
    const N: usize,
    L: ControlLaw<N> = Pid<N>,
    P: PhysicalSystem<N, Port = L::Port> = MassDamper<N>,
    E: Environment<N> = Option<WallContact<N>>,
> {
    lc: LoopLayer<L, N>,
    plant: P,
    environment: E,
    port: PortKind,
    ledger: BudgetLedger,
    limits: Limits,
    quiet: bool,
    exit_on_end: bool,
    queue: VecDeque<Due<N>>,
    wire: Down<N>,
    up: CoreUp<N>,
    rep: LoopReport,
    following: bool,
    /// Messages accepted so far.
    accepted: u64,
    /// Highest loop tick a message of the followed session was accepted for.
    latest_tick: Option<u64>,
    /// Next tick.
    k: u64,
    /// The first watchdog trip: tick, silence (s), position, velocity.
    first_trip: Option<(u64, f64, [f64; N], [f64; N])>,
    /// The status a monitor queries, written at the end of every tick.
    status: Arc<StatusCell>,
}

impl<const N: usize> LoopHost<N> {
    /// The control path of `cfg` under `opt` (limits, watchdog, safe behaviour, sequence
    /// divider), its components built and validated by [`Components`], session `session_id`.
    pub fn new(cfg: &ScenarioConfig<N>, opt: &LoopOptions, session_id: u64) -> Result<Self> {
        stack_loop_host::<N, PaperStack>(cfg, opt, session_id)
    }
}

/// The loop host of stack `S` of `cfg` (its law, its plant in the optional wall), built and
/// validated by [`Components`]; see [`LoopHost::new`].
#[allow(clippy::type_complexity)]
pub fn stack_loop_host<const N: usize, S: Stack<N>>(
    cfg: &ScenarioConfig<N>,
    opt: &LoopOptions,
    session_id: u64,
) -> Result<LoopHost<N, S::Law, S::Plant, Option<WallContact<N>>>> {
    let c = Components::<N, S>::build(cfg)?;
    LoopHost::from_parts(c.lc, c.plant, cfg.environment, opt, session_id)
}

impl<const N: usize, L, P, E> LoopHost<N, L, P, E>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    /// The control path of a loop layer (any law, built and validated by the caller at the
    /// node's loop period) around the simulated physical system `plant` on its port, in
    /// `environment`, under `opt` (limits, watchdog, safe behaviour, sequence divider),
    /// session `session_id`.
    pub fn from_parts(
        lc: LoopLayer<L, N>,
        plant: P,
        environment: E,
        opt: &LoopOptions,
        session_id: u64,
    ) -> Result<Self> {
        opt.limits.validate().map_err(|e| NetError::InvalidOption {
            name: "limits",
            value: e.to_string(),
            expected: "finite limits > 0",
        })?;
        if !easc_core::limits::SEQUENCE_RATIO.contains(opt.sequence_divider as f64) {
            return Err(NetError::InvalidOption {
                name: "rates.sequence",
                value: format!("{} loop periods", opt.sequence_divider),
                expected: "a whole multiple of the loop period, 1 to 100000",
            });
        }
        let period: f64 = lc.params().period;
        let watchdog_ticks = easc_core::policy::RuntimePolicy::ticks_of(
            opt.watchdog.as_nanos().min(u64::MAX as u128) as u64,
            (period * 1e9).round() as u64,
        );
        let lc = lc.with_watchdog(watchdog_ticks, opt.safe_behaviour);
        // numbering may run ahead of this node's ticks by 100 ms of messages queued in the
        // link (e.g. a streaming sequence answering a backlog of state reports) and by one
        // burst of a sequence layer at a lower rate
        let slack = (0.1 / period).ceil() as u64 + easc_wire::SEQ_SLACK;
        let burst = opt.sequence_divider as u64;
        let mut queue = VecDeque::new();
        let capacity = slack + burst;
        queue
            .try_reserve(capacity as usize)
            .map_err(|_| NetError::InvalidOption {
                name: "rates.sequence",
                value: format!("a queue of {capacity} setpoints"),
                expected: "a queue that fits in memory",
            })?;
        let rep = LoopReport {
            session_id,
            ticks: 0,
            active_ticks: 0,
            watchdog_trips: 0,
            watchdog_ticks: 0,
            first_trip: None,
            watchdog_s: opt.watchdog.as_secs_f64(),
            safe_behaviour: opt.safe_behaviour,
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
            velocity: plant.velocity().0.to_vec(),
            ended: false,
            up_sent: 0,
            withheld_aj: (0, 0),
            interrupted: false,
            tank_fault: None,
        };
        Ok(Self {
            first_trip: None,
            status: Arc::new(StatusCell::new()),
            lc,
            plant,
            environment,
            port: PortKind::of::<L::Port, N>(),
            // another sequence session may take over only after the watchdog time of
            // silence, counted in this node's own ticks
            ledger: BudgetLedger::new(
                opt.limits.max_budget_aj(),
                (opt.watchdog.as_secs_f64() / period).ceil().max(1.0) as u64,
            )
            .with_seq_slack(slack + burst),
            limits: opt.limits,
            quiet: opt.quiet,
            exit_on_end: opt.exit_on_end,
            queue,
            wire: Down::default(),
            up: CoreUp::default(),
            rep,
            following: false,
            accepted: 0,
            latest_tick: None,
            k: 0,
        })
    }

    /// Step 1 for one message at this node's next tick: decode (malformed: rejected,
    /// counted), range check against the [`Limits`] (rejected, counted), ledger (stale
    /// session, duplicate, reordered, forged totals: nothing credited, counted). An accepted
    /// message waits for its tick. `true` when the message was accepted.
    pub fn accept(&mut self, bytes: &[u8]) -> bool {
        let quiet = self.quiet;
        let down = &mut self.wire;
        let rep = &mut self.rep;
        if let Err(e) = down.decode_on(bytes, self.port) {
            rep.decode_rejected += 1;
            self.ledger.count_invalid();
            log_reject(quiet, rep.decode_rejected, e.kind(), &e);
            return false;
        }
        if let Err(e) = self.limits.check_down(down) {
            rep.range_rejected += 1;
            self.ledger.count_invalid();
            log_reject(quiet, rep.range_rejected, e.kind(), &e);
            return false;
        }
        let c = match self.ledger.offer_down(self.k, down) {
            Ok(c) => c,
            Err(e) => {
                if e.kind() != "already_credited" {
                    log_reject(quiet, self.ledger.stats().rejected(), e.kind(), &e);
                }
                return false;
            }
        };
        let due = Due {
            down: CoreDown {
                tick: down.tick,
                setpoint: down.setpoint,
                budget_aj: c.net_aj(),
                dh_budget: easc_core::energy::to_joules(c.net_aj()),
                in_window: down.in_window,
                ..CoreDown::default()
            },
            end: down.end,
        };
        let epoch = down.epoch;
        if c.new_epoch {
            // what the previous session still had queued is due now (its budget was
            // credited by the ledger and is booked, or discarded in the safe behaviour)
            self.offer_due(u64::MAX);
            // a new session after the watchdog tripped: the loop layer follows it again
            self.lc.resume(self.k);
            self.latest_tick = None;
            if !quiet {
                eprintln!(
                    "easc loop: following sequence session {}{}",
                    epoch,
                    if c.takeover {
                        " (the previous one fell silent)"
                    } else {
                        ""
                    }
                );
            }
        }
        if self.queue.len() == self.queue.capacity() {
            // more queued than a burst and the link's slack: the oldest is due now
            if let Some(d) = self.queue.pop_front() {
                self.offer(&d);
            }
        }
        self.queue.push_back(due);
        self.latest_tick = Some(
            self.latest_tick
                .map_or(due.down.tick, |t| t.max(due.down.tick)),
        );
        self.following = true;
        self.accepted += 1;
        true
    }

    /// Offer the queued messages for ticks up to `now` to the loop layer, in order.
    fn offer_due(&mut self, now: u64) {
        while let Some(d) = self.queue.front().copied() {
            if d.down.tick > now {
                break;
            }
            self.queue.pop_front();
            self.offer(&d);
        }
    }

    /// Offer one message at this tick; a setpoint the layer refuses still books its budget
    /// (the ledger credited it: no energy is lost).
    fn offer(&mut self, d: &Due<N>) {
        if d.end {
            self.rep.ended = true;
        }
        if let Err(e) = self.lc.offer(&d.down, self.k) {
            self.lc.credit(d.down.budget_aj);
            self.rep.range_rejected += 1;
            log_reject(self.quiet, self.rep.range_rejected, "setpoint", &e);
        }
    }

    /// Whether a message for this tick (or a later one) has arrived.
    pub fn has_setpoint_for_tick(&self) -> bool {
        self.latest_tick.is_some_and(|t| t >= self.k)
    }

    /// Steps 2 and 3 of the next tick: the messages due are offered, withheld budget the
    /// credit line releases now is credited, the loop layer ticks (watchdog, `ΔH_ex(k)`,
    /// `E_tank(k)`, steering), the up message of tick `k` is encoded into `buf` (its length
    /// returned) and the physical system integrates one period. Before the first accepted
    /// message the layer does not run (the robot rests); once the followed session ended its
    /// plan and the node stops on it, the tick reports the final state without another
    /// control tick (a one-process run ends with the plant step of the last tick).
    pub fn tick(&mut self, buf: &mut [u8]) -> Result<usize> {
        let k = self.k;
        self.offer_due(k);
        // budget declared earlier that the credit line withheld, as far as it allows now
        let owed = self.ledger.release(k);
        if owed.net_aj() != 0 {
            self.lc.credit(owed.net_aj());
        }
        let finishing = self.finished() && self.lc.pending_aj() == 0;
        let x = self.plant.position();
        let v = self.plant.velocity();
        let mut wire = Up::<N> {
            epoch: self.rep.session_id,
            seq: k,
            tick: k,
            idle: !self.following,
            port: self.port,
            position: x.0,
            law_position: x.0,
            velocity: v.0,
            e_tank: self.lc.tank().level(),
            robot_e_kin: self.plant.kinetic_energy(),
            ..Up::default()
        };
        let mut steering = None;
        if finishing {
            wire.steering = *L::Port::steering(self.lc.held());
        } else if self.following {
            let was_safe = self.up.safe;
            let st = self.lc.tick(k, &self.plant.feedback(), &mut self.up)?;
            let up = &self.up;
            if up.safe && !was_safe {
                self.rep.watchdog_trips += 1;
                if self.first_trip.is_none() {
                    // kept in fixed arrays here (no allocation at tick time), a Trip at the end
                    let silent = k.saturating_sub(self.lc.last_delivery());
                    let silence_s = silent as f64 * self.lc.params().period;
                    self.first_trip = Some((k, silence_s, x.0, v.0));
                }
                if !self.quiet {
                    eprintln!(
                        "easc loop: watchdog: no setpoint for {} ticks, {} (position {:?})",
                        self.lc.params().watchdog_ticks,
                        self.lc.params().safe_behaviour,
                        up.position
                    );
                }
            }
            wire.law_position = up.position;
            wire.steering = up.steering;
            wire.e_kin = up.e_kin;
            wire.e_pot = up.e_pot;
            wire.e_tank = up.e_tank;
            wire.dh_ex = up.dh_ex;
            steering = Some(st);
        }
        let ledger = &self.ledger;
        let st = ledger.stats();
        wire.watchdog = self.lc.is_safe();
        wire.down_epoch = ledger.epoch();
        wire.applied_seq = ledger.highest();
        wire.credited_aj = ledger.credited_aj();
        wire.debited_aj = ledger.debited_aj();
        wire.unpaid_aj = self.lc.counters().unpaid_aj;
        wire.rejected = st.rejected().min(u32::MAX as u64) as u32;
        wire.ignored = st.ignored.min(u32::MAX as u64) as u32;
        let n = wire
            .encode(buf)
            .map_err(|e| NetError::zenoh("encode state", e))?;
        if let Some(st) = steering {
            // the environment's force at the start of the interval, as System::step adds it
            let fe = self.environment.force(&x.0, &v.0);
            self.plant.advance(&st, &fe);
        }
        self.rep.up_sent += 1;
        self.k += 1;
        self.rep.ticks = self.k;
        let status = self.status_of(&wire, finishing);
        self.status.write(&status);
        Ok(n)
    }

    /// The status of the tick whose state report is `wire` (plain numbers: no allocation).
    fn status_of(&self, wire: &Up<N>, finishing: bool) -> Status {
        let lc = &self.lc;
        let state = if finishing || self.finished() {
            NodeState::Finished
        } else if !self.following {
            NodeState::Waiting
        } else if lc.is_safe() {
            NodeState::Safe
        } else {
            NodeState::Running
        };
        let c = lc.counters();
        Status {
            state,
            tick: wire.tick,
            e_tank: wire.e_tank,
            e_kin: wire.e_kin,
            e_pot: wire.e_pot,
            battery: lc.battery().map(|_| lc.battery_charge()),
            limiter: lc.passivity_floor().map(|_| LimiterStatus {
                active: lc.last_limited().active,
                ticks: c.limited,
                withheld: c.withheld,
            }),
            watchdog_trips: self.rep.watchdog_trips,
            credit_aj: wire.credited_aj,
            debit_aj: wire.debited_aj,
            events: EventList::default(),
        }
    }

    /// The status a monitor sees (what the last tick wrote), shared with the node's status
    /// queryable.
    pub fn status_cell(&self) -> Arc<StatusCell> {
        self.status.clone()
    }

    /// What does not change while the node runs, for its status document.
    pub fn node_info(&self, keys: &Keys) -> NodeInfo {
        NodeInfo {
            role: "loop",
            session_id: self.rep.session_id,
            key_prefix: keys.prefix.clone(),
            dof: N,
            port: self.port,
            period: self.lc.params().period,
            passivity_floor: self.lc.passivity_floor(),
        }
    }

    /// Latch the safe behaviour now (the message trigger's watchdog: no message for the
    /// watchdog time on the wall clock, the loop's ticks being the messages themselves).
    pub fn trip_watchdog(&mut self) {
        if self.following {
            self.lc.trip(self.k, TripCause::Watchdog);
        }
    }

    /// The followed session ended its plan and the node stops on it.
    pub fn finished(&self) -> bool {
        self.rep.ended && self.exit_on_end
    }

    /// The next tick.
    pub fn next_tick(&self) -> u64 {
        self.k
    }
    /// Messages accepted so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }
    /// A sequence session is followed.
    pub fn following(&self) -> bool {
        self.following
    }
    /// The loop layer.
    pub fn loop_layer(&self) -> &LoopLayer<L, N> {
        &self.lc
    }
    /// The loop layer's up message of the last tick (with the port's feedback `Fb(k)`).
    pub fn last_up(&self) -> &CoreUp<N> {
        &self.up
    }
    /// The simulated physical system.
    pub fn physical_system(&self) -> &P {
        &self.plant
    }
    /// The link's ledger.
    pub fn ledger(&self) -> &BudgetLedger {
        &self.ledger
    }

    /// The report at the end of the run.
    pub fn report(&self) -> LoopReport {
        let mut rep = self.rep.clone();
        let c = self.lc.counters();
        rep.active_ticks = c.ticks;
        rep.watchdog_ticks = c.safe_ticks;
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
        rep.velocity = self.plant.velocity().0.to_vec();
        rep.first_trip = self.first_trip.map(|(tick, silence_s, x, v)| Trip {
            tick,
            silence_s,
            position: x.to_vec(),
            velocity: v.to_vec(),
        });
        rep
    }
}

/// Run the loop node until the plan ends (`exit_on_end`), `max_duration` passes or `stop` is
/// set.
pub fn run_loop<const N: usize>(cfg: &ScenarioConfig<N>, opt: &LoopOptions) -> Result<LoopReport> {
    let session_id = opt.session_id.unwrap_or_else(net::unix_nanos);
    // the stack the configuration names (plant and robot model kinds, so causality)
    easc_mujoco::host_stack!(cfg, S => run_host(stack_loop_host::<N, S>(cfg, opt, session_id)?, opt))
}

/// Run a loop host (any law, physical system and environment; its session id is its own)
/// until the plan ends (`exit_on_end`), `max_duration` passes or `stop` is set.
pub fn run_host<const N: usize, L, P, E>(
    host: LoopHost<N, L, P, E>,
    opt: &LoopOptions,
) -> Result<LoopReport>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Send + 'static,
{
    let session = net::open(Role::Loop, &opt.keys, &opt.net)?;
    let publisher = session
        .declare_publisher(opt.keys.up.clone())
        .encoding(net::up_encoding())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::RealTime)
        .express(true)
        .wait()
        .map_err(|e| NetError::zenoh("declare publisher", e))?;
    // the liveliness token and the status queryable (served from the snapshot each tick writes)
    let presence = crate::status::declare_presence(
        &session,
        &opt.keys.alive(Role::Loop),
        &opt.keys.status(Role::Loop),
        host.node_info(&opt.keys),
        host.status_cell(),
    )?;
    let node = Node {
        opt: opt.clone(),
        period: host.loop_layer().params().period,
        host,
        publisher,
        buf: [0u8; MAX_MESSAGE_LEN],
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
    drop(presence);
    let _ = session.close().wait();
    rep
}

/// A running loop node: the control path and its transport.
struct Node<const N: usize, L, P, E>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    opt: LoopOptions,
    period: f64,
    host: LoopHost<N, L, P, E>,
    publisher: zenoh::pubsub::Publisher<'static>,
    buf: [u8; MAX_MESSAGE_LEN],
    /// When the last down message arrived (message trigger: the watchdog's clock).
    last_message: Instant,
    /// When the last down message was accepted (or the node started).
    accepted_at: Instant,
    /// No more ticks (plan ended with `exit_on_end`, or an error).
    done: bool,
    /// The error that stopped a tick run in the subscriber callback.
    error: Option<NetError>,
}

impl<const N: usize, L, P, E> Node<N, L, P, E>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    /// Step 1 for one message (see [`LoopHost::accept`]).
    fn accept(&mut self, bytes: &[u8]) -> bool {
        let ok = self.host.accept(bytes);
        if ok {
            self.accepted_at = Instant::now();
        }
        ok
    }

    /// One tick of the control path, its state report published.
    fn tick(&mut self) -> Result<()> {
        let n = self.host.tick(&mut self.buf)?;
        self.publisher
            .put(&self.buf[..n])
            .wait()
            .map_err(|e| NetError::zenoh("publish state", e))?;
        Ok(())
    }

    /// The followed session ended its plan and the node stops on it.
    fn finished(&self) -> bool {
        self.host.finished()
    }

    /// Asked to stop from outside, or out of time.
    fn stopped(&mut self, start: Instant) -> bool {
        let stop = self
            .opt
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed));
        if stop && !self.host.rep.ended {
            self.host.rep.interrupted = true;
        }
        stop || self.opt.max_duration.is_some_and(|d| start.elapsed() >= d)
    }

    /// No session followed (or the followed one silent) for longer than `wait_timeout` since
    /// the last accepted message (or the start): the error to stop with.
    fn waited_too_long(&self) -> Option<NetError> {
        let since = self.accepted_at;
        let t = self.opt.wait_timeout?;
        let following = self.host.following();
        let waiting = !following || self.host.loop_layer().is_safe();
        (waiting && since.elapsed() >= t).then(|| NetError::Timeout {
            what: if following {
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
        self.host.report()
    }
}

/// Clock trigger: ticks on an absolute schedule at the period, setpoints from a FIFO channel.
fn run_clock<const N: usize, L, P, E>(
    session: &zenoh::Session,
    mut node: Node<N, L, P, E>,
) -> Result<LoopReport>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N>,
{
    let opt = node.opt.clone();
    let subscriber = session
        .declare_subscriber(opt.keys.down.as_str())
        .with(zenoh::handlers::FifoChannel::new(4096))
        .wait()
        .map_err(|e| NetError::zenoh("declare subscriber", e))?;
    let period = node.period;
    let mut accepted_before: u64 = 0;
    let start = Instant::now();
    let mut anchor = start;
    let mut anchor_tick: u64 = 0;
    let grace = opt.grace;
    let t_period = Duration::from_secs_f64(period);
    loop {
        let k = node.host.next_tick();
        // 0. wait for the tick
        let deadline = anchor + t_period.mul_f64((k - anchor_tick) as f64);
        if let Some(d) = deadline.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
        let now = Instant::now();
        let late = now.saturating_duration_since(deadline).as_secs_f64();
        let rep = &mut node.host.rep;
        rep.max_lateness = rep.max_lateness.max(late);
        if late > period {
            // a deadline miss: counted, and the schedule restarts from now instead of
            // running the missed ticks back to back (the simulated robot's time is the
            // tick count, so nothing is skipped)
            rep.late_ticks += 1;
            anchor = now;
            anchor_tick = k;
        }
        // the setpoint of this tick is normally here already (or queued, from a burst);
        // give it `grace`
        let host = &node.host;
        if host.following()
            && !host.loop_layer().is_safe()
            && host.accepted() == accepted_before
            && !host.has_setpoint_for_tick()
            && !grace.is_zero()
        {
            let until = Instant::now() + grace;
            while node.host.accepted() == accepted_before {
                match crate::recv_until(&subscriber, until, opt.spin) {
                    Ok(Some(s)) => {
                        node.accept(&s.payload().to_bytes());
                    }
                    Ok(None) => {
                        node.host.rep.grace_expired += 1;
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
        accepted_before = node.host.accepted();
        // 2., 3. the loop layer's watchdog counts this node's ticks, so a stall of the node
        // itself (during which no setpoint could have been asked for) does not trip it;
        // control, state report, plant step
        node.tick()?;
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
/// watchdog (when no message arrived for the watchdog time: the loop layer's safe behaviour
/// latched with [`LoopHost::trip_watchdog`], and an idle tick) and
/// waits for the end. The node is behind a mutex that only this thread contends for, once per
/// watchdog interval.
fn run_on_message<const N: usize, L, P, E>(
    session: &zenoh::Session,
    node: Node<N, L, P, E>,
) -> Result<LoopReport>
where
    L: ControlLaw<N>,
    P: PhysicalSystem<N, Port = L::Port>,
    E: Environment<N> + Send + 'static,
{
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
            if let Err(e) = n.tick() {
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
                // no message for the watchdog time on the wall clock (the ticks are the
                // messages here): the loop layer's safe behaviour, and an idle tick
                n.last_message = now;
                n.host.trip_watchdog();
                n.tick()?;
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
