//! A run's outputs, in the same format as a one-process `easc run` (the `easc-report` crate):
//! `timeseries.csv` and `summary.json`, plus a `distributed` section with both nodes'
//! accounting.

use crate::error::{NetError, Result};
use easc_core::{ScenarioConfig, Summary, TickRecord};
use serde_json::Value;
use std::path::Path;

pub use easc_report::{header, OutputDir, COLUMNS};

/// Start a run's output folder `out`: the run writes into a temporary folder next to it, renamed
/// into place by [`commit`]; a folder holding an earlier run is refused unless `force` (then it
/// is replaced whole). See [`easc_report::OutputDir`].
pub fn begin(out: &Path, force: bool) -> Result<OutputDir> {
    OutputDir::begin(out, force).map_err(|e| NetError::io(out, e))
}

/// Rename a finished output folder into place.
pub fn commit(dir: OutputDir) -> Result<std::path::PathBuf> {
    let target = dir.target().to_path_buf();
    dir.commit().map_err(|e| NetError::io(target, e))
}

/// Write the time series.
pub fn write_csv<const N: usize>(path: &Path, trace: &[TickRecord<N>]) -> Result<()> {
    easc_report::write_csv(path, trace).map_err(|e| NetError::io(path, e))
}

/// The summary document of `easc run`, with the `distributed` section added.
pub fn summary_json<const N: usize>(
    cfg: &ScenarioConfig<N>,
    s: &Summary,
    distributed: Value,
) -> Value {
    let mut v = easc_report::summary_json(cfg, s);
    v["distributed"] = distributed;
    v
}

/// Write a JSON document (pretty).
pub fn write_json(path: &Path, v: &Value) -> Result<()> {
    let s = serde_json::to_string_pretty(v).expect("JSON values serialise");
    std::fs::write(path, s + "\n").map_err(|e| NetError::io(path, e))
}
