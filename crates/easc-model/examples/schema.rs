//! `cargo run -p easc-model --example schema -- -o schema/easc-model.schema.json` — write the
//! JSON Schema generated from the metamodel.
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: easc_model::cli::SchemaArgs,
}

fn main() {
    let cli = Cli::parse();
    std::process::exit(easc_model::cli::schema(&cli.args));
}
