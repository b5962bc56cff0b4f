//! Flag combinations the `easc` command refuses, checked on the parsed command line before
//! anything runs, so that no flag is silently ignored and no output overwrites an input:
//!
//! - `easc run`: a real-time option without `--realtime`, and any real-time or recording option
//!   with `--all` (the paper's three scenarios run as simulations with their built-in settings);
//! - every subcommand: an output path (`--out`, `--record`, `--report`, `--csv`) that names an
//!   input file (the model, the recording, a configuration or password file), or two outputs
//!   that name the same file.
//!
//! Each refusal is a clap usage error (exit 2) naming the flag, its value and what to do.

use clap::error::ErrorKind;
use clap::parser::ValueSource;
use clap::{Arg, ArgMatches, Args, Command};
use std::path::{Path, PathBuf};

/// Options of [`easc_runtime::cli::RealtimeArgs`] that a simulation run (`easc run` without
/// `--realtime`) honours as well; every other one given on the command line is refused there,
/// whatever its value (a default given explicitly included).
pub const SIMULATION_FLAGS: [&str; 2] = ["record", "duration"];

/// Argument ids that name files a command reads.
pub const INPUTS: [&str; 8] = [
    "model",
    "models",
    "file",
    "scenario",
    "zenoh_config",
    "password_file",
    "users_file",
    "exe",
];

/// Argument ids that name files or folders a command writes.
pub const OUTPUTS: [&str; 4] = ["out", "record", "report", "csv"];

/// Check the parsed command line `m` of `cmd` (the built `easc` command) against the rules of
/// this module; the error is formatted for the subcommand it concerns.
pub fn check(cmd: &mut Command, m: &ArgMatches) -> Result<(), clap::Error> {
    paths(cmd, m)?;
    if cmd.get_name() == "run" {
        run(cmd, m)?;
    }
    match m.subcommand() {
        Some((name, sub_m)) => match cmd.find_subcommand_mut(name) {
            Some(sub) => check(sub, sub_m),
            None => Ok(()),
        },
        None => Ok(()),
    }
}

/// `--name` of an argument (`<NAME>` for a positional one).
fn flag(a: &Arg) -> String {
    match a.get_long() {
        Some(l) => format!("--{l}"),
        None => format!("<{}>", a.get_id().as_str().to_uppercase()),
    }
}

/// The argument `id` was given on the command line (not a default).
fn given(m: &ArgMatches, a: &Arg) -> bool {
    m.value_source(a.get_id().as_str()) == Some(ValueSource::CommandLine)
}

fn has_flag(cmd: &Command, m: &ArgMatches, id: &str) -> bool {
    cmd.get_arguments()
        .find(|a| a.get_id() == id)
        .is_some_and(|a| given(m, a))
}

/// The real-time options (ids) of `easc run`.
pub fn realtime_options() -> Vec<String> {
    easc_runtime::cli::RealtimeArgs::augment_args(Command::new("realtime"))
        .get_arguments()
        .map(|a| a.get_id().to_string())
        .collect()
}

fn run(cmd: &mut Command, m: &ArgMatches) -> Result<(), clap::Error> {
    let all = has_flag(cmd, m, "all");
    let realtime = has_flag(cmd, m, "realtime");
    let options = realtime_options();
    let refused = cmd.get_arguments().find_map(|a| {
        let id = a.get_id().as_str();
        if !options.iter().any(|o| o == id) || !given(m, a) {
            return None;
        }
        if all {
            Some((
                ErrorKind::ArgumentConflict,
                format!(
                    "{} cannot be used with --all: --all runs the paper's three scenarios as simulations with their built-in settings; run one model to use {}",
                    flag(a),
                    flag(a)
                ),
            ))
        } else if !realtime && !SIMULATION_FLAGS.contains(&id) {
            Some((
                ErrorKind::MissingRequiredArgument,
                format!(
                    "{} applies only to real-time runs: add --realtime, or drop {} (a simulation runs at the model's rates and settings)",
                    flag(a),
                    flag(a)
                ),
            ))
        } else {
            None
        }
    });
    match refused {
        Some((kind, msg)) => Err(cmd.error(kind, msg)),
        None => Ok(()),
    }
}

/// Where a path leads: the file itself if it exists, else its (existing) folder joined with its
/// name, else the path as written, made absolute.
fn resolve(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    match (abs.parent(), abs.file_name()) {
        (Some(dir), Some(name)) => dir
            .canonicalize()
            .map_or_else(|_| abs.clone(), |d| d.join(name)),
        _ => abs,
    }
}

/// The paths argument `a` holds (defaults included).
fn values(m: &ArgMatches, a: &Arg) -> Vec<PathBuf> {
    m.get_raw(a.get_id().as_str())
        .map_or_else(Vec::new, |v| v.map(PathBuf::from).collect())
}

fn paths(cmd: &mut Command, m: &ArgMatches) -> Result<(), clap::Error> {
    let named = |ids: &[&str]| -> Vec<(String, PathBuf)> {
        cmd.get_arguments()
            .filter(|a| ids.contains(&a.get_id().as_str()))
            .flat_map(|a| values(m, a).into_iter().map(move |p| (flag(a), p)))
            .collect()
    };
    let inputs: Vec<_> = named(&INPUTS)
        .into_iter()
        .filter(|(_, p)| p.is_file())
        .collect();
    let outputs = named(&OUTPUTS);
    let mut problem = None;
    'outer: for (i, (of, op)) in outputs.iter().enumerate() {
        let o = resolve(op);
        for (inf, ip) in &inputs {
            if resolve(ip) == o {
                problem = Some(format!(
                    "{of} {} is the input {inf} {}: writing it would destroy the input; choose another path",
                    op.display(),
                    ip.display()
                ));
                break 'outer;
            }
        }
        for (of2, op2) in &outputs[i + 1..] {
            if resolve(op2) == o {
                problem = Some(format!(
                    "{of} {} and {of2} {} name the same file; give each output its own path",
                    op.display(),
                    op2.display()
                ));
                break 'outer;
            }
        }
    }
    match problem {
        Some(msg) => Err(cmd.error(ErrorKind::ArgumentConflict, msg)),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rules_name_arguments_the_command_has() {
        let cmd = <crate::Cli as clap::CommandFactory>::command();
        let run = cmd.find_subcommand("run").expect("run");
        for id in realtime_options()
            .iter()
            .chain(["all", "realtime"].map(String::from).iter())
        {
            assert!(
                run.get_arguments().any(|a| a.get_id() == id),
                "`easc run` has no argument `{id}`"
            );
        }
        for id in SIMULATION_FLAGS {
            assert!(realtime_options().iter().any(|o| o == id), "{id}");
        }
        // every input and output id is used by some subcommand
        fn ids(c: &Command, out: &mut Vec<String>) {
            out.extend(c.get_arguments().map(|a| a.get_id().to_string()));
            for s in c.get_subcommands() {
                ids(s, out);
            }
        }
        let mut all = Vec::new();
        ids(&cmd, &mut all);
        for id in INPUTS.iter().chain(OUTPUTS.iter()) {
            assert!(all.iter().any(|a| a == id), "no subcommand has `{id}`");
        }
    }
}
