//! `cargo run -p easc-model --example diagram -- <model> [-o out.svg]` — the same as
//! `easc diagram`.
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: easc_model::cli::DiagramArgs,
}

fn main() {
    let cli = Cli::parse();
    std::process::exit(easc_model::cli::diagram(&cli.args));
}
