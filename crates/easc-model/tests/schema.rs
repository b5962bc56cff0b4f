//! The published JSON Schema is the one generated from the metamodel, and it lists every kind
//! and every parameter the checker knows.

use easc_model::meta::KINDS;
use easc_model::schema::{json_schema, json_schema_text};

#[test]
fn published_schema_is_generated_from_the_metamodel() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../schema/easc-model.schema.json"
    );
    let published = std::fs::read_to_string(path).expect("schema/easc-model.schema.json");
    assert!(
        published == json_schema_text(),
        "schema/easc-model.schema.json is stale: regenerate it with \
         `cargo run -p easc-model --example schema -- -o schema/easc-model.schema.json`"
    );
}

#[test]
fn schema_lists_every_kind_and_parameter() {
    let s = json_schema();
    let kinds: Vec<&str> = s["$defs"]["component"]["properties"]["kind"]["enum"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(kinds, KINDS.iter().map(|k| k.name).collect::<Vec<_>>());
    for k in KINDS {
        let p = &s["$defs"][format!("params_{}", k.name)];
        let props = p["properties"].as_object().unwrap();
        assert_eq!(props.len(), k.params.len(), "{}", k.name);
        for spec in k.params {
            assert!(props.contains_key(spec.name), "{}.{}", k.name, spec.name);
        }
        let req: Vec<&str> = p["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        let want: Vec<&str> = k
            .params
            .iter()
            .filter(|p| p.required)
            .map(|p| p.name)
            .collect();
        assert_eq!(req, want, "{}", k.name);
    }
    assert_eq!(
        s["required"],
        serde_json::json!([
            "easc",
            "name",
            "rates",
            "duration",
            "components",
            "connections"
        ])
    );
}
