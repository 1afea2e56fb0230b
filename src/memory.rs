//! How much memory a solve or a decoded map needs, and how much this process
//! may still take: the least of the machine's available memory, the room
//! left under the process's control group limit (cgroup v2 `memory.max`, or
//! v1's `memory.limit_in_bytes`: a Slurm job, a container) and under its
//! address-space and data limits (`ulimit -v`, `ulimit -d`). Exceeding any of
//! them aborts the process, so every size that comes from input is checked
//! here before it is allocated.

use crate::elastic::{Boundary, Grid};
use crate::solver::Solver;
use crate::stress::HalfSpaceStress;

/// Resident memory of the process around a solve (bytes): its code, the
/// thread pool's stacks and the allocator's own. Measured: `asperity solve`
/// of a 16 x 16 surface peaks at 6.5 MiB.
const PROCESS_BYTES: u64 = 6 << 20;

/// Memory a solve of `grid` holds at its peak (bytes): what the solver
/// allocates ([`Solver::bytes`]: about 52 bytes a node periodic, 66
/// non-periodic) and the process around it. Within a few per cent of the
/// peaks measured at 1024^2 to 16384^2 (docs/benchmarks.md, "Memory").
pub fn solve_bytes(grid: Grid, boundary: Boundary) -> u64 {
    PROCESS_BYTES + Solver::bytes(grid, boundary)
}

/// Memory available to this process (bytes): `ASPERITY_MEMORY_LIMIT` if set
/// (a number of bytes, or with a suffix: `512MiB`, `8GiB`), else the least of
/// Linux's `MemAvailable`, the room under the control group's limit and the
/// room under the address-space and data limits; `None` when none of them
/// can be read.
pub fn available_bytes() -> Option<u64> {
    if let Ok(text) = std::env::var("ASPERITY_MEMORY_LIMIT") {
        return parse_bytes(&text);
    }
    [mem_available(), cgroup_room(), rlimit_room()].into_iter().flatten().min()
}

/// `MemAvailable` of /proc/meminfo.
fn mem_available() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A number in a control group file (`max` is no limit).
fn cgroup_number(path: &std::path::Path) -> Option<u64> {
    std::fs::read_to_string(path).ok()?.trim().parse().ok()
}

/// Room under this process's control group memory limit, v2 or v1.
fn cgroup_room() -> Option<u64> {
    let groups = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let mut rooms = Vec::new();
    for line in groups.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let path = path.trim_start_matches('/');
        if controllers.is_empty() {
            // v2: the limits of this group and of every group above it.
            let mut dir = std::path::Path::new("/sys/fs/cgroup").join(path);
            loop {
                if let (Some(max), Some(current)) =
                    (cgroup_number(&dir.join("memory.max")), cgroup_number(&dir.join("memory.current")))
                {
                    rooms.push(max.saturating_sub(current));
                }
                if !dir.pop() || !dir.starts_with("/sys/fs/cgroup") {
                    break;
                }
            }
        } else if controllers.split(',').any(|c| c == "memory") {
            let dir = std::path::Path::new("/sys/fs/cgroup/memory").join(path);
            if let (Some(limit), Some(usage)) =
                (cgroup_number(&dir.join("memory.limit_in_bytes")), cgroup_number(&dir.join("memory.usage_in_bytes")))
            {
                rooms.push(limit.saturating_sub(usage));
            }
        }
    }
    rooms.into_iter().min()
}

/// Room under the address-space (`RLIMIT_AS`) and data (`RLIMIT_DATA`)
/// limits, read from /proc/self/limits: the soft limit minus what the
/// process maps (`VmSize`, `VmData` of /proc/self/status).
fn rlimit_room() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let used = |key: &str| -> u64 {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
            .map_or(0, |kb| kb * 1024)
    };
    // `Max address space   unlimited   unlimited   bytes`: the soft limit
    // is the first number after the name.
    let soft = |name: &str| -> Option<u64> {
        let line = limits.lines().find(|l| l.starts_with(name))?;
        line[name.len()..].split_whitespace().next()?.parse().ok()
    };
    [
        soft("Max address space").map(|l| l.saturating_sub(used("VmSize:"))),
        soft("Max data size").map(|l| l.saturating_sub(used("VmData:"))),
    ]
    .into_iter()
    .flatten()
    .min()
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

/// Work that would need more memory than this process may take.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error("{what} needs about {}, and {} is available", format_bytes(*.needed), format_bytes(*.available))]
pub struct TooLarge {
    /// What needs it: `a solve of 4096 x 4096 nodes`, `decoding a map of ...`.
    pub what: String,
    /// Bytes needed.
    pub needed: u64,
    /// Bytes available.
    pub available: u64,
}

/// Refuses work that needs `needed` bytes when less is available; `what`
/// names it in the error.
pub fn check(needed: u64, what: impl FnOnce() -> String) -> Result<(), TooLarge> {
    match available_bytes() {
        Some(available) if needed > available => Err(TooLarge { what: what(), needed, available }),
        _ => Ok(()),
    }
}

/// Refuses a solve of `grid` that needs more than the available memory.
pub fn check_solve(grid: Grid, boundary: Boundary) -> Result<(), TooLarge> {
    check(solve_bytes(grid, boundary), || format!("a solve of {} x {} nodes", grid.nx, grid.ny))
}

/// What a contact does beside its solves, for its memory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Extras {
    /// Every case solved again on every second point (the resolution check).
    pub check_resolution: bool,
    /// The stresses below the surface of every case.
    pub stresses: bool,
}

/// Memory a contact of `grid` holds through its solves (bytes): a solve's
/// ([`solve_bytes`]) and, with the resolution check, that of the same
/// contact on every second point, which lives beside it; with stresses,
/// theirs ([`HalfSpaceStress::bytes`]) beside the solution.
pub fn contact_bytes(grid: Grid, boundary: Boundary, extras: Extras) -> u64 {
    let half = Grid { nx: grid.nx.div_ceil(2), ny: grid.ny.div_ceil(2), dx: 2.0 * grid.dx, dy: 2.0 * grid.dy };
    solve_bytes(grid, boundary)
        + if extras.check_resolution { Solver::bytes(half, boundary) } else { 0 }
        + if extras.stresses { HalfSpaceStress::bytes(grid, boundary) } else { 0 }
}

/// As [`check_solve`], for a contact with what it does beside its solves.
pub fn check_contact(grid: Grid, boundary: Boundary, extras: Extras) -> Result<(), TooLarge> {
    let with = match (extras.check_resolution, extras.stresses) {
        (false, false) => "",
        (true, false) => " with its resolution check",
        (false, true) => " with its stresses",
        (true, true) => " with its resolution check and stresses",
    };
    check(contact_bytes(grid, boundary, extras), || format!("a solve of {} x {} nodes{with}", grid.nx, grid.ny))
}

/// Memory the stresses below a solved case of `grid` take (bytes): the
/// half-space's transforms and planes ([`HalfSpaceStress::bytes`]), the von
/// Mises map being computed, and `kept` von Mises maps its caller holds
/// (8 bytes a node each).
pub fn stress_bytes(grid: Grid, boundary: Boundary, kept: usize) -> u64 {
    let map = 8 * grid.len() as u64;
    HalfSpaceStress::bytes(grid, boundary) + map.saturating_mul(kept as u64 + 1)
}

/// Refuses stresses of `grid` that need more than the available memory
/// ([`stress_bytes`]), `kept` planes held by the caller.
pub fn check_stresses(grid: Grid, boundary: Boundary, kept: usize) -> Result<(), TooLarge> {
    check(stress_bytes(grid, boundary, kept), || {
        format!("the stresses of {} x {} nodes on {kept} planes", grid.nx, grid.ny)
    })
}

/// Bytes to decode and prepare a map of `points` points for the statistics
/// or a picture: the decoded map, its scaled and levelled copies, the hole
/// filling's work arrays (an estimate on the large side, 48 bytes a point).
pub fn map_bytes(points: usize) -> u64 {
    (points as u64).saturating_mul(48)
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
    fn the_process_limits_bound_what_is_available() {
        // The test process runs under no address-space limit of its own, but
        // the least of what can be read is what is reported.
        let parts = [mem_available(), cgroup_room(), rlimit_room()];
        if let Some(least) = parts.iter().flatten().min()
            && std::env::var("ASPERITY_MEMORY_LIMIT").is_err()
        {
            assert_eq!(available_bytes(), Some(*least));
        }
        let e = check(u64::MAX, || "a test".into()).unwrap_err().to_string();
        assert!(e.starts_with("a test needs about"), "{e}");
    }

    #[test]
    fn the_estimate_is_within_ten_per_cent_of_the_measured_4096_square_peaks() {
        // `/usr/bin/time -f %M asperity solve` of 4096^2 capped cases, the
        // kB of maximum resident memory (docs/benchmarks.md, "Memory").
        let g = Grid { nx: 4096, ny: 4096, dx: 1e-6, dy: 1e-6 };
        for (boundary, measured_kb) in [(Boundary::Periodic, 866_208u64), (Boundary::NonPeriodic, 1_098_608)] {
            let (estimate, measured) = (solve_bytes(g, boundary) as f64, (measured_kb * 1024) as f64);
            assert!((estimate / measured - 1.0).abs() < 0.10, "{boundary:?}: {estimate} against {measured}");
        }
    }
}
