//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The folder of shared reference data: `$ASPERITY_SHARED`, else `../shared`
/// beside the repository. `None` (with a message) when it is missing, and a
/// failure instead when running under CI (`CI=true`).
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("ASPERITY_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join("shared"));
    if dir.join("reference").join("reference.json").is_file() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("shared data missing at {} (required under CI=true)", dir.display());
    }
    eprintln!("skipping: shared data not found at {} (set ASPERITY_SHARED)", dir.display());
    None
}

/// Relative difference `a / b - 1`.
pub fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}
