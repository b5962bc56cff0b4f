//! The `runtime:` section lowers to the core's `RuntimePolicy` (what the real-time executor and
//! the Zenoh loop node apply), with the documented defaults, and bad values are located.

use easc_core::policy::{DeadlineMiss, RuntimePolicy, SafeBehaviour};
use easc_model::{load_str, runtime_policy, Code};

fn paper_ideal() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/paper-ideal.yaml"
    ))
    .unwrap()
}

fn with_runtime(section: &str) -> String {
    format!("{}\nruntime:\n{section}\n", paper_ideal())
}

#[test]
fn no_runtime_section_gives_the_documented_defaults() {
    let m = load_str(&paper_ideal(), "ideal.yaml").unwrap();
    assert!(m.runtime.is_none());
    let p = runtime_policy(&m);
    assert_eq!(p, RuntimePolicy::default());
    assert_eq!(
        (p.watchdog_s, p.deadline_miss, p.safe_behaviour),
        (0.05, DeadlineMiss::Skip, SafeBehaviour::Brake)
    );
}

#[test]
fn every_field_is_applied_and_missing_ones_default() {
    let m = load_str(
        &with_runtime("  watchdog: 20 ms\n  safe_behaviour: hold_position\n  deadline_miss: abort"),
        "rt.yaml",
    )
    .unwrap();
    let p = runtime_policy(&m);
    assert_eq!(p.watchdog_s, 0.02);
    assert_eq!(p.deadline_miss, DeadlineMiss::Abort);
    assert_eq!(p.safe_behaviour, SafeBehaviour::HoldPosition);
    assert_eq!(p.watchdog_ns(), 20_000_000);
    // only one key given: the others keep their defaults
    let m = load_str(&with_runtime("  deadline_miss: safe_stop"), "rt.yaml").unwrap();
    let p = runtime_policy(&m);
    assert_eq!(
        (p.watchdog_s, p.deadline_miss, p.safe_behaviour),
        (0.05, DeadlineMiss::SafeStop, SafeBehaviour::Brake)
    );
    let m = load_str(&with_runtime("  watchdog: 1.5 s"), "rt.yaml").unwrap();
    assert_eq!(runtime_policy(&m).watchdog_s, 1.5);
    assert_eq!(runtime_policy(&m).deadline_miss, DeadlineMiss::Skip);
}

#[test]
fn bad_runtime_values_are_refused_with_their_key_line_and_range() {
    // line of the first runtime key: the model's lines, a blank one, `runtime:`
    let line = paper_ideal().lines().count() + 3;
    for (section, code, words) in [
        ("  watchdog: 0 ms", Code::OutOfRange, "(0, 60]"),
        ("  watchdog: 61 s", Code::OutOfRange, "(0, 60]"),
        ("  watchdog: 5 kg", Code::WrongUnit, "runtime.watchdog"),
        (
            "  watchdog: 1.5 ms",
            Code::OutOfRange,
            "shorter than two sequence periods",
        ),
        (
            "  safe_behaviour: hold",
            Code::BadChoice,
            "brake, hold_position",
        ),
        (
            "  deadline_miss: panic",
            Code::BadChoice,
            "abort, skip, safe_stop",
        ),
        ("  safe_stop: true", Code::UnknownKey, "safe_stop"),
    ] {
        let d = load_str(&with_runtime(section), "rt.yaml").unwrap_err();
        assert_eq!(d.codes(), vec![code], "{section}: {d}");
        let text = d.to_string();
        assert!(text.contains(words), "{section}: {text}");
        assert!(
            text.contains(&format!("rt.yaml:{line}:")),
            "{section}: not at line {line}: {text}"
        );
    }
    // two sequence periods exactly is enough
    let m = load_str(&with_runtime("  watchdog: 2 ms"), "rt.yaml").unwrap();
    assert_eq!(runtime_policy(&m).watchdog_s, 0.002);
}
