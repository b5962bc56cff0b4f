//! One module per subcommand.
pub mod bench;
pub mod detect_sweep;
pub mod plan;
pub mod run;
pub mod scenario;
