//! The real-time executor: loop and sequence layers as two threads on absolute-time schedules,
//! connected by preallocated lock-free SPSC queues, plus an optional recorder thread.
//!
//! See `docs/realtime.md` for the schedule, the deadline-miss policy and the watchdog.

use crate::clock::{monotonic_ns, realtime_ns, sleep_until};
use crate::error::{Result, RuntimeError};
use crate::hardware::{HardwareInterface, SimulatedPlant};
use crate::record::{
    stats_json, EventKind, EventRecord, Layer, LoopRecord, McapSink, Record, RunCounters, RunInfo,
    SequenceRecord,
};
use crate::rt::{self, Applied, RtOutcome, RtSettings};
use crate::stats::LayerStats;
use easc_core::control::{LoopController, LoopOutput};
use easc_core::energy::TankSnapshot;
use easc_core::ports::{Force, ForcePosition, Position};
use easc_core::sequence::{SequenceController, SequenceFeedback, SequenceOutput};
use easc_core::ScenarioConfig;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

pub use easc_core::policy::SafeBehaviour;

/// Deterministic faults injected into a run (for tests and demonstrations). Checked with one
/// comparison per tick; nothing is allocated during the run.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct FaultPlan {
    /// `(loop tick, ns)`: after computing this tick (or the first tick run after it, if it was
    /// skipped), the loop thread sleeps this long before writing the steering (an overrun; the
    /// following releases are missed). Strictly increasing ticks.
    pub loop_overruns: Vec<(u64, u64)>,
    /// `(sequence tick, ns)`: the sequence thread stalls this long at this tick, or the first one
    /// it runs after it (no setpoints;
    /// longer than the watchdog timeout trips it). `u64::MAX` = until the run ends.
    pub sequence_stall: Option<(u64, u64)>,
    /// The recorder thread sleeps this long before it starts draining its queues (the queues
    /// fill up and records are dropped and counted) \[ns\].
    pub recorder_stall_ns: Option<u64>,
}

/// Settings of a real-time run.
#[derive(Debug, Clone)]
pub struct ExecutorConfig {
    /// Loop period \[ns\] (1 kHz = 1_000_000, 10 kHz = 100_000).
    pub loop_period_ns: u64,
    /// Sequence period in loop ticks (e.g. 10: a 100 Hz EaSC over a 1 kHz loop).
    pub divider: u32,
    /// Run length \[s\]; the run has `round(duration/T) + 1` loop ticks (tick 0 at t = 0).
    pub duration_s: f64,
    /// Watchdog: longest time without a setpoint delivery before the safe behaviour \[ns\].
    pub watchdog_timeout_ns: u64,
    /// Stall limit: a loop wake-up later than this after its release latches the safe
    /// behaviour too (the control law is discrete-time with period `T`: after a gap of many
    /// periods its derivative and integral terms are wrong and it can inject large forces).
    /// `None` = never \[ns\].
    pub stall_limit_ns: Option<u64>,
    /// Safe behaviour after a watchdog trip.
    pub safe_behaviour: SafeBehaviour,
    /// Opt-in real-time settings.
    pub rt: RtSettings,
    /// Setpoint queue capacity, in bursts of `divider` setpoints (≥ 2).
    pub queue_bursts: usize,
    /// Write an MCAP recording here.
    pub record: Option<PathBuf>,
    /// Capacity of the loop → recorder queue \[records\].
    pub record_queue: usize,
    /// Sub-steps per loop period of the simulated plant (used by [`run_scenario`]).
    pub plant_substeps: u32,
    /// E_tank below `−tank_event_epsilon` raises `tank_below_zero`; back to ≥ 0 raises
    /// `tank_recovered` (a hysteresis, so a tank hovering at 0 J does not flood the log) \[J\].
    pub tank_event_epsilon: f64,
    /// Faults to inject.
    pub faults: FaultPlan,
    /// Functions called on each layer's thread just before its first tick and right after its
    /// last one, with the layer name (`"loop"`, `"sequence"`) — e.g. to register the thread
    /// with a tracer, or (in the tests) to count allocations made during the ticks.
    pub thread_hooks: Option<ThreadHooks>,
    /// Stop request: when this holds a non-zero value (a signal number, stored by a signal
    /// handler — `easc run --realtime` registers SIGINT and SIGTERM, see
    /// [`crate::cli::run_realtime_any_rates`]) the loop layer stops before its next tick, and the
    /// run ends normally: the recording and the report are finalized and say it was
    /// interrupted. One atomic load per tick, no syscall.
    pub interrupt: Option<Arc<AtomicUsize>>,
}

/// See [`ExecutorConfig::thread_hooks`].
#[derive(Debug, Clone, Copy)]
pub struct ThreadHooks {
    /// Called before the first tick.
    pub start: fn(&'static str),
    /// Called after the last tick.
    pub end: fn(&'static str),
}

impl Default for ExecutorConfig {
    fn default() -> Self {
        Self {
            loop_period_ns: 1_000_000,
            divider: 10,
            duration_s: 3.0,
            watchdog_timeout_ns: 50_000_000,
            stall_limit_ns: Some(20_000_000),
            safe_behaviour: SafeBehaviour::Brake,
            rt: RtSettings::default(),
            queue_bursts: 4,
            record: None,
            record_queue: 1 << 15,
            plant_substeps: 10,
            tank_event_epsilon: 1e-6,
            faults: FaultPlan::default(),
            thread_hooks: None,
            interrupt: None,
        }
    }
}

impl ExecutorConfig {
    fn validate(&self) -> Result<u64> {
        let bad = |name, value: String, expected| {
            Err(RuntimeError::InvalidSetting {
                name,
                value,
                expected,
            })
        };
        if !(10_000..=1_000_000_000).contains(&self.loop_period_ns) {
            return bad(
                "loop_period",
                format!("{} ns", self.loop_period_ns),
                "a period between 10 µs and 1 s",
            );
        }
        if self.divider == 0 || self.divider > 100_000 {
            return bad("divider", self.divider.to_string(), "1..=100000 loop ticks");
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 86_400.0) {
            return bad(
                "duration",
                format!("{}", self.duration_s),
                "a finite duration in (0, 86400] s",
            );
        }
        let seq_period = self.loop_period_ns * self.divider as u64;
        if self.watchdog_timeout_ns < 2 * seq_period {
            return bad(
                "watchdog_timeout",
                format!("{} ns", self.watchdog_timeout_ns),
                "at least two sequence periods",
            );
        }
        if matches!(self.stall_limit_ns, Some(l) if l < 2 * self.loop_period_ns) {
            return bad(
                "stall_limit",
                format!("{:?} ns", self.stall_limit_ns),
                "at least two loop periods (or none)",
            );
        }
        if self.queue_bursts < 2 {
            return bad("queue_bursts", self.queue_bursts.to_string(), "at least 2");
        }
        if self.record_queue < 16 {
            return bad(
                "record_queue",
                self.record_queue.to_string(),
                "at least 16 records",
            );
        }
        if self.plant_substeps == 0 || self.loop_period_ns % self.plant_substeps as u64 != 0 {
            return bad(
                "plant_substeps",
                self.plant_substeps.to_string(),
                "a divisor (> 0) of the loop period in ns",
            );
        }
        if !(self.tank_event_epsilon.is_finite() && self.tank_event_epsilon >= 0.0) {
            return bad(
                "tank_event_epsilon",
                format!("{}", self.tank_event_epsilon),
                "a finite energy >= 0 [J]",
            );
        }
        if self
            .faults
            .loop_overruns
            .windows(2)
            .any(|w| w[0].0 >= w[1].0)
        {
            return bad(
                "faults.loop_overruns",
                format!("{:?}", self.faults.loop_overruns),
                "strictly increasing ticks",
            );
        }
        if let Some(p) = self.rt.fifo_priority {
            let (lo, hi) = rt::fifo_range();
            // the loop thread gets P, the sequence thread P − 1: both must be valid
            if p <= lo || p > hi {
                return bad(
                    "--fifo",
                    p.to_string(),
                    "a SCHED_FIFO priority in 2..=99 (the loop thread gets P, the sequence thread P-1; valid SCHED_FIFO priorities are 1..=99)",
                );
            }
        }
        let ticks = (self.duration_s * 1e9 / self.loop_period_ns as f64).round() as u64 + 1;
        Ok(ticks)
    }
}

/// Event counters by kind (index = `EventKind as usize`).
pub type EventCounts = [u64; 8];

/// The outcome of a real-time run.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Loop ticks scheduled (`ticks_run + ticks_skipped` of the loop layer).
    pub ticks_total: u64,
    /// Loop-layer timing.
    pub loop_stats: LayerStats,
    /// Sequence-layer timing.
    pub sequence_stats: LayerStats,
    /// Budget and recording counters.
    pub counters: RunCounters,
    /// What the real-time settings did.
    pub rt: RtOutcome,
    /// Events raised, by kind.
    pub events: EventCounts,
    /// E_tank at the end \[J\].
    pub e_tank_final: f64,
    /// Σ ΔH_ex \[J\].
    pub energy_exchanged: f64,
    /// The tank's exact ledger at the end.
    pub tank: TankSnapshot,
    /// Messages written to the recording (0 without one).
    pub records_written: u64,
    /// The recording, if any.
    pub recording: Option<PathBuf>,
    /// Loop period \[ns\] and divider, for printing.
    pub loop_period_ns: u64,
    /// Sequence period in loop ticks.
    pub divider: u32,
    /// The run was stopped early by a stop request (a signal), see
    /// [`ExecutorConfig::interrupt`].
    pub interrupted: Option<Interruption>,
    /// The recording failed (e.g. a full disk): the error, naming the file and what was kept.
    /// The run itself went on to its end.
    pub recording_error: Option<String>,
}

/// When and how a run was stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interruption {
    /// The signal number (SIGINT = 2, SIGTERM = 15; any other value: a stop requested by code).
    pub signal: usize,
    /// The first loop tick not run.
    pub at_tick: u64,
    /// Its nominal time `at_tick · T` \[s\].
    pub t_s: f64,
    /// UNIX time when the loop layer stopped \[ns\].
    pub unix_ns: u64,
}

impl Interruption {
    /// `SIGINT`, `SIGTERM`, or `signal N`.
    pub fn signal_name(&self) -> String {
        match self.signal as i32 {
            libc::SIGINT => "SIGINT".into(),
            libc::SIGTERM => "SIGTERM".into(),
            n => format!("signal {n}"),
        }
    }
    /// As JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "signal": self.signal_name(),
            "at_tick": self.at_tick,
            "t_s": self.t_s,
            "unix_ns": self.unix_ns,
        })
    }
    /// Key/value pairs for the recording's `easc.run_end` metadata.
    pub fn run_end(&self) -> Vec<(&'static str, String)> {
        vec![
            ("ended", "interrupted".into()),
            ("signal", self.signal_name()),
            ("at_tick", self.at_tick.to_string()),
            ("t_s", self.t_s.to_string()),
            ("unix_ns", self.unix_ns.to_string()),
        ]
    }
}

const EVENT_KINDS: [EventKind; 8] = [
    EventKind::DeadlineMiss,
    EventKind::TicksSkipped,
    EventKind::Watchdog,
    EventKind::TankBelowZero,
    EventKind::TankRecovered,
    EventKind::SetpointStarved,
    EventKind::SequenceBackpressure,
    EventKind::Stall,
];

impl RunReport {
    /// The report as JSON (what `easc run --realtime` prints and logs).
    pub fn to_json(&self) -> serde_json::Value {
        let mut ev = serde_json::Map::new();
        for (i, k) in EVENT_KINDS.iter().enumerate() {
            ev.insert(k.name().into(), self.events[i].into());
        }
        serde_json::json!({
            "loop_period_ns": self.loop_period_ns,
            "sequence_divider": self.divider,
            "ticks_total": self.ticks_total,
            "loop": self.loop_stats.to_json(),
            "sequence": self.sequence_stats.to_json(),
            "events": ev,
            "records_dropped": self.counters.records_dropped,
            "records_written": self.records_written,
            "budget_sent_J": self.counters.budget_sent,
            "budget_credited_J": self.counters.budget_credited,
            "budget_discarded_J": self.counters.budget_discarded,
            "starved_ticks": self.counters.starved_ticks,
            "watchdog_tick": self.counters.watchdog_tick,
            "stall_tick": self.counters.stall_tick,
            "energy_exchanged_J": self.energy_exchanged,
            "e_tank_final_J": self.e_tank_final,
            "rt": self.rt.to_json(),
            "recording": self.recording.as_ref().map(|p| p.display().to_string()),
            "recording_error": self.recording_error,
            "interrupted": self.interrupted.as_ref().map(Interruption::to_json),
        })
    }

    /// `true` when the run or its recording did not go as asked: the watchdog tripped, a stall
    /// latched the safe behaviour, records were dropped, the run was interrupted or the
    /// recording failed (`easc run --realtime` then exits 1).
    pub fn found_problem(&self) -> bool {
        self.counters.watchdog_tick.is_some()
            || self.counters.stall_tick.is_some()
            || self.counters.records_dropped > 0
            || self.interrupted.is_some()
            || self.recording_error.is_some()
    }

    /// A short human-readable report.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let us = |ns: u64| ns as f64 / 1e3;
        s += &format!(
            "real-time run: loop {:.1} Hz, sequence every {} loop ticks, {} ticks scheduled\n",
            1e9 / self.loop_period_ns as f64,
            self.divider,
            self.ticks_total
        );
        for (name, st) in [
            ("loop", &self.loop_stats),
            ("sequence", &self.sequence_stats),
        ] {
            s += &format!(
                "  {name:<8} run {} skipped {} deadline misses {}\n",
                st.ticks_run, st.ticks_skipped, st.deadline_misses
            );
            for (what, h) in [("wake-up", &st.wake_latency), ("compute", &st.compute)] {
                s += &format!(
                    "    {what:<8} p50 {:>9.2} µs  p99 {:>9.2} µs  p99.9 {:>9.2} µs  max {:>9.2} µs\n",
                    us(h.quantile(0.5)),
                    us(h.quantile(0.99)),
                    us(h.quantile(0.999)),
                    us(h.max())
                );
            }
        }
        s += &format!(
            "  energy: budget sent {:.6} J, credited {:.6} J, discarded after watchdog {:.6} J, exchanged {:.6} J, E_tank final {:.6} J\n",
            self.counters.budget_sent,
            self.counters.budget_credited,
            self.counters.budget_discarded,
            self.energy_exchanged,
            self.e_tank_final
        );
        let evs: Vec<String> = EVENT_KINDS
            .iter()
            .enumerate()
            .filter(|(i, _)| self.events[*i] > 0)
            .map(|(i, k)| format!("{} {}", k.name(), self.events[i]))
            .collect();
        s += &format!(
            "  events: {}\n",
            if evs.is_empty() {
                "none".into()
            } else {
                evs.join(", ")
            }
        );
        if let Some(k) = self.counters.stall_tick {
            s += &format!("  STALL at loop tick {k} (woke later than the stall limit): safe behaviour, no budget credited after it\n");
        }
        if let Some(k) = self.counters.watchdog_tick {
            s += &format!("  WATCHDOG tripped at loop tick {k}: safe behaviour, no budget credited after it\n");
        }
        if let Some(i) = &self.interrupted {
            s += &format!(
                "  INTERRUPTED by {} before loop tick {} (t = {} s): the run stopped early; outputs and recording were finalized\n",
                i.signal_name(),
                i.at_tick,
                i.t_s
            );
        }
        if let Some(e) = &self.recording_error {
            s += &format!("  RECORDING FAILED: {e}\n");
        }
        if let Some(p) = &self.recording {
            s += &format!(
                "  recording {}: {} messages, {} records dropped{}\n",
                p.display(),
                self.records_written,
                self.counters.records_dropped,
                if self.counters.records_dropped > 0 {
                    " (QUEUE FULL: the recording is incomplete)"
                } else {
                    ""
                }
            );
        }
        for (k, v) in self.rt.lines() {
            if *v != Applied::NotRequested {
                s += &format!("  {k}: {v}\n");
            }
        }
        s
    }
}

#[derive(Clone, Copy)]
struct SetpointItem<const N: usize> {
    tick: u64,
    out: SequenceOutput<N>,
}

/// Build the EaSC and the loop controller of a scenario at the loop period.
fn build<const N: usize>(
    cfg: &ScenarioConfig<N>,
    period: f64,
    initial: Position<N>,
) -> Result<(SequenceController<N>, LoopController<N>)> {
    let easc = cfg.easc.sequence_controller(period)?;
    let lc = cfg.loop_controller.loop_controller(period, initial)?;
    Ok((easc, lc))
}

/// The simulated plant of a scenario, sub-stepped `substeps` times per loop period.
pub fn simulated_plant<const N: usize>(
    cfg: &ScenarioConfig<N>,
    loop_period_ns: u64,
    substeps: u32,
) -> Result<SimulatedPlant<N>> {
    Ok(SimulatedPlant::new(
        cfg.plant,
        cfg.environment,
        (loop_period_ns / substeps.max(1) as u64).max(1),
    )?)
}

/// Run a scenario in real time against its simulated plant. Returns the report and the plant
/// (whose [`actuator_work`](SimulatedPlant::actuator_work) is an independent energy ledger).
pub fn run_scenario<const N: usize>(
    cfg: &ScenarioConfig<N>,
    ex: &ExecutorConfig,
) -> Result<(RunReport, SimulatedPlant<N>)> {
    ex.validate()?;
    let mut plant = simulated_plant(cfg, ex.loop_period_ns, ex.plant_substeps)?;
    let report = run_realtime(cfg, &mut plant, ex)?;
    Ok((report, plant))
}

struct Emitter<'a, const N: usize> {
    q: Option<&'a mut rtrb::Producer<Record<N>>>,
    dropped: u64,
    events: EventCounts,
    layer: Layer,
}

impl<const N: usize> Emitter<'_, N> {
    #[inline]
    fn push(&mut self, r: Record<N>) {
        if let Some(q) = self.q.as_deref_mut() {
            if q.push(r).is_err() {
                self.dropped += 1;
            }
        }
    }
    #[inline]
    fn event(&mut self, kind: EventKind, tick: u64, t_ns: u64, value: f64) {
        self.events[kind as usize] += 1;
        self.push(Record::Event(EventRecord {
            tick,
            t_ns,
            layer: self.layer,
            kind,
            value,
        }));
    }
}

struct LoopResult {
    stats: LayerStats,
    dropped: u64,
    events: EventCounts,
    credited: f64,
    discarded: f64,
    starved: u64,
    watchdog_tick: Option<u64>,
    stall_tick: Option<u64>,
    exchanged: f64,
    tank: TankSnapshot,
    e_tank: f64,
    error: Option<RuntimeError>,
    /// (first tick not run, signal) when a stop request ended the loop.
    interrupted: Option<(u64, usize)>,
}

struct SeqResult {
    stats: LayerStats,
    dropped: u64,
    events: EventCounts,
    sent: f64,
    priority: Applied,
    affinity: Applied,
}

/// Run `cfg`'s EaSC and loop controller in real time against `hw`.
///
/// Threads: the loop layer (period `T`, `SCHED_FIFO` priority `p` if requested), the sequence
/// layer (period `divider·T`, priority `p − 1`) and, with a recording, a recorder thread at
/// normal priority. Returns when all ticks are done, or at the first hardware/control fault
/// (after writing the hardware's safe steering once).
pub fn run_realtime<const N: usize, H>(
    cfg: &ScenarioConfig<N>,
    hw: &mut H,
    ex: &ExecutorConfig,
) -> Result<RunReport>
where
    H: HardwareInterface<ForcePosition, N> + Send,
{
    let total = ex.validate()?;
    let period_ns = ex.loop_period_ns;
    let period = period_ns as f64 * 1e-9;
    let div = ex.divider as u64;
    let mut outcome = RtOutcome::default();
    if let Some(p) = ex.rt.fifo_priority {
        // asked for real-time priorities: refuse the run up front if the OS will not grant
        // them, rather than run the two layers at priorities other than asked
        rt::probe_fifo(p)?;
    }
    if ex.rt.mlockall {
        outcome.mlockall = rt::lock_memory();
    }

    let start_probe = monotonic_ns();
    let x0 = hw
        .initial_feedback(start_probe)
        .map_err(|source| RuntimeError::Hardware { tick: 0, source })?;
    let (mut easc, mut lc) = build(cfg, period, x0)?;
    let fb0 = SequenceFeedback::initial(x0, lc.tank().level());

    // Queues, all preallocated here.
    let (mut sp_tx, mut sp_rx) =
        rtrb::RingBuffer::<SetpointItem<N>>::new(ex.queue_bursts * div as usize);
    let (mut fb_tx, mut fb_rx) = rtrb::RingBuffer::<SequenceFeedback<N>>::new(2 * div as usize + 8);
    let recording = ex.record.is_some();
    let (mut rec_loop_tx, mut rec_loop_rx) =
        rtrb::RingBuffer::<Record<N>>::new(if recording { ex.record_queue } else { 1 });
    let (mut rec_seq_tx, mut rec_seq_rx) =
        rtrb::RingBuffer::<Record<N>>::new(if recording { 4096 } else { 1 });

    // Prime burst 0 (loop ticks 0..divider) with the initial feedback, before the clock starts.
    let mut sent = 0.0;
    let mut out = SequenceOutput::default();
    for tick in 0..div.min(total) {
        easc.tick_into(&fb0, &mut out);
        sent += out.dh_budget;
        let _ = sp_tx.push(SetpointItem { tick, out });
    }

    let mut sink = match &ex.record {
        Some(path) => {
            let info = RunInfo {
                scenario: cfg.name.clone(),
                dof: N,
                mode: "realtime",
                loop_period: period,
                divider: ex.divider,
                tank_initial: cfg.loop_controller.energy_tank.initial,
                initial_feedback: x0.0.to_vec(),
                hardware: hw.name().into(),
                start_unix_ns: 0, // set below, once t0 is known
                settings: serde_json::Value::Null,
            };
            Some((path.clone(), info))
        }
        None => None,
    };

    let stop = AtomicBool::new(false);
    let rec_stop = AtomicBool::new(false);
    // t0: the release of loop tick 0, a little ahead so the threads are up and configured.
    let t0 = monotonic_ns() + 20_000_000;
    let unix_at_t0 = realtime_ns() + (t0 - monotonic_ns());
    let t_end = t0 + total * period_ns;
    if let Some((_, info)) = &mut sink {
        info.start_unix_ns = unix_at_t0;
        info.settings = serde_json::json!({
            "watchdog_timeout_s": ex.watchdog_timeout_ns as f64 * 1e-9,
            "stall_limit_s": ex.stall_limit_ns.map(|l| l as f64 * 1e-9),
            "safe_behaviour": ex.safe_behaviour.name(),
            "queue_bursts": ex.queue_bursts,
            "record_queue": ex.record_queue,
            "rt": {
                "fifo_priority": ex.rt.fifo_priority,
                "mlockall": ex.rt.mlockall,
                "loop_cpu": ex.rt.loop_cpu,
                "sequence_cpu": ex.rt.sequence_cpu,
            },
            "faults": {
                "loop_overruns": ex.faults.loop_overruns,
                "sequence_stall": ex.faults.sequence_stall,
            },
        });
    }
    let mut sink = match sink {
        Some((path, info)) => Some(McapSink::<N>::create(&path, &info)?),
        None => None,
    };

    let kd = cfg.loop_controller.control_law.kd;
    let loop_prio = ex.rt.fifo_priority;
    let seq_prio = ex.rt.fifo_priority.map(|p| p - 1);

    let (loop_res, seq_res, rec_res) = std::thread::scope(|s| {
        // ---- recorder thread ----
        let recorder_stall = ex.faults.recorder_stall_ns;
        let recorder = sink.as_mut().map(|sink| {
            let rx1 = &mut rec_loop_rx;
            let rx2 = &mut rec_seq_rx;
            let rec_stop = &rec_stop;
            std::thread::Builder::new()
                .name("easc-recorder".into())
                .spawn_scoped(s, move || -> Result<()> {
                    if let Some(d) = recorder_stall {
                        sleep_until(monotonic_ns() + d);
                    }
                    loop {
                        let mut n = 0;
                        while let Ok(r) = rx1.pop() {
                            write_record(sink, &r)?;
                            n += 1;
                        }
                        while let Ok(r) = rx2.pop() {
                            write_record(sink, &r)?;
                            n += 1;
                        }
                        if n == 0 {
                            if rec_stop.load(Ordering::Acquire) && rx1.is_empty() && rx2.is_empty()
                            {
                                return Ok(());
                            }
                            std::thread::sleep(std::time::Duration::from_micros(500));
                        }
                    }
                })
        });

        // ---- sequence thread ----
        let stop_ref = &stop;
        let faults = &ex.faults;
        let seq_tx_rec = &mut rec_seq_tx;
        let sp_tx = &mut sp_tx;
        let fb_rx = &mut fb_rx;
        let easc = &mut easc;
        let seq = std::thread::Builder::new()
            .name("easc-sequence".into())
            .spawn_scoped(s, move || {
                let (priority, affinity) = rt::apply_thread(seq_prio, ex.rt.sequence_cpu);
                let mut em = Emitter {
                    q: recording.then_some(seq_tx_rec),
                    dropped: 0,
                    events: [0; 8],
                    layer: Layer::Sequence,
                };
                let mut st = LayerStats::default();
                let ts = period_ns * div;
                let mut fb = fb0;
                let mut next_tick = div.min(total);
                let mut out = SequenceOutput::default();
                let mut sent = 0.0;
                let mut j: u64 = 0;
                let mut stalled = false;
                let seq_total = total.div_ceil(div);
                if let Some(h) = ex.thread_hooks {
                    (h.start)("sequence");
                }
                while j < seq_total && !stop_ref.load(Ordering::Acquire) {
                    let release = t0 + j * ts;
                    sleep_until(release);
                    let wake = monotonic_ns();
                    if stop_ref.load(Ordering::Acquire) {
                        break;
                    }
                    let latency = wake as i64 - release as i64;
                    let mut skipped = 0;
                    if wake >= release + ts {
                        let jn = (wake - t0) / ts;
                        if jn >= seq_total {
                            st.ticks_skipped += seq_total - j;
                            break;
                        }
                        skipped = jn - j;
                        j = jn;
                        st.ticks_skipped += skipped;
                        em.event(EventKind::TicksSkipped, j, wake - t0, skipped as f64);
                    }
                    if let Some((at, d)) = faults.sequence_stall {
                        if at <= j && !stalled {
                            stalled = true;
                            sleep_until(wake.saturating_add(d).min(t_end));
                        }
                    }
                    while let Ok(f) = fb_rx.pop() {
                        fb = f;
                    }
                    let first = next_tick.max((j + 1) * div);
                    let last = ((j + 2) * div).min(total);
                    let mut produced = 0;
                    if first < last {
                        let need = (last - first) as usize;
                        if sp_tx.slots() < need {
                            em.event(
                                EventKind::SequenceBackpressure,
                                j,
                                wake - t0,
                                sp_tx.slots() as f64,
                            );
                        } else {
                            for tick in first..last {
                                easc.tick_into(&fb, &mut out);
                                sent += out.dh_budget;
                                let _ = sp_tx.push(SetpointItem { tick, out });
                            }
                            produced = last - first;
                            next_tick = last;
                        }
                    }
                    let end = monotonic_ns();
                    let missed = end > release + ts * (skipped + 1);
                    st.ticks_run += 1;
                    st.wake_latency.record(latency.max(0) as u64);
                    st.compute.record(end - wake);
                    if missed {
                        st.deadline_misses += 1;
                        em.event(
                            EventKind::DeadlineMiss,
                            j,
                            wake - t0,
                            (end - release - ts * (skipped + 1)) as f64 * 1e-9,
                        );
                    }
                    em.push(Record::Sequence(SequenceRecord {
                        tick: j,
                        release_ns: j * ts,
                        wake_latency_ns: latency,
                        compute_ns: (end - wake) as i64,
                        skipped_before: skipped,
                        deadline_missed: missed,
                        first_loop_tick: first,
                        produced,
                    }));
                    j += 1;
                }
                if let Some(h) = ex.thread_hooks {
                    (h.end)("sequence");
                }
                SeqResult {
                    stats: st,
                    dropped: em.dropped,
                    events: em.events,
                    sent,
                    priority,
                    affinity,
                }
            });

        // ---- loop thread ----
        let loop_tx_rec = &mut rec_loop_tx;
        let sp_rx = &mut sp_rx;
        let fb_tx = &mut fb_tx;
        let lc = &mut lc;
        let hw = &mut *hw;
        let lp = std::thread::Builder::new()
            .name("easc-loop".into())
            .spawn_scoped(s, move || {
                let applied = rt::apply_thread(loop_prio, ex.rt.loop_cpu);
                let mut em = Emitter {
                    q: recording.then_some(loop_tx_rec),
                    dropped: 0,
                    events: [0; 8],
                    layer: Layer::Loop,
                };
                let r = loop_layer(LoopCtx {
                    hw,
                    lc,
                    sp_rx,
                    fb_tx,
                    em: &mut em,
                    t0,
                    period_ns,
                    total,
                    ex,
                    kd,
                });
                if r.error.is_some() || r.interrupted.is_some() {
                    // abort: the sequence layer stops at its next wake-up
                    stop_ref.store(true, Ordering::Release);
                }
                (r, em.dropped, em.events, applied)
            });
        let lp = lp.map_err(|e| RuntimeError::Thread {
            thread: "easc-loop",
            detail: e.to_string(),
        });
        let loop_out = lp.and_then(|h| {
            h.join().map_err(|_| RuntimeError::Thread {
                thread: "easc-loop",
                detail: "panicked".into(),
            })
        });
        let seq_out = seq
            .map_err(|e| RuntimeError::Thread {
                thread: "easc-sequence",
                detail: e.to_string(),
            })
            .and_then(|h| {
                h.join().map_err(|_| RuntimeError::Thread {
                    thread: "easc-sequence",
                    detail: "panicked".into(),
                })
            });
        rec_stop.store(true, Ordering::Release);
        let rec_out = recorder.map(|r| {
            r.map_err(|e| RuntimeError::Thread {
                thread: "easc-recorder",
                detail: e.to_string(),
            })
            .and_then(|h| {
                h.join().map_err(|_| RuntimeError::Thread {
                    thread: "easc-recorder",
                    detail: "panicked".into(),
                })?
            })
        });
        (loop_out, seq_out, rec_out)
    });
    let (mut lr, ldropped, levents, (lprio, laff)) = loop_res?;
    let sr = seq_res?;
    outcome.loop_priority = lprio;
    outcome.loop_affinity = laff;
    outcome.sequence_priority = sr.priority;
    outcome.sequence_affinity = sr.affinity;
    lr.dropped = ldropped;
    lr.events = levents;
    let mut events = [0u64; 8];
    for (i, e) in events.iter_mut().enumerate() {
        *e = lr.events[i] + sr.events[i];
    }
    let counters = RunCounters {
        records_dropped: lr.dropped + sr.dropped,
        budget_sent: sent + sr.sent,
        budget_credited: lr.credited,
        budget_discarded: lr.discarded,
        starved_ticks: lr.starved,
        watchdog_tick: lr.watchdog_tick,
        stall_tick: lr.stall_tick,
    };
    let mut report = RunReport {
        ticks_total: total,
        loop_stats: lr.stats,
        sequence_stats: sr.stats,
        counters,
        rt: outcome,
        events,
        e_tank_final: lr.e_tank,
        energy_exchanged: lr.exchanged,
        tank: lr.tank,
        records_written: 0,
        recording: ex.record.clone(),
        loop_period_ns: period_ns,
        divider: ex.divider,
        interrupted: lr.interrupted.map(|(k, signal)| Interruption {
            signal,
            at_tick: k,
            t_s: k as f64 * period,
            unix_ns: unix_at_t0.saturating_add(k * period_ns),
        }),
        recording_error: None,
    };
    if let Some(sink) = sink {
        match rec_res.and_then(|r| r.err()) {
            // the recorder failed (a full disk…): the file keeps what was written before
            Some(e) => {
                report.records_written = sink.messages_written();
                report.recording_error = Some(e.to_string());
            }
            None => {
                let stats = stats_json(
                    &report.loop_stats,
                    &report.sequence_stats,
                    &report.counters,
                    serde_json::json!({
                        "rt": report.rt.to_json(),
                        "e_tank_final_J": report.e_tank_final,
                        "interrupted": report.interrupted.as_ref().map(Interruption::to_json),
                    }),
                );
                let (end_ns, run_end) = match &report.interrupted {
                    Some(i) => (i.at_tick * period_ns, i.run_end()),
                    None => (t_end - t0, vec![("ended", "completed".to_string())]),
                };
                report.records_written = sink.messages_written();
                match sink.finish(&stats, end_ns, &run_end) {
                    Ok(n) => report.records_written = n,
                    Err(e) => report.recording_error = Some(e.to_string()),
                }
            }
        }
    }
    if let Some(e) = lr.error.take() {
        return Err(e);
    }
    Ok(report)
}

fn write_record<const N: usize>(sink: &mut McapSink<N>, r: &Record<N>) -> Result<()> {
    match r {
        Record::Loop(l) => sink.write_loop(l),
        Record::Sequence(s) => sink.write_sequence(s),
        Record::Event(e) => sink.write_event(e),
    }
}

struct LoopCtx<'a, 'q, const N: usize, H> {
    hw: &'a mut H,
    lc: &'a mut LoopController<N>,
    sp_rx: &'a mut rtrb::Consumer<SetpointItem<N>>,
    fb_tx: &'a mut rtrb::Producer<SequenceFeedback<N>>,
    em: &'a mut Emitter<'q, N>,
    t0: u64,
    period_ns: u64,
    total: u64,
    ex: &'a ExecutorConfig,
    kd: [f64; N],
}

/// The loop layer's schedule. Per tick (see docs/realtime.md): wake at the absolute release,
/// skip whole missed periods, read feedback, take the setpoints due, watchdog, control law +
/// energy observer, write steering, report feedback up, log.
fn loop_layer<const N: usize, H: HardwareInterface<ForcePosition, N>>(
    c: LoopCtx<'_, '_, N, H>,
) -> LoopResult {
    let LoopCtx {
        hw,
        lc,
        sp_rx,
        fb_tx,
        em,
        t0,
        period_ns,
        total,
        ex,
        kd,
    } = c;
    let period = period_ns as f64 * 1e-9;
    let mut st = LayerStats::default();
    let mut out = LoopOutput::<N>::default();
    let mut current = SequenceOutput::<N>::default();
    let mut have_setpoint = false;
    let mut tripped = false;
    let mut hold = Position::<N>::ZERO;
    let mut prev_fb = *lc.observer().sampler.previous_feedback();
    let mut prev_stamp: Option<u64> = None;
    let mut stall_tick = None;
    let mut last_delivery = t0;
    let mut credited = 0.0;
    let mut discarded = 0.0;
    let mut exchanged = 0.0;
    let mut starved = 0;
    let mut watchdog_tick = None;
    let mut below = false;
    let mut starving = false;
    let mut fault_idx = 0usize;
    let overruns = &ex.faults.loop_overruns;
    let mut error = None;
    let mut interrupted = None;
    let interrupt = ex.interrupt.as_deref();
    let mut k: u64 = 0;
    if let Some(h) = ex.thread_hooks {
        (h.start)("loop");
    }
    while k < total {
        if let Some(f) = interrupt {
            let sig = f.load(Ordering::Relaxed);
            if sig != 0 {
                interrupted = Some((k, sig));
                break;
            }
        }
        let release0 = t0 + k * period_ns;
        sleep_until(release0);
        let wake = monotonic_ns();
        let latency = wake as i64 - release0 as i64;
        let mut skipped = 0;
        if wake >= release0 + period_ns {
            // Deadline-miss policy: skip the releases that have passed, run the current one.
            let kn = (wake - t0) / period_ns;
            skipped = kn - k;
            if kn >= total {
                st.ticks_skipped += total - k;
                break;
            }
            st.ticks_skipped += skipped;
            k = kn;
            em.event(EventKind::TicksSkipped, k, wake - t0, skipped as f64);
        }
        let release = t0 + k * period_ns;
        if !tripped {
            if let Some(limit) = ex.stall_limit_ns {
                if wake - release0 > limit {
                    tripped = true;
                    stall_tick = Some(k);
                    em.event(
                        EventKind::Stall,
                        k,
                        wake - t0,
                        (wake - release0) as f64 * 1e-9,
                    );
                }
            }
        }

        // 1. feedback of this tick
        let fb = match hw.read_feedback(wake) {
            Ok(f) => f,
            Err(source) => {
                error = Some(RuntimeError::Hardware { tick: k, source });
                break;
            }
        };
        // 2. setpoints due: every item for a tick <= k is taken now; its budget is credited once
        let mut budget = 0.0;
        let mut fresh = false;
        let mut delivered = false;
        while let Ok(item) = sp_rx.peek() {
            if item.tick > k {
                break;
            }
            let item = *item;
            let _ = sp_rx.pop();
            delivered = true;
            if tripped {
                discarded += item.out.dh_budget;
                continue;
            }
            budget += item.out.dh_budget;
            current = item.out;
            have_setpoint = true;
            fresh |= item.tick == k;
        }
        if delivered && !tripped {
            last_delivery = wake;
        }
        if !fresh && !tripped {
            starved += 1;
            if !starving {
                // one event per streak of starved ticks
                em.event(EventKind::SetpointStarved, k, wake - t0, 0.0);
            }
        }
        starving = !fresh;
        if stall_tick == Some(k) {
            hold = fb.value;
        }
        // 3. watchdog
        if !tripped && !fresh && wake.saturating_sub(last_delivery) > ex.watchdog_timeout_ns {
            tripped = true;
            watchdog_tick = Some(k);
            hold = fb.value;
            em.event(
                EventKind::Watchdog,
                k,
                wake - t0,
                (wake - last_delivery) as f64 * 1e-9,
            );
        }
        if !have_setpoint {
            current.setpoint = prev_fb;
        }
        // 4. control law + energy observer
        let r = if tripped {
            match ex.safe_behaviour {
                SafeBehaviour::HoldPosition => lc.tick_into(&hold, 0.0, &fb.value, &mut out),
                SafeBehaviour::Brake => {
                    let r = lc.tick_into(&fb.value, 0.0, &fb.value, &mut out);
                    if r.is_ok() {
                        // velocity over the interval that really elapsed between the samples
                        let dt = match prev_stamp {
                            Some(p) if fb.stamp_ns > p => (fb.stamp_ns - p) as f64 * 1e-9,
                            _ => period,
                        };
                        let mut f = [0.0; N];
                        for i in 0..N {
                            f[i] = -kd[i] * (fb.value.0[i] - prev_fb.0[i]) / dt;
                        }
                        out.force = Force(f);
                        lc.set_held_force(out.force);
                    }
                    r
                }
            }
        } else {
            lc.tick_into(&current.setpoint, budget, &fb.value, &mut out)
        };
        if let Err(source) = r {
            error = Some(RuntimeError::Control { tick: k, source });
            break;
        }
        if !tripped {
            credited += budget;
        }
        exchanged += out.dh_ex;
        if fault_idx < overruns.len() && overruns[fault_idx].0 <= k {
            // at this tick, or at the first tick run after it if it was skipped
            sleep_until(monotonic_ns() + overruns[fault_idx].1);
            fault_idx += 1;
        }
        // 5. steering
        let steer_at = match hw.write_steering(&out.force, monotonic_ns()) {
            Ok(t) => t,
            Err(source) => {
                error = Some(RuntimeError::Hardware { tick: k, source });
                break;
            }
        };
        // 6. feedback and energy state up to the EaSC (dropped if the EaSC is not reading)
        let _ = fb_tx.push(SequenceFeedback {
            position: fb.value,
            force: out.force,
            e_kin: out.e_kin,
            e_pot: out.e_pot,
            e_tank: out.e_tank,
        });
        prev_fb = fb.value;
        prev_stamp = Some(fb.stamp_ns);
        // 7. energy events
        if !below && out.e_tank < -ex.tank_event_epsilon {
            below = true;
            em.event(EventKind::TankBelowZero, k, wake - t0, out.e_tank);
        } else if below && out.e_tank >= 0.0 {
            below = false;
            em.event(EventKind::TankRecovered, k, wake - t0, out.e_tank);
        }
        let end = monotonic_ns();
        let missed = end > release + period_ns;
        st.ticks_run += 1;
        st.wake_latency.record(latency.max(0) as u64);
        st.compute.record(end - wake);
        if missed {
            st.deadline_misses += 1;
            em.event(
                EventKind::DeadlineMiss,
                k,
                wake - t0,
                (end - release - period_ns) as f64 * 1e-9,
            );
        }
        if em.q.is_some() {
            em.push(Record::Loop(LoopRecord {
                tick: k,
                t: k as f64 * period,
                feedback_stamp_ns: fb.stamp_ns.saturating_sub(t0),
                steering_stamp_ns: steer_at.saturating_sub(t0),
                feedback: fb.value.0,
                steering: out.force.0,
                // the setpoint the control law really used (hold / measured position in safe mode)
                setpoint: if !tripped {
                    current.setpoint.0
                } else if ex.safe_behaviour == SafeBehaviour::HoldPosition {
                    hold.0
                } else {
                    fb.value.0
                },
                setpoint_velocity: current.setpoint_velocity.0,
                x_model: current.x_model.0,
                rate: current.rate,
                tau: current.tau,
                in_window: current.in_window,
                fresh,
                dh_budget: if tripped { 0.0 } else { budget },
                dh_ex: out.dh_ex,
                e_tank: out.e_tank,
                e_kin: out.e_kin,
                e_pot: out.e_pot,
                wake_latency_ns: latency,
                compute_ns: (end - wake) as i64,
                skipped_before: skipped,
                deadline_missed: missed,
                safe_mode: tripped,
            }));
        }
        k += 1;
    }
    if let Some(h) = ex.thread_hooks {
        (h.end)("loop");
    }
    if error.is_some() {
        let safe = hw.safe_steering();
        let _ = hw.write_steering(&safe, monotonic_ns());
    }
    LoopResult {
        stats: st,
        dropped: 0,
        events: [0; 8],
        credited,
        discarded,
        starved,
        watchdog_tick,
        stall_tick,
        exchanged,
        tank: lc.tank().snapshot(),
        e_tank: lc.tank().level(),
        error,
        interrupted,
    }
}
