//! `easc-zenoh serve sequence|loop …`, `easc-zenoh launch …` (the same commands `easc` offers).

use clap::{Parser, Subcommand};
use easc_zenoh::cli;

#[derive(Debug, Parser)]
#[command(
    name = "easc-zenoh",
    version,
    about = "easc's two layers as processes over Zenoh"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

// parsed once per process: the size difference of the variants does not matter
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
enum Cmd {
    /// Serve one node: `sequence` or `loop`.
    Serve(cli::ServeArgs),
    /// Start both nodes, run the plan, stop both, write the outputs.
    Launch(cli::LaunchArgs),
}

fn main() {
    zenoh::init_log_from_env_or("error");
    let code = match Cli::parse().command {
        Cmd::Serve(a) => cli::serve(&a),
        Cmd::Launch(a) => cli::launch(&a),
    };
    std::process::exit(code);
}
