//! Block diagrams of a model in the style of the paper's Fig. 4 and 6: composites as nested
//! boxes, primitives as blocks, signals as arrows, and each {power} pair (steering one way,
//! feedback back) as one bold line with arrows at both ends, labelled `{power}`.

use std::fmt::Write;

use crate::ast::ModelAst;
use crate::check::Resolved;
use crate::meta::Direction;

/// One edge of the diagram.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Edge {
    /// Source component name.
    pub from: String,
    /// Target component name.
    pub to: String,
    /// Label.
    pub label: String,
    /// A {power} pair (drawn once, both directions).
    pub power: bool,
}

fn label_of(m: &ModelAst, r: &Resolved, c: usize, p: usize) -> String {
    let _ = m;
    let port = &r.ports[c][p];
    match port.name {
        "dh" => match m.components[c]
            .parent
            .map(|x| m.components[x].kind.as_str())
        {
            Some("energy_estimator") => "ΔH_budget".into(),
            Some("energy_observer") => "ΔH_ex".into(),
            _ => "ΔH".into(),
        },
        "e_tank" => "E_tank".into(),
        "e_kin" => "E_kin".into(),
        "e_pot" => "E_pot".into(),
        "fb_rbt" => "Fb_rbt".into(),
        "fb_lc" => "Fb_LC".into(),
        n => n.into(),
    }
}

/// The edges: every non-power wire, and one edge per {power} pair (from the controller side,
/// labelled with the steering and feedback quantities).
pub fn edges(m: &ModelAst, r: &Resolved) -> Vec<Edge> {
    let mut out = Vec::new();
    for w in &r.wires {
        let (Some((fc, fp)), Some((tc, tp))) = (w.from, w.to) else {
            continue;
        };
        let (a, b) = (&r.ports[fc][fp], &r.ports[tc][tp]);
        if a.dir != Direction::Out || b.dir != Direction::In {
            continue;
        }
        if w.power {
            // draw the pair once: at its steering wire (controller -> plant side)
            let steering = a.pair.is_some_and(|p| p.1);
            if !steering {
                continue;
            }
            let fb = r.ports[fc]
                .iter()
                .find(|p| p.pair.is_some_and(|q| q.0 == a.pair.unwrap().0 && !q.1));
            out.push(Edge {
                from: m.components[fc].name.clone(),
                to: m.components[tc].name.clone(),
                label: format!(
                    "{{power}} {} / {}",
                    a.quantity.name(),
                    fb.map_or("?", |p| p.quantity.name())
                ),
                power: true,
            });
        } else {
            let (la, lb) = (label_of(m, r, fc, fp), label_of(m, r, tc, tp));
            out.push(Edge {
                from: m.components[fc].name.clone(),
                to: m.components[tc].name.clone(),
                label: if la == lb {
                    la
                } else {
                    format!("{la} → {lb}")
                },
                power: false,
            });
        }
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// Graphviz DOT text.
pub fn dot(m: &ModelAst, r: &Resolved) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "digraph \"{}\" {{", esc(&m.name));
    let _ = writeln!(
        s,
        "  graph [rankdir=LR, compound=true, fontname=\"Helvetica\", label=\"{} (dimension {}, loop {} s, sequence {} s)\", labelloc=t];",
        esc(&m.name),
        m.dimension,
        m.loop_period,
        m.sequence_period
    );
    let _ = writeln!(
        s,
        "  node [shape=box, style=\"rounded,filled\", fillcolor=white, fontname=\"Helvetica\"];"
    );
    let _ = writeln!(s, "  edge [fontname=\"Helvetica\", fontsize=10];");
    fn emit(m: &ModelAst, i: usize, depth: usize, s: &mut String) {
        let c = &m.components[i];
        let pad = "  ".repeat(depth + 1);
        if c.spec.is_some_and(|k| k.composite) {
            let _ = writeln!(s, "{pad}subgraph cluster_{} {{", c.name);
            let _ = writeln!(
                s,
                "{pad}  label=\"{}\\n«{}»\"; style=\"rounded,filled\"; fillcolor=\"{}\";",
                esc(&c.name),
                esc(&c.kind),
                if depth % 2 == 0 { "#eef3fb" } else { "#fbf6e9" }
            );
            for &k in &c.children {
                emit(m, k, depth + 1, s);
            }
            let _ = writeln!(s, "{pad}}}");
        } else {
            let _ = writeln!(
                s,
                "{pad}\"{}\" [label=\"{}\\n«{}»\"];",
                esc(&c.name),
                esc(&c.name),
                esc(&c.kind)
            );
        }
    }
    for &r0 in &m.roots {
        emit(m, r0, 0, &mut s);
    }
    for e in edges(m, r) {
        if e.power {
            let _ = writeln!(
                s,
                "  \"{}\" -> \"{}\" [label=\"{}\", dir=both, arrowtail=normal, penwidth=3, style=bold, color=\"#1f3b73\", fontcolor=\"#b00000\"];",
                esc(&e.from),
                esc(&e.to),
                esc(&e.label)
            );
        } else {
            let _ = writeln!(
                s,
                "  \"{}\" -> \"{}\" [label=\"{}\"];",
                esc(&e.from),
                esc(&e.to),
                esc(&e.label)
            );
        }
    }
    s.push_str("}\n");
    s
}

fn mid(name: &str) -> String {
    format!("n_{name}")
}

/// Mermaid flowchart text.
pub fn mermaid(m: &ModelAst, r: &Resolved) -> String {
    let mut s = String::from("flowchart LR\n");
    fn emit(m: &ModelAst, i: usize, depth: usize, s: &mut String) {
        let c = &m.components[i];
        let pad = "  ".repeat(depth + 1);
        if c.spec.is_some_and(|k| k.composite) {
            let _ = writeln!(
                s,
                "{pad}subgraph {}[\"{} «{}»\"]",
                mid(&c.name),
                c.name,
                c.kind
            );
            for &k in &c.children {
                emit(m, k, depth + 1, s);
            }
            let _ = writeln!(s, "{pad}end");
        } else {
            let _ = writeln!(s, "{pad}{}[\"{}<br/>«{}»\"]", mid(&c.name), c.name, c.kind);
        }
    }
    for &r0 in &m.roots {
        emit(m, r0, 0, &mut s);
    }
    for e in edges(m, r) {
        let label = e.label.replace('"', "'");
        if e.power {
            let _ = writeln!(s, "  {} <==>|\"{}\"| {}", mid(&e.from), label, mid(&e.to));
        } else {
            let _ = writeln!(s, "  {} -->|\"{}\"| {}", mid(&e.from), label, mid(&e.to));
        }
    }
    s
}
