//! `cargo run -p easc-model --example reference` — print the generated kinds reference of
//! docs/model-language.md (paste it between the GENERATED markers).
fn main() {
    print!("{}", easc_model::schema::reference_markdown());
}
