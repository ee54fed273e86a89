//! Running the `kresling` binary under test, shared by the integration
//! tests that call it (included by `#[path]`, like `outputs.rs`).
#![allow(dead_code)]

use std::path::Path;
use std::process::Command;

/// The `kresling` binary under test, as a command to add arguments to.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kresling"))
}

/// Run `kresling ARGS` to the end: (exit code, or -1 when a signal ended
/// it; stdout; stderr).
pub fn kresling(args: &[&str]) -> (i32, String, String) {
    let out = command().args(args).output().expect("run kresling");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Run `kresling ARGS`, which must succeed; returns its stdout.
pub fn ok(args: &[&str]) -> String {
    let (code, out, err) = kresling(args);
    assert!(code == 0, "kresling {args:?} failed:\n{out}\n{err}");
    out
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}
