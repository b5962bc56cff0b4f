//! `easc check` and `easc diagram`: clap argument structs and entry points returning an exit
//! code, for the `easc` command to call.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::{analyse, lower, read, Diagnostics};

/// `easc check <model>...`: check model files against the metamodel before anything runs.
#[derive(Debug, Clone, clap::Args)]
pub struct CheckArgs {
    /// Model files (YAML) to check.
    #[arg(required = true)]
    pub models: Vec<PathBuf>,
    /// Print only problems (no summary line for a model that conforms).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Check every model; print every problem as `file:line:col: error[CODE]: message` on stderr
/// and a one-line summary per conforming model on stdout. Returns 0 if all conform, 1 if any
/// does not.
pub fn check(args: &CheckArgs) -> i32 {
    check_to(args, &mut std::io::stdout(), &mut std::io::stderr())
}

/// [`check`] writing to the given streams.
pub fn check_to(args: &CheckArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let mut code = 0;
    for path in &args.models {
        match check_one(path) {
            Ok(summary) => {
                if !args.quiet {
                    let _ = writeln!(out, "{}: ok — {summary}", path.display());
                }
            }
            Err(d) => {
                code = 1;
                let _ = write!(err, "{d}");
                let _ = writeln!(
                    err,
                    "{}: {} problem{} found; the rules and codes are in docs/model-language.md",
                    path.display(),
                    d.len(),
                    if d.len() == 1 { "" } else { "s" }
                );
            }
        }
    }
    code
}

fn check_one(path: &Path) -> Result<String, Diagnostics> {
    let source = read(path)?;
    let name = path.display().to_string();
    let (ast, r, mut d) = analyse(&source, &name);
    let (Some(ast), Some(r)) = (ast, r) else {
        return Err(d);
    };
    if !d.is_empty() {
        return Err(d);
    }
    // also run what `easc run` would refuse (simulator limits, easc-core validation)
    if lower::lower(&ast, &mut d).is_none() || !d.is_empty() {
        return Err(d);
    }
    let leaves = ast
        .components
        .iter()
        .filter(|c| c.spec.is_some_and(|s| !s.composite))
        .count();
    let composites = ast.components.len() - leaves;
    let power = crate::diagram::edges(&ast, &r)
        .iter()
        .filter(|e| e.power)
        .count();
    Ok(format!(
        "`{}`: {} components ({composites} composites), {} connections ({power} {{power}} pairs), dimension {}, loop {} s, sequence {} s",
        ast.name,
        ast.components.len(),
        ast.connections.len(),
        ast.dimension,
        ast.loop_period,
        ast.sequence_period
    ))
}

/// Output format of `easc diagram`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DiagramFormat {
    /// Graphviz DOT text.
    Dot,
    /// Mermaid flowchart text.
    Mermaid,
    /// SVG, rendered by Graphviz `dot`.
    Svg,
    /// PNG, rendered by Graphviz `dot`.
    Png,
}

/// `easc diagram <model>`: draw the composition as nested boxes with {power} pairs marked.
#[derive(Debug, Clone, clap::Args)]
pub struct DiagramArgs {
    /// Model file (YAML).
    pub model: PathBuf,
    /// Output format; by default taken from the extension of `--out`, else DOT.
    #[arg(long, short, value_enum)]
    pub format: Option<DiagramFormat>,
    /// Output file; text formats go to stdout if absent (required for SVG and PNG).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Graphviz `dot` program to render SVG/PNG with.
    #[arg(long, default_value = "dot")]
    pub dot: PathBuf,
}

/// Render the diagram. Returns 0 on success, 1 if the model does not conform, 2 on a usage or
/// rendering problem (message on stderr).
pub fn diagram(args: &DiagramArgs) -> i32 {
    diagram_to(args, &mut std::io::stdout(), &mut std::io::stderr())
}

/// [`diagram`] writing to the given streams.
pub fn diagram_to(args: &DiagramArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let format = match (args.format, &args.out) {
        (Some(f), _) => f,
        (None, Some(p)) => match p.extension().and_then(|e| e.to_str()) {
            Some("svg") => DiagramFormat::Svg,
            Some("png") => DiagramFormat::Png,
            Some("mmd") | Some("mermaid") => DiagramFormat::Mermaid,
            _ => DiagramFormat::Dot,
        },
        (None, None) => DiagramFormat::Dot,
    };
    let source = match read(&args.model) {
        Ok(s) => s,
        Err(d) => {
            let _ = write!(err, "{d}");
            return 1;
        }
    };
    let (ast, r, d) = analyse(&source, &args.model.display().to_string());
    let (Some(ast), Some(r)) = (ast, r) else {
        let _ = write!(err, "{d}");
        return 1;
    };
    if !d.is_empty() {
        let _ = write!(err, "{d}");
        let _ = writeln!(
            err,
            "{}: the model does not conform ({} problems); fix them to draw it (`easc check`)",
            args.model.display(),
            d.len()
        );
        return 1;
    }
    let text = match format {
        DiagramFormat::Mermaid => crate::diagram::mermaid(&ast, &r),
        _ => crate::diagram::dot(&ast, &r),
    };
    match format {
        DiagramFormat::Dot | DiagramFormat::Mermaid => match &args.out {
            Some(p) => match std::fs::write(p, text) {
                Ok(()) => 0,
                Err(e) => {
                    let _ = writeln!(err, "error: cannot write {}: {e}", p.display());
                    2
                }
            },
            None => {
                let _ = out.write_all(text.as_bytes());
                0
            }
        },
        DiagramFormat::Svg | DiagramFormat::Png => {
            let Some(p) = &args.out else {
                let _ = writeln!(
                    err,
                    "error: --out <file> is required for SVG and PNG (or use --format dot|mermaid for text on stdout)"
                );
                return 2;
            };
            let t = if format == DiagramFormat::Svg {
                "-Tsvg"
            } else {
                "-Tpng"
            };
            match render(&args.dot, t, p, &text) {
                Ok(()) => 0,
                Err(msg) => {
                    let _ = writeln!(err, "error: {msg}");
                    2
                }
            }
        }
    }
}

fn render(dot: &Path, t: &str, out: &Path, text: &str) -> Result<(), String> {
    let mut child = Command::new(dot)
        .arg(t)
        .arg("-o")
        .arg(out)
        .stdin(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "Graphviz `{}` was not found; install Graphviz (e.g. `apt-get install graphviz`) or use --format dot|mermaid for text output",
                    dot.display()
                )
            } else {
                format!("cannot start `{}`: {e}", dot.display())
            }
        })?;
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(text.as_bytes())
        .map_err(|e| format!("cannot feed `{}`: {e}", dot.display()))?;
    let res = child
        .wait_with_output()
        .map_err(|e| format!("`{}` failed: {e}", dot.display()))?;
    if res.status.success() {
        Ok(())
    } else {
        Err(format!(
            "`{}` {t} failed ({}): {}",
            dot.display(),
            res.status,
            String::from_utf8_lossy(&res.stderr).trim()
        ))
    }
}

/// `easc schema`: print (or write) the JSON Schema of model files.
#[derive(Debug, Clone, clap::Args)]
pub struct SchemaArgs {
    /// Write to this file instead of stdout.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// Print or write the JSON Schema. Returns 0, or 2 if the file cannot be written.
pub fn schema(args: &SchemaArgs) -> i32 {
    let text = crate::schema::json_schema_text();
    match &args.out {
        Some(p) => match std::fs::write(p, text) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", p.display());
                2
            }
        },
        None => {
            print!("{text}");
            0
        }
    }
}
