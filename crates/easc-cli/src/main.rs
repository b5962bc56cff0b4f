//! The `easc` binary (the same command the Python package installs).
fn main() {
    let outcome = easc_cli::main_with_args(std::env::args_os());
    std::process::exit(outcome.code);
}
