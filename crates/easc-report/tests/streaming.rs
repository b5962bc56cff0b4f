//! The streamed outputs equal the in-memory ones byte for byte, and the paper's CSVs are
//! byte-identical to those written before streaming (FNV-1a of the files the in-memory writer
//! produced); an interrupted run keeps its rows and says when it stopped.

use easc_core::{simulate, PaperScenario, ScenarioConfig, System};
use easc_report::{stream::check_disk, stream_run, summary_json, write_csv, OutputDir, RunStatus};
use std::fs;
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x100_0000_01b3)
    })
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-stream-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn streamed_csv_and_summary_equal_the_in_memory_outputs() {
    // (scenario, FNV-1a and length of timeseries.csv). These pin the files of the tank whose
    // attojoule conversion rounds once: the pre-streaming files differed from them only by the
    // old double rounding (`a + 0.5` above 2^52 aJ), at most 7.2e-16 J in any column.
    let golden = [
        (PaperScenario::Ideal, 0x1013_1d12_7ebd_0785u64, 567_733usize),
        (PaperScenario::Friction, 0x06c8_54f2_69d9_da6f, 592_750),
        (PaperScenario::Adapted, 0xa8c8_d752_80a9_adb0, 1_093_189),
    ];
    let base = scratch("equal");
    for (which, hash, len) in golden {
        let cfg = ScenarioConfig::paper(which);
        let dir = OutputDir::begin(&base.join(&cfg.name), false).unwrap();
        let mut sys = System::new(&cfg).unwrap();
        let (summary, status) =
            stream_run(&mut sys, &cfg, dir.path(), &AtomicUsize::new(0)).unwrap();
        assert_eq!(status, RunStatus::Complete);
        let out = dir.commit().unwrap();
        let streamed = fs::read(out.join("timeseries.csv")).unwrap();
        assert_eq!((fnv1a(&streamed), streamed.len()), (hash, len), "{which:?}");
        let (trace, in_memory) = simulate(&cfg).unwrap();
        let old = base.join(format!("{}.csv", cfg.name));
        write_csv(&old, &trace).unwrap();
        assert_eq!(fs::read(&old).unwrap(), streamed, "{which:?}");
        assert_eq!(summary, in_memory);
        // summary.json is the in-memory run's document, text for text
        let text = fs::read_to_string(out.join("summary.json")).unwrap();
        let expected =
            serde_json::to_string_pretty(&summary_json(&cfg, &in_memory)).unwrap() + "\n";
        assert_eq!(text, expected);
        assert!(text.contains("\"status\": \"complete\""));
    }
    let _ = fs::remove_dir_all(base);
}

#[test]
fn an_interrupted_run_keeps_its_rows_and_says_when() {
    let base = scratch("interrupt");
    let mut cfg = ScenarioConfig::paper(PaperScenario::Friction);
    cfg.duration = 1e4; // ten million ticks: stopped long before the end
    let dir = OutputDir::begin(&base.join("out"), false).unwrap();
    let mut sys = System::new(&cfg).unwrap();
    let (summary, status) = stream_run(&mut sys, &cfg, dir.path(), &AtomicUsize::new(15)).unwrap();
    let out = dir.commit().unwrap();
    // the flag is read every 4096 ticks: the run stops after tick 4095 (t = 4.095 s)
    assert_eq!(
        status,
        RunStatus::Interrupted {
            signal: 15,
            at_s: 4.095,
            ticks: 4096
        }
    );
    assert_eq!(summary.ticks, 4096);
    let csv = fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 4096);
    let last: Vec<f64> = rows[4095].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!((last[0], last[8]), (4.095, summary.e_tank_final));
    let js: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(js["run"]["status"], "interrupted");
    assert_eq!(js["run"]["signal"], "SIGTERM");
    assert_eq!(js["run"]["interrupted_at_s"].as_f64(), Some(4.095));
    let _ = fs::remove_dir_all(base);
}

#[test]
fn a_csv_larger_than_the_free_disk_is_refused_naming_the_estimate() {
    let e = check_disk::<1>(&std::env::temp_dir(), u64::MAX / 2)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains(&format!("{} bytes", u64::MAX)) && e.contains("free space"),
        "{e}"
    );
    assert!(check_disk::<1>(&std::env::temp_dir(), 1000).is_ok());
}
