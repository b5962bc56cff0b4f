//! docs/model-language.md documents every code, and its kinds reference is the one generated
//! from the metamodel.

use easc_model::Code;

fn doc() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/model-language.md"
    ))
    .expect("docs/model-language.md")
}

#[test]
fn every_code_has_a_rule_row() {
    let d = doc();
    for c in Code::ALL {
        let row = format!("| {} | `{}` | ", c.as_str(), c.kind());
        assert!(d.contains(&row), "no rule row for {} ({})", c, c.kind());
    }
}

#[test]
fn kinds_reference_is_generated() {
    let d = doc();
    let start = d.find("<!-- BEGIN GENERATED").expect("begin marker");
    let start = start + d[start..].find("-->\n").unwrap() + 4;
    let end = d.find("<!-- END GENERATED -->").expect("end marker");
    assert_eq!(
        d[start..end].trim(),
        easc_model::schema::reference_markdown().trim(),
        "docs/model-language.md is stale: paste `cargo run -p easc-model --example reference`"
    );
}
