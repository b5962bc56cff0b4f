//! Recording, reading back, export, replay and the CLI functions (no wall-clock dependence:
//! these use the simulation path).

use easc_core::{simulate, AnyScenario, PaperScenario, ScenarioConfig, System, TickRecord};
use easc_runtime::cli;
use easc_runtime::record::export::{csv_header, write_csv};
use easc_runtime::record::{cdr, read_recording, topics, LoopRecord, McapSink, RunInfo};
use easc_runtime::{record_simulation, replay};
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-runtime-rec-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn simulation_recording_matches_the_core_trace_and_replays_exactly() {
    for which in [
        PaperScenario::Ideal,
        PaperScenario::Friction,
        PaperScenario::Adapted,
    ] {
        let cfg = ScenarioConfig::paper(which);
        let path = tmp(&format!("{}.mcap", cfg.name));
        let (trace, summary, written) = record_simulation(&cfg, &path).unwrap();
        // the recorded run is the core's run
        let (ref_trace, ref_summary) = simulate(&cfg).unwrap();
        assert_eq!(trace, ref_trace);
        assert_eq!(summary, ref_summary);
        let rec = read_recording(&path).unwrap();
        // 4 per tick + run_info + stats + one per detection
        let events = summary.events.as_slice();
        assert_eq!(written, 4 * trace.len() as u64 + 2 + events.len() as u64);
        // the detections are the summary's events, with their final magnitudes
        assert_eq!(rec.detections.len(), events.len(), "{which:?}");
        for (d, e) in rec.detections.iter().zip(events) {
            assert_eq!(d["t_s"].as_f64().unwrap().to_bits(), e.t.to_bits());
            assert_eq!(d["kind"], e.kind.name());
            assert_eq!(d["signal"], e.kind.signal());
            assert_eq!(
                d["magnitude"].as_f64().unwrap().to_bits(),
                e.magnitude.to_bits()
            );
        }
        assert_eq!(rec.rows.len(), trace.len());
        for (row, t) in rec.rows.iter().zip(&trace) {
            assert_eq!(row.t.to_bits(), t.t.to_bits());
            // force/position: the port's feedback is the position
            assert_eq!(row.position, t.x.to_vec());
            assert_eq!(row.feedback, t.x.to_vec());
            assert_eq!(row.limit_active, t.limited);
            assert_eq!(row.energy_withheld.to_bits(), t.withheld.to_bits());
            assert_eq!(row.battery.to_bits(), t.battery.to_bits());
            assert_eq!(row.steering, t.f.to_vec());
            assert_eq!(row.setpoint, t.sp.to_vec());
            assert_eq!(row.e_tank.to_bits(), t.e_tank.to_bits());
            assert_eq!(row.dh_budget.to_bits(), t.dh_budget.to_bits());
        }
        for t in topics::PER_TICK {
            assert_eq!(rec.topics[t].0, trace.len() as u64, "{t}");
        }
        let r = replay(&path).unwrap();
        assert!(r.exact(), "{which:?}: {r:?}");
        assert!(r.complete(), "{which:?}: {r:?}");
        assert_eq!(r.ticks, trace.len() as u64);
        assert_eq!(
            r.e_tank_replayed.to_bits(),
            ref_summary.e_tank_final.to_bits()
        );
    }
}

/// The core's run of `cfg`, each record with the budget its tick booked, exactly [aJ] (what a
/// recording must carry: above 2^51 aJ the joules of `dh_budget` name several counts).
fn trace_with_budgets(cfg: &ScenarioConfig<1>) -> (Vec<TickRecord<1>>, Vec<i128>) {
    let mut sys = System::new(cfg).unwrap();
    let mut rec = TickRecord::default();
    let (mut down, mut up) = Default::default();
    (0..sys.total_ticks())
        .map(|_| {
            sys.step_messages(&mut rec, &mut down, &mut up).unwrap();
            (rec, up.budget_aj)
        })
        .unzip()
}

#[test]
fn replay_finds_a_tampered_tank_value() {
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let (trace, budgets) = trace_with_budgets(&cfg);
    assert_eq!(trace, simulate(&cfg).unwrap().0);
    let path = tmp("tampered.mcap");
    let info = RunInfo {
        scenario: "tampered".into(),
        dof: 1,
        mode: "simulation",
        loop_period: cfg.rates.loop_period,
        divider: 1,
        tank_initial: cfg.loop_controller.energy_tank.initial,
        initial_feedback: vec![0.0],
        hardware: "test".into(),
        start_unix_ns: 0,
        settings: serde_json::Value::Null,
    };
    let mut sink = McapSink::<1>::create(&path, &info).unwrap();
    for (k, t) in trace.iter().enumerate() {
        let mut e_tank = t.e_tank;
        if k == 1234 {
            e_tank = f64::from_bits(e_tank.to_bits() + 1); // one ulp
        }
        sink.write_loop(&LoopRecord {
            tick: k as u64,
            t: t.t,
            feedback: t.x,
            steering: t.f,
            setpoint: t.sp,
            dh_budget: t.dh_budget,
            dh_budget_aj: Some(budgets[k]),
            dh_ex: t.dh_ex,
            e_tank,
            ..LoopRecord::default()
        })
        .unwrap();
    }
    sink.finish(&serde_json::json!({}), 0, &[]).unwrap();
    let r = replay(&path).unwrap();
    assert!(!r.exact());
    assert_eq!(r.e_tank_matches, trace.len() as u64 - 1);
    assert_eq!(r.first_mismatch.unwrap().0, 1234);
    assert_eq!(
        cli::replay(&cli::ReplayArgs {
            file: path,
            json: false,
            limit: Default::default(),
        }),
        1
    );
    // a recording that lost a tick in the middle (tick 100 absent, no skip accounted for it)
    let gap = tmp("gap.mcap");
    let mut sink = McapSink::<1>::create(&gap, &info).unwrap();
    for (k, t) in trace.iter().enumerate().filter(|(k, _)| *k != 100) {
        sink.write_loop(&LoopRecord {
            tick: k as u64,
            t: t.t,
            feedback: t.x,
            steering: t.f,
            dh_budget: t.dh_budget,
            dh_ex: t.dh_ex,
            e_tank: t.e_tank,
            ..LoopRecord::default()
        })
        .unwrap();
    }
    sink.finish(&serde_json::json!({"records_dropped": 1}), 0, &[])
        .unwrap();
    let rec = read_recording(&gap).unwrap();
    assert_eq!(rec.first_unaccounted_gap(), Some(100));
    let e = replay(&gap).unwrap_err();
    assert_eq!(e.kind(), "malformed_recording");
    assert!(
        e.to_string().contains("tick 101") && e.to_string().contains("records were lost"),
        "{e}"
    );
}

#[test]
fn malformed_files_are_rejected_with_a_reason() {
    let garbage = tmp("garbage.mcap");
    std::fs::write(&garbage, b"this is not an mcap file at all").unwrap();
    let e = read_recording(&garbage).unwrap_err();
    assert_eq!(e.kind(), "malformed_recording");
    assert!(e.to_string().contains("garbage.mcap"), "{e}");
    let missing = tmp("does-not-exist.mcap");
    assert_eq!(read_recording(&missing).unwrap_err().kind(), "io");
    // truncated: a valid file cut in half
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let good = tmp("good.mcap");
    record_simulation(&cfg, &good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = tmp("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    // a cut file is read up to its last complete chunk (see tests below), and says so
    let r = read_recording(&cut).unwrap();
    assert!(!r.integrity.complete);
    assert!(r.integrity.cut_at.is_some());
    // an MCAP file without easc run info
    let other = tmp("other.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(
            std::fs::File::create(&other).unwrap(),
        ))
        .unwrap();
        let ch = w
            .add_channel(0, "/chatter", "json", &Default::default())
            .unwrap();
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            b"{}",
        )
        .unwrap();
        w.finish().unwrap();
    }
    let e = read_recording(&other).unwrap_err();
    assert!(e.to_string().contains("/easc/run_info"), "{e}");
    for f in [&garbage, &other] {
        let s = cli::LogSummaryArgs {
            file: f.clone(),
            json: true,
            limit: Default::default(),
        };
        assert_eq!(cli::log_summary(&s), 2);
        assert_eq!(
            cli::replay(&cli::ReplayArgs {
                file: f.clone(),
                json: false,
                limit: Default::default(),
            }),
            2
        );
    }
}

#[test]
fn csv_export_round_trips_every_value() {
    let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    let path = tmp("adapted.mcap");
    let (trace, _, _) = record_simulation(&cfg, &path).unwrap();
    let out = tmp("adapted.csv");
    let code = cli::log(&cli::LogArgs {
        command: cli::LogCommand::Export(cli::LogExportArgs {
            file: path.clone(),
            csv: Some(out.clone()),
            timeseries: false,
            limit: Default::default(),
        }),
    });
    assert_eq!(code, 0);
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header, csv_header(1));
    for c in [
        "t",
        "sp",
        "x",
        "x_model",
        "F",
        "dH_budget",
        "dH_ex",
        "E_tank",
        "E_kin",
        "E_pot",
    ] {
        assert!(header.contains(&c), "{c}");
    }
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), trace.len());
    for (r, t) in rows.iter().zip(&trace) {
        assert_eq!(r.len(), header.len());
        assert_eq!(
            r[col("E_tank")].parse::<f64>().unwrap().to_bits(),
            t.e_tank.to_bits()
        );
        assert_eq!(
            r[col("x")].parse::<f64>().unwrap().to_bits(),
            t.x[0].to_bits()
        );
        assert_eq!(
            r[col("dH_ex")].parse::<f64>().unwrap().to_bits(),
            t.dh_ex.to_bits()
        );
    }
    // export into a folder that does not exist: a clear io error, exit 2
    let bad = cli::LogExportArgs {
        file: path,
        csv: Some(tmp("no/such/dir/x.csv")),
        timeseries: true,
        limit: Default::default(),
    };
    assert_eq!(cli::log_export(&bad), 2);
    let rec = read_recording(&tmp("adapted.mcap")).unwrap();
    assert!(write_csv(&rec, &tmp("no/such/dir/y.csv")).is_err());
}

#[test]
fn summary_reports_the_energy_figures() {
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let path = tmp("friction-summary.mcap");
    let (_, summary, _) = record_simulation(&cfg, &path).unwrap();
    let rec = read_recording(&path).unwrap();
    let v = easc_runtime::record::export::summary_json(&rec);
    let close = |k: &str, x: f64| {
        let got = v[k].as_f64().unwrap();
        assert!(
            (got - x).abs() <= 1e-12 * x.abs().max(1.0),
            "{k}: {got} vs {x}"
        );
    };
    close("budget_credited_J", summary.budget_sent);
    close("energy_exchanged_J", summary.energy_exchanged);
    close("e_tank_final_J", summary.e_tank_final);
    assert!(v["e_tank_min_J"].as_f64().unwrap() <= summary.e_tank_min_window);
    assert_eq!(v["loop_ticks_recorded"], 3001);
    assert_eq!(v["run_info"]["mode"], "simulation");
    assert_eq!(
        v["topics"][topics::ENERGY]["schema"],
        "easc_msgs/msg/EnergyState"
    );
    assert_eq!(v["topics"][topics::ENERGY]["message_encoding"], "cdr");
    assert_eq!(
        cli::log_summary(&cli::LogSummaryArgs {
            file: path,
            json: false,
            limit: Default::default(),
        }),
        0
    );
}

#[test]
fn any_scenario_front_ends() {
    let any = AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Ideal));
    let path = tmp("any.mcap");
    let (s, n) = cli::record_simulation_any(&any, &path).unwrap();
    assert_eq!(n, 4 * s.ticks + 2);
    assert_eq!(
        cli::replay(&cli::ReplayArgs {
            file: path,
            json: true,
            limit: Default::default(),
        }),
        0
    );
    // realtime front end: a short run, recorded, and bad settings rejected with exit code 2
    let rt_path = tmp("any-rt.mcap");
    let args = cli::RealtimeArgs {
        loop_hz: Some(1000.0),
        divider: None,
        duration: Some(0.1),
        record: Some(rt_path.clone()),
        watchdog_ms: Some(50.0),
        stall_limit_ms: 0.0,
        safe: Some(cli::SafeArg::Brake),
        deadline_miss: None,
        fifo: None,
        mlockall: false,
        loop_cpu: None,
        sequence_cpu: None,
        record_queue: 1 << 15,
        substeps: 10,
        json: true,
        report: None,
    };
    let r = cli::run_realtime_any(&any, &args).unwrap();
    assert_eq!(r.ticks_total, 101);
    assert_eq!(
        cli::log_summary(&cli::LogSummaryArgs {
            file: rt_path,
            json: false,
            limit: Default::default(),
        }),
        0
    );
    // the i32 front end: writes the JSON report file (exit 0, or 1 if this loaded machine
    // stalled past the default stall limit or dropped records — both reported in the file)
    let mut with_report = args.clone();
    let report = tmp("report.json");
    with_report.report = Some(report.clone());
    with_report.record = None;
    let code = cli::realtime(&any, &with_report);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(v["ticks_total"], 101);
    let flagged = !v["watchdog_tick"].is_null() || !v["stall_tick"].is_null();
    assert_eq!(code, if flagged { 1 } else { 0 });
    let mut bad = args.clone();
    bad.loop_hz = Some(f64::NAN);
    assert_eq!(cli::realtime(&any, &bad), 2);
    let mut bad = args;
    bad.watchdog_ms = Some(1.0); // shorter than two sequence periods
    assert_eq!(
        cli::run_realtime_any(&any, &bad).unwrap_err().kind(),
        "invalid_setting"
    );
}

/// The Python `mcap` reader (1.6 here) opens the file: message counts per topic and the last
/// E_tank decoded from the CDR bytes with the documented layout agree with the Rust reader.
#[test]
fn python_mcap_reads_it() {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import mcap, mcap_ros2.decoder"])
        .status();
    if !matches!(probe, Ok(s) if s.success()) {
        panic!(
            "python3 with the `mcap` and `mcap-ros2-support` packages is required for this test"
        );
    }
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let path = tmp("py.mcap");
    let (trace, _, _) = record_simulation(&cfg, &path).unwrap();
    let script = r#"
import sys, json
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
counts = {}
last = None
with open(sys.argv[1], "rb") as f:
    r = make_reader(f, decoder_factories=[DecoderFactory()])
    for schema, channel, message, m in r.iter_decoded_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/easc/energy":
            last = (m.tick, m.e_tank.hex())
print(json.dumps({"counts": counts, "last": last}))
"#;
    let out = std::process::Command::new("python3")
        .args(["-c", script])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["counts"][topics::JOINT_STATES], trace.len() as u64);
    assert_eq!(v["counts"][topics::RUN_INFO], 1);
    assert_eq!(v["last"][0], trace.len() as u64 - 1);
    let hex = v["last"][1].as_str().unwrap();
    let py_value = f64::from_str_radix_hex(hex);
    assert_eq!(py_value.to_bits(), trace.last().unwrap().e_tank.to_bits());
}

trait FromHex {
    fn from_str_radix_hex(s: &str) -> f64;
}
impl FromHex for f64 {
    /// Parse Python's `float.hex()` output (`[-]0x1.<hex>p<exp>` or `0x0.0p+0`).
    fn from_str_radix_hex(s: &str) -> f64 {
        let (neg, s) = s.strip_prefix('-').map(|r| (true, r)).unwrap_or((false, s));
        let s = s.strip_prefix("0x").unwrap();
        let (mant, exp) = s.split_once('p').unwrap();
        let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
        let mut m = u64::from_str_radix(int, 16).unwrap() as f64;
        let mut scale = 1.0 / 16.0;
        for c in frac.chars() {
            m += c.to_digit(16).unwrap() as f64 * scale;
            scale /= 16.0;
        }
        let e: i32 = exp.parse().unwrap();
        let v = m * 2f64.powi(e);
        if neg {
            -v
        } else {
            v
        }
    }
}

/// A 2-DOF scenario (two waypoints, minimum-jerk, a wall in the real plant) through the generic
/// paths: schemas with `float64[2]`, CSV columns `x_0, x_1`, replay for N = 2, and a short
/// real-time run.
#[test]
fn two_dof_records_exports_and_replays() {
    use easc_core::config::Rates;
    use easc_core::control::PidGains;
    use easc_core::plant::{MassDamperParams, WallContact};
    use easc_core::sequence::{Adaptation, BudgetSource, Profile, Segment};
    let gains = PidGains::uniform(400.0, 1000.0, 40.0);
    let mut cfg = ScenarioConfig::<2>::defaults("planar", 2.0, Rates::single(1e-3));
    cfg.plant = MassDamperParams::new([1.0, 2.0], [1.0, 3.0]).into();
    cfg.environment = Some(WallContact::new([0.8, 10.0], [500.0, 0.0], [5.0, 0.0]).unwrap());
    let est = &mut cfg.easc.energy_estimator;
    est.robot_model = MassDamperParams::new([1.0, 2.0], [1.0, 1.0]).into();
    est.lc_model = gains;
    est.budget = BudgetSource::Lockstep;
    cfg.loop_controller.control_law = gains;
    cfg.loop_controller.kinetic_mass = [1.0, 2.0];
    cfg.loop_controller.energy_tank.initial = 0.25;
    let sc = &mut cfg.easc.setpoint_computing;
    sc.waypoints = vec![
        Segment {
            goal: [0.5, 0.2],
            duration: 0.6,
        },
        Segment {
            goal: [1.0, -0.3],
            duration: 0.6,
        },
    ];
    sc.profile = Profile::MinimumJerk;
    sc.adaptation = Adaptation::None;
    sc.goal_tolerance = 0.01;
    let path = tmp("planar.mcap");
    let (trace, summary, _) = record_simulation(&cfg, &path).unwrap();
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.dof, 2);
    assert_eq!(rec.tank_initial, 0.25);
    assert_eq!(rec.rows[700].feedback, trace[700].x.to_vec());
    let r = replay(&path).unwrap();
    assert!(r.exact(), "{r:?}");
    assert_eq!(r.e_tank_replayed.to_bits(), summary.e_tank_final.to_bits());
    let csv = tmp("planar.csv");
    write_csv(&rec, &csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with(
            "tick,t,sp_0,sp_1,sp_v_0,sp_v_1,x_model_0,x_model_1,x_0,x_1,v_0,v_1,F_0,F_1,fb_0,fb_1,dH_budget"
        ),
        "{header}"
    );
    // and in real time, through the AnyScenario front end
    let any = AnyScenario::D2(cfg);
    let rt = tmp("planar-rt.mcap");
    let ex = easc_runtime::ExecutorConfig {
        duration_s: 0.2,
        record: Some(rt.clone()),
        stall_limit_ns: None,
        ..Default::default()
    };
    let (report, _) = easc_core::with_scenario!(&any, c => {
        let (r, p) = easc_runtime::run_scenario(c, &ex).unwrap();
        (r, p.mass_damper().position().0.to_vec())
    });
    assert_eq!(
        report.loop_stats.ticks_run + report.loop_stats.ticks_skipped,
        201
    );
    if report.counters.records_dropped == 0 {
        assert!(replay(&rt).unwrap().exact());
    }
}

/// The multi-rate simulation (sequence layer every 10 loop ticks, `System::multi_rate`) is
/// recorded as the core runs it and replays exactly; the real-time front end takes the model's
/// divider unless `--divider` is given.
#[test]
fn multi_rate_paths_follow_the_model_rates() {
    let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
    let path = tmp("adapted-multirate.mcap");
    let (trace, _, _) = easc_runtime::record_simulation_multi_rate(&cfg, 10, &path).unwrap();
    let mut sys = easc_core::System::multi_rate(&cfg, 10).unwrap();
    let reference = sys.run().unwrap();
    assert_eq!(trace, reference);
    let rec = read_recording(&path).unwrap();
    assert_eq!(rec.info["sequence_divider"], 10);
    assert!(replay(&path).unwrap().exact());
    let any = AnyScenario::D1(cfg);
    let (s, _) = cli::record_simulation_any_rates(&any, 10, &tmp("any-mr.mcap")).unwrap();
    assert_eq!(s.ticks, trace.len() as u64);
    let mut args = cli::RealtimeArgs {
        loop_hz: None,
        divider: None,
        duration: Some(0.05),
        record: None,
        watchdog_ms: Some(50.0),
        stall_limit_ms: 0.0,
        safe: Some(cli::SafeArg::Brake),
        deadline_miss: None,
        fifo: None,
        mlockall: false,
        loop_cpu: None,
        sequence_cpu: None,
        record_queue: 1 << 15,
        substeps: 10,
        json: false,
        report: None,
    };
    let r = cli::run_realtime_any_rates(&any, Some(5), &args).unwrap();
    assert_eq!((r.divider, r.loop_period_ns), (5, 1_000_000)); // the model's rates
    args.divider = Some(20);
    args.loop_hz = Some(2000.0);
    let r = cli::run_realtime_any_rates(&any, Some(5), &args).unwrap();
    assert_eq!((r.divider, r.loop_period_ns), (20, 500_000)); // the command line wins
    assert_eq!(r.ticks_total, 101);
    // without a model's divider (no model file): the configuration's own sequence rate, not
    // a fixed one; and a rate that is no whole multiple is refused naming rates.sequence
    args.divider = None;
    args.loop_hz = None;
    for k in [1u32, 4] {
        let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
        c.rates.sequence_period = f64::from(k) * c.rates.loop_period;
        let r = cli::run_realtime_any(&AnyScenario::D1(c), &args).unwrap();
        assert_eq!((r.divider, r.loop_period_ns), (k, 1_000_000));
    }
    let mut c = ScenarioConfig::paper(PaperScenario::Ideal);
    c.rates.sequence_period = 2.5 * c.rates.loop_period;
    let e = cli::run_realtime_any(&AnyScenario::D1(c), &args).unwrap_err();
    assert!(e.to_string().contains("rates.sequence"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Recordings that survive faults: cut files, corruption, signals, a full disk.

/// A recording of `ticks` synthetic loop ticks whose values are functions of the tick (so what
/// is read back can be checked value by value), finished normally. Returns its bytes.
fn synthetic_recording(path: &std::path::Path, ticks: u64) -> Vec<u8> {
    let info = RunInfo {
        scenario: "synthetic".into(),
        dof: 1,
        mode: "simulation",
        loop_period: 1e-3,
        divider: 1,
        tank_initial: 0.5,
        initial_feedback: vec![0.0],
        hardware: "test".into(),
        start_unix_ns: 0,
        settings: serde_json::Value::Null,
    };
    let mut sink = McapSink::<1>::create(path, &info).unwrap();
    for k in 0..ticks {
        sink.write_loop(&synthetic_row(k)).unwrap();
    }
    sink.finish(&serde_json::json!({"loop": {"ticks_run": ticks}}), 0, &[])
        .unwrap();
    std::fs::read(path).unwrap()
}

fn synthetic_row(k: u64) -> LoopRecord<1> {
    let x = k as f64;
    LoopRecord {
        tick: k,
        t: x * 1e-3,
        feedback_stamp_ns: k * 1_000_000,
        steering_stamp_ns: k * 1_000_000 + 500,
        feedback: [x.sin()],
        steering: [x.cos()],
        setpoint: [x * 0.25],
        e_tank: 1.0 / (x + 1.0),
        dh_ex: x * 1e-6,
        ..LoopRecord::default()
    }
}

/// (start offset, end offset, loop ticks) of every chunk, from the `mcap` crate's own summary
/// reader (independent of easc's reader).
fn chunks_of(bytes: &[u8]) -> Vec<(u64, u64, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary
                .stream_chunk(bytes, ci)
                .unwrap()
                .filter(|m| m.as_ref().unwrap().channel.topic == topics::ENERGY)
                .count() as u64;
            (
                ci.chunk_start_offset,
                ci.chunk_start_offset + ci.chunk_length,
                n,
            )
        })
        .collect()
}

#[test]
fn a_cut_recording_keeps_every_complete_chunk() {
    let path = tmp("chunks.mcap");
    let bytes = synthetic_recording(&path, 20_000);
    let chunks = chunks_of(&bytes);
    assert!(chunks.len() >= 8, "{} chunks", chunks.len());
    assert_eq!(chunks.iter().map(|c| c.2).sum::<u64>(), 20_000);
    let cut = tmp("chunks-cut.mcap");
    // cut at every chunk end (a boundary), one byte before it, in the middle and one byte in
    let mut cuts = Vec::new();
    for &(start, end, _) in &chunks {
        cuts.extend([end, end - 1, (start + end) / 2, start + 1]);
    }
    for at in cuts {
        std::fs::write(&cut, &bytes[..at as usize]).unwrap();
        let whole: Vec<_> = chunks.iter().filter(|c| c.1 <= at).collect();
        let expect_ticks: u64 = whole.iter().map(|c| c.2).sum();
        if whole.is_empty() {
            // cut inside the first chunk (schemas, channels, run info): nothing to recover
            let e = read_recording(&cut).unwrap_err().to_string();
            assert!(
                e.contains("cut at byte offset") && e.contains("nothing to recover"),
                "{e}"
            );
            continue;
        }
        let rec = read_recording(&cut).unwrap();
        let it = &rec.integrity;
        assert!(!it.complete, "cut at {at}");
        assert_eq!(it.chunks, whole.len() as u64, "cut at {at}");
        assert_eq!(rec.rows.len() as u64, expect_ticks, "cut at {at}");
        assert_eq!(it.messages_discarded, 0, "ticks never span chunks");
        let cut_at = it.cut_at.unwrap();
        assert!(cut_at >= whole.last().map_or(0, |c| c.1) && cut_at <= at);
        assert_eq!(it.bytes_lost, at - cut_at);
        for (k, r) in rec.rows.iter().enumerate() {
            let w = synthetic_row(k as u64);
            assert_eq!(r.tick, w.tick);
            assert_eq!(r.feedback, w.feedback.to_vec());
            assert_eq!(r.steering, w.steering.to_vec());
            assert_eq!(r.e_tank.to_bits(), w.e_tank.to_bits());
        }
        let line = it.loss_line().unwrap();
        assert!(line.contains(&format!("byte offset {cut_at}")), "{line}");
        // the CLI: summary and export work on the recovered part and exit 1 (documented)
        let s = cli::LogSummaryArgs {
            file: cut.clone(),
            json: true,
            limit: Default::default(),
        };
        assert_eq!(cli::log_summary(&s), 1);
        let csv = tmp("chunks-cut.csv");
        let e = cli::LogExportArgs {
            file: cut.clone(),
            csv: Some(csv.clone()),
            timeseries: false,
            limit: Default::default(),
        };
        assert_eq!(cli::log_export(&e), 1);
        let lines = std::fs::read_to_string(&csv).unwrap().lines().count() as u64;
        assert_eq!(lines, expect_ticks + 1);
    }
    // cut inside the summary section: every chunk is there
    let data_end = chunks.last().unwrap().1;
    let at = (data_end as usize + bytes.len()) / 2;
    std::fs::write(&cut, &bytes[..at]).unwrap();
    let rec = read_recording(&cut).unwrap();
    assert_eq!(rec.rows.len(), 20_000);
    assert!(!rec.integrity.complete);
    // the whole file: complete, data-section CRC verified
    let rec = read_recording(&path).unwrap();
    assert!(rec.integrity.complete && rec.integrity.data_crc_verified);
    assert_eq!(rec.integrity.chunks, chunks.len() as u64);
    assert_eq!(rec.integrity.loss_line(), None);
}

#[test]
fn a_tick_split_across_chunks_by_another_writer_is_discarded_not_fatal() {
    // the `mcap` crate's own chunking (as in recordings from other tools) cuts anywhere
    let path = tmp("split.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .chunk_size(Some(10_000))
            .create(std::io::BufWriter::new(
                std::fs::File::create(&path).unwrap(),
            ))
            .unwrap();
        let info = RunInfo {
            scenario: "split".into(),
            dof: 1,
            mode: "simulation",
            loop_period: 1e-3,
            divider: 1,
            tank_initial: 0.0,
            initial_feedback: vec![0.0],
            hardware: "none".into(),
            start_unix_ns: 0,
            settings: serde_json::Value::Null,
        };
        let mut ri_msg = Vec::new();
        easc_runtime::record::encode_run_info(&info, &mut ri_msg).unwrap();
        let sch = |w: &mut mcap::Writer<_>, def: &cdr::MsgDef| {
            w.add_schema(def.name, "ros2msg", def.schema_text().as_bytes())
                .unwrap()
        };
        let ri_schema = sch(&mut w, &cdr::RUN_INFO);
        let ri = w
            .add_channel(ri_schema, topics::RUN_INFO, "cdr", &Default::default())
            .unwrap();
        let sch = sch(&mut w, &cdr::ENERGY);
        let hdr = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: 0,
            publish_time: 0,
        };
        w.write_to_known_channel(&hdr(ri, 0), &ri_msg).unwrap();
        let e = w
            .add_channel(sch, topics::ENERGY, "cdr", &Default::default())
            .unwrap();
        let mut cdr = Vec::new();
        // a valid EnergyState: one value per field of its table
        let vals: Vec<(&str, cdr::Put)> = cdr::ENERGY
            .fields
            .iter()
            .map(|f| {
                let v = match f.ty {
                    cdr::Ty::Header => cdr::Put::Header(0),
                    cdr::Ty::U64 => cdr::Put::U64(if f.name == "tick" { 7 } else { 0 }),
                    cdr::Ty::U32 => cdr::Put::U32(1),
                    cdr::Ty::I64 => cdr::Put::I64(0),
                    cdr::Ty::F64 => cdr::Put::F64(if f.name == "e_tank" { 1.0 } else { 0.0 }),
                    cdr::Ty::Bool => cdr::Put::Bool(false),
                    cdr::Ty::F64Seq => cdr::Put::F64s(&[0.0]),
                    t => panic!("EnergyState has no {t:?} field"),
                };
                (f.name, v)
            })
            .collect();
        cdr::encode(&mut cdr, &cdr::ENERGY, &vals).unwrap();
        for k in 0..2000 {
            w.write_to_known_channel(&hdr(e, k), &cdr).unwrap();
        }
        w.finish().unwrap();
    }
    let bytes = std::fs::read(&path).unwrap();
    let chunks = chunks_of(&bytes);
    let cut = tmp("split-cut.mcap");
    std::fs::write(&cut, &bytes[..chunks[3].1 as usize]).unwrap();
    // every "tick" lacks three of its four topics: all are discarded, none read as complete
    let rec = read_recording(&cut).unwrap();
    assert_eq!(rec.rows.len(), 0);
    let on_e_tank: u64 = chunks[..4].iter().map(|c| c.2).sum();
    assert_eq!(rec.integrity.messages_discarded, on_e_tank);
    // the same in a complete file is an error
    let e = read_recording(&path).unwrap_err();
    assert!(e.to_string().contains("lacks messages"), "{e}");
}

#[test]
fn corruption_is_an_error_naming_the_file_and_the_offset() {
    let path = tmp("crc.mcap");
    let bytes = synthetic_recording(&path, 6_000);
    let chunks = chunks_of(&bytes);
    let bad = tmp("crc-bad.mcap");
    let (start, end, _) = chunks[2];
    // a flipped bit in the compressed records of a chunk: zstd or the chunk CRC catches it
    for at in [end - 20, (start + end) / 2, start + 60] {
        let mut b = bytes.clone();
        b[at as usize] ^= 0x10;
        std::fs::write(&bad, &b).unwrap();
        let e = read_recording(&bad).unwrap_err();
        assert_eq!(e.kind(), "malformed_recording");
        let s = e.to_string();
        assert!(s.contains("crc-bad.mcap"), "{s}");
        assert!(s.contains(&format!("chunk at byte offset {start}")), "{s}");
        // a cut file is checked the same way
        std::fs::write(&bad, &b[..end as usize + 5]).unwrap();
        let s = read_recording(&bad).unwrap_err().to_string();
        assert!(s.contains(&format!("chunk at byte offset {start}")), "{s}");
    }
    // an uncompressed chunk changed in its data: only the CRC can tell
    let raw = tmp("crc-raw.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .compression(None)
            .create(std::io::BufWriter::new(
                std::fs::File::create(&raw).unwrap(),
            ))
            .unwrap();
        let ch = w
            .add_channel(0, topics::RUN_INFO, "json", &Default::default())
            .unwrap();
        let info = serde_json::json!({"format": "easc-recording", "version": 1, "dof": 1,
            "tank_initial_bits": 0u64, "initial_feedback_bits": [0u64]});
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            &serde_json::to_vec(&info).unwrap(),
        )
        .unwrap();
        w.finish().unwrap();
    }
    let mut b = std::fs::read(&raw).unwrap();
    let c = chunks_of(&b)[0];
    // the run info's "format" value, inside the (uncompressed) chunk
    let i = b.windows(14).position(|w| w == b"easc-recording").unwrap();
    assert!((c.0..c.1).contains(&(i as u64)));
    b[i] = b'E';
    std::fs::write(&bad, &b).unwrap();
    let s = read_recording(&bad).unwrap_err().to_string();
    assert!(
        s.contains("CRC mismatch") && s.contains(&format!("byte offset {}", c.0)),
        "{s}"
    );
    // a flip outside any chunk (in a message index) is caught by the data-section CRC
    let mut b = bytes.clone();
    b[chunks[1].1 as usize + 12] ^= 1;
    std::fs::write(&bad, &b).unwrap();
    let s = read_recording(&bad).unwrap_err().to_string();
    assert!(
        s.contains("data section") && s.contains("CRC mismatch"),
        "{s}"
    );
    // a length that exceeds the file: refused with the offset, nothing allocated for it
    let mut b = bytes.clone();
    b[start as usize + 1..start as usize + 9]
        .copy_from_slice(&(5_800_000_000_000_000_000u64).to_le_bytes());
    std::fs::write(&bad, &b).unwrap();
    let s = read_recording(&bad).unwrap_err().to_string();
    assert!(
        s.contains(&format!(
            "chunk record at byte offset {start} declares 5800000000000000000 bytes"
        )),
        "{s}"
    );
    // a file over the read limit is refused, naming the limit
    let small = easc_runtime::record::ReadLimits::with_max_file_bytes(1000);
    let s = easc_runtime::record::read_recording_with(&path, &small)
        .unwrap_err()
        .to_string();
    assert!(
        s.contains("crc.mcap") && s.contains("limit of 1000 bytes"),
        "{s}"
    );
    // the CLI exits 2 on each
    let s = cli::LogSummaryArgs {
        file: bad.clone(),
        json: false,
        limit: Default::default(),
    };
    assert_eq!(cli::log_summary(&s), 2);
}

#[test]
fn replay_verdict_and_exit_code_always_agree() {
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let good = tmp("verdict-good.mcap");
    record_simulation(&cfg, &good).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let code = |file: &std::path::Path| {
        cli::replay(&cli::ReplayArgs {
            file: file.to_path_buf(),
            json: true,
            limit: Default::default(),
        })
    };
    // complete and exact
    let r = replay(&good).unwrap();
    let (v, why) = r.verdict();
    assert_eq!((v.name(), v.exit_code(), code(&good)), ("EXACT", 0, 0));
    assert!(why.contains(&format!("all {} ticks", r.ticks)), "{why}");
    assert_eq!(r.to_json()["exit_code"], 0);
    // cut: the recorded prefix replays bit for bit, the verdict says INCOMPLETE and why
    let cut = tmp("verdict-cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let r = replay(&cut).unwrap();
    assert!(r.exact() && r.ticks > 0);
    let (v, why) = r.verdict();
    assert_eq!((v.name(), v.exit_code(), code(&cut)), ("INCOMPLETE", 1, 1));
    assert!(why.contains("cut at byte offset"), "{why}");
    assert_eq!(r.to_json()["verdict"], "INCOMPLETE");
    // ΔH_ex tampered while E_tank is right: once printed "EXACT" with exit 1
    let (trace, budgets) = trace_with_budgets(&cfg);
    let info = RunInfo {
        scenario: "dh".into(),
        dof: 1,
        mode: "simulation",
        loop_period: cfg.rates.loop_period,
        divider: 1,
        tank_initial: cfg.loop_controller.energy_tank.initial,
        initial_feedback: vec![0.0],
        hardware: "test".into(),
        start_unix_ns: 0,
        settings: serde_json::Value::Null,
    };
    let dh = tmp("verdict-dh.mcap");
    let mut sink = McapSink::<1>::create(&dh, &info).unwrap();
    for (k, t) in trace.iter().enumerate() {
        sink.write_loop(&LoopRecord {
            tick: k as u64,
            t: t.t,
            feedback: t.x,
            steering: t.f,
            dh_budget: t.dh_budget,
            dh_budget_aj: Some(budgets[k]),
            dh_ex: if k == 77 { t.dh_ex + 1.0 } else { t.dh_ex },
            e_tank: t.e_tank,
            ..LoopRecord::default()
        })
        .unwrap();
    }
    let n = trace.len() as u64;
    sink.finish(&serde_json::json!({"loop": {"ticks_run": n}}), 0, &[])
        .unwrap();
    let r = replay(&dh).unwrap();
    assert!(r.first_mismatch.is_none());
    assert_eq!(r.first_dh_ex_mismatch.unwrap().0, 77);
    let (v, why) = r.verdict();
    assert_eq!((v.name(), v.exit_code(), code(&dh)), ("MISMATCH", 1, 1));
    assert!(why.contains("ΔH_ex first differs at tick 77"), "{why}");
    assert_eq!(r.to_json()["first_dh_ex_mismatch"]["tick"], 77);
}

/// The `easc` binary (EASC_BIN, else `$CARGO_TARGET_DIR/release/easc`, else the workspace's
/// `target/release/easc`): build it with `cargo build --release -p easc-cli`.
fn easc_bin() -> PathBuf {
    let p = std::env::var_os("EASC_BIN")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("CARGO_TARGET_DIR").map(|d| PathBuf::from(d).join("release/easc"))
        })
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/release/easc")
        });
    assert!(
        p.exists(),
        "{} not found: this test drives the real binary (cargo build --release -p easc-cli)",
        p.display()
    );
    p
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

#[test]
fn sigint_and_sigterm_finalize_the_recording_and_the_report() {
    for (sig, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let dir = tmp(&format!("signal-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let rec = dir.join("run.mcap");
        let out = dir.join("out");
        let child = std::process::Command::new(easc_bin())
            .arg("run")
            .arg(example("paper-ideal.yaml"))
            .args(["--realtime", "--duration", "20", "--record"])
            .arg(&rec)
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        // SAFETY: kill(2) on our own child.
        assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
        let t = std::time::Instant::now();
        let o = child.wait_with_output().unwrap();
        assert!(
            t.elapsed().as_secs_f64() < 5.0,
            "the run did not stop promptly"
        );
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains(&format!("interrupted by {name}")),
            "{stderr}"
        );
        // the recording is complete (footer, CRCs), with stats and the run-end metadata
        let r = read_recording(&rec).unwrap();
        assert!(r.integrity.complete && r.integrity.data_crc_verified);
        let stats = r.stats.as_ref().expect("/easc/stats written");
        let intr = &stats["extra"]["interrupted"];
        assert_eq!(intr["signal"], name);
        let at = intr["at_tick"].as_u64().unwrap();
        assert!(at > 0 && at < 20_001, "stopped at tick {at}");
        let md = &r.metadata["easc.run_end"];
        assert_eq!(md["ended"], "interrupted");
        assert_eq!(md["signal"], name);
        assert_eq!(md["at_tick"], at.to_string());
        // every tick run is recorded and replays bit for bit: the verdict is EXACT
        let ran = stats["loop"]["ticks_run"].as_u64().unwrap();
        let skipped = stats["loop"]["ticks_skipped"].as_u64().unwrap();
        assert_eq!(r.rows.len() as u64, ran);
        assert_eq!(
            ran + skipped,
            at,
            "ticks run + skipped = ticks before the stop"
        );
        assert_eq!(r.rows.last().unwrap().tick, at - 1);
        let rp = replay(&rec).unwrap();
        assert_eq!(rp.verdict().0.name(), "EXACT");
        // the report in the output folder says so too
        let js: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("realtime.json")).unwrap()).unwrap();
        assert_eq!(js["interrupted"]["signal"], name);
        assert_eq!(js["interrupted"]["at_tick"], at);
        let summary = summary_of(&rec);
        assert_eq!(summary["interrupted"]["signal"], name);
    }
}

fn summary_of(path: &std::path::Path) -> serde_json::Value {
    easc_runtime::record::export::summary_json(&read_recording(path).unwrap())
}

#[test]
fn a_full_disk_names_the_file_and_keeps_what_was_written() {
    use std::os::unix::process::CommandExt;
    let limit: u64 = 300_000;
    let dir = tmp("fsize");
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&std::ffi::OsStr]| {
        let mut c = std::process::Command::new(easc_bin());
        c.args(args);
        // SAFETY: setrlimit is async-signal-safe; nothing else runs between fork and exec.
        unsafe {
            c.pre_exec(move || {
                let l = libc::rlimit {
                    rlim_cur: limit,
                    rlim_max: limit,
                };
                if libc::setrlimit(libc::RLIMIT_FSIZE, &l) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        c.output().unwrap()
    };
    // the simulation path: `easc run <model> --record`
    let rec = dir.join("sim.mcap");
    let o = run(&[
        "run".as_ref(),
        example("paper-ideal.yaml").as_os_str(),
        "--record".as_ref(),
        rec.as_os_str(),
        "--out".as_ref(),
        dir.join("sim-out").as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("sim.mcap") && stderr.contains("File too large"),
        "{stderr}"
    );
    assert!(stderr.contains("every chunk written before"), "{stderr}");
    let r = read_recording(&rec).unwrap();
    assert!(!r.integrity.complete && r.integrity.chunks >= 1 && !r.rows.is_empty());
    assert!(std::fs::metadata(&rec).unwrap().len() <= limit);
    // the real-time path: the run goes on to its end, the report says the recording failed
    let rec = dir.join("rt.mcap");
    let out = dir.join("rt-out");
    let o = run(&[
        "run".as_ref(),
        example("paper-ideal.yaml").as_os_str(),
        "--realtime".as_ref(),
        "--duration".as_ref(),
        "3".as_ref(),
        "--record".as_ref(),
        rec.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("recording failed") && stderr.contains("rt.mcap"),
        "{stderr}"
    );
    let js: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("realtime.json")).unwrap()).unwrap();
    assert!(js["recording_error"]
        .as_str()
        .unwrap()
        .contains("File too large"));
    let r = read_recording(&rec).unwrap();
    assert!(!r.integrity.complete && !r.rows.is_empty());
    let rp = replay(&rec).unwrap();
    assert!(rp.exact(), "the recovered ticks replay bit for bit");
    assert_eq!(rp.verdict().0.name(), "INCOMPLETE");
}

#[test]
fn log_times_strictly_increase_per_channel_while_headers_keep_the_true_stamps() {
    use easc_runtime::record::{EventKind, EventRecord, Layer};
    let path = tmp("monotonic.mcap");
    let start = 1_700_000_000_000_000_000u64;
    let info = RunInfo {
        scenario: "mono".into(),
        dof: 1,
        mode: "realtime",
        loop_period: 1e-3,
        divider: 1,
        tank_initial: 1.0,
        initial_feedback: vec![0.0],
        hardware: "test".into(),
        start_unix_ns: start,
        settings: serde_json::Value::Null,
    };
    let mut sink = McapSink::<1>::create(&path, &info).unwrap();
    // two ticks sampled at the same clock reading, and events of two layers out of order
    for k in 0..3u64 {
        sink.write_loop(&LoopRecord {
            tick: k,
            t: k as f64 * 1e-3,
            feedback_stamp_ns: 5_000,
            steering_stamp_ns: 5_000 + k,
            e_tank: 1.0,
            ..LoopRecord::default()
        })
        .unwrap();
    }
    for (layer, t_ns) in [(Layer::Loop, 9_000), (Layer::Sequence, 4_000)] {
        sink.write_event(&EventRecord {
            tick: 0,
            t_ns,
            layer,
            kind: EventKind::DeadlineMiss,
            value: 0.5,
        })
        .unwrap();
    }
    sink.finish(&serde_json::json!({}), 10_000, &[]).unwrap();
    // the `mcap` crate's reader: log times per channel
    let bytes = std::fs::read(&path).unwrap();
    let mut times: std::collections::BTreeMap<String, Vec<u64>> = Default::default();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        times
            .entry(m.channel.topic.clone())
            .or_default()
            .push(m.log_time);
    }
    let at = start + 5_000;
    assert_eq!(times[topics::ENERGY], vec![at, at + 1, at + 2]);
    assert_eq!(times[topics::JOINT_STATES], vec![at, at + 1, at + 2]);
    assert_eq!(times[topics::EVENTS], vec![start + 9_000, start + 9_001]);
    // easc's reader gets the true stamps back from the headers
    let rec = read_recording(&path).unwrap();
    for (k, r) in rec.rows.iter().enumerate() {
        assert_eq!(r.feedback_stamp, 5e-6);
        assert_eq!(r.steering_stamp, (5_000 + k as u64) as f64 * 1e-9);
    }
    assert_eq!(rec.events[1]["t"], 4_000f64 * 1e-9);
    assert_eq!(rec.events[1]["layer"], "sequence");
}
