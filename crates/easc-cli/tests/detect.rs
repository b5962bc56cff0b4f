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

fn sweep(out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_easc"))
        .args([
            "detect-sweep",
            examples().join("paper-ideal.yaml").to_str().unwrap(),
            "--param",
            "plant.damping=1..5",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn roc(out: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(out.join("roc.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (c[0], c[1], c[2])
        })
        .collect()
}

#[test]
fn the_sweep_without_noise_separates_healthy_from_faulty_and_agrees_with_a_single_run() {
    let out = tmp("sweep0");
    let o = sweep(&out, &["--noise", "0", "--seeds", "2"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let at1 = roc(&out).into_iter().find(|r| r.0 == 1.0).expect("scale 1");
    assert_eq!((at1.1, at1.2), (1.0, 0.0), "{at1:?}");
    // damping 3 is the paper's friction scenario: its first event is the single run's
    let (s, run_dir) = run("paper-friction.yaml");
    let first = events(&s)[0].0;
    let runs = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let row = runs
        .lines()
        .find(|l| l.starts_with("3,0,1,true,"))
        .expect("the run of damping 3, seed 0, scale 1");
    let t: f64 = row.split(',').nth(4).unwrap().parse().unwrap();
    assert_eq!(t, first, "{row}");
    // more friction the model lacks is detected sooner
    let delay = |v: &str| -> f64 {
        let row = runs
            .lines()
            .find(|l| l.starts_with(&format!("{v},0,1,true,")))
            .unwrap();
        row.split(',').nth(4).unwrap().parse().unwrap()
    };
    assert!(delay("2") > delay("3") && delay("3") > delay("5"));
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(run_dir);
}

#[test]
fn sensor_noise_raises_false_alarms_that_larger_thresholds_remove_and_is_seeded() {
    let out = tmp("sweep-noise");
    let o = sweep(
        &out,
        &["--noise", "1e-4", "--seeds", "4", "--scales", "0.25,1,8"],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = roc(&out);
    // at a quarter of the thresholds every healthy run alarms; at eight times none does
    assert_eq!(r[0].2, 1.0, "{r:?}");
    assert_eq!(r[2].2, 0.0, "{r:?}");
    // the false-alarm rate falls as the thresholds grow, and so does the hit rate
    assert!(
        r.windows(2).all(|w| w[1].2 <= w[0].2 && w[1].1 <= w[0].1),
        "{r:?}"
    );
    // the same seeds give the same runs
    let again = tmp("sweep-noise-again");
    sweep(
        &again,
        &["--noise", "1e-4", "--seeds", "4", "--scales", "0.25,1,8"],
    );
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        std::fs::read_to_string(again.join("runs.csv")).unwrap()
    );
    // the plotting script draws the curve (where Python with matplotlib is installed)
    let png = out.join("roc.png");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/plot_roc.py");
    if let Ok(p) = Command::new("python3")
        .arg(&script)
        .arg(out.join("roc.csv"))
        .arg(&png)
        .output()
    {
        if p.status.success() {
            assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        } else {
            let err = String::from_utf8_lossy(&p.stderr);
            assert!(err.contains("No module named 'matplotlib'"), "{err}");
        }
    }
    let _ = std::fs::remove_dir_all(out);
    let _ = std::fs::remove_dir_all(again);
}

#[test]
fn bad_sweep_arguments_are_refused_by_name() {
    let out = tmp("sweep-bad");
    for (args, what) in [
        (vec!["--noise", "-1"], "--noise"),
        (vec!["--noise", "nan"], "--noise"),
        (vec!["--scales", "0,1"], "--scales"),
        (vec!["--scales", "2"], "--scales must include 1"),
        (vec!["--steps", "0"], "--steps"),
        (vec!["--seeds", "0"], "--seeds"),
    ] {
        let o = sweep(&out, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(what),
            "{args:?}"
        );
        assert!(!out.exists(), "{args:?} wrote output");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args([
            "detect-sweep",
            "examples/paper-ideal.yaml",
            "--param",
            "plant.colour=1..2",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("plant.damping"));
}
