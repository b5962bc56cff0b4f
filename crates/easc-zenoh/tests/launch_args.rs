//! `launch` passes the tuning flags (limits, low latency, spin, CPU, CPU latency, real-time
//! priority) to both children, as `--flag=value`; `--spin` reaches the sequence node only when
//! the loop ticks on each message. The children here are a stand-in program that records its
//! arguments and exits 0.

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_easc-zenoh");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("easc-zenoh-args-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A stand-in for `easc`: writes its arguments, one a line, to `<dir>/<role>.args`.
fn recorder(dir: &Path) -> PathBuf {
    let p = dir.join("record-args.sh");
    let script = format!(
        "#!/bin/sh\n# serve <role> ...\nprintf '%s\\n' \"$@\" > '{}'/\"$2\".args\n",
        dir.display()
    );
    std::fs::write(&p, script).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    p
}

fn args_of(dir: &Path, role: &str) -> Vec<String> {
    std::fs::read_to_string(dir.join(format!("{role}.args")))
        .unwrap_or_else(|e| panic!("{role}: {e}"))
        .lines()
        .map(String::from)
        .collect()
}

const TUNING: [&str; 11] = [
    "--max-budget=0.5",
    "--max-force=100",
    "--max-velocity=5",
    "--max-position=10",
    "--cpu-latency-us=5",
    "--realtime=10",
    "--cpu",
    "1",
    "--low-latency",
    "--spin",
    "--quiet",
];

fn launch(dir: &Path, extra: &[&str]) {
    let out = dir.join("out");
    let status = Command::new(BIN)
        .args(["launch", "--paper", "ideal", "--out"])
        .arg(&out)
        .arg("--exe")
        .arg(recorder(dir))
        .args(TUNING)
        .args(extra)
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn launch_passes_the_tuning_flags_to_both_children() {
    let dir = tmp("clock");
    launch(&dir, &[]);
    for role in ["loop", "sequence"] {
        let a = args_of(&dir, role);
        assert_eq!(a[0..2], ["serve".to_string(), role.to_string()], "{a:?}");
        for flag in TUNING {
            assert!(a.iter().any(|x| x == flag), "{role} lacks {flag}: {a:?}");
        }
        let cpu = a.iter().position(|x| x == "--cpu").unwrap();
        assert_eq!(a[cpu + 1], "1", "{a:?}");
    }
    let a = args_of(&dir, "loop");
    assert!(a.iter().any(|x| x == "--grace-ms=20"), "{a:?}");
    let _ = std::fs::remove_dir_all(&dir);

    // the loop ticking on each message never polls: --spin is the sequence's only
    let dir = tmp("on-message");
    launch(&dir, &["--on-message"]);
    let (l, s) = (args_of(&dir, "loop"), args_of(&dir, "sequence"));
    assert!(l.iter().any(|x| x == "--on-message"), "{l:?}");
    assert!(!l.iter().any(|x| x == "--spin"), "{l:?}");
    assert!(s.iter().any(|x| x == "--spin"), "{s:?}");
    for flag in TUNING.iter().filter(|f| **f != "--spin") {
        assert!(l.iter().any(|x| x == flag), "loop lacks {flag}: {l:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
