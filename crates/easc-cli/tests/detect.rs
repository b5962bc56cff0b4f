//! The fault and contact detector as a user sees it: the events `summary.json` lists for the
//! paper's scenarios and for a wall the model lacks, checked against the time series the same
//! run wrote.
use std::path::{Path, PathBuf};
use std::process::Command;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-detect-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Run `easc run <model>` into a fresh folder; the summary and the CSV's columns.
fn run(model: &str) -> (serde_json::Value, PathBuf) {
    let out = tmp(model);
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args(["run", examples().join(model).to_str().unwrap(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    (serde_json::from_str(&s).unwrap(), out)
}

fn column(dir: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

fn events(s: &serde_json::Value) -> Vec<(f64, String, String, f64)> {
    s["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            (
                e["t_s"].as_f64().unwrap(),
                e["kind"].as_str().unwrap().to_string(),
                e["signal"].as_str().unwrap().to_string(),
                e["magnitude"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn the_ideal_scenario_reports_no_event() {
    let (s, out) = run("paper-ideal.yaml");
    assert_eq!(s["events"], serde_json::json!([]));
    assert_eq!(s["events_overflow"], 0);
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn the_friction_scenario_reports_a_fault_whose_energy_is_the_tanks_deficit() {
    let (s, out) = run("paper-friction.yaml");
    let ev = events(&s);
    assert!(!ev.is_empty());
    assert!(ev.iter().all(|e| e.1 == "fault"), "{ev:?}");
    // the energy alarm: raised the first tick E_tank < −u·preview (u = 0.2 by default), its
    // magnitude the deepest deficit in the window (the summary's own minimum)
    let preview = s["figures"]["preview_budget_J"].as_f64().unwrap();
    let threshold = 0.2 * preview;
    let e = ev
        .iter()
        .find(|e| e.2 == "energy")
        .expect("an energy fault");
    let t = column(&out, "t");
    let tank = column(&out, "E_tank");
    let k = tank.iter().position(|x| *x < -threshold).unwrap();
    assert!((e.0 - t[k]).abs() < 1e-9, "{} vs {}", e.0, t[k]);
    let min = s["figures"]["e_tank_min_window_J"].as_f64().unwrap();
    assert!((e.3 + min).abs() < 1e-12, "{} vs {min}", e.3);
    // the power alarm comes first: the tank drains at ≈ 2 W (2 N·s/m of friction the model
    // lacks, at 1 m/s) against a threshold of 0.2 W + 20 % of the ≈ 3 W the robot takes
    let p = ev.iter().find(|e| e.2 == "power").expect("a power fault");
    assert!(p.0 < e.0 && p.0 < 0.2, "{p:?}");
    assert!(p.3 > 1.9 && p.3 < 3.0, "{p:?}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_wall_the_model_lacks_is_detected_within_ten_milliseconds_of_the_contact() {
    let (s, out) = run("detect-contact.yaml");
    let ev = events(&s);
    let t = column(&out, "t");
    let x = column(&out, "x");
    // the cart reaches the wall (0.6 m) at this tick
    let k = x.iter().position(|x| *x >= 0.6).unwrap();
    let first = ev.first().expect("an event");
    assert!(
        first.0 >= t[k] && first.0 - t[k] <= 0.01,
        "{first:?} vs contact at {}",
        t[k]
    );
    // then the wall holds the cart: the tank fills (a surplus, `contact`)
    let c = ev
        .iter()
        .find(|e| e.1 == "contact")
        .expect("a contact event");
    assert!(c.0 - t[k] <= 0.05, "{c:?}");
    // nothing before the contact
    assert!(ev.iter().all(|e| e.0 >= t[k]));
    let _ = std::fs::remove_dir_all(out);
}
