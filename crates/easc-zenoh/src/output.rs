//! A run's outputs, in the same format as a one-process `easc run`: `timeseries.csv` and
//! `summary.json` (the figures of [`Summary::fields`] under `figures`), plus a `distributed`
//! section with both nodes' accounting.

use crate::error::{NetError, Result};
use easc_core::{ScenarioConfig, Summary, TickRecord};
use serde_json::{json, Map, Value};
use std::io::{BufWriter, Write};
use std::path::Path;

/// CSV columns and units, in order (vector columns get `_0, _1, …` with more than one DOF).
pub const COLUMNS: [(&str, &str); 13] = [
    ("t", "s"),
    ("sp", "m"),
    ("x", "m"),
    ("x_model", "m"),
    ("v", "m/s"),
    ("F", "N"),
    ("dH_budget", "J"),
    ("dH_ex", "J"),
    ("E_tank", "J"),
    ("E_kin", "J"),
    ("E_pot", "J"),
    ("rate", "1"),
    ("in_window", "bool"),
];

/// The CSV header for `N` DOF.
pub fn header<const N: usize>() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for name in ["sp", "x", "x_model", "v", "F"] {
        if N == 1 {
            h.push(name.to_string());
        } else {
            h.extend((0..N).map(|i| format!("{name}_{i}")));
        }
    }
    h.extend(COLUMNS[6..].iter().map(|(c, _)| c.to_string()));
    h
}

/// Write the time series.
pub fn write_csv<const N: usize>(path: &Path, trace: &[TickRecord<N>]) -> Result<()> {
    let io = |e| NetError::io(path, e);
    let mut w = BufWriter::new(std::fs::File::create(path).map_err(io)?);
    writeln!(w, "{}", header::<N>().join(",")).map_err(io)?;
    for r in trace {
        write!(w, "{}", r.t).map_err(io)?;
        for v in [&r.sp, &r.x, &r.x_model, &r.v, &r.f] {
            for x in v.iter() {
                write!(w, ",{x}").map_err(io)?;
            }
        }
        writeln!(
            w,
            ",{},{},{},{},{},{},{}",
            r.dh_budget,
            r.dh_ex,
            r.e_tank,
            r.e_kin,
            r.e_pot,
            r.rate,
            u8::from(r.in_window)
        )
        .map_err(io)?;
    }
    w.flush().map_err(io)
}

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The summary document.
pub fn summary_json<const N: usize>(
    cfg: &ScenarioConfig<N>,
    s: &Summary,
    distributed: Value,
) -> Value {
    let mut figures = Map::new();
    for (k, v) in s.fields() {
        figures.insert(k.to_string(), v.map_or(Value::Null, num));
    }
    json!({
        "scenario": cfg.name,
        "dimension": N,
        "figures": figures,
        "parameters": {
            "period_s": cfg.period,
            "duration_s": cfg.duration,
            "tank_initial_J": cfg.tank_initial,
            "budget_source": format!("{:?}", cfg.budget).to_lowercase(),
            "adaptation": format!("{:?}", cfg.adaptation),
            "goal_tolerance_m": cfg.goal_tolerance,
        },
        "units": {
            "columns": COLUMNS.iter().map(|(c, u)| json!([c, u])).collect::<Vec<_>>(),
            "figures": "suffix _J joules, _s seconds, _m metres"
        },
        "distributed": distributed,
    })
}

/// Write a JSON document (pretty).
pub fn write_json(path: &Path, v: &Value) -> Result<()> {
    let s = serde_json::to_string_pretty(v).expect("JSON values serialise");
    std::fs::write(path, s + "\n").map_err(|e| NetError::io(path, e))
}
