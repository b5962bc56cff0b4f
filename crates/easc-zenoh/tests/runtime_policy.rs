//! The Zenoh loop node applies the model's `runtime:` section: its watchdog time and safe
//! behaviour, unless `--watchdog-ms` / `--safe` override them. The sequence node's plan is cut
//! short while the cart moves at about 1 m/s, so the loop falls silent and its watchdog trips.
//! The node's simulated robot advances one period per tick, so the physics after the trip does
//! not depend on this machine's timing.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_easc-zenoh");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-zenoh-rtp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn finished(c: &mut Child, secs: u64) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(secs) {
        if let Ok(Some(s)) = c.try_wait() {
            return s.success();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = c.kill();
    let _ = c.wait();
    panic!("process did not finish within {secs} s");
}

fn serve(role: &str, args: &[&str]) -> Child {
    Command::new(BIN)
        .arg("serve")
        .arg(role)
        .args(args)
        .arg("--quiet")
        .stdin(Stdio::null())
        .spawn()
        .unwrap()
}

/// The paper's ideal model (1 ms loop) with a `runtime:` section, written to `dir`.
fn model(dir: &Path, runtime: &str) -> PathBuf {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/paper-ideal.yaml"
    ))
    .unwrap();
    let p = dir.join("model.yaml");
    std::fs::write(&p, format!("{src}\nruntime:\n{runtime}\n")).unwrap();
    p
}

/// A loop node on the model (clock trigger, up for 2.5 s) and a sequence node whose plan ends
/// at 0.4 s; returns the loop's report.
fn run(dir: &Path, model: &Path, loop_flags: &[&str]) -> Value {
    let (port, _) = easc_zenoh::cli::free_ports().unwrap();
    let ep = format!("tcp/127.0.0.1:{port}");
    let report = dir.join("loop.json");
    let m = model.to_str().unwrap();
    let mut la = vec![
        m,
        "--listen",
        &ep,
        "--max-seconds",
        "2.5",
        "--report",
        report.to_str().unwrap(),
    ];
    la.extend_from_slice(loop_flags);
    let mut lp = serve("loop", &la);
    let out = dir.join("seq");
    let mut sp = serve(
        "sequence",
        &[
            m,
            "--connect",
            &ep,
            "--listen",
            "tcp/127.0.0.1:0",
            "--duration",
            "0.4",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(finished(&mut sp, 60), "sequence failed");
    assert!(finished(&mut lp, 30), "loop failed");
    serde_json::from_str(&std::fs::read_to_string(report).unwrap()).unwrap()
}

/// The trip came at the first tick whose silence (ticks since the last accepted setpoint ×
/// the 1 ms period, as the node counts it) exceeds `timeout_s`. Returns (trip position, trip
/// velocity, final position, final velocity).
fn tripped_at(r: &Value, timeout_s: f64) -> [f64; 4] {
    assert_eq!(r["watchdog_s"], timeout_s, "{r}");
    assert_eq!(r["watchdog_trips"], 1, "{r}");
    let trip = &r["first_trip"];
    let silence = trip["silence_s"].as_f64().unwrap();
    assert!(
        silence > timeout_s && silence - 1e-3 <= timeout_s,
        "silence {silence} s for a {timeout_s} s watchdog: {r}"
    );
    let x = |v: &Value| v[0].as_f64().unwrap();
    [
        x(&trip["position_m"]),
        x(&trip["velocity_m_s"]),
        x(&r["position_m"]),
        x(&r["velocity_m_s"]),
    ]
}

#[test]
fn the_loop_node_trips_at_the_models_watchdog_and_applies_its_safe_behaviour() {
    let dir = tmp("model");
    let m = model(&dir, "  watchdog: 20 ms\n  safe_behaviour: hold_position");
    let r = run(&dir, &m, &[]);
    assert_eq!(r["safe_behaviour"], "hold_position", "{r}");
    let [x_trip, _, x_end, v_end] = tripped_at(&r, 0.02);
    // mid-plan (the plan goes 0 → 1 m in 1 s; it was cut at 0.4 s): the PID brings the cart
    // back to where it tripped over the 2 s that follow (closed-loop poles near 20 rad/s)
    assert!(x_trip > 0.2 && x_trip < 0.6, "{r}");
    assert!((x_end - x_trip).abs() < 1e-3 && v_end.abs() < 1e-3, "{r}");

    // the flags override the model: a 60 ms watchdog and the brake
    let dir = tmp("flags");
    let m = model(&dir, "  watchdog: 20 ms\n  safe_behaviour: hold_position");
    let r = run(&dir, &m, &["--watchdog-ms", "60", "--safe", "brake"]);
    assert_eq!(r["safe_behaviour"], "brake", "{r}");
    let [x_trip, v_trip, x_end, v_end] = tripped_at(&r, 0.06);
    // F = −Kd·v̂ (Kd = 40 N·s/m) on a 1 kg cart with c = 1 N·s/m of friction and no spring:
    // m·dv/dt = −(Kd + c)·v, so the cart comes to rest v_trip·m/(Kd + c) further on and stays
    // there. The brake acts on the backward difference v̂, half a period late: the slide
    // differs from the continuous one to first order in T·(Kd + c)/m = 4.1 %; allow twice that
    let slide = v_trip / 41.0;
    assert!(v_end.abs() < 1e-9, "{r}");
    assert!(slide.abs() > 1e-4, "the cart was moving at the trip: {r}");
    assert!(
        (x_end - x_trip - slide).abs() <= 2.0 * 1e-3 * 41.0 * slide.abs(),
        "slid {} m, expected {slide} m: {r}",
        x_end - x_trip
    );
    let _ = std::fs::remove_dir_all(dir);
}
