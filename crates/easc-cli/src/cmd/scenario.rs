//! Where scenarios come from: model files, or the paper's scenarios built into the binary.

use easc_core::{AnyScenario, PaperScenario, ScenarioConfig};
use std::path::Path;

/// The paper's scenarios by name, in the order of the paper's figures 8–10.
pub const PAPER: [(&str, PaperScenario); 3] = [
    ("ideal", PaperScenario::Ideal),
    ("friction", PaperScenario::Friction),
    ("adapted", PaperScenario::Adapted),
];

/// Load a scenario from a model file; the error is the full diagnostic text.
pub fn load(path: &Path) -> Result<AnyScenario, String> {
    let _ = path;
    Err("model files are not supported yet".into())
}

/// The paper's scenario `name`.
pub fn paper(name: &str) -> Option<AnyScenario> {
    PAPER
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, p)| AnyScenario::D1(ScenarioConfig::paper(*p)))
}
