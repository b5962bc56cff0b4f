//! Writing a run's outputs: `timeseries.csv` and `summary.json`.
//!
//! CSV columns (SI units): `t` [s], `sp` [m], `x` [m], `x_model` [m], `v` [m/s], `F` [N],
//! `dH_budget` [J], `dH_ex` [J], `E_tank` [J], `E_kin` [J], `E_pot` [J], `rate` [-],
//! `in_window` [0/1]. With more than one DOF the vector columns are `sp_0, sp_1, …`. A model
//! with the loop layer's passivity limiter appends `limited` [0/1] and `withheld` [J]; one with
//! a battery account appends `battery` [J] (its charge) — [`Extras`].
//!
//! Every host writes through the same pieces: [`OutputDir`] (a run's folder is written whole
//! into a temporary folder and renamed into place; an earlier run is never mixed in),
//! [`CsvWriter`] (rows streamed as the run goes) and [`stream_run`] (a simulated run streamed to
//! disk in constant memory, finalized on interruption).
#![warn(missing_docs)]

pub mod dir;
pub mod stream;

pub use dir::OutputDir;
pub use stream::{stream_run, RunStatus, StreamError};

use easc_core::config::{
    adaptation_field, segment_field, wall_field, Block, Field, Param, ParamType, SubField, PARAMS,
};
use easc_core::{ScenarioConfig, Summary, TickRecord};
use serde_json::{json, Map, Value};
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Unit of each CSV column, in column order (vector columns repeat per DOF).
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

fn vector_header<const N: usize>(name: &str, out: &mut Vec<String>) {
    if N == 1 {
        out.push(name.to_string());
    } else {
        for i in 0..N {
            out.push(format!("{name}_{i}"));
        }
    }
}

/// The CSV header for `N` DOF.
pub fn header<const N: usize>() -> Vec<String> {
    let mut h = vec!["t".to_string()];
    for name in ["sp", "x", "x_model", "v", "F"] {
        vector_header::<N>(name, &mut h);
    }
    for name in [
        "dH_budget",
        "dH_ex",
        "E_tank",
        "E_kin",
        "E_pot",
        "rate",
        "in_window",
    ] {
        h.push(name.to_string());
    }
    h
}

/// The optional columns at the end of a row, for the loop layer's optional blocks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Extras {
    /// `limited` [0/1], `withheld` [J]: the passivity limiter is on.
    pub passivity: bool,
    /// `battery` [J]: a battery account is kept.
    pub battery: bool,
}

/// Units of the optional columns, in the order they are appended.
pub const EXTRA_COLUMNS: [(&str, &str); 3] =
    [("limited", "bool"), ("withheld", "J"), ("battery", "J")];

impl Extras {
    /// The columns `cfg`'s loop controller asks for.
    pub fn of<const N: usize>(cfg: &ScenarioConfig<N>) -> Self {
        Self {
            passivity: cfg.loop_controller.passivity.enabled,
            battery: cfg.loop_controller.battery.enabled,
        }
    }

    /// The optional columns in use, with their units.
    pub fn columns(self) -> impl Iterator<Item = (&'static str, &'static str)> {
        let on = [self.passivity, self.passivity, self.battery];
        EXTRA_COLUMNS
            .into_iter()
            .zip(on)
            .filter_map(|(c, on)| on.then_some(c))
    }
}

/// Writes `timeseries.csv` one row at a time, as the run goes (constant memory; buffer `w`
/// with a [`BufWriter`] for files).
#[derive(Debug)]
pub struct CsvWriter<W: Write, const N: usize> {
    w: W,
    rows: u64,
    extras: Extras,
}

impl<W: Write, const N: usize> CsvWriter<W, N> {
    /// Start a CSV: writes the header.
    pub fn new(w: W) -> io::Result<Self> {
        Self::with_extras(w, Extras::default())
    }

    /// Start a CSV with the optional columns of `extras` at the end of each row.
    pub fn with_extras(mut w: W, extras: Extras) -> io::Result<Self> {
        let mut h = header::<N>();
        h.extend(extras.columns().map(|(c, _)| c.to_string()));
        writeln!(w, "{}", h.join(","))?;
        Ok(Self { w, rows: 0, extras })
    }

    /// Write one row.
    #[inline]
    pub fn push(&mut self, r: &TickRecord<N>) -> io::Result<()> {
        let w = &mut self.w;
        write!(w, "{}", r.t)?;
        for v in [&r.sp, &r.x, &r.x_model, &r.v, &r.f] {
            for x in v.iter() {
                write!(w, ",{x}")?;
            }
        }
        write!(
            w,
            ",{},{},{},{},{},{},{}",
            r.dh_budget,
            r.dh_ex,
            r.e_tank,
            r.e_kin,
            r.e_pot,
            r.rate,
            u8::from(r.in_window)
        )?;
        if self.extras.passivity {
            write!(w, ",{},{}", u8::from(r.limited), r.withheld)?;
        }
        if self.extras.battery {
            write!(w, ",{}", r.battery)?;
        }
        writeln!(w)?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flush and hand back the writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.w.flush()?;
        Ok(self.w)
    }
}

/// Estimated CSV row for `N` DOF [bytes]: 25 bytes per value (17 significant digits, sign,
/// point and separator). Values are written in their shortest exact decimal form without an
/// exponent, so rows of very small or very large values are longer; a disk that fills up
/// during the run is still reported, naming the file.
pub const fn csv_row_bytes_estimate<const N: usize>() -> u64 {
    (COLUMNS.len() as u64 + 5 * (N as u64 - 1)) * 25
}

/// Estimated size of a CSV of `ticks` rows [bytes] (saturating).
pub fn csv_bytes_estimate<const N: usize>(ticks: u64) -> u64 {
    ticks
        .saturating_add(1)
        .saturating_mul(csv_row_bytes_estimate::<N>())
}

/// Write the time series as CSV.
pub fn write_csv<const N: usize>(path: &Path, trace: &[TickRecord<N>]) -> io::Result<()> {
    write_csv_with(path, trace, Extras::default())
}

/// [`write_csv`] with the optional columns of `extras`.
pub fn write_csv_with<const N: usize>(
    path: &Path,
    trace: &[TickRecord<N>],
    extras: Extras,
) -> io::Result<()> {
    let mut csv = CsvWriter::<_, N>::with_extras(BufWriter::new(fs::File::create(path)?), extras)?;
    for r in trace {
        csv.push(r)?;
    }
    csv.finish().map(drop)
}

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

fn arr<const N: usize>(a: &[f64; N]) -> Value {
    Value::Array(a.iter().map(|v| num(*v)).collect())
}

/// The value of one parameter as JSON (SI units; names as the model language spells them).
fn field_json<const N: usize>(p: &Param, f: Field<'_, N>) -> Value {
    match f {
        Field::Text(s) => json!(s),
        Field::Number(x) => num(*x),
        Field::Vector(a) => arr(a),
        Field::Profile(x) => json!(x.name()),
        Field::Budget(x) => json!(x.name()),
        Field::Integrator(x) => json!(x.name()),
        Field::Kind(k) => json!(k.name()),
        Field::Robot(r) => json!(r.name),
        Field::Point(a) => arr(a),
        Field::Reaction(r) => json!(r.name()),
        Field::Waypoints(w) => Value::Array(
            w.iter()
                .map(|s| {
                    let mut o = Map::new();
                    for sub in Block::Waypoint.params() {
                        // a waypoint's pose is in the planner's `cartesian` list
                        let v = match segment_field(s, sub) {
                            Some(SubField::Number(x)) => num(x),
                            Some(SubField::Vector(a)) => arr(&a),
                            None => continue,
                        };
                        o.insert(sub.key.into(), v);
                    }
                    Value::Object(o)
                })
                .collect(),
        ),
        Field::Adaptation(a) => {
            let mut o = Map::new();
            o.insert("policy".into(), json!(a.kind().name()));
            for sub in Block::Adaptation.params() {
                if let Some(x) = adaptation_field(a, sub) {
                    o.insert(sub.key.into(), num(x));
                }
            }
            Value::Object(o)
        }
        Field::Wall(w) => match (w, p.ty) {
            (Some(w), ParamType::Wall(b)) => Value::Object(
                b.params()
                    .map(|sub| {
                        (
                            sub.key.to_string(),
                            wall_field(w, sub).map_or(Value::Null, |a| arr(&a)),
                        )
                    })
                    .collect(),
            ),
            _ => Value::Null,
        },
    }
}

/// Every parameter of `cfg`, nested by block as the configuration is (`rates.loop`,
/// `easc.energy_estimator.robot_model.mass`, `loop_controller.energy_tank.initial`), from the
/// one table `easc_core::config::PARAMS`.
pub fn parameters_json<const N: usize>(cfg: &ScenarioConfig<N>) -> Value {
    let mut root = Map::new();
    'params: for p in PARAMS.iter().copied().filter(|p| p.is_top_level()) {
        let Some(f) = cfg.field(p) else { continue };
        // the language's default physical system is not written, so that a mass-damper
        // scenario's summary is the same as before there were other types
        if matches!(f, Field::Kind(k) if k.name() == "mass_damper") {
            continue;
        }
        let mut at = &mut root;
        for part in p.block.path().split('.').filter(|s| !s.is_empty()) {
            // a block is an object (never a value: block paths and keys do not collide)
            let Value::Object(m) = at.entry(part).or_insert_with(|| Value::Object(Map::new()))
            else {
                continue 'params;
            };
            at = m;
        }
        at.insert(p.key.into(), field_json(p, f));
    }
    Value::Object(root)
}

/// The unit of every numeric parameter `cfg` has, by its path (`plant.mass`: `kg`; a key its
/// plant's type does not take, such as a mass-damper's `stiffness`, is left out, and so is an
/// optional block of the loop controller, `passivity` or `battery`, that is off).
pub fn parameter_units<const N: usize>(cfg: &ScenarioConfig<N>) -> Value {
    PARAMS
        .iter()
        .filter(|p| !(p.is_top_level() || p.block.is_optional()) || cfg.field(p).is_some())
        .filter_map(|p| p.limit().map(|l| (p.path(), json!(l.unit))))
        .collect::<Map<_, _>>()
        .into()
}

/// The summary as JSON: the figures of merit plus the parameters that produced them, for a
/// complete run.
pub fn summary_json<const N: usize>(cfg: &ScenarioConfig<N>, s: &Summary) -> Value {
    summary_json_status(cfg, s, RunStatus::Complete)
}

/// [`summary_json`] with how the run ended in `run`: `{"status": "complete"}`, or
/// `{"status": "interrupted", "signal": "SIGINT", "interrupted_at_s": t, "ticks": n}` (the
/// figures then cover the ticks up to `t`).
pub fn summary_json_status<const N: usize>(
    cfg: &ScenarioConfig<N>,
    s: &Summary,
    status: RunStatus,
) -> Value {
    let run = match status {
        RunStatus::Complete => json!({"status": "complete", "ticks": s.ticks}),
        RunStatus::Interrupted {
            signal,
            at_s,
            ticks,
        } => json!({
            "status": "interrupted",
            "signal": RunStatus::signal_name(signal),
            "interrupted_at_s": num(at_s),
            "ticks": ticks,
        }),
    };
    let mut figures = Map::new();
    for (k, v) in s.fields() {
        figures.insert(k.to_string(), v.map_or(Value::Null, num));
    }
    energy_safety_figures(s, &mut figures);
    json!({
        "scenario": cfg.name,
        "dimension": N,
        "run": run,
        "figures": figures,
        "events": events_json(&s.events),
        "events_overflow": s.events.overflow,
        "parameters": parameters_json(cfg),
        "units": {
            "columns": COLUMNS
                .iter()
                .copied()
                .chain(Extras::of(cfg).columns())
                .map(|(c, u)| json!([c, u]))
                .collect::<Vec<_>>(),
            "figures": "suffix _J joules, _s seconds, _m metres",
            "parameters": parameter_units(cfg),
        }
    })
}

/// The detector's events as `summary.json` lists them: `{"t_s", "kind" (fault or contact),
/// "signal" (energy or power), "magnitude", "unit" (J or W)}` each, in time order.
pub fn events_json(events: &easc_core::layers::Events) -> Value {
    events
        .as_slice()
        .iter()
        .map(|e| {
            json!({
                "t_s": num(e.t),
                "kind": e.kind.name(),
                "signal": e.kind.signal(),
                "magnitude": num(e.magnitude),
                "unit": e.kind.unit(),
            })
        })
        .collect()
}

/// The figures of the loop layer's optional blocks, only when they were on (a paper run's
/// summary is unchanged): `passivity_*` and `battery_*`.
fn energy_safety_figures(s: &Summary, figures: &mut Map<String, Value>) {
    if let Some(p) = s.passivity {
        figures.insert("passivity_floor_J".into(), num(p.floor));
        figures.insert("passivity_limited_ticks".into(), json!(p.limited_ticks));
        figures.insert("passivity_withheld_J".into(), num(p.withheld));
        figures.insert("passivity_refused_budget_J".into(), num(p.refused));
        figures.insert("passivity_unpaid_J".into(), num(p.unpaid));
    }
    if let Some(b) = s.battery {
        figures.insert("battery_drawn_J".into(), num(b.drawn));
        figures.insert("battery_returned_J".into(), num(b.returned));
        figures.insert("battery_remaining_J".into(), num(b.remaining));
        figures.insert("battery_shortfall_J".into(), num(b.shortfall));
        figures.insert("battery_spilled_J".into(), num(b.spilled));
    }
}

/// Write both files into `dir` (created if needed).
pub fn write_run<const N: usize>(
    dir: &Path,
    cfg: &ScenarioConfig<N>,
    trace: &[TickRecord<N>],
    summary: &Summary,
) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    write_csv_with(&dir.join("timeseries.csv"), trace, Extras::of(cfg))?;
    let js = serde_json::to_string_pretty(&summary_json(cfg, summary)).map_err(io::Error::other)?;
    fs::write(dir.join("summary.json"), js + "\n")
}

#[cfg(test)]
mod tests {
    use super::*;
    use easc_core::{simulate, PaperScenario};

    #[test]
    fn parameters_use_the_configs_paths_and_names() {
        let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
        let p = parameters_json(&cfg);
        assert_eq!(p["rates"]["loop"].as_f64(), Some(1e-3));
        assert_eq!(p["rates"]["sequence"].as_f64(), Some(1e-3));
        assert_eq!(p["plant"]["damping"][0].as_f64(), Some(3.0));
        assert_eq!(
            p["easc"]["energy_estimator"]["robot_model"]["damping"][0].as_f64(),
            Some(1.0)
        );
        assert_eq!(p["easc"]["energy_estimator"]["budget"], "preview");
        assert_eq!(
            p["easc"]["setpoint_computing"]["adaptation"]["policy"],
            "tank_servo"
        );
        assert_eq!(
            p["easc"]["setpoint_computing"]["waypoints"][0]["goal"][0].as_f64(),
            Some(1.0)
        );
        assert_eq!(
            p["loop_controller"]["energy_tank"]["initial"].as_f64(),
            Some(0.0)
        );
        assert_eq!(p["environment"], Value::Null);
        // every unit names a path that holds a value (or a part of a list / an absent wall)
        let units = parameter_units(&cfg);
        for (path, _) in units.as_object().unwrap() {
            let mut at = &p;
            for part in path.split('.') {
                at = &at[part];
            }
            // (the loop controller's optional blocks are absent from the paper's run)
            let holder = path.contains("waypoints")
                || path.contains("adaptation")
                || path.contains("environment")
                || path.starts_with("loop_controller.passivity")
                || path.starts_with("loop_controller.battery");
            assert!(!at.is_null() || holder, "{path}");
        }
    }

    #[test]
    fn optional_blocks_add_their_parameters_columns_and_figures() {
        let mut cfg = ScenarioConfig::paper(easc_core::PaperScenario::Friction);
        cfg.loop_controller.passivity.enabled = true;
        cfg.loop_controller.battery = easc_core::energy::BatteryParams {
            enabled: true,
            capacity: 10.0,
            initial: 4.0,
            efficiency: 0.5,
        };
        let p = parameters_json(&cfg);
        assert_eq!(
            p["loop_controller"]["passivity"]["floor"].as_f64(),
            Some(0.0)
        );
        assert_eq!(
            p["loop_controller"]["battery"]["efficiency"].as_f64(),
            Some(0.5)
        );
        let extras = Extras::of(&cfg);
        let mut csv = CsvWriter::<_, 1>::with_extras(Vec::new(), extras).unwrap();
        let r = TickRecord {
            limited: true,
            withheld: 0.25,
            battery: 3.5,
            ..TickRecord::default()
        };
        csv.push(&r).unwrap();
        let text = String::from_utf8(csv.finish().unwrap()).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert!(
            lines[0].ends_with(",in_window,limited,withheld,battery"),
            "{}",
            lines[0]
        );
        assert!(lines[1].ends_with(",1,0.25,3.5"), "{}", lines[1]);
        let mut sys = easc_core::System::new(&cfg).unwrap();
        let trace = sys.run().unwrap();
        let s = sys.summarize(&trace);
        let js = summary_json(&cfg, &s);
        let f = &js["figures"];
        let b = s.battery.unwrap();
        assert_eq!(f["battery_remaining_J"].as_f64(), Some(b.remaining));
        assert_eq!(
            f["passivity_limited_ticks"].as_u64(),
            Some(trace.iter().filter(|r| r.limited).count() as u64)
        );
        // the paper's summary has none of these
        let plain = ScenarioConfig::paper(easc_core::PaperScenario::Friction);
        let js = summary_json(&plain, &s_without(&s));
        assert!(js["figures"].get("battery_drawn_J").is_none());
        assert!(js["figures"].get("passivity_floor_J").is_none());
    }

    fn s_without(s: &Summary) -> Summary {
        Summary {
            passivity: None,
            battery: None,
            ..s.clone()
        }
    }

    #[test]
    fn header_per_dof() {
        assert_eq!(header::<1>().len(), COLUMNS.len());
        let h = header::<2>();
        assert_eq!(h.len(), COLUMNS.len() + 5);
        assert_eq!(&h[1..3], ["sp_0", "sp_1"]);
    }

    #[test]
    fn csv_round_trips_every_value_exactly() {
        let cfg = ScenarioConfig::paper(PaperScenario::Adapted);
        let (trace, summary) = simulate(&cfg).unwrap();
        let dir = std::env::temp_dir().join(format!("easc-report-{}", std::process::id()));
        write_run(&dir, &cfg, &trace, &summary).unwrap();
        let text = fs::read_to_string(dir.join("timeseries.csv")).unwrap();
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), trace.len());
        for (r, t) in rows.iter().zip(&trace) {
            assert_eq!(r[0], t.t);
            assert_eq!(r[2], t.x[0]);
            assert_eq!(r[8], t.e_tank);
            assert_eq!(r[12], f64::from(u8::from(t.in_window)));
        }
        let js: Value =
            serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        assert_eq!(
            js["figures"]["e_tank_final_J"].as_f64(),
            Some(summary.e_tank_final)
        );
        assert_eq!(js["scenario"], "adapted");
        let _ = fs::remove_dir_all(dir);
    }
}
