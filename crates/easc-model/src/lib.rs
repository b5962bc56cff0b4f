//! # easc-model — model files for energy-aware sequence control
//!
//! A YAML composition language for the control structures of Cobos Mendez et al. (RoSE'22):
//! components by role (paper Fig. 3 and 5), their parameters with units, their ports, the
//! composites that contain them, the connections between ports and the rates of the sequence
//! and loop layers. [`load_path`] / [`load_str`] parse a file, check it against the metamodel
//! (every rule in `docs/model-language.md`, each with a stable [`Code`]) and lower it to an
//! [`easc_core::AnyScenario`]. Every problem is reported, with its location, before anything
//! runs.
//!
//! ```
//! use easc_core::{PaperScenario, ScenarioConfig, AnyScenario};
//! let src = std::fs::read_to_string(
//!     concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/paper-ideal.yaml")).unwrap();
//! let model = easc_model::load_str(&src, "paper-ideal.yaml").unwrap();
//! assert_eq!(model.scenario, AnyScenario::D1(ScenarioConfig::paper(PaperScenario::Ideal)));
//! assert_eq!(model.rates.loop_period, 1e-3);
//! ```
#![warn(missing_docs)]

pub mod ast;
pub mod check;
pub mod cli;
pub mod diag;
pub mod diagram;
mod lower;
pub mod meta;
pub mod schema;
#[doc(hidden)]
pub mod testing;
pub mod units;
pub mod yaml;

use std::path::{Path, PathBuf};

pub use ast::ModelAst;
pub use diag::{Code, Diagnostic, Diagnostics, Span};
use easc_core::AnyScenario;

/// Sample periods of the two layers [s] (the core's type: `scenario`'s `rates` is this value).
pub use easc_core::config::Rates;

/// What a real-time executor does when a loop tick misses its deadline: the core type
/// ([`easc_core::policy::DeadlineMiss`]), under the name this crate has always used.
pub type DeadlineMissPolicy = easc_core::policy::DeadlineMiss;
pub use easc_core::policy::{RuntimePolicy, SafeBehaviour};
pub use lower::runtime_policy;

/// Real-time settings of an executor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Realtime {
    /// Ask for real-time scheduling.
    pub enabled: bool,
    /// SCHED_FIFO priority, 1..=99.
    pub priority: Option<u8>,
    /// CPU to pin the loop to.
    pub cpu: Option<usize>,
    /// Lock memory (mlockall).
    pub lock_memory: bool,
}

/// `runtime:` section as written — applied by the real-time executor and the Zenoh loop node
/// through [`runtime_policy`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Runtime {
    /// Watchdog timeout [s], in [`easc_core::limits::WATCHDOG`] and at least two sequence
    /// periods.
    pub watchdog_timeout: Option<f64>,
    /// Deadline-miss policy (default `skip`).
    pub deadline_miss: DeadlineMissPolicy,
    /// Safe behaviour after a watchdog trip, a stall or a `safe_stop`, if given (default
    /// `brake`).
    pub safe_behaviour: Option<SafeBehaviour>,
    /// Real-time settings, if given.
    pub realtime: Option<Realtime>,
}

/// Safety limits of a deployment.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Limits {
    /// Largest force magnitude accepted per DOF [N], > 0.
    pub max_force: Option<f64>,
    /// Largest energy budget accepted per tick [J], > 0.
    pub max_budget_per_tick: Option<f64>,
}

/// `deployment:` section — read by networked executors.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Deployment {
    /// Key-expression prefix, e.g. `easc/cart1` (empty if not given).
    pub key_prefix: String,
    /// Endpoints such as `tcp/127.0.0.1:7447`.
    pub endpoints: Vec<String>,
    /// A middleware configuration file, as written (relative to the model file's folder
    /// unless absolute; see [`Model::resolve`]).
    pub config_file: Option<PathBuf>,
    /// Safety limits.
    pub limits: Limits,
}

/// A model that conforms to the metamodel, lowered for the simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The scenario for `easc-core` (`scenario.period` = `rates.loop_period`).
    pub scenario: AnyScenario,
    /// Periods of the two layers.
    pub rates: Rates,
    /// `runtime:` section, if given.
    pub runtime: Option<Runtime>,
    /// `deployment:` section, if given.
    pub deployment: Option<Deployment>,
    /// The checked composition (components, ports, connections) with locations.
    pub ast: ModelAst,
    /// Folder of the model file (for relative paths), if loaded from a path.
    pub dir: Option<PathBuf>,
}

impl Model {
    /// A path written in the model, resolved against the model file's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        match &self.dir {
            Some(d) if p.is_relative() => d.join(p),
            _ => p.to_path_buf(),
        }
    }
}

/// Parse and check a model without lowering it (the `easc check` front end).
///
/// Returns the parsed model and every problem found (empty if it conforms).
pub fn check_str(source: &str, file_name: &str) -> (Option<ModelAst>, Diagnostics) {
    let (ast, _, d) = analyse(source, file_name);
    (ast, d)
}

pub(crate) fn analyse(
    source: &str,
    file_name: &str,
) -> (Option<ModelAst>, Option<check::Resolved>, Diagnostics) {
    let mut d = Diagnostics::new(file_name);
    let Some(root) = yaml::parse(source, &mut d) else {
        return (None, None, d);
    };
    let ast = ast::parse_model(&root, &mut d);
    let r = check::check(&ast, &mut d);
    d.sort();
    (Some(ast), Some(r), d)
}

/// Load a model from text: parse, check against the metamodel, lower to a scenario.
///
/// `file_name` is only used in messages. On error, every problem found is returned.
pub fn load_str(source: &str, file_name: &str) -> Result<Model, Diagnostics> {
    let (ast, mut d) = check_str(source, file_name);
    let Some(ast) = ast else { return Err(d) };
    if !d.is_empty() {
        return Err(d);
    }
    let scenario = lower::lower(&ast, &mut d);
    d.sort();
    match scenario {
        Some(scenario) if d.is_empty() => Ok(Model {
            scenario,
            rates: Rates {
                loop_period: ast.loop_period,
                sequence_period: ast.sequence_period,
            },
            runtime: ast.runtime,
            deployment: ast.deployment.clone(),
            ast,
            dir: None,
        }),
        _ => {
            if d.is_empty() {
                // never expected after a clean check; keep the "no error without a message" rule
                d.error(
                    Code::Unsupported,
                    ast.components_span,
                    "the simulator cannot run this model",
                );
            }
            Err(d)
        }
    }
}

/// Load a model file (see [`load_str`]). I/O errors are reported as `E001`.
pub fn load_path(path: &Path) -> Result<Model, Diagnostics> {
    let name = path.display().to_string();
    let source = read(path)?;
    let mut m = load_str(&source, &name)?;
    m.dir = Some(
        path.parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from(".")),
    );
    Ok(m)
}

/// Largest model file read [bytes] (4 MiB; the shipped examples are a few kilobytes).
pub const MAX_MODEL_BYTES: u64 = 4 << 20;

/// Read a model file: a regular file of at most [`MAX_MODEL_BYTES`], UTF-8. FIFOs, devices
/// (`/dev/zero`) and directories are refused before they are opened; at most
/// `MAX_MODEL_BYTES + 1` bytes are ever read.
pub(crate) fn read(path: &Path) -> Result<String, Diagnostics> {
    read_limited(path, MAX_MODEL_BYTES).map_err(|msg| {
        let mut d = Diagnostics::new(path.display().to_string());
        d.error(Code::Syntax, Span::new(1, 1), msg);
        d
    })
}

fn read_limited(path: &Path, limit: u64) -> Result<String, String> {
    use std::io::Read;
    let cannot = |e: std::io::Error| format!("cannot read the model file: {e}");
    let kind = |m: &std::fs::Metadata| {
        let t = m.file_type();
        if t.is_dir() {
            Some("a directory")
        } else if t.is_file() {
            None
        } else {
            Some("not a regular file (a FIFO, socket or device such as /dev/zero)")
        }
    };
    let too_big = |n: &str| {
        format!("the model file is {n} bytes, more than the limit of {limit} bytes: refusing to read it")
    };
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if let Some(k) = kind(&meta) {
        return Err(format!("cannot read the model file: it is {k}"));
    }
    if meta.len() > limit {
        return Err(too_big(&meta.len().to_string()));
    }
    let file = std::fs::File::open(path).map_err(cannot)?;
    // the file may have been replaced since the check: check what was opened
    if let Some(k) = file.metadata().ok().as_ref().and_then(kind) {
        return Err(format!("cannot read the model file: it is {k}"));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return Err(too_big("more than"));
    }
    String::from_utf8(bytes).map_err(|e| {
        format!(
            "cannot read the model file: not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        )
    })
}

#[cfg(test)]
mod read_tests {
    use super::*;

    #[test]
    fn refuses_devices_directories_and_oversized_files() {
        let e = read_limited(Path::new("/dev/zero"), MAX_MODEL_BYTES).unwrap_err();
        assert!(e.contains("not a regular file"), "{e}");
        let e = read_limited(Path::new("/"), MAX_MODEL_BYTES).unwrap_err();
        assert!(e.contains("a directory"), "{e}");
        let p = std::env::temp_dir().join(format!("easc-read-{}.yaml", std::process::id()));
        std::fs::write(&p, "x".repeat(101)).unwrap();
        let e = read_limited(&p, 100).unwrap_err();
        assert!(
            e.contains("101 bytes") && e.contains("limit of 100 bytes"),
            "{e}"
        );
        assert_eq!(read_limited(&p, 101).unwrap().len(), 101);
        std::fs::write(&p, b"a: \xff").unwrap();
        let e = read_limited(&p, 100).unwrap_err();
        assert!(e.contains("offset 3"), "{e}");
        let _ = std::fs::remove_file(p);
    }
}
