//! The `easc` command as a user runs it: outputs of the paper scenarios read back from the files
//! they write, bad input rejected with the key and location named and nothing written, and
//! every subcommand's `--help`.
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn easc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_easc"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run easc")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn figures(dir: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&s).unwrap()["figures"].clone()
}

/// Column `name` of the CSV in `dir`.
fn column(dir: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn paper_writes_three_runs_whose_files_show_the_papers_claims() {
    let out = tmp("paper");
    let o = easc(&["paper", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("ideal/timeseries.csv")).unwrap();
    let header = text.lines().next().unwrap();
    for c in [
        "t",
        "sp",
        "x",
        "x_model",
        "v",
        "F",
        "dH_budget",
        "dH_ex",
        "E_tank",
        "E_kin",
        "E_pot",
    ] {
        assert!(
            header.split(',').any(|h| h == c),
            "missing column {c} in {header}"
        );
    }
    // ideal: tank ≈ 0 in the window, rises after it
    let ideal = figures(&out.join("ideal"));
    assert!(ideal["e_tank_max_window_J"].as_f64().unwrap().abs() < 1e-9);
    assert!(ideal["energy_returned_after_window_J"].as_f64().unwrap() > 0.3);
    // friction: negative for most of the window, robot lags the model
    let fr = out.join("friction");
    let f = figures(&fr);
    assert!(f["fraction_negative_window"].as_f64().unwrap() > 0.8);
    let (x, xm, w) = (
        column(&fr, "x"),
        column(&fr, "x_model"),
        column(&fr, "in_window"),
    );
    let lag = x
        .iter()
        .zip(&xm)
        .zip(&w)
        .filter(|((x, xm), w)| **w == 1.0 && x < xm)
        .count();
    assert!(lag as f64 > 0.8 * w.iter().filter(|w| **w == 1.0).count() as f64);
    // adapted: E_tank ≥ 0 in the window, goal later, less energy than without adaptation
    let ad = out.join("adapted");
    let a = figures(&ad);
    let (e, w) = (column(&ad, "E_tank"), column(&ad, "in_window"));
    assert!(e
        .iter()
        .zip(&w)
        .filter(|(_, w)| **w == 1.0)
        .all(|(e, _)| *e >= 0.0));
    assert!(a["goal_reached_s"].as_f64().unwrap() > ideal["goal_reached_s"].as_f64().unwrap());
    assert!(a["energy_exchanged_J"].as_f64().unwrap() < f["energy_exchanged_J"].as_f64().unwrap());
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn run_from_example_file_equals_paper_run() {
    let out = tmp("example");
    let model = examples().join("paper-friction.yaml");
    let o = easc(&[
        "run",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let f = figures(&out);
    let (_, s) = easc_core::simulate(&easc_core::ScenarioConfig::paper(
        easc_core::PaperScenario::Friction,
    ))
    .unwrap();
    assert_eq!(f["e_tank_final_J"].as_f64().unwrap(), s.e_tank_final);
    let _ = std::fs::remove_dir_all(out);
}

/// A copy of the ideal model with one line replaced.
fn mutated(from: &str, to: &str) -> String {
    let src = std::fs::read_to_string(examples().join("paper-ideal.yaml")).unwrap();
    assert!(src.contains(from), "fixture drifted: {from}");
    src.replacen(from, to, 1)
}

#[test]
fn bad_input_names_the_key_and_location_and_writes_nothing() {
    let cases: Vec<(&str, String, &str)> = vec![
        ("missing key", mutated("duration: 3 s\n", ""), "duration"),
        (
            "unknown key",
            mutated("duration: 3 s\n", "duration: 3 s\nspeed: 2\n"),
            "speed",
        ),
        (
            "wrong type",
            mutated("duration: 3 s", "duration: [3]"),
            "duration",
        ),
        (
            "negative mass",
            mutated(
                "params: { mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
                "params: { mass: -1 kg, damping: 1 N*s/m }\n\nconnections",
            ),
            "mass",
        ),
        (
            "nan",
            mutated(
                "damping: 1 N*s/m }\n\nconnections",
                "damping: .nan N*s/m }\n\nconnections",
            ),
            "damping",
        ),
        (
            "zero period",
            mutated("loop: 1 ms", "loop: 0 ms"),
            "rates.loop",
        ),
        (
            "negative period",
            mutated("loop: 1 ms", "loop: -1 ms"),
            "rates.loop",
        ),
        (
            "wrong unit",
            mutated("duration: 3 s", "duration: 3 kg"),
            "duration",
        ),
    ];
    for (what, src, key) in cases {
        let dir = tmp(&what.replace(' ', "-"));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("model.yaml");
        std::fs::write(&file, &src).unwrap();
        let out = dir.join("out");
        let o = easc(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{what}: {err}");
        assert!(
            err.contains(key),
            "{what}: the error does not name `{key}`: {err}"
        );
        let loc = format!("{}:", file.display());
        assert!(
            err.lines()
                .filter(|l| !l.is_empty())
                .all(|l| l.starts_with(&loc)),
            "{what}: not file:line:col: {err}"
        );
        assert!(err.contains("error["), "{what}: {err}");
        assert!(!out.exists(), "{what}: wrote output despite the error");
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn every_subcommand_has_help() {
    let o = easc(&["--help"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let mut subcommands = Vec::new();
    let mut in_cmds = false;
    for l in text.lines() {
        if l.starts_with("Commands:") {
            in_cmds = true;
            continue;
        }
        if in_cmds {
            if l.trim().is_empty() {
                break;
            }
            subcommands.push(l.split_whitespace().next().unwrap().to_string());
        }
    }
    assert!(subcommands.len() >= 3, "{text}");
    for c in subcommands.iter().filter(|c| *c != "help") {
        let o = easc(&[c, "--help"]);
        assert!(o.status.success(), "{c} --help");
        assert!(!o.stdout.is_empty());
    }
}

#[test]
fn bench_prints_the_figures_users_size_budgets_with() {
    let o = easc(&[
        "bench",
        "ideal",
        "--repeats",
        "3",
        "--ticks",
        "2000",
        "--batch",
        "64",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["ns_per_tick"].as_f64().unwrap() > 0.0);
    assert!(v["batch_scenario_ticks_per_s"].as_f64().unwrap() > 0.0);
    // a batch that does not fit in memory is refused up front, naming the flag and the estimate
    let o = easc(&["bench", "ideal", "--batch", "4294967295"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--batch 4294967295") && err.contains("bytes"),
        "{err}"
    );
}

#[test]
fn realtime_report_file_holds_the_run_report_and_the_exit_code_counts_a_stall() {
    let dir = tmp("rt-report");
    std::fs::create_dir_all(&dir).unwrap();
    let model = examples().join("paper-ideal.yaml");
    let m = model.to_str().unwrap();
    // 100 kHz with a 20 us stall limit: a loop wake-up that late latches the safe behaviour
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args([
            "run",
            m,
            "--realtime",
            "--duration",
            "0.05",
            "--loop-hz",
            "100000",
            "--stall-limit-ms",
            "0.02",
            "--json",
            "--report",
            "r.json",
            "--out",
            "o",
        ])
        .current_dir(&dir)
        .output()
        .expect("run easc");
    let err = String::from_utf8_lossy(&o.stderr);
    let report = std::fs::read(dir.join("r.json")).expect("--report written");
    assert_eq!(report, o.stdout, "--report holds the printed JSON report");
    assert_eq!(
        std::fs::read(dir.join("o/realtime.json")).unwrap(),
        report,
        "and <out>/realtime.json"
    );
    let r: serde_json::Value = serde_json::from_slice(&report).unwrap();
    assert_eq!(r["ticks_total"], 5001, "0.05 s at 10 us");
    // no temporary file is left next to the report
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["o", "r.json"]);
    let problem = !r["stall_tick"].is_null()
        || !r["watchdog_tick"].is_null()
        || r["records_dropped"].as_u64().unwrap_or(0) > 0;
    assert_eq!(o.status.code(), Some(i32::from(problem)), "{err}");
    // a report that cannot be written is an error naming it (the run's outputs are kept)
    std::fs::write(dir.join("f"), "").unwrap();
    let (code, err) = easc_in(
        &dir,
        &[
            "run",
            m,
            "--realtime",
            "--duration",
            "0.01",
            "--report",
            "f/r.json",
            "--out",
            "o2",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("f/r.json"), "{err}");
    assert!(dir.join("o2/realtime.json").is_file());
    let _ = std::fs::remove_dir_all(dir);
}

/// `easc ARGS` in `dir`: (exit code, stderr).
fn easc_in(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_easc"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run easc");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn realtime_options_are_refused_where_they_would_be_ignored() {
    let dir = tmp("rt-only");
    std::fs::create_dir_all(&dir).unwrap();
    let model = examples().join("paper-ideal.yaml");
    let m = model.to_str().unwrap();
    for opt in [
        &["--divider", "5"][..],
        &["--watchdog-ms", "100"],
        &["--stall-limit-ms", "5"],
        &["--safe", "hold-position"],
        &["--fifo", "10"],
        &["--mlockall"],
        &["--loop-cpu", "0"],
        &["--sequence-cpu", "0"],
        &["--substeps", "5"],
        &["--json"],
        &["--report", "r.json"],
        &["--loop-hz", "1000"],
        // the defaults, given explicitly, are refused too: the flag was given
        &["--watchdog-ms", "50"],
        &["--stall-limit-ms", "20"],
        &["--safe", "brake"],
        &["--substeps", "10"],
    ] {
        let (code, err) = easc_in(&dir, &[&["run", m][..], opt].concat());
        assert_eq!(code, Some(2), "{opt:?}: {err}");
        assert!(
            err.contains(&format!(
                "error: {} applies only to real-time runs: add --realtime",
                opt[0]
            )),
            "{opt:?}: {err}"
        );
        let (code, err) = easc_in(&dir, &[&["run", "--all"][..], opt].concat());
        assert_eq!(code, Some(2), "--all {opt:?}: {err}");
        assert!(
            err.contains(&format!("error: {} cannot be used with --all", opt[0])),
            "{err}"
        );
    }
    let (code, err) = easc_in(&dir, &["run", "--all", "--record", "x.mcap"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("--record cannot be used with --all"), "{err}");
    // nothing was written by any refused command
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_output_never_overwrites_an_input_or_another_output() {
    let dir = tmp("overwrite");
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("m.yaml");
    let text = std::fs::read_to_string(examples().join("paper-ideal.yaml")).unwrap();
    std::fs::write(&model, &text).unwrap();
    let (code, err) = easc_in(
        &dir,
        &["run", "m.yaml", "--record", "r.mcap", "--out", "sim"],
    );
    assert_eq!(code, Some(0), "{err}");
    let rec = std::fs::read(dir.join("r.mcap")).unwrap();
    for (args, needle) in [
        (
            &["run", "m.yaml", "--record", "m.yaml"][..],
            "--record m.yaml is the input <MODEL> m.yaml",
        ),
        (
            &["run", "m.yaml", "--record", "./m.yaml"],
            "--record ./m.yaml is the input <MODEL> m.yaml",
        ),
        (
            &["run", "m.yaml", "--out", "m.yaml"],
            "--out m.yaml is the input <MODEL> m.yaml",
        ),
        (
            &["run", "m.yaml", "--realtime", "--report", "m.yaml"],
            "--report m.yaml is the input <MODEL> m.yaml",
        ),
        (
            &[
                "run",
                "m.yaml",
                "--realtime",
                "--record",
                "x.mcap",
                "--report",
                "x.mcap",
            ],
            "--record x.mcap and --report x.mcap name the same file",
        ),
        (
            &["log", "export", "r.mcap", "--csv", "r.mcap"],
            "--csv r.mcap is the input <FILE> r.mcap",
        ),
        (
            &["diagram", "m.yaml", "-o", "m.yaml"],
            "--out m.yaml is the input <MODEL> m.yaml",
        ),
    ] {
        let (code, err) = easc_in(&dir, args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(
            err.contains("destroy") || !needle.contains("input"),
            "{err}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(&model).unwrap(),
        text,
        "the model is intact"
    );
    assert_eq!(
        std::fs::read(dir.join("r.mcap")).unwrap(),
        rec,
        "the recording is intact"
    );
    assert!(!dir.join("x.mcap").exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn numeric_flags_out_of_range_name_the_flag_value_and_range() {
    let model = examples().join("paper-ideal.yaml");
    let m = model.to_str().unwrap();
    let run: &[&str] = &["run", m, "--realtime"];
    // `easc bench`: refused at parse time (before the model loads: `nosuch.yaml` is never read)
    let bench: &[&str] = &["bench", "nosuch.yaml"];
    for (cmd, flag, value, range) in [
        (bench, "--repeats", "0", "[1, 1000]"),
        (bench, "--repeats", "1e12", "[1, 1000]"),
        (bench, "--repeats", "1000000000000", "[1, 1000]"),
        (bench, "--ticks", "0", "[1, 1000000]"),
        (bench, "--ticks", "1000000000000000000", "[1, 1000000]"),
        (bench, "--ticks", "-1", "[1, 1000000]"),
        (bench, "--batch", "0", "[1, 4294967295]"),
        (bench, "--batch", "1.5", "[1, 4294967295]"),
    ]
    .into_iter()
    .chain(
        [
            ("--loop-hz", "0", "[1, 100000] Hz"),
            ("--loop-hz", "1e6", "[1, 100000] Hz"),
            ("--duration", "-1", "(0, 86400] s"),
            ("--duration", "nan", "(0, 86400] s"),
            ("--watchdog-ms", "inf", "(0, 60000] ms"),
            ("--stall-limit-ms", "1e300", "[0, 60000] ms"),
            ("--fifo", "100", "2..=99"),
            ("--divider", "0", "1..=100000"),
            ("--substeps", "0", "1..=1000"),
            ("--loop-cpu", "99999", "0..1024"),
        ]
        .map(|(f, v, r)| (run, f, v, r)),
    ) {
        let (code, err) = easc_in(Path::new("."), &[cmd, &[flag, value]].concat());
        assert_eq!(code, Some(2), "{flag} {value}: {err}");
        assert!(
            err.contains(&format!("invalid value '{value}' for '{flag} <")) && err.contains(range),
            "{flag} {value}: {err}"
        );
    }
}

#[test]
fn schema_is_written_only_to_a_json_file() {
    let dir = tmp("schema");
    std::fs::create_dir_all(&dir).unwrap();
    let (code, err) = easc_in(&dir, &["schema", "-o", "s.png"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--out s.png: the schema is JSON") && err.contains(".json"),
        "{err}"
    );
    assert!(!dir.join("s.png").exists());
    let (code, err) = easc_in(&dir, &["schema", "-o", "s.json"]);
    assert_eq!(code, Some(0), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    assert!(v["$schema"].is_string(), "{v}");
    let _ = std::fs::remove_dir_all(dir);
}
