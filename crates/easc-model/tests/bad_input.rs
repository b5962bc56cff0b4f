//! Issue 2's bad-input cases on a model file: each is rejected with a code, the key's name and
//! the exact location; several mistakes are all reported.

use easc_core::limits;
use easc_model::{load_str, Code};

const IDEAL: &str = include_str!("../../../examples/paper-ideal.yaml");

/// Replace `from` (which must occur once) and return the new text and the 1-based line and
/// column where the replacement starts.
fn edit(from: &str, to: &str) -> (String, u32, u32) {
    assert_eq!(IDEAL.matches(from).count(), 1, "`{from}` must occur once");
    let at = IDEAL.find(from).unwrap();
    let line = IDEAL[..at].matches('\n').count() as u32 + 1;
    let col = (at - IDEAL[..at].rfind('\n').map_or(0, |i| i + 1)) as u32 + 1;
    (IDEAL.replacen(from, to, 1), line, col)
}

fn errors(src: &str) -> easc_model::Diagnostics {
    load_str(src, "m.yaml").expect_err("the model must be rejected")
}

/// The single error of `src`: code, line, column, message.
fn one(src: &str) -> (Code, u32, u32, String) {
    let d = errors(src);
    assert_eq!(d.len(), 1, "exactly one error expected, got:\n{d}");
    let e = &d.errors()[0];
    (e.code, e.span.line, e.span.col, e.message.clone())
}

#[test]
fn negative_mass_names_the_key_and_location() {
    let (src, l, c) = edit(
        "mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
        "mass: -1 kg, damping: 1 N*s/m }\n\nconnections",
    );
    let (code, line, col, msg) = one(&src);
    assert_eq!(code, Code::OutOfRange);
    assert_eq!((line, col), (l, c + "mass: ".len() as u32));
    assert!(
        msg.contains("`cart.params.mass`") && msg.contains("-1"),
        "{msg}"
    );
    let text = errors(&src).to_string();
    assert!(
        text.starts_with(&format!("m.yaml:{line}:{col}: error[E105]: ")),
        "{text}"
    );
    // the range of the one table (easc_core::limits::MASS)
    assert!(
        text.contains("expected a value in [1e-6, 1e6] [kg]"),
        "{text}"
    );
}

#[test]
fn nan_and_inf_are_non_finite() {
    for bad in [".nan", ".inf", "-.inf", "nan kg", "inf kg", "1e999 kg"] {
        let (src, l, c) = edit(
            "mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
            &format!("mass: {bad}, damping: 1 N*s/m }}\n\nconnections"),
        );
        let (code, line, col, msg) = one(&src);
        assert_eq!(code, Code::NonFinite, "{bad}: {msg}");
        assert_eq!((line, col), (l, c + 6), "{bad}");
        assert!(msg.contains("cart.params.mass"), "{msg}");
    }
}

#[test]
fn zero_and_negative_periods_are_rejected() {
    for bad in ["0 ms", "-1 ms", "0 s"] {
        let (src, l, c) = edit("loop: 1 ms", &format!("loop: {bad}"));
        let (code, line, col, msg) = one(&src);
        assert_eq!(code, Code::BadRate, "{bad}: {msg}");
        assert_eq!((line, col), (l, c + 6));
        assert!(msg.contains("rates.loop"), "{msg}");
    }
    let (src, _, _) = edit("sequence: 1 ms", "sequence: 1.5 ms");
    let (code, _, _, msg) = one(&src);
    assert_eq!(code, Code::BadRate);
    assert!(msg.contains("integer multiple"), "{msg}");
}

#[test]
fn missing_key_is_named() {
    let (src, _, _) = edit("duration: 3 s\n", "");
    let (code, line, col, msg) = one(&src);
    assert_eq!(code, Code::MissingKey);
    // the top-level mapping starts at `easc: 1`
    let top = src.lines().position(|l| l.starts_with("easc:")).unwrap() as u32 + 1;
    assert_eq!((line, col), (top, 1));
    assert!(msg.contains("`duration`"), "{msg}");
    let (src, _, _) = edit(
        "{ mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
        "{ mass: 1 kg }\n\nconnections",
    );
    let (code, _, _, msg) = one(&src);
    assert_eq!(code, Code::MissingKey);
    assert!(msg.contains("`cart.params.damping`"), "{msg}");
}

#[test]
fn unknown_key_is_named_with_valid_keys() {
    let (src, l, c) = edit("duration: 3 s\n", "duration: 3 s\ndurration: 4 s\n");
    let d = errors(&src);
    let e = &d.errors()[0];
    assert_eq!(d.len(), 1, "{d}");
    assert_eq!(e.code, Code::UnknownKey);
    assert_eq!((e.span.line, e.span.col), (l + 1, c));
    assert!(e.message.contains("`durration`"));
    assert!(e.help.as_deref().unwrap().contains("duration"));
    let (src, _, _) = edit("kind: plant\n", "kind: plant\n    colour: red\n");
    let (code, _, _, msg) = one(&src);
    assert_eq!(code, Code::UnknownKey);
    assert!(msg.contains("`cart.colour`"), "{msg}");
}

#[test]
fn wrong_type_and_wrong_unit() {
    let (src, _, _) = edit("duration: 3 s", "duration: [3 s]");
    let (code, _, _, msg) = one(&src);
    assert_eq!(code, Code::WrongType);
    assert!(msg.contains("`duration`"), "{msg}");
    let (src, l, c) = edit(
        "{ mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
        "{ mass: 1 m, damping: 1 N*s/m }\n\nconnections",
    );
    let (code, line, col, msg) = one(&src);
    assert_eq!(code, Code::WrongUnit);
    assert_eq!((line, col), (l, c + "{ mass: ".len() as u32));
    assert!(
        msg.contains("length [m]") && msg.contains("mass [kg]"),
        "{msg}"
    );
    let (src, _, _) = edit("duration: 3 s", "duration: 3");
    assert_eq!(one(&src).0, Code::MissingUnit);
    let (src, _, _) = edit("duration: 3 s", "duration: 3 parsecs");
    assert_eq!(one(&src).0, Code::BadUnit);
}

#[test]
fn every_mistake_is_reported_not_only_the_first() {
    let src = IDEAL
        .replace("duration: 3 s", "duration: -3 s")
        .replace("loop: 1 ms", "loop: 0 ms")
        .replace("kind: plant", "kind: plant\n    colour: red")
        .replace("start: 0 m", "start: .nan");
    let d = errors(&src);
    let codes = d.codes();
    assert_eq!(
        codes,
        vec![
            Code::BadRate,
            Code::OutOfRange,
            Code::NonFinite,
            Code::UnknownKey
        ],
        "{d}"
    );
    // one line per problem, in file order
    let text = d.to_string();
    assert_eq!(text.lines().count(), 4, "{text}");
    let lines: Vec<u32> = d.errors().iter().map(|e| e.span.line).collect();
    assert!(lines.windows(2).all(|w| w[0] <= w[1]));
}

#[test]
fn yaml_syntax_errors_have_a_location() {
    let d = errors("easc: 1\nname: [unclosed\n");
    assert_eq!(d.codes(), vec![Code::Syntax]);
    assert!(d.errors()[0].span.line >= 2, "{d}");
}

// Issue 9, class 2: a value outside the one table of ranges (`easc_core::limits`) is refused
// at load, with the parameter as the model spells it, its line and column, and the range.

/// [`one`], with the whole printed text instead of the message.
fn one_text(src: &str) -> (Code, u32, u32, String) {
    let (code, line, col, _) = one(src);
    (code, line, col, errors(src).to_string())
}

#[test]
fn huge_initial_tank_names_initial_its_location_and_the_range() {
    let (src, l, c) = edit("initial: 0 J", "initial: 1e21 J");
    let (code, line, col, text) = one_text(&src);
    assert_eq!(code, Code::OutOfRange);
    assert_eq!((line, col), (l, c + "initial: ".len() as u32));
    assert!(
        text.starts_with(&format!(
            "m.yaml:{line}:{col}: error[E105]: `tank.params.initial` = 1e21 J is out of range"
        )),
        "{text}"
    );
    assert!(
        text.contains("; help: expected a value in [-1e12, 1e12] [J]"),
        "{text}"
    );
}

#[test]
fn every_ranged_parameter_of_the_example_is_refused_just_outside_and_accepted_at_the_ends() {
    // (text in the example, key as written, the table entry, unit as written)
    let cases: &[(&str, &str, &limits::Limit, &str)] = &[
        (
            "initial: 0 J",
            "tank.params.initial",
            &limits::TANK_INITIAL,
            "J",
        ),
        (
            "kinetic_mass: 1 kg",
            "lc.params.kinetic_mass",
            &limits::KINETIC_MASS,
            "kg",
        ),
        ("start: 0 m", "planner.params.start", &limits::START, "m"),
        (
            "goal_tolerance: 1 cm",
            "planner.params.goal_tolerance",
            &limits::GOAL_TOLERANCE,
            "m",
        ),
    ];
    for (from, path, lim, unit) in cases {
        let key = from.split(':').next().unwrap();
        for bad in [lim.max * 10.0, -lim.max * 10.0] {
            if lim.contains(bad) {
                continue;
            }
            let (src, l, c) = edit(from, &format!("{key}: {bad:e} {unit}"));
            let (code, line, col, text) = one_text(&src);
            assert_eq!(code, Code::OutOfRange, "{text}");
            assert_eq!((line, col), (l, c + key.len() as u32 + 2), "{text}");
            assert!(text.contains(&format!("`{path}`")), "{text}");
            let want = format!("expected a value in {} [{}]", lim.interval(), lim.unit);
            assert!(text.contains(&want), "{text}");
        }
        for good in [lim.max, if lim.min_open { lim.max / 2.0 } else { lim.min }] {
            let (src, _, _) = edit(from, &format!("{key}: {good:e} {unit}"));
            load_str(&src, "m.yaml").unwrap_or_else(|d| panic!("{from} -> {good}: {d}"));
        }
    }
}

#[test]
fn gains_masses_and_periods_beyond_the_table_are_refused_where_written() {
    // the plant `cart` (last line with a mass), the control law `pid`
    let (src, l, c) = edit(
        "mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
        "mass: 1e-300 kg, damping: 1 N*s/m }\n\nconnections",
    );
    let (code, line, col, text) = one_text(&src);
    assert_eq!(code, Code::OutOfRange);
    assert_eq!((line, col), (l, c + "mass: ".len() as u32));
    assert!(
        text.contains("`cart.params.mass` = 1e-300 kg is out of range"),
        "{text}"
    );
    assert!(
        text.contains("expected a value in [1e-6, 1e6] [kg]"),
        "{text}"
    );

    let from = "kind: control_law\n        params: { kp: 400 N/m";
    let (src, l, c) = edit(from, "kind: control_law\n        params: { kp: 1e300 N/m");
    let (code, line, col, text) = one_text(&src);
    assert_eq!(code, Code::OutOfRange);
    let _ = (l, c);
    assert_eq!(line, l + 1);
    assert_eq!(col, "        params: { kp: ".len() as u32 + 1);
    assert!(
        text.contains("`pid.params.kp` = 1e300 N/m is out of range"),
        "{text}"
    );
    assert!(
        text.contains(&format!(
            "expected a value in {} [N/m]",
            limits::KP.interval()
        )),
        "{text}"
    );

    let (src, l, c) = edit("loop: 1 ms", "loop: 1e-300 s");
    let (code, line, col, text) = one_text(&src);
    assert_eq!(code, Code::OutOfRange);
    assert_eq!((line, col), (l, c + "loop: ".len() as u32));
    assert!(
        text.contains("`rates.loop` = 1e-300 s is out of range"),
        "{text}"
    );
}

#[test]
fn tiny_gains_are_accepted_and_run() {
    let (src, _, _) = edit(
        "kind: control_law\n        params: { kp: 400 N/m, ki: 1000 N/(m*s), kd: 40 N*s/m }",
        "kind: control_law\n        params: { kp: 1e-300 N/m, ki: 1e-300 N/(m*s), kd: 1e-300 N*s/m }",
    );
    let m = load_str(&src, "m.yaml").expect("tiny gains are in range");
    let easc_core::AnyScenario::D1(cfg) = &m.scenario else {
        panic!("1 DOF")
    };
    let (_, s) = easc_core::simulate(cfg).unwrap();
    // no force: the cart stays put, nothing is exchanged, the tank holds the budget sent
    assert_eq!(s.energy_exchanged, 0.0);
    assert!((s.e_tank_final - s.budget_sent).abs() < 1e-12);
    assert!(!s.tank_fault);
}
