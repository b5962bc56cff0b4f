//! Recording, reading back, export, replay and the CLI functions (no wall-clock dependence:
//! these use the simulation path).

use easc_core::{simulate, AnyScenario, PaperScenario, ScenarioConfig};
use easc_runtime::cli;
use easc_runtime::record::export::{csv_header, write_csv};
use easc_runtime::record::{read_recording, topics, LoopRecord, McapSink, RunInfo};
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
        assert_eq!(written, 9 * trace.len() as u64 + 2); // 9 per tick + run_info + stats
        assert_eq!(rec.rows.len(), trace.len());
        for (row, t) in rec.rows.iter().zip(&trace) {
            assert_eq!(row.t.to_bits(), t.t.to_bits());
            assert_eq!(row.feedback, t.x.to_vec());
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

#[test]
fn replay_finds_a_tampered_tank_value() {
    let cfg = ScenarioConfig::paper(PaperScenario::Friction);
    let (trace, _) = simulate(&cfg).unwrap();
    let path = tmp("tampered.mcap");
    let info = RunInfo {
        scenario: "tampered".into(),
        dof: 1,
        mode: "simulation",
        loop_period: cfg.period,
        divider: 1,
        tank_initial: cfg.tank_initial,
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
        v["topics"][topics::E_TANK]["schema"],
        "easc_msgs/msg/Scalar"
    );
    assert_eq!(v["topics"][topics::E_TANK]["message_encoding"], "cdr");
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
    assert_eq!(n, 9 * s.ticks + 2);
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
        watchdog_ms: 50.0,
        stall_limit_ms: 0.0,
        safe: cli::SafeArg::Brake,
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
    bad.watchdog_ms = 1.0; // shorter than two sequence periods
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
        .args(["-c", "import mcap"])
        .status();
    if !matches!(probe, Ok(s) if s.success()) {
        panic!("python3 with the `mcap` package is required for this test (pip install mcap)");
    }
    let cfg = ScenarioConfig::paper(PaperScenario::Ideal);
    let path = tmp("py.mcap");
    let (trace, _, _) = record_simulation(&cfg, &path).unwrap();
    let script = r#"
import sys, struct, json
from mcap.reader import make_reader
counts = {}
last = None
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    for schema, channel, message in r.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/easc/E_tank":
            tick, t, value = struct.unpack_from("<Qdd", message.data, 4)
            last = (tick, value.hex())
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
    assert_eq!(v["counts"][topics::FEEDBACK], trace.len() as u64);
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
    use easc_core::control::PidGains;
    use easc_core::plant::{MassDamperParams, WallContact};
    use easc_core::sequence::{Adaptation, BudgetSource, Profile, Segment};
    let gains = PidGains::uniform(400.0, 1000.0, 40.0);
    let cfg = ScenarioConfig::<2> {
        name: "planar".into(),
        period: 1e-3,
        duration: 2.0,
        plant: MassDamperParams::new([1.0, 2.0], [1.0, 3.0]),
        plant_environment: Some(WallContact::new([0.8, 10.0], [500.0, 0.0], [5.0, 0.0]).unwrap()),
        model: MassDamperParams::new([1.0, 2.0], [1.0, 1.0]),
        model_environment: None,
        controller: gains,
        lc_model: gains,
        controller_mass: [1.0, 2.0],
        start: [0.0, 0.0],
        waypoints: vec![
            Segment {
                goal: [0.5, 0.2],
                duration: 0.6,
            },
            Segment {
                goal: [1.0, -0.3],
                duration: 0.6,
            },
        ],
        profile: Profile::MinimumJerk,
        tank_initial: 0.25,
        budget: BudgetSource::Lockstep,
        adaptation: Adaptation::None,
        goal_tolerance: 0.01,
    };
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
            "tick,t,sp_0,sp_1,sp_v_0,sp_v_1,x_model_0,x_model_1,x_0,x_1,F_0,F_1,dH_budget"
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
        watchdog_ms: 50.0,
        stall_limit_ms: 0.0,
        safe: cli::SafeArg::Brake,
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
}
