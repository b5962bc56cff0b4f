//! `cli::check` and `cli::diagram`: exit codes, output shape, nesting and {power} marking in
//! the diagrams, Graphviz rendering (and its absence).

use std::path::{Path, PathBuf};

use easc_model::cli::{check_to, diagram_to, CheckArgs, DiagramArgs, DiagramFormat};

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}
fn bad(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/bad")
        .join(name)
}

fn run_check(models: Vec<PathBuf>) -> (i32, String, String) {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = check_to(
        &CheckArgs {
            models,
            quiet: false,
        },
        &mut out,
        &mut err,
    );
    (
        code,
        String::from_utf8(out).unwrap(),
        String::from_utf8(err).unwrap(),
    )
}

fn run_diagram(
    model: &Path,
    format: Option<DiagramFormat>,
    out_file: Option<PathBuf>,
    dot: &str,
) -> (i32, String, String) {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = diagram_to(
        &DiagramArgs {
            model: model.to_path_buf(),
            format,
            out: out_file,
            // `--dot` is only accepted where something is rendered
            dot: (dot != "dot").then(|| dot.into()),
        },
        &mut out,
        &mut err,
    );
    (
        code,
        String::from_utf8(out).unwrap(),
        String::from_utf8(err).unwrap(),
    )
}

#[test]
fn check_accepts_the_examples_and_summarises_them() {
    let (code, out, err) = run_check(vec![
        example("paper-ideal.yaml"),
        example("paper-friction.yaml"),
        example("paper-adapted.yaml"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty());
    assert_eq!(out.lines().count(), 3);
    assert!(
        out.contains("12 components (4 composites), 17 connections (4 {power} pairs)"),
        "{out}"
    );
}

#[test]
fn check_reports_every_problem_and_fails() {
    let (code, out, err) = run_check(vec![
        example("paper-ideal.yaml"),
        bad("e509_algebraic_loop.yaml"),
    ]);
    assert_eq!(code, 1);
    assert_eq!(
        out.lines().count(),
        1,
        "the good file is still reported: {out}"
    );
    let lines: Vec<&str> = err.lines().collect();
    // two problems (E305, E509) and the summary line
    assert_eq!(lines.len(), 3, "{err}");
    assert!(lines[0].contains(":65:5: error[E305]: "), "{err}");
    assert!(
        lines[1].contains(":66:5: error[E509]: algebraic loop: "),
        "{err}"
    );
    assert!(
        lines[1].contains("; help: "),
        "says what would be valid: {err}"
    );
    assert!(
        lines[2].ends_with("2 problems found; the rules and codes are in docs/model-language.md")
    );
    let (code, _, err) = run_check(vec![PathBuf::from("/nonexistent/model.yaml")]);
    assert_eq!(code, 1);
    assert!(
        err.contains("error[E001]: cannot read the model file"),
        "{err}"
    );
}

/// The cluster path (outermost first) at which each node is declared in DOT text.
fn dot_nesting(dot: &str) -> Vec<(String, Vec<String>)> {
    let mut stack: Vec<String> = Vec::new();
    let mut out = Vec::new();
    for l in dot.lines().map(str::trim) {
        if let Some(rest) = l.strip_prefix("subgraph cluster_") {
            stack.push(rest.trim_end_matches(" {").to_string());
        } else if l == "}" {
            stack.pop();
        } else if l.starts_with('"') && !l.contains("->") {
            let name = l[1..].split('"').next().unwrap().to_string();
            out.push((name, stack.clone()));
        }
    }
    out
}

#[test]
fn dot_nests_composites_and_marks_power_pairs() {
    let (code, dot, err) = run_diagram(
        &example("paper-ideal.yaml"),
        Some(DiagramFormat::Dot),
        None,
        "dot",
    );
    assert_eq!(code, 0, "{err}");
    let nesting = dot_nesting(&dot);
    let at = |n: &str| {
        nesting
            .iter()
            .find(|(x, _)| x == n)
            .map(|(_, s)| s.join("/"))
            .unwrap()
    };
    assert_eq!(nesting.len(), 8, "8 primitives: {nesting:?}");
    assert_eq!(at("planner"), "easc");
    assert_eq!(at("robot_model"), "easc/estimator");
    assert_eq!(at("budget_sampling"), "easc/estimator");
    assert_eq!(at("pid"), "lc");
    assert_eq!(at("tank"), "lc/observer");
    assert_eq!(at("cart"), "");
    let edges: Vec<&str> = dot.lines().filter(|l| l.contains("->")).collect();
    let power: Vec<&&str> = edges.iter().filter(|l| l.contains("{power}")).collect();
    // 17 wires: 4 pairs of 2 wires drawn once each, 9 plain signals
    assert_eq!(power.len(), 4, "{dot}");
    assert_eq!(edges.len(), 13, "{dot}");
    assert!(power
        .iter()
        .all(|l| l.contains("dir=both") && l.contains("penwidth=3")));
    for pair in [
        ("pid", "ex_sampling"),
        ("ex_sampling", "cart"),
        ("lc_model", "budget_sampling"),
        ("budget_sampling", "robot_model"),
    ] {
        assert!(
            power.iter().any(|l| l
                .trim()
                .starts_with(&format!("\"{}\" -> \"{}\"", pair.0, pair.1))),
            "{pair:?} not a power edge"
        );
    }
    assert!(dot.contains("label=\"ΔH_budget → dh_budget\""));
}

#[test]
fn mermaid_has_subgraphs_and_thick_power_links() {
    let (code, text, _) = run_diagram(
        &example("paper-adapted.yaml"),
        Some(DiagramFormat::Mermaid),
        None,
        "dot",
    );
    assert_eq!(code, 0);
    assert!(text.starts_with("flowchart LR\n"));
    assert_eq!(text.matches("subgraph ").count(), 4);
    assert_eq!(text.matches(" end\n").count(), 4);
    assert_eq!(
        text.matches(" <==>|\"{power} force / position\"| ").count(),
        4
    );
    assert_eq!(text.matches(" -->|").count(), 9);
}

#[test]
fn svg_and_png_are_rendered_by_graphviz() {
    if !Path::new("/usr/bin/dot").exists() {
        // rendering is covered by the missing-dot test below on machines without Graphviz
        return;
    }
    let dir = std::env::temp_dir().join(format!("easc-model-diagram-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("ideal.svg");
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        None,
        Some(svg.clone()),
        "/usr/bin/dot",
    );
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"));
    assert_eq!(text.matches("{power}").count(), 4);
    let png = dir.join("ideal.png");
    let (code, _, err) = run_diagram(
        &example("planar-2dof-wall.yaml"),
        None,
        Some(png.clone()),
        "/usr/bin/dot",
    );
    assert_eq!(code, 0, "{err}");
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_graphviz_and_bad_models_fail_clearly() {
    let out = std::env::temp_dir().join("easc-model-never-written.svg");
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        None,
        Some(out.clone()),
        "/nonexistent/dot",
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("Graphviz `/nonexistent/dot` was not found")
            && err.contains("--format dot|mermaid"),
        "{err}"
    );
    assert!(!out.exists());
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        Some(DiagramFormat::Svg),
        None,
        "dot",
    );
    assert_eq!(code, 2);
    assert!(err.contains("--format svg needs --out <file>"), "{err}");
    let (code, text, err) = run_diagram(&bad("e401_layer_bypass.yaml"), None, None, "dot");
    assert_eq!(code, 1);
    assert!(text.is_empty());
    assert!(
        err.contains("error[E401]") && err.contains("does not conform"),
        "{err}"
    );
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-model-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A stand-in for Graphviz that records its arguments and writes `FAKE <args>` as the image,
/// so the format passed to `dot -T` is checked on any machine.
fn fake_dot(dir: &Path) -> PathBuf {
    use std::os::unix::fs::PermissionsExt;
    let p = dir.join("fake-dot");
    std::fs::write(&p, "#!/bin/sh\ncat > /dev/null\nprintf 'FAKE %s' \"$*\"\n").unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

#[test]
fn the_extension_of_out_chooses_the_format() {
    let dir = tmp_dir("ext");
    let dot = fake_dot(&dir);
    let dot = dot.to_str().unwrap();
    for (name, expected) in [
        ("d.jpg", "FAKE -Tjpg"),
        ("d.JPEG", "FAKE -Tjpg"),
        ("d.png", "FAKE -Tpng"),
        ("d.svg", "FAKE -Tsvg"),
        ("d.pdf", "FAKE -Tpdf"),
        ("d.gif", "FAKE -Tgif"),
        ("d.ps", "FAKE -Tps"),
        ("d.eps", "FAKE -Teps"),
    ] {
        let out = dir.join(name);
        let (code, stdout, err) =
            run_diagram(&example("paper-ideal.yaml"), None, Some(out.clone()), dot);
        assert_eq!(code, 0, "{name}: {err}");
        assert!(stdout.is_empty());
        assert_eq!(std::fs::read_to_string(&out).unwrap(), expected, "{name}");
    }
    // text formats are written by easc itself, never through Graphviz
    for (name, start) in [
        ("d.dot", "digraph \"ideal\" {"),
        ("d.gv", "digraph \"ideal\" {"),
        ("d.mmd", "flowchart LR"),
        ("d.mermaid", "flowchart LR"),
    ] {
        let out = dir.join(name);
        let (code, _, err) =
            run_diagram(&example("paper-ideal.yaml"), None, Some(out.clone()), "dot");
        assert_eq!(code, 0, "{name}: {err}");
        assert!(
            std::fs::read_to_string(&out).unwrap().starts_with(start),
            "{name}"
        );
    }
    // an explicit format that agrees with the extension, and one for a name without extension
    let out = dir.join("agree.jpeg");
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        Some(DiagramFormat::Jpg),
        Some(out.clone()),
        dot,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "FAKE -Tjpg");
    let out = dir.join("diagram");
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        Some(DiagramFormat::Pdf),
        Some(out.clone()),
        dot,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "FAKE -Tpdf");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unsupported_or_contradicting_outputs_are_refused_and_nothing_is_written() {
    let dir = tmp_dir("refuse");
    let dot = fake_dot(&dir);
    let dot = dot.to_str().unwrap();
    let cases: Vec<(Option<DiagramFormat>, &str, &str, &[&str])> = vec![
        (
            None,
            "x.txt",
            dot,
            &[
                "--out",
                "x.txt",
                "unsupported extension .txt",
                ".jpg (jpg)",
                ".dot (dot)",
            ],
        ),
        (
            None,
            "x.yaml",
            dot,
            &["--out", "unsupported extension .yaml", ".svg (svg)"],
        ),
        (None, "x", dot, &["--out", "no file extension", "--format"]),
        (
            Some(DiagramFormat::Png),
            "x.svg",
            dot,
            &["--format png contradicts --out", "x.svg", "means svg"],
        ),
        (
            Some(DiagramFormat::Dot),
            "x.jpg",
            dot,
            &["--format dot contradicts --out", "means jpg"],
        ),
        (
            Some(DiagramFormat::Mermaid),
            "x.dot",
            "dot",
            &["--format mermaid contradicts", "means dot"],
        ),
        (
            None,
            "x.dot",
            dot,
            &["--dot", "is only used to render", "dot text"],
        ),
        (
            Some(DiagramFormat::Mermaid),
            "x.mmd",
            dot,
            &["--dot", "mermaid text"],
        ),
    ];
    for (format, name, dot, needles) in cases {
        let out = dir.join(name);
        let (code, stdout, err) =
            run_diagram(&example("paper-ideal.yaml"), format, Some(out.clone()), dot);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(stdout.is_empty());
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: `{n}` not in {err}");
        }
        assert!(!out.exists(), "{name} was written");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_renderer_leaves_no_file_and_keeps_an_earlier_one() {
    let dir = tmp_dir("fail");
    let out = dir.join("d.png");
    let (code, _, err) = run_diagram(
        &example("paper-ideal.yaml"),
        None,
        Some(out.clone()),
        "/bin/false",
    );
    assert_eq!(code, 2);
    assert!(err.contains("Graphviz `/bin/false -Tpng` failed"), "{err}");
    assert!(!out.exists());
    std::fs::write(&out, "earlier").unwrap();
    let (code, _, _) = run_diagram(
        &example("paper-ideal.yaml"),
        None,
        Some(out.clone()),
        "/bin/true",
    );
    assert_eq!(code, 2, "a renderer that writes nothing is an error");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier");
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary file left: {names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn graphviz_renders_every_image_format_it_is_asked_for() {
    if !Path::new("/usr/bin/dot").exists() {
        // the format passed to Graphviz is checked with a stand-in above
        return;
    }
    let dir = tmp_dir("graphviz");
    for (name, magic) in [
        ("d.jpg", &b"\xff\xd8\xff"[..]),
        ("d.pdf", b"%PDF-"),
        ("d.gif", b"GIF8"),
        ("d.png", b"\x89PNG"),
        ("d.svg", b"<?xml"),
        ("d.ps", b"%!PS"),
        ("d.eps", b"%!PS"),
    ] {
        let out = dir.join(name);
        let (code, _, err) = run_diagram(
            &example("planar-2dof-wall.yaml"),
            None,
            Some(out.clone()),
            "/usr/bin/dot",
        );
        assert_eq!(code, 0, "{name}: {err}");
        let bytes = std::fs::read(&out).unwrap();
        assert!(
            bytes.starts_with(magic),
            "{name} is not that format: {:?}",
            &bytes[..8.min(bytes.len())]
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn numeric_flag_ranges_refuse_nan_infinity_and_values_outside() {
    use easc_model::cli::Range;
    let r = Range::above(0.0, 60_000.0, "ms");
    assert_eq!(r.to_string(), "(0, 60000] ms");
    assert_eq!(Range::closed(1.0, 1e5, "Hz").to_string(), "[1, 100000] Hz");
    for x in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -1.0,
        60_000.001,
        1e300,
    ] {
        assert!(!r.contains(x), "{x}");
    }
    for x in [1e-9, 1.0, 60_000.0] {
        assert!(r.contains(x), "{x}");
    }
    assert!(Range::closed(0.0, 1.0, "").contains(0.0));
    #[derive(clap::Parser, Debug)]
    struct T {
        #[arg(long, allow_negative_numbers = true, value_parser = Range::above(0.0, 60_000.0, "ms").parser())]
        wait_ms: f64,
    }
    use clap::Parser;
    assert_eq!(
        T::try_parse_from(["t", "--wait-ms", "2.5"])
            .unwrap()
            .wait_ms,
        2.5
    );
    for bad in ["nan", "inf", "-5", "0", "1e400", "70000", "five", ""] {
        let e = T::try_parse_from(["t", "--wait-ms", bad]).unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{bad}");
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("invalid value '{bad}' for '--wait-ms <WAIT_MS>'"))
                && msg.contains("expected a finite number in (0, 60000] ms"),
            "{msg}"
        );
    }
}
