//! Helpers shared by the integration tests.

use std::path::PathBuf;
use std::process::{Command, Output};

/// The `asperity` command built for these tests, or the one that
/// `ASPERITY_TEST_BIN` names (to run the command-line tests against another
/// build, such as the last release).
pub fn asperity() -> Command {
    Command::new(bin())
}

/// The path of the command [`asperity`] runs.
pub fn bin() -> std::ffi::OsString {
    std::env::var_os("ASPERITY_TEST_BIN").unwrap_or_else(|| env!("CARGO_BIN_EXE_asperity").into())
}

/// Runs `asperity` with `args`.
pub fn run(args: &[&str]) -> Output {
    asperity().args(args).output().expect("run asperity")
}

/// The standard output of a run that must succeed (else the test fails
/// with the exit code and standard error).
pub fn ok(out: &Output) -> String {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// The data the tests keep in the repository (`tests/data/`): the
/// certified reference solutions, copied from `../shared/reference`.
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests").join("data")
}

/// The third-party scans (`$ASPERITY_SHARED/samples`, else
/// `../shared/samples` beside the repository). The tests that read them are
/// `#[ignore = "needs ../shared/samples; ..."]` (`cargo test` lists them as ignored); run
/// with `--include-ignored`, they fail when the folder is missing.
pub fn samples_dir() -> PathBuf {
    let shared = std::env::var_os("ASPERITY_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join("shared"));
    let dir = shared.join("samples");
    assert!(
        dir.join("MANIFEST.json").is_file(),
        "the third-party samples are missing at {} (set ASPERITY_SHARED to the folder holding samples/)",
        dir.display()
    );
    dir
}

/// Relative difference `a / b - 1`.
pub fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}
