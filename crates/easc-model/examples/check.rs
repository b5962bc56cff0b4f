//! `cargo run -p easc-model --example check -- <model>...` — the same as `easc check`.
use clap::Parser;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: easc_model::cli::CheckArgs,
}

fn main() {
    let cli = Cli::parse();
    std::process::exit(easc_model::cli::check(&cli.args));
}
