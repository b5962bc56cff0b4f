//! The model's sequence rate over Zenoh: a model whose sequence layer runs every 10 loop
//! ticks (`rates: { loop: 1 ms, sequence: 10 ms }`) split across two processes gives the run of
//! the in-process host at the same rate, `System::multi_rate(cfg, 10)`: the same tank to the
//! attojoule and the same figures — exactly when the loop ticks on each setpoint (no setpoint
//! can miss its tick), and on the loop's clock under `launch` whenever no tick was delayed.

use easc_core::{AnyScenario, ScenarioConfig, System};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_easc-zenoh");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-zenoh-mr-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(p: &Path) -> Value {
    serde_json::from_str(
        &std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

fn aj(v: &Value) -> i128 {
    v.as_str().unwrap().parse().unwrap()
}

/// The paper's adapted example (energy-aware time scaling: the sequence layer acts on the
/// tank it reads, so its rate matters) with its sequence layer at `sequence_ms`.
fn model(dir: &Path, sequence_ms: u32) -> (PathBuf, ScenarioConfig<1>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let src = std::fs::read_to_string(root.join("examples/paper-adapted.yaml")).unwrap();
    let from = "rates: { loop: 1 ms, sequence: 1 ms }";
    assert!(src.contains(from));
    let text = src.replace(
        from,
        &format!("rates: {{ loop: 1 ms, sequence: {sequence_ms} ms }}"),
    );
    let path = dir.join(format!("adapted-seq-{sequence_ms}ms.yaml"));
    std::fs::write(&path, text).unwrap();
    let m = easc_model::load_path(&path).unwrap();
    assert_eq!(m.rates.ratio(), sequence_ms);
    let AnyScenario::D1(cfg) = m.scenario else {
        panic!("1 DOF")
    };
    (path, cfg)
}

/// The figures of `summary` against the one-process run at `divider`: within 1e-12 (relative)
/// and the tank's ledger bit for bit.
fn assert_matches(name: &str, cfg: &ScenarioConfig<1>, divider: u32, summary: &Value, lp: &Value) {
    let mut sys = System::multi_rate(cfg, divider).unwrap();
    let trace = sys.run().unwrap();
    let reference = sys.summarize(&trace);
    for (field, v) in reference.fields() {
        let got = summary["figures"][field].as_f64();
        match (v, got) {
            (Some(a), Some(b)) => assert!(
                (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                "{name}: {field}: one process {a}, two processes {b}"
            ),
            (a, b) => assert_eq!(a.is_some(), b.is_some(), "{name}: {field}"),
        }
    }
    let tank = sys.loop_layer().tank().snapshot();
    assert_eq!(aj(&lp["tank"]["credited_aj"]), tank.credited_aj, "{name}");
    assert_eq!(aj(&lp["tank"]["debited_aj"]), tank.debited_aj, "{name}");
    assert_eq!(
        summary["figures"]["ticks"].as_f64(),
        Some(trace.len() as f64)
    );
}

#[test]
fn sequence_every_ten_loop_ticks_matches_system_multi_rate() {
    let out = tmp("ten");
    let (path, cfg) = model(&out, 10);
    // the reference differs from the loop-rate run: the test can tell the rates apart
    let mut at_loop_rate = System::multi_rate(&cfg, 1).unwrap();
    at_loop_rate.run().unwrap();
    let mut at_ten = System::multi_rate(&cfg, 10).unwrap();
    at_ten.run().unwrap();
    assert_ne!(
        at_loop_rate.loop_layer().tank().snapshot(),
        at_ten.loop_layer().tank().snapshot()
    );

    // 1. the loop ticking on each setpoint: no setpoint can miss its tick
    let (port, _) = easc_zenoh::cli::free_ports().unwrap();
    let ep = format!("tcp/127.0.0.1:{port}");
    let (lr, so) = (out.join("msg-loop.json"), out.join("msg"));
    let model_arg = path.to_str().unwrap();
    let mut lp = Command::new(BIN)
        .args(["serve", "loop", model_arg, "--on-message", "--listen", &ep])
        .args([
            "--watchdog-ms",
            "500",
            "--exit-on-end",
            "--max-seconds",
            "60",
        ])
        .args(["--report", lr.to_str().unwrap(), "--quiet"])
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    let sp = Command::new(BIN)
        .args(["serve", "sequence", model_arg, "--connect", &ep])
        .args([
            "--listen",
            "tcp/127.0.0.1:0",
            "--out",
            so.to_str().unwrap(),
            "--quiet",
        ])
        .stdin(Stdio::null())
        .status()
        .unwrap();
    assert!(sp.success(), "sequence failed");
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = lp.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = lp.kill();
            panic!("the loop did not stop on the end of the plan");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "loop failed");
    let (l, summary) = (json(&lr), json(&so.join("summary.json")));
    let d = &summary["distributed"];
    assert_eq!(d["credited_equals_sent"], true, "{d}");
    assert_eq!(d["late_reports"], 0, "{d}");
    // one message per loop tick of the plan, sent ten at a time, + the end of the plan
    assert_eq!(l["accepted"].as_u64(), Some(at_ten.ticks() + 1), "{l}");
    assert_eq!(l["watchdog_trips"], 0, "{l}");
    assert_matches("on message", &cfg, 10, &summary, &l);
    let csv = std::fs::read_to_string(so.join("timeseries.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64, at_ten.ticks() + 1);

    // 2. `launch`: the loop on its clock, the bursts queued for their ticks
    let lo = out.join("launch");
    let status = Command::new(BIN)
        .arg("launch")
        .arg(&path)
        .args(["--quiet", "--out"])
        .arg(&lo)
        .status()
        .unwrap();
    assert!(status.success(), "launch failed");
    let (l, summary) = (json(&lo.join("loop.json")), json(&lo.join("summary.json")));
    let d = &summary["distributed"];
    assert_eq!(d["credited_equals_sent"], true, "{d}");
    assert_eq!(aj(&l["credited_aj"]), aj(&d["sent_credit_aj"]));
    assert_eq!(l["rejected"]["total"], 0, "{l}");
    assert_eq!(l["skipped_sequence_numbers"], 0, "{l}");
    let delayed = d["late_reports"].as_u64().unwrap();
    eprintln!(
        "launch at sequence = 10 loop ticks: {delayed} delayed ticks, {} grace expiries",
        l["grace_expired"]
    );
    if delayed == 0 {
        assert_matches("launch", &cfg, 10, &summary, &l);
    } else {
        // a delayed burst shifts the plan against the robot; the ledger is still exact
        let e = summary["figures"]["final_position_error_m"]
            .as_f64()
            .unwrap();
        assert!(e < 0.05, "final position error {e} m");
    }
    let _ = std::fs::remove_dir_all(&out);
}
