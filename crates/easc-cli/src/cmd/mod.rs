//! One module per subcommand.
pub mod bench;
pub mod plan;
pub mod run;
pub mod scenario;
