//! The guaranteed adaptation at the worst corners of its envelope (docs/adaptation.md), run as a
//! user runs it: `easc run` on a model file, the result read back from summary.json. Each corner
//! asserts min E_tank ≥ −1 % of the preview budget and that the goal is reached; the paper's tank
//! servo is run at the same corners and fails them (so the check can fail).
use std::path::PathBuf;
use std::process::Command;

/// The sweep's model of one grid point, written by bench/adapt_envelope.py (the one writer of
/// these models: `--model-text`): the paper's cart with gains per kg, `v` m/s over 1 s, real
/// friction `rho` times the model's 1 N·s/m, mass `m`, loop period `t` s, sequence divider
/// `d`, `n` DOF, adaptation `policy` (the script's policy names).
fn model(policy: &str, v: f64, rho: f64, m: f64, t: f64, d: u32, n: usize) -> String {
    model_with_profile("linear", policy, v, rho, m, t, d, n)
}

/// [`model`] with the trajectory profile `profile` (`linear`, `minimum_jerk`).
#[allow(clippy::too_many_arguments)]
fn model_with_profile(
    profile: &str,
    policy: &str,
    v: f64,
    rho: f64,
    m: f64,
    t: f64,
    d: u32,
    n: usize,
) -> String {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bench/adapt_envelope.py");
    let args = [v, rho, m, t * 1e3].map(|x| x.to_string());
    let o = Command::new("python3")
        .arg(script)
        .arg("--profiles")
        .arg(profile)
        .arg("--model-text")
        .arg(policy)
        .args(&args)
        .args([d.to_string(), n.to_string()])
        .output()
        .expect("python3 runs bench/adapt_envelope.py");
    assert!(
        o.status.success(),
        "bench/adapt_envelope.py --model-text: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

const GUARANTEED: &str = "guaranteed";
const SERVO: &str = "tank_servo";

/// (min E_tank / preview budget, goal reached [s]) of one corner, from summary.json.
fn run(name: &str, text: &str) -> (f64, Option<f64>) {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("easc-adapt-envelope-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("model.yaml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args(["run", file.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let f = serde_json::from_str::<serde_json::Value>(&s).unwrap()["figures"].clone();
    std::fs::remove_dir_all(&dir).unwrap();
    let min = f["e_tank_min_window_J"]
        .as_f64()
        .unwrap()
        .min(f["e_tank_min_after_J"].as_f64().unwrap());
    (
        min / f["preview_budget_J"].as_f64().unwrap(),
        f["goal_reached_s"].as_f64(),
    )
}

/// (v, rho, m, T, d, N) of the corners the servo fails worst and where the law is slowest.
const CORNERS: &[(f64, f64, f64, f64, u32, usize)] = &[
    // 3 m/s, 10× friction, 20 kg, 10 ms loop, sequence at 1/10: the servo goes to −97 %
    (3.0, 10.0, 20.0, 1e-2, 10, 1),
    // the same friction at 0.2 kg, 0.1 ms, in 3 DOF: the slowest run of the law
    (3.0, 10.0, 0.2, 1e-4, 10, 3),
    // no friction mismatch but 20 kg: the robot's kinetic overshoot over the model's
    (1.0, 1.0, 20.0, 1e-2, 10, 1),
    // 3× friction at 3 m/s with a slow sequence: the servo never reaches the goal
    (3.0, 3.0, 1.0, 1e-2, 10, 1),
];

#[test]
fn guaranteed_holds_at_the_worst_corners() {
    for (i, &(v, rho, m, t, d, n)) in CORNERS.iter().enumerate() {
        let outcome = run(&format!("g{i}"), &model(GUARANTEED, v, rho, m, t, d, n));
        // the plan is 1 s; at 10× friction the law may take up to about 1/(loss ratio) longer
        assert_holds(i, outcome, 1.5 + 1.2 * rho);
    }
}

/// The law's claim at corner `i`: min E_tank ≥ −1 % of the budget, the goal reached before
/// `by` seconds.
fn assert_holds(i: usize, (share, reached): (f64, Option<f64>), by: f64) {
    assert!(
        share >= -0.01,
        "corner {i}: min E_tank = {:.3} % of the budget",
        100.0 * share
    );
    let t_goal = reached.unwrap_or_else(|| panic!("corner {i}: goal not reached"));
    assert!(t_goal < by, "corner {i}: goal at {t_goal} s");
}

#[test]
fn guaranteed_holds_at_the_worst_corners_with_minimum_jerk() {
    // the same corners with a plan that brakes to rest, and the heavy cart that lost 6 % of the
    // budget before the law held its rate while the plan brakes
    let corners = CORNERS
        .iter()
        .copied()
        .chain([(1.0, 6.0, 10.0, 1e-3, 1, 1)]);
    for (i, (v, rho, m, t, d, n)) in corners.enumerate() {
        let text = model_with_profile("minimum_jerk", GUARANTEED, v, rho, m, t, d, n);
        assert!(text.contains("profile: minimum_jerk"));
        // within the sweep's run of 3 + 1.5·rho s
        assert_holds(i, run(&format!("mj{i}"), &text), 3.0 + 1.5 * rho);
    }
}

#[test]
fn the_tank_servo_fails_the_same_corners() {
    let mut failed = 0;
    for (i, &(v, rho, m, t, d, n)) in CORNERS.iter().enumerate() {
        let (share, reached) = run(&format!("s{i}"), &model(SERVO, v, rho, m, t, d, n));
        if share < -0.01 || reached.is_none() {
            failed += 1;
        }
    }
    assert_eq!(failed, CORNERS.len());
}

#[test]
fn guaranteed_refuses_a_servo_field_and_the_lockstep_budget() {
    for (name, text, what) in [
        (
            "band",
            model(GUARANTEED, 1.0, 1.0, 1.0, 1e-3, 1, 1)
                .replace("{ policy: guaranteed,", "{ policy: guaranteed, band: 1 J,"),
            "`planner.params.adaptation.band` has no meaning with `policy: guaranteed`",
        ),
        (
            "lockstep",
            model(GUARANTEED, 1.0, 1.0, 1.0, 1e-3, 1, 1)
                .replace("budget: preview", "budget: lockstep"),
            "easc.energy_estimator.budget",
        ),
    ] {
        let dir =
            std::env::temp_dir().join(format!("easc-adapt-refuse-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("model.yaml");
        std::fs::write(&file, text).unwrap();
        let out = dir.join("out");
        let o = Command::new(env!("CARGO_BIN_EXE_easc"))
            .args(["run", file.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(
            err.contains(what) && err.contains("model.yaml:"),
            "{name}: {err}"
        );
        assert!(!out.exists(), "{name}: an output was written");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
