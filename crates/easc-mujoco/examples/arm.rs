//! The Panda's point-to-point joint move through the core's two layers.
//!
//!     cargo run --release -p easc-mujoco --features mujoco --example arm -- ideal|payload <out-dir>
//!
//! `ideal`: the physical system is the nominal model. `payload`: +2 kg the planner does not
//! know, at the last link. Writes `<out-dir>/timeseries.csv` (easc-report's columns: x = joint
//! angles), `<out-dir>/end_effector.csv` (t, x, y, z of the last link) and
//! `<out-dir>/summary.json` (the core's figures, plus the scenario and its reality).
use easc_core::TickRecord;
use easc_mujoco::stack::JointMove;
use easc_mujoco::Reality;
use serde_json::{json, Map, Value};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

fn run(which: &str, out: &Path) -> Result<(), String> {
    let reality = match which {
        "ideal" => Reality::nominal(),
        "payload" => Reality {
            payload: 2.0,
            ..Reality::nominal()
        },
        other => return Err(format!("scenario {other:?}: expected ideal or payload")),
    };
    let mv = JointMove::panda(reality);
    let mut sys = mv.system().map_err(|e| e.to_string())?;
    let n = sys.total_ticks() as usize;
    let mut trace = Vec::with_capacity(n);
    let mut ee = Vec::with_capacity(n);
    let mut rec = TickRecord::default();
    for _ in 0..n {
        let p = sys.physical_system().end_effector();
        sys.step(&mut rec).map_err(|e| e.to_string())?;
        trace.push(rec);
        ee.push((rec.t, p));
    }
    let summary = sys.summarize(&trace);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    easc_report::write_csv(&out.join("timeseries.csv"), &trace)
        .map_err(|e| format!("{}: {e}", out.join("timeseries.csv").display()))?;
    let path = out.join("end_effector.csv");
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?,
    );
    let mut w = || -> std::io::Result<()> {
        writeln!(f, "t,x,y,z")?;
        for (t, p) in &ee {
            writeln!(f, "{t},{},{},{}", p[0], p[1], p[2])?;
        }
        f.flush()
    };
    w().map_err(|e| format!("{}: {e}", path.display()))?;
    let mut figures = Map::new();
    for (k, v) in summary.fields() {
        figures.insert(k.into(), v.map_or(Value::Null, |x| json!(x)));
    }
    let js = json!({
        "scenario": format!("arm-{which}"),
        "robot": "panda (example-robot-data 6.0.0, 7 arm joints)",
        "dimension": 7,
        "reality": {"payload_kg": mv.reality.payload, "damping_Nms": mv.reality.damping,
                    "frictionloss_Nm": mv.reality.frictionloss},
        "move": {"start_rad": mv.start, "goal_rad": mv.goal, "duration_s": mv.duration,
                 "settle_s": mv.settle, "period_s": mv.period},
        "figures": figures,
    });
    let path = out.join("summary.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&js).unwrap_or_default() + "\n",
    )
    .map_err(|e| format!("{}: {e}", path.display()))?;
    println!(
        "arm-{which}: E_tank min in window {:.6} J, at window end {:.6} J, final position error {:.5} rad, goal reached {:?}",
        summary.e_tank_min_window,
        summary.e_tank_end_window,
        summary.final_position_error,
        summary.goal_reached
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 {
        eprintln!("usage: arm ideal|payload <out-dir>");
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
