//! The generated fleet model used by the benchmark conforms, holds 1,001 components, and is
//! refused by the simulator (one structure only) with E601.

use easc_model::{check_str, load_str, Code};

#[test]
fn fleet_model_conforms_and_is_large() {
    let src = easc_model::testing::fleet_model(77);
    let (ast, d) = check_str(&src, "fleet.yaml");
    assert!(d.is_empty(), "{d}");
    let ast = ast.unwrap();
    assert_eq!(ast.components.len(), 1001);
    assert_eq!(ast.connections.len(), 77 * 17);
    let e = load_str(&src, "fleet.yaml").unwrap_err();
    assert_eq!(e.codes(), vec![Code::Unsupported]);
}

#[test]
fn a_mistake_in_one_structure_of_the_fleet_is_found() {
    // cut one feedback wire deep in the file: exactly that structure's problems are reported
    let src = easc_model::testing::fleet_model(20).replace("  - cart13.fb -> xs13.fb_in\n", "");
    let (_, d) = check_str(&src, "fleet.yaml");
    let codes = d.codes();
    assert_eq!(codes, vec![Code::Unconnected, Code::PowerSplit], "{d}");
    assert!(d.to_string().contains("xs13.fb_in"));
}
