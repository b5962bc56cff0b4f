//! The model's `runtime:` section applied by the real-time executor: its watchdog and safe
//! behaviour unless a flag overrides them, and its deadline-miss policy (`abort`, `safe_stop`).
//!
//! These runs are against the wall clock on a loaded machine: the assertions are the ones that
//! hold whatever the timing (checked on the loop's own wake-up times from the recording), never
//! timing figures.

use easc_core::policy::{DeadlineMiss, RuntimePolicy, SafeBehaviour};
use easc_core::{AnyScenario, ScenarioConfig};
use easc_core::{Force, ForcePosition, Position};
use easc_runtime::cli::{DeadlineArg, RealtimeArgs, SafeArg};
use easc_runtime::record::{read_recording, Recording};
use easc_runtime::{
    run_realtime, run_scenario, ExecutorConfig, HardwareError, HardwareInterface, RunReport,
    SimulatedPlant, Stamped,
};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-rtpolicy-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// examples/paper-ideal.yaml (1 ms loop and sequence) with `runtime:` lines appended.
fn model(runtime: &str) -> easc_model::Model {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/paper-ideal.yaml"
    ))
    .unwrap();
    easc_model::load_str(&format!("{src}\nruntime:\n{runtime}\n"), "rt.yaml").unwrap()
}

fn cfg(m: &easc_model::Model) -> ScenarioConfig<1> {
    let AnyScenario::D1(c) = &m.scenario else {
        panic!("1-DOF model")
    };
    c.clone()
}

/// `easc run --realtime` options with none of the runtime-policy flags, no stall limit (this
/// loaded machine's own stalls must not latch the safe behaviour first) and a recording.
fn args(duration: f64, record: PathBuf) -> RealtimeArgs {
    RealtimeArgs {
        loop_hz: None,
        divider: None,
        duration: Some(duration),
        record: Some(record),
        watchdog_ms: None,
        stall_limit_ms: 0.0,
        safe: None,
        deadline_miss: None,
        fifo: None,
        mlockall: false,
        loop_cpu: None,
        sequence_cpu: None,
        record_queue: 1 << 15,
        substeps: 10,
        json: false,
        report: None,
    }
}

/// The executor settings `easc run --realtime` derives from the model and the flags.
fn executor(m: &easc_model::Model, a: &RealtimeArgs) -> ExecutorConfig {
    let c = cfg(m);
    a.executor_config_with(
        c.rates.loop_period,
        c.duration,
        Some(m.rates.ratio()),
        &easc_model::runtime_policy(m),
    )
    .unwrap()
}

/// Check that the watchdog tripped at the timeout `timeout_s` and not at another one: the
/// silence it saw exceeds the timeout, and at the loop's previous wake-up (not tripped) it did
/// not, so the silence is at most the timeout plus the interval between the two wake-ups.
/// Returns the trip's row.
fn tripped_at(r: &RunReport, rec: &Recording, timeout_s: f64) -> usize {
    let k = r.counters.watchdog_tick.expect("the watchdog tripped");
    let trip = rec.rows.iter().position(|x| x.tick == k).unwrap();
    let ev = rec
        .events
        .iter()
        .find(|e| e["kind"] == "watchdog")
        .expect("watchdog event");
    let silence = ev["value"].as_f64().unwrap();
    // the loop layer's watchdog counts loop ticks: it trips at the first tick more than
    // ceil(timeout / T) ticks after the last delivery, and reports that silence in ticks × T
    let period = 1e-3;
    assert!(
        silence > timeout_s && silence <= timeout_s + period + 1e-9,
        "silence {silence} s for a {timeout_s} s watchdog (period {period} s)"
    );
    assert!(rec.rows[..trip].iter().all(|x| !x.safe_mode));
    assert!(rec.rows[trip..]
        .iter()
        .all(|x| x.safe_mode && x.dh_budget == 0.0));
    trip
}

/// No loop wake-up from row `i` on was later than 10 ms (physical claims about holding or
/// braking need sample intervals well below m/Kd = 25 ms).
fn calm_from(rec: &Recording, i: usize) -> bool {
    let calm = rec.rows[i..].iter().all(|x| x.wake_latency_ns < 10_000_000);
    if !calm {
        eprintln!("note: the loop stalled after row {i}; physical convergence not checked");
    }
    calm
}

fn ledger_closes(r: &RunReport, rec: &Recording) {
    // what the recording says was credited is what the executor credited, and the tank is
    // initial (0 J) + credited − exchanged
    if r.counters.records_dropped == 0 {
        let credited: f64 = rec.rows.iter().map(|x| x.dh_budget).sum();
        assert!((credited - r.counters.budget_credited).abs() < 1e-12);
    }
    assert!((r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs() < 1e-12);
    assert!(r.counters.budget_credited <= r.counters.budget_sent + 1e-12);
}

fn run(ex: &ExecutorConfig, m: &easc_model::Model) -> (RunReport, SimulatedPlant<1>, Recording) {
    let (r, plant) = run_scenario(&cfg(m), ex).unwrap();
    let rec = read_recording(ex.record.as_ref().unwrap()).unwrap();
    (r, plant, rec)
}

#[test]
fn the_models_watchdog_trips_and_holds_position() {
    let m = model("  watchdog: 20 ms\n  safe_behaviour: hold_position");
    let path = tmp("model-watchdog.mcap");
    let mut ex = executor(&m, &args(0.7, path.clone()));
    assert_eq!(ex.watchdog_timeout_ns, 20_000_000);
    assert_eq!(ex.safe_behaviour, SafeBehaviour::HoldPosition);
    assert_eq!(ex.deadline_miss, DeadlineMiss::Skip);
    // the recording states the settings the run used
    ex.faults.sequence_stall = Some((300, u64::MAX)); // at 0.3 s the EaSC falls silent for good
    let (r, plant, rec) = run(&ex, &m);
    assert_eq!(rec.info["settings"]["watchdog_timeout_s"], 0.02);
    assert_eq!(rec.info["settings"]["safe_behaviour"], "hold_position");
    let trip = tripped_at(&r, &rec, 0.020);
    // from the trip on, the control law's setpoint is the position measured at the trip
    let x_trip = rec.rows[trip].feedback[0];
    assert!(rec.rows[trip..].iter().all(|x| x.setpoint[0] == x_trip));
    assert!(r.found_problem());
    ledger_closes(&r, &rec);
    // the cart (moving at about 1 m/s at 0.3 s) comes back to the trip position (closed-loop
    // poles near 20 rad/s; about 0.38 s remain)
    if calm_from(&rec, trip) && r.counters.watchdog_tick.unwrap() < 400 {
        let x_end = plant.mass_damper().position().0[0];
        assert!((x_end - x_trip).abs() < 0.01, "{x_end} vs {x_trip}");
    }
}

#[test]
fn flags_override_the_models_watchdog_and_safe_behaviour() {
    let m = model("  watchdog: 20 ms\n  safe_behaviour: hold_position\n  deadline_miss: abort");
    let path = tmp("flag-watchdog.mcap");
    let mut a = args(0.6, path.clone());
    a.watchdog_ms = Some(70.0);
    a.safe = Some(SafeArg::Brake);
    a.deadline_miss = Some(DeadlineArg::Skip);
    let mut ex = executor(&m, &a);
    assert_eq!(ex.watchdog_timeout_ns, 70_000_000);
    assert_eq!(ex.safe_behaviour, SafeBehaviour::Brake);
    assert_eq!(ex.deadline_miss, DeadlineMiss::Skip);
    ex.faults.sequence_stall = Some((300, u64::MAX));
    let (r, plant, rec) = run(&ex, &m);
    assert_eq!(rec.info["settings"]["watchdog_timeout_s"], 0.07);
    assert_eq!(rec.info["settings"]["deadline_miss"], "skip");
    let trip = tripped_at(&r, &rec, 0.070);
    // brake: the setpoint is the measured position (no spring), and the cart comes to rest
    assert!(rec.rows[trip..].iter().all(|x| x.setpoint == x.feedback));
    ledger_closes(&r, &rec);
    assert!(r.deadline_stop.is_none());
    if calm_from(&rec, trip) && r.counters.watchdog_tick.unwrap() < 450 {
        let v = plant.mass_damper().velocity().0[0];
        assert!(v.abs() < 0.02, "{v}");
    }
    // a model watchdog the flags make too short for the sequence rate is named as the model's
    let mut a = args(0.1, path);
    a.divider = Some(15);
    let c = cfg(&m);
    let e = a
        .executor_config_with(
            c.rates.loop_period,
            c.duration,
            None,
            &easc_model::runtime_policy(&m),
        )
        .unwrap_err();
    assert_eq!(e.kind(), "invalid_setting");
    let msg = e.to_string();
    assert!(
        msg.contains("runtime.watchdog")
            && msg.contains("20 ms")
            && msg.contains("two sequence periods"),
        "{msg}"
    );
    // and the default policy (no runtime section, no flag) is the documented one
    let ex = args(0.1, tmp("x.mcap"))
        .executor_config(1e-3, 1.0, Some(1))
        .unwrap();
    let d = RuntimePolicy::default();
    assert_eq!(ex.watchdog_timeout_ns, d.watchdog_ns());
    assert_eq!(
        (ex.safe_behaviour, ex.deadline_miss),
        (d.safe_behaviour, d.deadline_miss)
    );
}

/// The run's first loop tick at or after `at` (where the overrun is injected), or `None`.
fn injected_row(rec: &Recording, at: u64) -> Option<usize> {
    rec.rows.iter().position(|x| x.tick >= at)
}

#[test]
fn deadline_miss_abort_ends_the_run_with_a_finalized_recording() {
    let m = model("  deadline_miss: abort");
    let path = tmp("abort.mcap");
    let mut ex = executor(&m, &args(0.5, path.clone()));
    assert_eq!(ex.deadline_miss, DeadlineMiss::Abort);
    // after computing tick 200 the loop sleeps 5 ms before writing the steering: the tick ends
    // at least 4 ms after its deadline
    ex.faults.loop_overruns = vec![(200, 5_000_000)];
    let c = cfg(&m);
    let mut plant = Spy {
        inner: easc_runtime::executor::simulated_plant(&c, ex.loop_period_ns, ex.plant_substeps)
            .unwrap(),
        last: None,
        writes: 0,
    };
    // not an error of the API: the report says what happened
    let r = run_realtime(&c, &mut plant, &ex).unwrap();
    let rec = read_recording(&path).unwrap();
    let d = r.deadline_stop.expect("the policy acted");
    assert_eq!(d.policy, DeadlineMiss::Abort);
    assert!(r.found_problem());
    // it stopped at the first miss: the injected one, or an earlier one of this machine's own
    assert!(d.tick <= 200, "{d:?}");
    if d.tick == 200 {
        assert_eq!(d.skipped, 0);
        assert!(d.overrun_ns >= 4_000_000, "{d:?}");
    } else {
        eprintln!("note: this machine missed a deadline by itself first: {d:?}");
    }
    let msg = d.message();
    let named = if d.skipped == 0 {
        format!("loop tick {} finished", d.tick)
    } else {
        format!(
            "loop ticks {}..={} were skipped",
            d.tick - d.skipped,
            d.tick - 1
        )
    };
    assert!(
        msg.contains(&named) && msg.contains("ms after") && msg.contains("deadline_miss: abort"),
        "{msg}"
    );
    assert!(r.render().contains("ABORTED") && r.to_json()["deadline_stop"]["tick"] == d.tick);
    // the run ended there: nothing ran after it, and the recording is complete and says why
    assert!(r.loop_stats.ticks_run + r.loop_stats.ticks_skipped < r.ticks_total);
    assert!(rec.integrity.complete && rec.integrity.data_complete);
    let end = &rec.metadata["easc.run_end"];
    assert_eq!(end["ended"], "aborted");
    assert_eq!(end["at_tick"], d.tick.to_string());
    assert!(end["reason"].contains("deadline_miss: abort"), "{end:?}");
    assert_eq!(
        rec.stats.as_ref().unwrap()["extra"]["deadline_stop"]["tick"],
        d.tick
    );
    if r.counters.records_dropped == 0 {
        if d.skipped == 0 {
            // the tick that missed was recorded, with its miss, and is the last one
            let last = rec.rows.last().unwrap();
            assert_eq!((last.tick, last.deadline_missed), (d.tick, true));
        } else {
            assert!(rec.rows.last().unwrap().tick < d.tick);
        }
        assert_eq!(rec.rows.len() as u64, r.loop_stats.ticks_run);
    }
    ledger_closes(&r, &rec);
    // the hardware got its safe steering (zero force) once, as the last write, after the
    // steering of every tick run
    assert_eq!(plant.last, Some(Force([0.0])));
    assert_eq!(plant.writes, r.loop_stats.ticks_run + 1);
}

/// The simulated plant, counting the steering written to it and keeping the last one.
struct Spy {
    inner: SimulatedPlant<1>,
    last: Option<Force<1>>,
    writes: u64,
}

impl HardwareInterface<ForcePosition, 1> for Spy {
    fn name(&self) -> &'static str {
        "spy"
    }
    fn initial_feedback(&mut self, now: u64) -> Result<Position<1>, HardwareError> {
        self.inner.initial_feedback(now)
    }
    fn read_feedback(&mut self, now: u64) -> Result<Stamped<Position<1>>, HardwareError> {
        self.inner.read_feedback(now)
    }
    fn write_steering(&mut self, f: &Force<1>, now: u64) -> Result<u64, HardwareError> {
        self.last = Some(*f);
        self.writes += 1;
        self.inner.write_steering(f, now)
    }
}

#[test]
fn deadline_miss_safe_stop_latches_the_safe_behaviour_and_runs_to_the_end() {
    let m = model("  deadline_miss: safe_stop\n  safe_behaviour: hold_position\n  watchdog: 1 s");
    let path = tmp("safe-stop.mcap");
    let mut ex = executor(&m, &args(0.5, path.clone()));
    ex.faults.loop_overruns = vec![(200, 5_000_000)];
    let (r, _plant, rec) = run(&ex, &m);
    let d = r.deadline_stop.expect("the policy acted");
    assert_eq!(d.policy, DeadlineMiss::SafeStop);
    assert!(d.tick <= 200, "{d:?}");
    assert!(r.found_problem() && r.render().contains("SAFE STOP"));
    assert_eq!(
        r.counters.watchdog_tick, None,
        "not the watchdog: 1 s never ran out"
    );
    // the run went on to its end
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert_eq!(rec.metadata["easc.run_end"]["ended"], "completed");
    if r.counters.records_dropped == 0 {
        // the tick that missed steered as usual; every tick after it is in safe mode, credits
        // nothing and holds the position measured at the miss
        // (latched after the tick that finished late, or at the wake-up for the tick that
        // found releases skipped); the hold position is the one the loop layer measures at
        // its first safe tick (LoopLayer::trip)
        let i = rec.rows.iter().position(|x| x.tick == d.tick).unwrap();
        let first_safe = i + usize::from(d.skipped == 0);
        let hold = rec.rows[first_safe].feedback[0];
        // a miss found as a late finish is that row's miss; one found at the wake-up
        // (releases skipped) says nothing about how late that tick then finished (under load
        // it may finish late as well)
        if d.skipped == 0 {
            assert!(rec.rows[i].deadline_missed, "{d:?}");
        }
        assert!(rec.rows[..first_safe].iter().all(|x| !x.safe_mode));
        assert!(rec.rows[first_safe..]
            .iter()
            .all(|x| x.safe_mode && x.dh_budget == 0.0 && x.setpoint[0] == hold));
        assert!(injected_row(&rec, 200).is_some_and(|j| j >= i));
    }
    ledger_closes(&r, &rec);
}
