//! Real-time executor tests. They run against the wall clock on a loaded machine, so they
//! assert only structural facts (counts add up, no tick is skipped silently, energy ledgers
//! agree) and physics that hold whatever the timing — never timing figures.

mod common;

use easc_core::plant::MassDamperParams;
use easc_core::{PaperScenario, ScenarioConfig};
use easc_runtime::record::read_recording;
use easc_runtime::{
    replay, run_layers, run_scenario, ExecutorConfig, FaultPlan, SafeBehaviour, VelocitySourcePlant,
};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-runtime-tests-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn ex(duration: f64, record: Option<PathBuf>) -> ExecutorConfig {
    ExecutorConfig {
        loop_period_ns: 1_000_000,
        divider: 10,
        duration_s: duration,
        record,
        // natural stalls of this loaded machine must not latch the safe behaviour here
        stall_limit_ns: None,
        ..ExecutorConfig::default()
    }
}

#[test]
fn counts_add_up_and_the_recording_replays_bit_for_bit() {
    let path = tmp("ideal.mcap");
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let (r, _plant) = run_scenario(&cfg, &ex(0.4, Some(path.clone()))).unwrap();
    assert_eq!(r.ticks_total, 401);
    // every release is either run or skipped (and then accounted for)
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert_eq!(r.loop_stats.wake_latency.count(), r.loop_stats.ticks_run);
    assert_eq!(r.loop_stats.compute.count(), r.loop_stats.ticks_run);
    assert_eq!(
        r.sequence_stats.ticks_run + r.sequence_stats.ticks_skipped,
        r.ticks_total.div_ceil(10)
    );
    // energy: credited ≤ sent; the tank's exact ledger is initial + credited − debited
    assert!(r.counters.budget_credited <= r.counters.budget_sent + 1e-12);
    assert!((r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs() < 1e-12);

    let rec = read_recording(&path).unwrap();
    if r.counters.records_dropped == 0 {
        assert_eq!(rec.rows.len() as u64, r.loop_stats.ticks_run);
        assert_eq!(rec.first_unaccounted_gap(), None);
        // skipped releases recorded per tick add up to the executor's count
        let skipped: u64 = rec.rows.iter().map(|x| x.skipped_before).sum();
        assert_eq!(
            skipped + (r.ticks_total - 1 - rec.rows.last().unwrap().tick),
            r.loop_stats.ticks_skipped
        );
        let rp = replay(&path).unwrap();
        assert!(rp.exact(), "{rp:?}");
        assert!(rp.complete(), "{rp:?}");
        assert_eq!(rp.ticks, r.loop_stats.ticks_run);
        assert_eq!(rp.e_tank_replayed.to_bits(), r.e_tank_final.to_bits());
        let credited: f64 = rec.rows.iter().map(|x| x.dh_budget).sum();
        assert!((credited - r.counters.budget_credited).abs() < 1e-12);
    }
    assert_eq!(rec.dof, 1);
    assert_eq!(rec.info["mode"], "realtime");
    assert!(rec.stats.is_some());
}

#[test]
fn late_ticks_create_no_energy() {
    // A frictionless cart: the work the actuator does equals the change of kinetic energy
    // exactly, so Σ ΔH_ex must equal E_kin at the last sample however late the ticks were.
    let mut cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    cfg.plant = MassDamperParams::new([1.0], [0.0]).into();
    let mut e = ex(0.5, None);
    e.faults = FaultPlan {
        loop_overruns: vec![(50, 3_500_000), (120, 10_000_000), (300, 2_200_000)],
        sequence_stall: None,
        recorder_stall_ns: None,
    };
    let (r, plant) = run_scenario(&cfg, &e).unwrap();
    // structural: each overrun makes at least floor(d/T) releases pass (sleeps never return early)
    let at_least = 2 + 9 + 1; // 3.5 ms, 10 ms, 2.2 ms overruns
    assert!(r.loop_stats.ticks_skipped >= at_least, "{:?}", r.loop_stats);
    assert!(r.loop_stats.deadline_misses >= 3);
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    // physics: Σ ΔH_ex (sampled only at ticks that happened) = actuator work = ΔE_kin
    let ke = plant.mass_damper().kinetic_energy();
    assert!(ke > 0.01, "the cart moved: {ke}");
    // (tolerances relative to the energies: a stall of this loaded machine can kick the PID)
    let tol = 1e-9 * ke.max(1.0);
    assert!(
        (r.energy_exchanged - plant.actuator_work()).abs() < tol,
        "{} vs {}",
        r.energy_exchanged,
        plant.actuator_work()
    );
    assert!(
        (r.energy_exchanged - ke).abs() < tol,
        "{} vs {ke}",
        r.energy_exchanged
    );
    // the tank never holds more than was credited minus what was really spent
    assert!(
        (r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs()
            < 1e-12 * r.energy_exchanged.abs().max(1.0)
    );
    assert!(r.counters.budget_credited <= r.counters.budget_sent + 1e-12);
}

fn watchdog_run(
    safe: SafeBehaviour,
    stall_ns: u64,
    name: &str,
    duration: f64,
) -> (
    easc_runtime::RunReport,
    easc_runtime::SimulatedPlant<1>,
    PathBuf,
) {
    let path = tmp(name);
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let mut e = ex(duration, Some(path.clone()));
    e.watchdog_timeout_ns = 30_000_000;
    e.safe_behaviour = safe;
    e.faults.sequence_stall = Some((30, stall_ns)); // at 300 ms the EaSC stops delivering
    let (r, plant) = run_scenario(&cfg, &e).unwrap();
    (r, plant, path)
}

/// The row of the trip, after checking from the recording that the trip came only once the
/// loop had gone more than the 30 ms timeout without a fresh setpoint (measured on the loop's
/// own wake-up times), and not before the injected stall.
fn trip_row(rec: &easc_runtime::record::Recording, k: u64) -> usize {
    let trip = rec.rows.iter().position(|x| x.tick == k).unwrap();
    // latency is measured from the release the loop slept for (before any skipped releases)
    let wake = |i: usize| {
        let r = &rec.rows[i];
        (r.tick - r.skipped_before) as i64 * 1_000_000 + r.wake_latency_ns
    };
    let last_fresh = (0..trip).rev().find(|&i| rec.rows[i].fresh).unwrap();
    assert!(
        wake(trip) - wake(last_fresh) > 30_000_000,
        "tripped too early at {k}"
    );
    if k < 300 {
        // the injected silence starts at loop tick 300; an earlier trip means this loaded
        // machine held the sequence thread off for > 30 ms by itself (checked just above)
        eprintln!("note: the watchdog tripped at {k}, before the injected stall");
    }
    trip
}

/// No loop wake-up at or after tick `k` was later than 10 ms (a physical claim about braking or
/// holding needs sample intervals well below 2·m/Kd = 50 ms; this loaded machine sometimes
/// stalls longer, and then the claim is not checked).
fn calm_after(rec: &easc_runtime::record::Recording, k: u64) -> bool {
    let calm = rec
        .rows
        .iter()
        .filter(|x| x.tick >= k)
        .all(|x| x.wake_latency_ns < 10_000_000);
    if !calm {
        eprintln!("note: the loop stalled after tick {k}; physical convergence not checked");
    }
    calm
}

#[test]
fn watchdog_brakes_and_credits_nothing_more() {
    let (r, plant, path) = watchdog_run(SafeBehaviour::Brake, 60_000_000, "watchdog.mcap", 0.45);
    let rec = read_recording(&path).unwrap();
    let Some(k) = r.counters.watchdog_tick else {
        // Only possible if the loop itself was stalled through the EaSC's 60 ms silence, so
        // that from its own wake-ups it never saw 30 ms without a setpoint: check that.
        let worst = rec.rows.iter().map(|x| x.wake_latency_ns).max().unwrap();
        assert!(worst > 30_000_000, "no trip, yet the loop never stalled");
        eprintln!("note: the loop stalled {worst} ns through the silence; no trip to check");
        return;
    };
    assert_eq!(r.events[2], 1, "one watchdog event");
    // the EaSC resumed after 60 ms: what it sent after the trip was discarded, not credited
    assert!(
        r.counters.budget_credited + r.counters.budget_discarded <= r.counters.budget_sent + 1e-12
    );
    if r.counters.records_dropped == 0 {
        let trip = trip_row(&rec, k);
        assert!(rec.rows[..trip].iter().all(|x| !x.safe_mode));
        let credited: f64 = rec.rows.iter().map(|x| x.dh_budget).sum();
        assert!((credited - r.counters.budget_credited).abs() < 1e-12);
        for w in rec.rows[trip..].windows(2) {
            assert!(w[1].safe_mode && w[1].dh_budget == 0.0);
            // no credit after the trip: the tank only changes by what was exchanged
            // (to rounding: one tick's budget is ~1e-3 J, so any credit would show)
            assert!(
                (w[1].e_tank - (w[0].e_tank - w[1].dh_ex)).abs()
                    < 1e-12 * w[0].e_tank.abs().max(1.0)
            );
        }
        assert!(rec.events.iter().any(|e| e["kind"] == "watchdog"));
        assert!(replay(&path).unwrap().exact());
        // brake: the cart (moving at ~1 m/s at 0.3 s) is damped to rest (τ = m/Kd = 25 ms)
        if calm_after(&rec, k) {
            let v = plant.mass_damper().velocity().0[0];
            assert!(v.abs() < 0.02, "{v}");
        }
    }
}

#[test]
fn watchdog_can_hold_position() {
    let (r, plant, path) = watchdog_run(SafeBehaviour::HoldPosition, u64::MAX, "hold.mcap", 0.9);
    let k = r.counters.watchdog_tick.expect("watchdog tripped");
    assert_eq!(r.counters.budget_discarded, 0.0); // the EaSC never came back
    let rec = read_recording(&path).unwrap();
    let trip = trip_row(&rec, k);
    let x_trip = rec.rows[trip].feedback[0];
    // from the trip on, the control law's setpoint is the position measured at the trip
    assert!(rec.rows[trip..]
        .iter()
        .all(|x| x.safe_mode && x.setpoint[0] == x_trip && x.dh_budget == 0.0));
    assert!(rec.rows[..trip].iter().all(|x| !x.safe_mode));
    // the PID holds the trip position: the cart (at ~1 m/s when it tripped) comes back to it
    // within ~0.2 s (closed-loop poles near 20 rad/s); ≥ 0.4 s remain after a trip by 0.5 s
    if calm_after(&rec, k) && k < 500 {
        let x_end = plant.mass_damper().position().0[0];
        assert!(
            (x_end - x_trip).abs() < 0.01,
            "{x_end} vs {x_trip} (trip at {k})"
        );
    }
}

#[test]
fn a_stall_beyond_the_limit_latches_the_brake() {
    let path = tmp("stall.mcap");
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let mut e = ex(0.4, Some(path.clone()));
    e.stall_limit_ns = Some(20_000_000);
    e.faults.loop_overruns = vec![(200, 35_000_000)];
    let (r, plant) = run_scenario(&cfg, &e).unwrap();
    let k = r.counters.stall_tick.expect("stall latched");
    assert_eq!(r.events[7], 1, "one stall event");
    assert_eq!(r.counters.watchdog_tick, None);
    let rec = read_recording(&path).unwrap();
    if r.counters.records_dropped == 0 {
        let trip = rec.rows.iter().position(|x| x.tick == k).unwrap();
        // the overrun is injected at the first tick run from 200 on; the wake-up right after it
        // is > 20 ms late, so the stall latches there at the latest (earlier only if this
        // machine stalled by itself)
        let injected = rec.rows.iter().position(|x| x.tick >= 200).unwrap();
        assert!(
            trip <= injected + 1,
            "trip at row {trip}, overrun at row {injected}"
        );
        assert!(rec.rows[trip].wake_latency_ns > 20_000_000);
        assert!(rec.rows[..trip]
            .iter()
            .all(|x| !x.safe_mode && x.wake_latency_ns <= 20_000_000));
        assert!(rec.rows[trip..]
            .iter()
            .all(|x| x.safe_mode && x.dh_budget == 0.0));
        assert!(replay(&path).unwrap().exact());
        // braked to rest over the remaining ≥ 0.16 s (τ = 25 ms)
        if calm_after(&rec, k + 1) {
            assert!(plant.mass_damper().velocity().0[0].abs() < 0.05);
        }
    }
}

#[test]
fn a_full_recording_queue_drops_counts_and_says_so() {
    let path = tmp("dropped.mcap");
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let mut e = ex(0.2, Some(path.clone()));
    e.record_queue = 16;
    // the recorder sleeps past the end of the run: nothing is drained while the loop runs
    e.faults.recorder_stall_ns = Some(400_000_000);
    let (r, _) = run_scenario(&cfg, &e).unwrap();
    // the loop was not blocked: every release is run or skipped
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    let rec = read_recording(&path).unwrap();
    // the loop's queue holds 16 records: the rest of the loop's records were dropped, counted
    assert!(rec.rows.len() <= 16);
    assert!(r.counters.records_dropped >= r.loop_stats.ticks_run - rec.rows.len() as u64);
    assert_eq!(
        rec.stats.as_ref().unwrap()["records_dropped"],
        r.counters.records_dropped
    );
    if r.loop_stats.ticks_run > 16 {
        assert!(r.render().contains("QUEUE FULL"));
        // the kept records are the run's first ticks: their prefix replays exactly, and replay
        // says the recording is incomplete (exit code 1)
        let rp = replay(&path).unwrap();
        assert!(rp.exact());
        assert!(!rp.complete());
        assert_eq!(rp.records_dropped, r.counters.records_dropped);
        assert_eq!(rp.ticks_in_run, Some(r.loop_stats.ticks_run));
        let code = easc_runtime::cli::replay(&easc_runtime::cli::ReplayArgs {
            file: path.clone(),
            json: false,
            limit: Default::default(),
        });
        assert_eq!(code, 1);
    }
}

#[test]
fn ten_khz_multi_rate_runs_structurally_sound() {
    let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    let path = tmp("adapted10k.mcap");
    let e = ExecutorConfig {
        loop_period_ns: 100_000,
        divider: 100,
        duration_s: 0.3,
        record: Some(path.clone()),
        stall_limit_ns: None,
        ..ExecutorConfig::default()
    };
    let (r, _) = run_scenario(&cfg, &e).unwrap();
    assert_eq!(r.ticks_total, 3001);
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    assert_eq!(
        r.sequence_stats.ticks_run + r.sequence_stats.ticks_skipped,
        31
    );
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.first_unaccounted_gap(), None);
    if r.counters.records_dropped == 0 {
        assert!(replay(&path).unwrap().exact());
    }
}

#[test]
fn bad_settings_are_rejected_before_anything_runs() {
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let path = tmp("never.mcap");
    for (mut e, name) in [
        (ex(1.0, Some(path.clone())), "loop_period"),
        (ex(f64::NAN, Some(path.clone())), "duration"),
        (ex(1.0, Some(path.clone())), "watchdog_timeout"),
        (ex(1.0, Some(path.clone())), "divider"),
    ] {
        match name {
            "loop_period" => e.loop_period_ns = 0,
            "watchdog_timeout" => e.watchdog_timeout_ns = 1_000,
            "divider" => e.divider = 0,
            _ => {}
        }
        let err = run_scenario(&cfg, &e).unwrap_err();
        assert_eq!(err.kind(), "invalid_setting");
        assert!(err.to_string().contains(name), "{err}");
        assert!(!path.exists(), "nothing written");
    }
}

#[test]
fn a_velocity_momentum_robot_runs_through_the_same_executor() {
    // the paper's plan (1 m in 1 s) on an ideal velocity source of 2 kg, steered in velocity
    // with momentum feedback: the executor is generic over the law's port
    let m = 2.0;
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let path = tmp("velocity.mcap");
    let e = ex(0.6, Some(path.clone()));
    let mut robot = VelocitySourcePlant::new([m]).unwrap();
    let r = run_layers(&mut robot, &e, "velocity source", |p0| {
        common::velocity_layers(&cfg, &e, m, p0)
    })
    .unwrap();
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    let rec = read_recording(&path).unwrap();
    if r.counters.records_dropped > 0 {
        return;
    }
    // eq. 2 against the closed form of an ideal velocity source: the momentum read at a tick
    // is m times the velocity written last, so Σ ΔH_ex = Σ_j m·s_j·(s_j − s_(j−1)) over the
    // steering written, the last write (never sampled) excluded
    let s: Vec<f64> = rec.rows.iter().map(|x| x.steering[0]).collect();
    let mut expect = 0.0;
    for j in 0..s.len() - 1 {
        let before = if j == 0 { 0.0 } else { s[j - 1] };
        expect += m * s[j] * (s[j] - before);
    }
    assert!(expect > 0.1, "the robot moved: {expect} J");
    assert!(
        (r.energy_exchanged - expect).abs() < 1e-12,
        "{} vs {expect}",
        r.energy_exchanged
    );
    for w in rec.rows.windows(2) {
        assert_eq!(w[1].feedback[0], m * w[0].steering[0]);
    }
    // the tank's exact ledger, and the recording replays bit for bit
    assert!((r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs() < 1e-12);
    assert!(r.counters.budget_credited <= r.counters.budget_sent + 1e-12);
    assert!(replay(&path).unwrap().exact());
    // the law follows the plan's 1 m/s ramp: the robot ends moving forward at about 1 m/s
    // (the law's pole is at kp = 20 /s; releases skipped on this loaded machine make the
    // setpoint jump, which the law then catches up with, so the bound is loose)
    let last = rec.rows.last().unwrap();
    if calm_after(&rec, last.tick.saturating_sub(200)) {
        let v_end = last.feedback[0] / m;
        assert!(v_end > 0.5 && v_end < 2.0, "{v_end}");
    }
}

#[test]
fn layers_at_other_rates_than_the_schedule_are_refused_before_anything_runs() {
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let path = tmp("never-rates.mcap");
    let e = ex(0.2, Some(path.clone()));
    // a sequence layer built for every 5 loop ticks, hosted on a schedule of every 10
    let mut other = e.clone();
    other.divider = 5;
    let mut robot = VelocitySourcePlant::new([1.0]).unwrap();
    let err = run_layers(&mut robot, &e, "velocity source", |p0| {
        common::velocity_layers(&cfg, &other, 1.0, p0)
    })
    .unwrap_err();
    assert_eq!(err.kind(), "invalid_setting");
    assert!(err.to_string().contains("divider"), "{err}");
    // a loop layer at 1 ms hosted at 0.5 ms
    let mut fast = e.clone();
    fast.loop_period_ns = 500_000;
    let err = run_layers(&mut robot, &fast, "velocity source", |p0| {
        common::velocity_layers(&cfg, &fast, 1.0, p0)
    })
    .unwrap_err();
    assert!(err.to_string().contains("loop_period"), "{err}");
    assert!(!path.exists(), "nothing written");
}

#[test]
fn the_cores_velocity_stack_runs_through_the_executor_and_balances_its_energy() {
    // the core's velocity law on its velocity-source robot (2 kg, 1.5 N*s/m), simulated in
    // 100 µs sub-steps against the wall clock: 0.3 m in 0.4 s, 0.6 s run
    use easc_core::plant::{FreeSpace, PhysicalSystem, VelocitySource, VelocitySourceParams};
    let (m, b) = (2.0, 1.5);
    let path = tmp("velocity-stack.mcap");
    let e = ex(0.6, Some(path.clone()));
    let params = VelocitySourceParams::new([m], [b]);
    let mut robot = easc_runtime::SimulatedPlant::with(
        "simulated velocity source",
        |dt| VelocitySource::new("plant", params, dt),
        FreeSpace,
        100_000,
    )
    .unwrap();
    let r = run_layers(&mut robot, &e, "velocity stack", |p0| {
        common::velocity_stack(&e, m, b, 0.3, p0)
    })
    .unwrap();
    assert_eq!(
        r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
        r.ticks_total
    );
    // the observer's Σ ΔH_ex is the actuator's own ledger Σ v·Δp over the sub-steps
    assert!(
        (r.energy_exchanged - robot.actuator_work()).abs() < 1e-12,
        "{} vs {}",
        r.energy_exchanged,
        robot.actuator_work()
    );
    let rec = read_recording(&path).unwrap();
    if r.counters.records_dropped > 0 {
        return;
    }
    // … and the physics of an ideal velocity drive, whatever the timing: with v_j held from
    // the feedback stamp of tick j to that of the next tick run, Σ ΔH_ex = E_kin(end) +
    // Σ b v_j² Δt_j + Σ ½ m (v_j − v_(j−1))² (the jump losses), the last write excluded
    let rows = &rec.rows;
    let (mut friction, mut jumps, mut before) = (0.0, 0.0, 0.0);
    for w in rows.windows(2) {
        let v = w[0].steering[0];
        let dt = w[1].feedback_stamp - w[0].feedback_stamp;
        if dt == 0.0 {
            continue; // replaced before the plant's next sub-step: it never acted
        }
        friction += b * v * v * dt;
        jumps += 0.5 * m * (v - before) * (v - before);
        before = v;
    }
    let ke = 0.5 * m * before * before;
    let balance = r.energy_exchanged - ke - friction - jumps;
    assert!(
        balance.abs() < 1e-9,
        "{} = {ke} + {friction} + {jumps}? ({balance})",
        r.energy_exchanged
    );
    assert!(
        friction > 0.01,
        "the robot moved against friction: {friction} J"
    );
    // the plant's own kinetic energy at the last sample is the one the drive paid for (the
    // last write has not acted yet)
    let ke_plant = PhysicalSystem::kinetic_energy(robot.physical_system());
    assert!((ke_plant - ke).abs() < 1e-12, "{ke_plant} vs {ke}");
    // the tank's exact ledger, and the recording replays bit for bit
    assert!((r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs() < 1e-12);
    assert!(replay(&path).unwrap().exact());
}

#[test]
fn models_of_other_plant_kinds_run_through_the_configured_stack() {
    // the model files' stacks, as `easc run --realtime` picks them (run_configured): a
    // velocity-source robot and a mass-spring-damper, each against its simulated plant
    use easc_core::{with_stack, AnyScenario};
    for name in ["velocity-source", "mass-spring-damper"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../examples")
            .join(format!("{name}.yaml"));
        let m = easc_model::load_path(&path).unwrap_or_else(|d| panic!("{name}: {d}"));
        let AnyScenario::D1(cfg) = m.scenario else {
            panic!("{name}: 1 DOF")
        };
        let e = ex(0.5, None);
        let r = easc_runtime::executor::run_configured(&cfg, &e).unwrap();
        assert_eq!(
            r.loop_stats.ticks_run + r.loop_stats.ticks_skipped,
            r.ticks_total
        );
        // the same run through the stack's own host: its plant's ledger is the observer's
        let (r2, plant) =
            with_stack!(&cfg, S => easc_runtime::executor::run_stack::<1, S>(&cfg, &e)
            .map(|(r, p)| (r, p.actuator_work())))
            .unwrap();
        assert!(
            (r2.energy_exchanged - plant).abs() < 1e-12 * plant.abs().max(1.0),
            "{name}: observer {} vs plant {plant}",
            r2.energy_exchanged
        );
        assert!(plant > 1e-3, "{name}: the robot was driven: {plant} J");
        // the tank's exact ledger
        for r in [&r, &r2] {
            assert!(
                (r.e_tank_final - (r.counters.budget_credited - r.energy_exchanged)).abs() < 1e-12
            );
            assert!(r.counters.budget_credited <= r.counters.budget_sent + 1e-12);
        }
    }
}
