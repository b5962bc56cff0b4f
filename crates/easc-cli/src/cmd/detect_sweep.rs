//! `easc detect-sweep <model> --param plant.damping=1..5 --noise <σ>`: how well the fault and
//! contact detector (docs/detection.md) tells a faulty robot from a healthy one when the sensor
//! is noisy.
//!
//! Every value of the swept parameter is run with `--seeds` noise sequences (Gaussian noise of
//! `--noise` metres on the position feedback, seeded) and with the detector's thresholds scaled
//! by each of `--scales` (the model's `uncertainty` and explicit thresholds times the scale). A
//! run is *faulty* when the parameter differs from the model file's own value, *healthy* when
//! it equals it. Per value it prints, at scale 1, the share of runs with an event and the delay
//! of the first event (from t = 0, where the fault is present); per scale, the true-positive
//! rate (faulty runs with an event) and the false-alarm rate (healthy runs with an event): the
//! ROC curve, written to `<out>/roc.csv` (draw it with `scripts/plot_roc.py`), every run to
//! `<out>/runs.csv`.

use super::scenario;
use crate::Outcome;
use clap::Args;
use easc_core::config::{Param, PARAMS};
use easc_core::plant::NoisySensor;
use easc_core::system::Components;
use easc_core::{with_scenario, ScenarioConfig};
use std::fmt::Write as _;
use std::path::PathBuf;

/// `easc detect-sweep`.
#[derive(Debug, Args)]
pub struct DetectSweepArgs {
    /// Model file (YAML).
    pub model: PathBuf,
    /// The swept parameter and its range, `path=a..b` (a numeric parameter of the model, by its
    /// path in the configuration: `plant.damping`, `plant.mass`, `environment.stiffness` is not
    /// one: walls are swept by their model).
    #[arg(long)]
    pub param: String,
    /// Values of the range (evenly spaced, both ends included), 1 to 1000.
    #[arg(long, default_value_t = 5)]
    pub steps: u32,
    /// Standard deviation of the position sensor's noise [m], 0 to 1.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub noise: f64,
    /// Noise sequences per value (seeds 0..n), 1 to 1000.
    #[arg(long, default_value_t = 10)]
    pub seeds: u32,
    /// Threshold scales of the ROC curve, comma-separated, each > 0.
    #[arg(
        long,
        default_value = "0.25,0.5,1,2,4,8,16",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub scales: Vec<f64>,
    /// Output folder for roc.csv and runs.csv (created).
    #[arg(long, short, default_value = "detect-sweep")]
    pub out: PathBuf,
}

fn usage(msg: String) -> Outcome {
    eprintln!("easc detect-sweep: error[usage]: {msg}");
    Outcome::fail(2)
}

/// Parse `path=a..b` into the parameter and the range.
fn parse_param(s: &str) -> Result<(&'static Param, f64, f64), String> {
    let (path, range) = s
        .split_once('=')
        .ok_or_else(|| format!("--param `{s}`: expected `path=a..b`, e.g. plant.damping=1..5"))?;
    let (a, b) = range
        .split_once("..")
        .ok_or_else(|| format!("--param `{s}`: expected a range `a..b` after `=`"))?;
    let num = |t: &str| {
        t.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--param `{s}`: `{t}` is not a finite number"))
    };
    let (a, b) = (num(a)?, num(b)?);
    let p = easc_core::config::scalar_params()
        .find(|p| p.path() == path.trim())
        .ok_or_else(|| {
            let names: Vec<String> = PARAMS
                .iter()
                .filter(|p| p.limit().is_some() && p.is_top_level())
                .map(|p| p.path())
                .collect();
            format!(
                "--param `{s}`: `{path}` is not a numeric parameter; one of: {}",
                names.join(", ")
            )
        })?;
    Ok((p, a, b))
}

/// One run's outcome.
struct RunOutcome {
    value: f64,
    seed: u32,
    scale: f64,
    faulty: bool,
    first_event: Option<f64>,
    events: usize,
}

fn run_one<const N: usize>(
    cfg: &ScenarioConfig<N>,
    noise: f64,
    seed: u32,
) -> easc_core::Result<(Option<f64>, usize)> {
    let c = Components::new(cfg)?;
    let plant = NoisySensor::new(c.plant, noise, seed as u64)?;
    let mut sys = c.into_system(cfg, cfg.rates.ratio(), plant, cfg.environment)?;
    let mut b = sys.summary_builder();
    sys.run_with(|r| {
        b.push(r);
        std::ops::ControlFlow::Continue(())
    })?;
    let s = sys.finish_summary(b);
    let ev = s.events.as_slice();
    Ok((
        ev.first().map(|e| e.t),
        ev.len() + s.events.overflow as usize,
    ))
}

fn sweep<const N: usize>(
    base: &ScenarioConfig<N>,
    p: &'static Param,
    values: &[f64],
    a: &DetectSweepArgs,
) -> easc_core::Result<Vec<RunOutcome>> {
    let mut own = base.clone();
    // the model's own value: what set_scalar would broadcast, read back as the first DOF
    let model_value = match base.field(p) {
        Some(easc_core::config::Field::Number(x)) => *x,
        Some(easc_core::config::Field::Vector(v)) => v[0],
        _ => f64::NAN,
    };
    let mut out = Vec::new();
    for &v in values {
        own.clone_from(base);
        own.set_scalar(p, v);
        for &k in &a.scales {
            let mut cfg = own.clone();
            let d = &mut cfg.easc.detector;
            d.uncertainty *= k;
            d.energy_threshold *= k;
            d.power_threshold *= k;
            for seed in 0..a.seeds {
                let (first_event, events) = run_one(&cfg, a.noise, seed)?;
                out.push(RunOutcome {
                    value: v,
                    seed,
                    scale: k,
                    faulty: v != model_value,
                    first_event,
                    events,
                });
            }
        }
    }
    Ok(out)
}

fn rate(runs: &[&RunOutcome]) -> f64 {
    if runs.is_empty() {
        f64::NAN
    } else {
        runs.iter().filter(|r| r.first_event.is_some()).count() as f64 / runs.len() as f64
    }
}

/// Run `easc detect-sweep`.
pub fn detect_sweep(a: &DetectSweepArgs) -> Outcome {
    let (p, lo, hi) = match parse_param(&a.param) {
        Ok(x) => x,
        Err(e) => return usage(e),
    };
    if !(1..=1000).contains(&a.steps) {
        return usage(format!("--steps {}: expected 1 to 1000", a.steps));
    }
    if !(1..=1000).contains(&a.seeds) {
        return usage(format!("--seeds {}: expected 1 to 1000", a.seeds));
    }
    if !(0.0..=1.0).contains(&a.noise) {
        return usage(format!("--noise {}: expected a value in [0, 1] m", a.noise));
    }
    if a.scales.is_empty() || a.scales.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
        return usage(format!("--scales {:?}: expected values > 0", a.scales));
    }
    if !a.scales.contains(&1.0) {
        return usage("--scales must include 1 (the model's own thresholds)".into());
    }
    let model = match scenario::load(&a.model) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{e}");
            return Outcome::fail(2);
        }
    };
    let values: Vec<f64> = (0..a.steps)
        .map(|i| {
            if a.steps == 1 {
                lo
            } else {
                lo + (hi - lo) * i as f64 / (a.steps - 1) as f64
            }
        })
        .collect();
    let runs = match with_scenario!(&model.scenario, cfg => sweep(cfg, p, &values, a)) {
        Ok(r) => r,
        Err(e) => {
            eprintln!(
                "easc detect-sweep: error[{}]: {}: {e}",
                e.kind(),
                a.model.display()
            );
            return Outcome::fail(2);
        }
    };
    // per value, at scale 1
    let mut table = format!(
        "{:>12} {:>7} {:>6} {:>10} {:>16} {:>14}\n",
        p.path(),
        "faulty",
        "runs",
        "detected",
        "mean delay [s]",
        "max delay [s]"
    );
    for &v in &values {
        let at: Vec<&RunOutcome> = runs
            .iter()
            .filter(|r| r.value == v && r.scale == 1.0)
            .collect();
        let delays: Vec<f64> = at.iter().filter_map(|r| r.first_event).collect();
        let mean = if delays.is_empty() {
            f64::NAN
        } else {
            delays.iter().sum::<f64>() / delays.len() as f64
        };
        let max = delays.iter().cloned().fold(f64::NAN, f64::max);
        let _ = writeln!(
            table,
            "{:>12.4} {:>7} {:>6} {:>10.3} {:>16.4} {:>14.4}",
            v,
            at.first().is_some_and(|r| r.faulty),
            at.len(),
            rate(&at),
            mean,
            max
        );
    }
    let mut roc =
        String::from("scale,true_positive_rate,false_alarm_rate,faulty_runs,healthy_runs\n");
    table += &format!(
        "\n{:>8} {:>20} {:>18}\n",
        "scale", "true-positive rate", "false-alarm rate"
    );
    for &k in &a.scales {
        let faulty: Vec<&RunOutcome> = runs.iter().filter(|r| r.scale == k && r.faulty).collect();
        let healthy: Vec<&RunOutcome> = runs.iter().filter(|r| r.scale == k && !r.faulty).collect();
        let (tpr, fpr) = (rate(&faulty), rate(&healthy));
        let _ = writeln!(table, "{k:>8} {tpr:>20.3} {fpr:>18.3}");
        let _ = writeln!(roc, "{k},{tpr},{fpr},{},{}", faulty.len(), healthy.len());
    }
    if runs.iter().all(|r| r.faulty) {
        table += "(no value of the range equals the model's own: the false-alarm rate is not measured)\n";
    }
    print!("{table}");
    let mut csv = String::from("value,seed,scale,faulty,first_event_s,events\n");
    for r in &runs {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{}",
            r.value,
            r.seed,
            r.scale,
            r.faulty,
            r.first_event.map_or(String::new(), |t| t.to_string()),
            r.events
        );
    }
    let write = || -> std::io::Result<()> {
        std::fs::create_dir_all(&a.out)?;
        std::fs::write(a.out.join("roc.csv"), &roc)?;
        std::fs::write(a.out.join("runs.csv"), &csv)
    };
    if let Err(e) = write() {
        eprintln!(
            "easc detect-sweep: error[output]: cannot write into {}: {e}",
            a.out.display()
        );
        return Outcome::fail(2);
    }
    println!("wrote {} and runs.csv", a.out.join("roc.csv").display());
    Outcome::fail(0)
}
