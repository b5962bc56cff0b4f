//! Issue 2's bad-input cases on a model file: each is rejected with a code, the key's name and
//! the exact location; several mistakes are all reported.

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
    assert!(text.contains("expected a finite value > 0 [kg]"), "{text}");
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
    assert_eq!((line, col), (4, 1)); // the top-level mapping starts at `easc: 1`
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
