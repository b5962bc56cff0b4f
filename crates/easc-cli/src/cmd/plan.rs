//! `easc plan <model>`: ahead-of-time go/no-go from the estimator's preview (docs/plan.md).
//!
//! Prints one row per segment (energy budget, peak power, peak kinetic energy of the moving
//! mass) and the verdict against the model's `safety:` limits; `--json` writes the same as
//! JSON; `--max-speed` also searches the largest speed scale that passes. Exit 0: go; 1: no-go
//! (the first exceeded limit and its segment named); 2: a model or an output that cannot be
//! read or written.

use super::scenario;
use crate::Outcome;
use clap::Args;
use easc_core::plan::{self, PlanLimits, PlanReport};
use easc_core::with_scenario;
use serde_json::{json, Value};
use std::path::PathBuf;

/// `easc plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Model file (YAML); its `safety:` section holds the limits.
    pub model: PathBuf,
    /// Also write the report as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Speed scale of the plan to assess (2: every segment twice as fast), 0.001 to 1000.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Also report the largest speed scale that passes (bisection on the time scaling).
    #[arg(long)]
    pub max_speed: bool,
}

fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// The report as JSON (`go`, `speed_scale`, `segments`, `total_budget_J`, `energy_drawn_J`,
/// `violations`).
pub fn report_json(r: &PlanReport) -> Value {
    json!({
        "go": r.go(),
        "speed_scale": num(r.speed_scale),
        "total_budget_J": num(r.total_budget),
        "energy_drawn_J": num(r.energy_drawn),
        "segments": r.segments.iter().map(|s| json!({
            "segment": s.index,
            "from_s": num(s.from_s),
            "to_s": num(s.to_s),
            "budget_J": num(s.budget),
            "peak_power_W": num(s.peak_power),
            "peak_kinetic_energy_J": num(s.peak_kinetic_energy),
        })).collect::<Vec<_>>(),
        "violations": r.violations.iter().map(|v| json!({
            "segment": v.segment,
            "limit": v.limit,
            "value": num(v.value),
            "bound": num(v.bound),
            "unit": v.unit,
        })).collect::<Vec<_>>(),
    })
}

fn limits_json(l: &PlanLimits) -> Value {
    json!({
        "moving_mass_kg": l.moving_mass.map_or(Value::Null, num),
        "body_regions_J": l.body_regions.iter().map(|(n, e)| (n.clone(), num(*e))).collect::<serde_json::Map<_, _>>(),
        "battery_J": l.battery.map_or(Value::Null, num),
        "max_power_W": l.max_power.map_or(Value::Null, num),
    })
}

fn table(r: &PlanReport) -> String {
    let mut s = format!(
        "{:>7} {:>9} {:>9} {:>12} {:>14} {:>18}\n",
        "segment", "from [s]", "to [s]", "budget [J]", "peak power [W]", "peak kinetic [J]"
    );
    for f in &r.segments {
        s += &format!(
            "{:>7} {:>9.4} {:>9.4} {:>12.6} {:>14.6} {:>18.6}\n",
            f.index, f.from_s, f.to_s, f.budget, f.peak_power, f.peak_kinetic_energy
        );
    }
    s += &format!(
        "plan at speed x{}: budget {:.6} J, drawn {:.6} J\n",
        r.speed_scale, r.total_budget, r.energy_drawn
    );
    s
}

/// A plan assessment: the JSON report (as `--json` writes it), the printed table and verdict
/// lines, and the exit code (0 go, 1 no-go).
#[derive(Debug)]
pub struct Assessment {
    /// The report.
    pub json: Value,
    /// What `easc plan` prints on standard output.
    pub text: String,
    /// One line per exceeded limit (`NO-GO: segment ...`).
    pub no_go: Vec<String>,
}

/// Assess the model file `path` at speed scale `speed` (and search the largest passing scale
/// with `max_speed`): the [`Assessment`], or the error text (a model that does not load, a bad
/// limit or speed).
pub fn assess_file(
    path: &std::path::Path,
    speed: f64,
    max_speed: bool,
) -> Result<Assessment, String> {
    let model = scenario::load(path)?;
    let limits = model
        .ast
        .safety
        .as_ref()
        .map(|s| s.plan_limits())
        .unwrap_or_default();
    let result = with_scenario!(&model.scenario, cfg => {
        plan::assess(cfg, &limits, speed).and_then(|r| {
            let best = if max_speed { plan::max_speed(cfg, &limits, 1e-4)? } else { None };
            Ok((r, best))
        })
    });
    let (report, best) =
        result.map_err(|e| format!("easc plan: error[{}]: {}: {e}", e.kind(), path.display()))?;
    let mut text = table(&report);
    if limits == PlanLimits::default() {
        text += "no limits declared (the model has no `safety:` section)\n";
    }
    let mut js = report_json(&report);
    js["model"] = json!(path.display().to_string());
    js["limits"] = limits_json(&limits);
    if max_speed {
        match &best {
            Some((s, _)) => text += &format!("largest speed scale that passes: x{s:.4}\n"),
            None => {
                text += &format!(
                    "no speed scale in [{}, {}] passes\n",
                    plan::MIN_SPEED_SCALE,
                    plan::MAX_SPEED_SCALE
                )
            }
        }
        js["max_speed_scale"] = best.as_ref().map_or(Value::Null, |(s, _)| num(*s));
    }
    let no_go: Vec<String> = report
        .violations
        .iter()
        .map(|v| {
            format!(
                "NO-GO: segment {}: {} {:.6} {} exceeds {:.6} {}",
                v.segment, v.limit, v.value, v.unit, v.bound, v.unit
            )
        })
        .collect();
    for l in &no_go {
        text += l;
        text += "\n";
    }
    if report.go() {
        text += "GO\n";
    }
    Ok(Assessment {
        json: js,
        text,
        no_go,
    })
}

/// Run `easc plan`.
pub fn plan(a: &PlanArgs) -> Outcome {
    let r = match assess_file(&a.model, a.speed, a.max_speed) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("{e}");
            return Outcome::fail(2);
        }
    };
    print!("{}", r.text);
    for l in &r.no_go {
        eprintln!("easc plan: {}: {l}", a.model.display());
    }
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(&r.json).unwrap_or_default() + "\n";
        if let Err(e) = std::fs::write(path, text) {
            eprintln!(
                "easc plan: error[output]: cannot write {}: {e}",
                path.display()
            );
            return Outcome::fail(2);
        }
    }
    Outcome::fail(if r.no_go.is_empty() { 0 } else { 1 })
}
