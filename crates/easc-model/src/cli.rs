//! `easc check` and `easc diagram`: clap argument structs and entry points returning an exit
//! code, for the `easc` command to call.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::{analyse, lower, read, Diagnostics};

/// The range a numeric command-line flag accepts; its [`parser`](Range::parser) refuses NaN,
/// ±infinity and every value outside at parse time, with an error naming the flag, the value
/// and this range (`invalid value 'nan' for '--watchdog-ms <WATCHDOG_MS>': expected a finite
/// number in (0, 60000] ms`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest value.
    pub min: f64,
    /// Largest value (inclusive).
    pub max: f64,
    /// `min` itself is refused.
    pub min_open: bool,
    /// Unit named in the error (may be empty).
    pub unit: &'static str,
}

impl Range {
    /// `[min, max]`.
    pub const fn closed(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: false,
            unit,
        }
    }

    /// `(min, max]`.
    pub const fn above(min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min,
            max,
            min_open: true,
            unit,
        }
    }

    /// `x` is finite and inside.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && (x > self.min || (!self.min_open && x == self.min)) && x <= self.max
    }

    /// The clap value parser of a flag taking a number in this range.
    pub fn parser(self) -> impl clap::builder::TypedValueParser<Value = f64> {
        use clap::builder::TypedValueParser;
        clap::builder::StringValueParser::new().try_map(move |text| match text.trim().parse() {
            Ok(x) if self.contains(x) => Ok(x),
            _ => Err(format!("expected a finite number in {self}")),
        })
    }
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let open = if self.min_open { '(' } else { '[' };
        write!(f, "{open}{}, {}]", self.min, self.max)?;
        if !self.unit.is_empty() {
            write!(f, " {}", self.unit)?;
        }
        Ok(())
    }
}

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
    /// Graphviz DOT text (`.dot`, `.gv`).
    Dot,
    /// Mermaid flowchart text (`.mmd`, `.mermaid`).
    Mermaid,
    /// SVG, rendered by Graphviz `dot` (`.svg`).
    Svg,
    /// PNG, rendered by Graphviz `dot` (`.png`).
    Png,
    /// PDF, rendered by Graphviz `dot` (`.pdf`).
    Pdf,
    /// JPEG, rendered by Graphviz `dot` (`.jpg`, `.jpeg`).
    #[value(alias = "jpeg")]
    Jpg,
    /// GIF, rendered by Graphviz `dot` (`.gif`).
    Gif,
    /// PostScript, rendered by Graphviz `dot` (`.ps`).
    Ps,
    /// Encapsulated PostScript, rendered by Graphviz `dot` (`.eps`).
    Eps,
}

/// The file extensions `easc diagram --out` understands (compared case-insensitively), and
/// the format each stands for.
pub const DIAGRAM_EXTENSIONS: [(&str, DiagramFormat); 12] = [
    ("dot", DiagramFormat::Dot),
    ("gv", DiagramFormat::Dot),
    ("mmd", DiagramFormat::Mermaid),
    ("mermaid", DiagramFormat::Mermaid),
    ("svg", DiagramFormat::Svg),
    ("png", DiagramFormat::Png),
    ("pdf", DiagramFormat::Pdf),
    ("jpg", DiagramFormat::Jpg),
    ("jpeg", DiagramFormat::Jpg),
    ("gif", DiagramFormat::Gif),
    ("ps", DiagramFormat::Ps),
    ("eps", DiagramFormat::Eps),
];

impl DiagramFormat {
    /// The name `--format` takes.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dot => "dot",
            Self::Mermaid => "mermaid",
            Self::Svg => "svg",
            Self::Png => "png",
            Self::Pdf => "pdf",
            Self::Jpg => "jpg",
            Self::Gif => "gif",
            Self::Ps => "ps",
            Self::Eps => "eps",
        }
    }

    /// The Graphviz output format (`dot -T<fmt>`) of a rendered format; `None` for a text
    /// format (DOT, Mermaid), which easc writes itself.
    pub fn graphviz(self) -> Option<&'static str> {
        match self {
            Self::Dot | Self::Mermaid => None,
            f => Some(f.name()),
        }
    }

    /// The format the extension of `path` stands for; `Err` with the extension (lower case;
    /// `None` when there is none) if it is not one of [`DIAGRAM_EXTENSIONS`].
    pub fn from_path(path: &Path) -> Result<Self, Option<String>> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .ok_or(None)?;
        DIAGRAM_EXTENSIONS
            .iter()
            .find(|(e, _)| *e == ext)
            .map(|&(_, f)| f)
            .ok_or(Some(ext))
    }
}

/// `easc diagram <model>`: draw the composition as nested boxes with {power} pairs marked.
#[derive(Debug, Clone, clap::Args)]
pub struct DiagramArgs {
    /// Model file (YAML).
    pub model: PathBuf,
    /// Output format; by default the one the extension of `--out` stands for, else DOT on
    /// stdout. Must agree with that extension when both are given.
    #[arg(long, short, value_enum)]
    pub format: Option<DiagramFormat>,
    /// Output file; its extension gives the format (.dot .gv .mmd .mermaid .svg .png .pdf .jpg
    /// .jpeg .gif .ps .eps). Text formats go to stdout if absent; rendered ones need it.
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// Graphviz `dot` program that renders svg/png/pdf/jpg/gif/ps/eps [default: dot on PATH].
    #[arg(long)]
    pub dot: Option<PathBuf>,
}

fn extension_list() -> String {
    DIAGRAM_EXTENSIONS
        .iter()
        .map(|(e, f)| format!(".{e} ({})", f.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The format `easc diagram` writes for these flags, or the usage error (one line, naming the
/// flag, its value and the valid choices).
pub fn diagram_format(args: &DiagramArgs) -> Result<DiagramFormat, String> {
    let format = match (args.format, &args.out) {
        (None, None) => DiagramFormat::Dot,
        (Some(f), None) if f.graphviz().is_some() => {
            return Err(format!(
                "--format {} needs --out <file> (rendered images are not written to stdout; --format dot|mermaid writes text to stdout)",
                f.name()
            ))
        }
        (Some(f), None) => f,
        (f, Some(p)) => match (DiagramFormat::from_path(p), f) {
            (Ok(by_ext), Some(f)) if f != by_ext => {
                return Err(format!(
                    "--format {} contradicts --out {} (whose extension means {}); drop --format or give the file a .{} extension",
                    f.name(),
                    p.display(),
                    by_ext.name(),
                    f.name()
                ))
            }
            (Ok(by_ext), _) => by_ext,
            (Err(None), Some(f)) => f,
            (Err(None), None) => {
                return Err(format!(
                    "--out {}: no file extension to take the format from; use one of {} or give --format",
                    p.display(),
                    extension_list()
                ))
            }
            (Err(Some(ext)), _) => {
                return Err(format!(
                    "--out {}: unsupported extension .{ext}; supported: {}",
                    p.display(),
                    extension_list()
                ))
            }
        },
    };
    if let (Some(d), None) = (&args.dot, format.graphviz()) {
        return Err(format!(
            "--dot {} is only used to render svg, png, pdf, jpg, gif, ps or eps, but this writes {} text; drop --dot",
            d.display(),
            format.name()
        ));
    }
    Ok(format)
}

/// Render the diagram. Returns 0 on success, 1 if the model does not conform, 2 on a usage or
/// rendering problem (message on stderr).
pub fn diagram(args: &DiagramArgs) -> i32 {
    diagram_to(args, &mut std::io::stdout(), &mut std::io::stderr())
}

/// [`diagram`] writing to the given streams.
pub fn diagram_to(args: &DiagramArgs, out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let format = match diagram_format(args) {
        Ok(f) => f,
        Err(msg) => {
            let _ = writeln!(err, "error: {msg}");
            return 2;
        }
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
    let bytes = match format.graphviz() {
        None => text.into_bytes(),
        Some(t) => {
            let dot = args.dot.as_deref().unwrap_or(Path::new("dot"));
            match render(dot, t, &text) {
                Ok(b) => b,
                Err(msg) => {
                    let _ = writeln!(err, "error: {msg}");
                    return 2;
                }
            }
        }
    };
    match &args.out {
        Some(p) => match write_replacing(p, &bytes) {
            Ok(()) => 0,
            Err(e) => {
                let _ = writeln!(err, "error: --out {}: cannot write: {e}", p.display());
                2
            }
        },
        None => match out.write_all(&bytes) {
            Ok(()) => 0,
            Err(e) => {
                let _ = writeln!(err, "error: cannot write to stdout: {e}");
                2
            }
        },
    }
}

/// Write `bytes` to `path` through a temporary file in the same folder renamed into place, so
/// a failed write leaves no partial file (and an earlier file stays whole).
fn write_replacing(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    let res = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

/// Render DOT `text` with Graphviz (`<dot> -T<t>`); the image bytes, or the error naming the
/// program (not found, failed with its message, or wrote nothing).
fn render(dot: &Path, t: &str, text: &str) -> Result<Vec<u8>, String> {
    let mut child = Command::new(dot)
        .arg(format!("-T{t}"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                format!(
                    "Graphviz `{}` was not found (needed for --format {t}); install Graphviz (e.g. `apt-get install graphviz`), name it with --dot <path>, or use --format dot|mermaid for text output",
                    dot.display()
                )
            } else {
                format!("cannot start Graphviz `{}`: {e}", dot.display())
            }
        })?;
    let mut stdin = child.stdin.take().expect("piped stdin");
    // feed the input from another thread, so a program that writes before it has read all of
    // its input cannot block both sides
    let fed = std::thread::scope(|s| {
        let feeder = s.spawn(move || stdin.write_all(text.as_bytes()));
        let res = child.wait_with_output();
        (feeder.join(), res)
    });
    let res = fed
        .1
        .map_err(|e| format!("Graphviz `{}` failed: {e}", dot.display()))?;
    let stderr = String::from_utf8_lossy(&res.stderr);
    let stderr = stderr.trim();
    if !res.status.success() {
        return Err(format!(
            "Graphviz `{} -T{t}` failed ({}): {}",
            dot.display(),
            res.status,
            if stderr.is_empty() {
                "no message"
            } else {
                stderr
            }
        ));
    }
    if let Ok(Err(e)) = fed.0 {
        return Err(format!("cannot feed Graphviz `{}`: {e}", dot.display()));
    }
    if res.stdout.is_empty() {
        return Err(format!(
            "Graphviz `{} -T{t}` wrote nothing{}",
            dot.display(),
            if stderr.is_empty() {
                String::new()
            } else {
                format!(": {stderr}")
            }
        ));
    }
    Ok(res.stdout)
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
    if let Some(p) = &args.out {
        if let Some(ext) = p.extension().filter(|e| !e.eq_ignore_ascii_case("json")) {
            eprintln!(
                "error: --out {}: the schema is JSON, but the extension is .{}; give a .json file",
                p.display(),
                ext.to_string_lossy()
            );
            return 2;
        }
    }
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
