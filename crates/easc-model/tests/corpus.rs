//! The corpus of deliberately bad models (tests/bad/*.yaml): each file states the code it must
//! be rejected with (`# expect: E...`) and any consequential codes (`# also: ...`); the set of
//! codes reported must be exactly that. Every good example is accepted.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use easc_model::{load_path, Code};

fn dir(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn header(src: &str, key: &str) -> Vec<Code> {
    src.lines()
        .filter_map(|l| l.strip_prefix(&format!("# {key}: ")))
        .flat_map(|l| {
            l.split(',')
                .map(|c| c.trim().to_string())
                .collect::<Vec<_>>()
        })
        .map(|c| Code::parse(&c).unwrap_or_else(|| panic!("unknown code `{c}`")))
        .collect()
}

#[test]
fn every_bad_model_is_rejected_with_its_code() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir("tests/bad"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    assert!(files.len() >= 25, "only {} bad models", files.len());
    let mut covered = BTreeSet::new();
    let mut failures = Vec::new();
    for f in &files {
        let src = std::fs::read_to_string(f).unwrap();
        let expect = header(&src, "expect");
        assert_eq!(expect.len(), 1, "{}: one `# expect:` line", f.display());
        let mut want: BTreeSet<Code> = header(&src, "also").into_iter().collect();
        want.insert(expect[0]);
        match load_path(f) {
            Ok(_) => failures.push(format!("{}: accepted", f.display())),
            Err(d) => {
                let got: BTreeSet<Code> = d.codes().into_iter().collect();
                if got != want {
                    failures.push(format!(
                        "{}: expected {:?}, got {:?}\n{d}",
                        f.display(),
                        want,
                        got
                    ));
                }
                // every line has the documented shape and points into the file
                let lines = src.lines().count() as u32;
                for e in d.errors() {
                    assert!(e.span.line >= 1 && e.span.line <= lines + 1, "{d}");
                    assert!(e.span.col >= 1, "{d}");
                }
                for l in d.to_string().lines() {
                    assert!(
                        l.starts_with(&format!("{}:", f.display())) && l.contains(": error[E"),
                        "{l}"
                    );
                }
            }
        }
        covered.insert(expect[0]);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // the corpus exercises every code the checker and loader define
    let missing: Vec<&str> = Code::ALL
        .iter()
        .filter(|c| !covered.contains(c))
        .map(|c| c.as_str())
        .collect();
    assert!(missing.is_empty(), "codes without a bad model: {missing:?}");
}

#[test]
fn every_good_example_is_accepted() {
    let mut n = 0;
    for e in std::fs::read_dir(dir("../../examples")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|e| e == "yaml") {
            if let Err(d) = load_path(&p) {
                panic!("{} rejected:\n{d}", p.display());
            }
            n += 1;
        }
    }
    assert!(n >= 3);
}

#[test]
fn velocity_momentum_models_check_and_lower() {
    // tests/good: conforming models kept for the tests (velocity/momentum causality, types
    // omitted); the simulator runs them like the examples
    for e in std::fs::read_dir(dir("tests/good")).unwrap() {
        let p = e.unwrap().path();
        let src = std::fs::read_to_string(&p).unwrap();
        let (ast, d) = easc_model::check_str(&src, &p.display().to_string());
        assert!(d.is_empty(), "{d}");
        assert!(ast.is_some());
        if let Err(d) = load_path(&p) {
            panic!("{} rejected:\n{d}", p.display());
        }
    }
    // the same model with one feedback port declared as a position breaks eq. 2
    let src = std::fs::read_to_string(dir("tests/good/velocity-momentum.yaml"))
        .unwrap()
        .replace(
            "    params: { mass: 1 kg, damping: 1 N*s/m }\n\nconnections",
            "    params: { mass: 1 kg, damping: 1 N*s/m }\n    ports: { fb: { quantity: position } }\n\nconnections",
        );
    let (_, d) = easc_model::check_str(&src, "vm.yaml");
    let codes: BTreeSet<Code> = d.codes().into_iter().collect();
    assert_eq!(codes, BTreeSet::from([Code::NotConjugate]), "{d}");
}
