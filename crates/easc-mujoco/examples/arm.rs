//! The Panda's scenarios of issue 11 through the core's two layers.
//!
//!     cargo run --release --features easc-mujoco/mujoco --example arm -- <scenario> <out-dir>
//!
//! `<scenario>`: a Panda model file (`examples/arm-*.yaml`, any file of 7 joints), or the name
//! of one of issue 11's, which are those files: `ideal` (the physical system is the nominal
//! model), `payload` (+2 kg the planner does not know, at the last link), `adapted` (the
//! payload, the plan time-scaled from the tank), `obstacle` (a box in the hand's path; the
//! sequence layer backs off on contact), `cartesian` (through a Cartesian waypoint resolved by
//! inverse kinematics). Writes
//! `<out-dir>/timeseries.csv` (easc-report's columns: x = joint angles),
//! `<out-dir>/end_effector.csv` (t, x, y, z of the last link, contacts, energy put into them)
//! and `<out-dir>/summary.json` (the core's figures and the detector's events, plus the
//! scenario, its reality and its joint plan with the preview's budget).
use easc_mujoco::scenario::{ArmScenario, Preset};
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

fn names() -> String {
    let n: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    n.join(", ")
}

fn run(which: &str, out: &Path) -> Result<(), String> {
    let sc = if which.ends_with(".yaml") {
        let text = std::fs::read_to_string(which).map_err(|e| format!("{which}: {e}"))?;
        ArmScenario::<7>::from_model(&text, which).map_err(|e| e.to_string())?
    } else {
        let preset = Preset::parse(which).ok_or_else(|| {
            format!(
                "scenario {which:?}: expected a model file (.yaml) or one of {}",
                names()
            )
        })?;
        ArmScenario::panda(preset)
    };
    let plan = sc.plan().map_err(|e| e.to_string())?;
    let preview = sc
        .sequence_controller()
        .map_err(|e| e.to_string())?
        .preview()
        .total();
    let r = sc.run().map_err(|e| e.to_string())?;
    let s = &r.summary;
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    easc_report::write_csv(&out.join("timeseries.csv"), &r.trace)
        .map_err(|e| format!("{}: {e}", out.join("timeseries.csv").display()))?;
    let path = out.join("end_effector.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let mut w = || -> std::io::Result<()> {
        writeln!(f, "t,x,y,z,contacts,contact_energy")?;
        for k in 0..r.trace.len() {
            let p = r.end_effector[k];
            writeln!(
                f,
                "{},{},{},{},{},{}",
                r.trace[k].t, p[0], p[1], p[2], r.contacts[k], r.contact_energy[k]
            )?;
        }
        f.flush()
    };
    w().map_err(|e| format!("{}: {e}", path.display()))?;
    let mut figures = Map::new();
    for (k, v) in s.fields() {
        figures.insert(k.into(), v.map_or(Value::Null, |x| json!(x)));
    }
    let t = |k: Option<u64>| k.map(|k| k as f64 * sc.period);
    let segments: Vec<Value> = plan
        .iter()
        .zip(&sc.waypoints)
        .map(|(seg, w)| {
            let pose = match w {
                easc_mujoco::scenario::Waypoint::Cartesian { position, .. } => Some(*position),
                easc_mujoco::scenario::Waypoint::Joint { .. } => None,
            };
            json!({"waypoint": format!("{w:?}"), "goal_rad": seg.goal, "duration_s": seg.duration,
                   "pose_m": pose})
        })
        .collect();
    let js = json!({
        "scenario": sc.name,
        "robot": "panda (example-robot-data 6.0.0, 7 arm joints)",
        "dimension": 7,
        "reality": {"payload_kg": sc.reality.payload, "damping_Nms": sc.reality.damping,
                    "frictionloss_Nm": sc.reality.frictionloss,
                    "obstacle": sc.reality.obstacle.map(|o| json!({"centre_m": o.centre, "half_size_m": o.half_size}))},
        "move": {"start_rad": sc.start, "goal_rad": plan.last().map(|s| s.goal),
                 "duration_s": sc.duration(), "settle_s": sc.settle, "period_s": sc.period},
        "plan": segments,
        "budget": sc.budget.name(),
        "adaptation": sc.adaptation.to_string(),
        "reaction": sc.reaction.name(),
        "preview_budget_J": preview,
        "contact": {"first_contact_s": t(r.first_contact()), "reaction_s": t(r.reacted_at),
                    "max_energy_into_contact_J": r.max_contact_energy()},
        "figures": figures,
        "events": easc_report::events_json(&s.events),
    });
    let path = out.join("summary.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&js).unwrap_or_default() + "\n",
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    println!(
        "{}: E_tank min in window {:.6} J, at window end {:.6} J, final position error {:.5} rad, goal reached {:?}, events {}",
        sc.name,
        s.e_tank_min_window,
        s.e_tank_end_window,
        s.final_position_error,
        s.goal_reached,
        s.events.as_slice().len()
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 {
        eprintln!(
            "usage: arm <model.yaml|{}> <out-dir>",
            names().replace(", ", "|")
        );
        return ExitCode::from(2);
    }
    match run(&args[0], Path::new(&args[1])) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("arm: {e}");
            ExitCode::from(1)
        }
    }
}
