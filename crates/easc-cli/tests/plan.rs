//! `easc plan` as a user runs it: the verdicts of examples/plan-go.yaml and plan-nogo.yaml and
//! the figures of their JSON reports, checked against closed forms.
use std::path::{Path, PathBuf};
use std::process::Command;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn plan(model: &str, extra: &[&str]) -> (i32, String, serde_json::Value) {
    let out = std::env::temp_dir().join(format!(
        "easc-plan-test-{}-{model}.json",
        std::process::id()
    ));
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args(["plan", examples().join(model).to_str().unwrap(), "--json"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    let js = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let _ = std::fs::remove_file(&out);
    (
        o.status.code().unwrap(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        js,
    )
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn plan_go_passes_and_its_largest_speed_is_the_square_root_of_the_energy_ratio() {
    let (code, stdout, js) = plan("plan-go.yaml", &["--max-speed"]);
    assert_eq!(code, 0, "{stdout}");
    assert!(stdout.contains("GO"));
    assert_eq!(js["go"], true);
    let segs = js["segments"].as_array().unwrap();
    assert_eq!(segs.len(), 2);
    // segment budgets add up to the plan's
    let sum: f64 = segs.iter().map(|s| f(&s["budget_J"])).sum();
    assert!((sum - f(&js["total_budget_J"])).abs() < 1e-12);
    // the first leg at 1 m/s: its kinetic energy peaks above ½·1 kg·(1 m/s)² (the PID's
    // overshoot) and its budget is ≈ 1 J of friction plus the ½ J of kinetic energy
    assert!(f(&segs[0]["peak_kinetic_energy_J"]) > 0.5);
    assert!((f(&segs[0]["budget_J"]) - 1.5).abs() < 0.05);
    // the binding limit is the hand's 1 J: the kinetic energy scales with the speed squared,
    // so the largest scale is √(1 J / peak KE at x1) (to the search's 1e-4)
    let ke = segs
        .iter()
        .map(|s| f(&s["peak_kinetic_energy_J"]))
        .fold(0.0, f64::max);
    let closed = (1.0 / ke).sqrt();
    let s = f(&js["max_speed_scale"]);
    assert!((s - closed).abs() < 2e-4 * closed, "{s} vs {closed}");
}

#[test]
fn plan_nogo_is_refused_naming_the_segment_and_the_limit() {
    let (code, stdout, js) = plan("plan-nogo.yaml", &[]);
    assert_eq!(code, 1, "{stdout}");
    assert_eq!(js["go"], false);
    let v = &js["violations"][0];
    assert_eq!(v["segment"], 1);
    assert_eq!(v["limit"], "body_region:hand");
    assert_eq!(f(&v["bound"]), 1.0);
    // the value is the return leg's peak kinetic energy (2 m/s: above ½·1·2² = 2 J)
    assert_eq!(v["value"], js["segments"][1]["peak_kinetic_energy_J"]);
    assert!(f(&v["value"]) > 2.0);
    assert!(
        stdout.contains("NO-GO: segment 1: body_region:hand"),
        "{stdout}"
    );
    // at half the speed the return leg's kinetic energy falls below the hand's limit (about a
    // quarter: not exactly, the leg starts from the state the first leg left)
    let (_, _, slow) = plan("plan-nogo.yaml", &["--speed", "0.5"]);
    let ke_half = f(&slow["segments"][1]["peak_kinetic_energy_J"]);
    assert!(ke_half < 1.0 && ke_half > 0.2 * f(&v["value"]), "{ke_half}");
    assert!(slow["violations"]
        .as_array()
        .unwrap()
        .iter()
        .all(|v| v["limit"] != "body_region:hand"));
}
