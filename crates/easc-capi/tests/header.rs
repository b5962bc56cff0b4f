//! The committed header `include/easc.h` is exactly what cbindgen generates from this crate now
//! (so it cannot drift from the ABI). `EASC_BLESS=1` rewrites it.

use std::path::Path;

#[test]
fn committed_header_equals_a_fresh_generation() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("cbindgen.toml");
    let bindings = cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header");
    let mut fresh = Vec::new();
    bindings.write(&mut fresh);
    let path = dir.join("include/easc.h");
    if std::env::var_os("EASC_BLESS").is_some_and(|v| v == "1") {
        std::fs::write(&path, &fresh).expect("write include/easc.h");
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == fresh,
        "{} differs from what cbindgen generates from the crate now; regenerate it with \
         `EASC_BLESS=1 cargo test --release -p easc-capi --test header` and commit it",
        path.display()
    );
    let text = String::from_utf8(fresh).unwrap();
    // the header names the array length the ABI was built with, and every entry point
    assert!(text.contains("#define EASC_MAX_DOF 12"), "{text}");
    for f in [
        "easc_loop_tick",
        "easc_sequence_burst",
        "easc_model_load",
        "easc_last_error",
    ] {
        assert!(
            text.contains(&format!("{f}(")),
            "{f} missing from the header"
        );
    }
}
