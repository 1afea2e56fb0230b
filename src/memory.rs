//! How much memory a solve needs and how much the machine has.

use crate::elastic::{Boundary, Grid};

/// Memory a solve of `grid` holds at its peak (bytes): the operator's
/// spectrum and kernel, the working arrays, the solution's copies, the
/// previous solution of a warm start and the surface (an estimate that
/// errs on the large side: about 123 bytes per node non-periodic, 95
/// periodic).
pub fn solve_bytes(grid: Grid, boundary: Boundary) -> u64 {
    let nodes = grid.len() as u64;
    // Per node: 3 working f64 arrays + state (25 B), the load shift's lists
    // of near nodes (8 B per 8 nodes), separation (8), solution
    // pressure, gap, deflection (24), previous solution (8), heights and mask
    // (9); spectrum and kernel: 16 + 4 B periodic, 32 + 16 B on the padded grid.
    let per_node = 75 + if boundary == Boundary::Periodic { 20 } else { 48 };
    nodes * per_node
}

/// Memory available to this process (bytes): `ASPERITY_MEMORY_LIMIT` if set
/// (a number of bytes, or with a suffix: `512MiB`, `8GiB`), else Linux's
/// `MemAvailable`; `None` when neither can be read.
pub fn available_bytes() -> Option<u64> {
    if let Ok(text) = std::env::var("ASPERITY_MEMORY_LIMIT") {
        return parse_bytes(&text);
    }
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// `123`, `512KiB`, `64MiB`, `8GiB`, `1TiB` (also `k`, `M`, `G`, `T`, `KB`,
/// `MB`, `GB`, `TB` as binary multiples).
pub fn parse_bytes(text: &str) -> Option<u64> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let value: f64 = number.parse().ok()?;
    let factor: u64 = match unit.trim() {
        "" | "B" => 1,
        "k" | "K" | "KB" | "KiB" => 1 << 10,
        "M" | "MB" | "MiB" => 1 << 20,
        "G" | "GB" | "GiB" => 1 << 30,
        "T" | "TB" | "TiB" => 1 << 40,
        _ => return None,
    };
    (value.is_finite() && value >= 0.0).then_some((value * factor as f64) as u64)
}

/// Bytes as `1.50 GiB`.
pub fn format_bytes(b: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b as f64;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < units.len() {
        v /= 1024.0;
        k += 1;
    }
    if k == 0 { format!("{b} B") } else { format!("{v:.2} {}", units[k]) }
}

/// A solve that would need more memory than the machine has.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "a solve of {nx} x {ny} nodes needs about {}, and {} is available; use a smaller scan, or --force to try anyway",
    format_bytes(*.needed),
    format_bytes(*.available)
)]
pub struct TooLarge {
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Bytes needed.
    pub needed: u64,
    /// Bytes available.
    pub available: u64,
}

/// Refuses a solve of `grid` that needs more than the available memory.
pub fn check_solve(grid: Grid, boundary: Boundary) -> Result<(), TooLarge> {
    let needed = solve_bytes(grid, boundary);
    match available_bytes() {
        Some(available) if needed > available => Err(TooLarge { nx: grid.nx, ny: grid.ny, needed, available }),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_sizes_parse_and_format() {
        assert_eq!(parse_bytes("512MiB"), Some(512 << 20));
        assert_eq!(parse_bytes("8G"), Some(8 << 30));
        assert_eq!(parse_bytes("1000"), Some(1000));
        assert_eq!(parse_bytes("1.5 GiB"), Some(3 << 29));
        assert_eq!(parse_bytes("lots"), None);
        assert_eq!(format_bytes(3 << 29), "1.50 GiB");
        assert_eq!(format_bytes(12), "12 B");
    }

    #[test]
    fn the_4096_square_estimate_covers_the_measured_peak_and_stays_under_three_gib() {
        // `/usr/bin/time -v asperity solve` of a 4096^2 non-periodic capped
        // case: 1,486,512 kB maximum resident (docs/benchmarks.md).
        let measured = 1_486_512u64 * 1024;
        let g = Grid { nx: 4096, ny: 4096, dx: 1e-6, dy: 1e-6 };
        let b = solve_bytes(g, Boundary::NonPeriodic);
        assert!(b > measured && b < 3 << 30, "{}", format_bytes(b));
    }
}
