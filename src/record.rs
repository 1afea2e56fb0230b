//! The record of one solved case, the same for every client, and the key
//! that says which case it is.
//!
//! A case is who it is: its key ([`case_key`]) is the MD5 of the surface's
//! name, of its files' bytes and of every parameter that changes the
//! answer, so that two names for the same bytes are two cases, a renamed
//! surface is a new one, and a batch run again skips exactly the cases it
//! holds.

use std::path::Path;

use md5::{Digest, Md5};
use serde::{Deserialize, Serialize};

use crate::prepare::SurfaceSpec;
use crate::setup::CaseSetup;
use crate::solver::{Control, Restart};
use crate::stress::Depths;
use crate::summary::CaseSummary;

/// One case: its inputs and its answer ([`CaseSummary`]), as every client
/// records it: a row of a batch's `results.jsonl` (a JSON object, the
/// summary's fields at the top level) and `results.csv` (the same fields as
/// columns derived from the serde form, [`crate::csv`]: a field added here
/// or to the summary is a column of the same name), a case of `asperity
/// solve --json`, a row of `solve --csv`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Surface name (as in the manifest).
    pub surface: String,
    /// Second body's map, if any.
    pub second: Option<String>,
    /// Grid.
    pub nx: usize,
    /// Grid.
    pub ny: usize,
    /// Pixel size `[dx, dy]` (m); columns `pixel_size_m`, `pixel_size_y_m`.
    pub pixel_size_m: [f64; 2],
    /// Contact modulus (Pa).
    pub modulus_pa: f64,
    /// Yield pressure (Pa), null when elastic.
    pub pmax_pa: Option<f64>,
    /// Periodic half-space.
    pub periodic: bool,
    /// The answer.
    #[serde(flatten)]
    pub case: CaseSummary,
    /// Levelling applied.
    pub levelling: String,
    /// Hole policy.
    pub holes: String,
    /// Undefined points of the scan.
    pub undefined_points: usize,
    /// Case key (content and parameters).
    pub key: String,
    /// The channel of the first map that was solved (empty in rows written
    /// before channels were reported).
    #[serde(default)]
    pub channel: String,
    /// The version of asperity that solved the case (empty in rows written
    /// before versions were recorded).
    #[serde(default)]
    pub version: String,
    /// What the case imposed: `load` or `approach` (empty in rows written
    /// before displacement control).
    #[serde(default)]
    pub control: String,
}

impl ResultRow {
    /// The header of `results.csv` (and of `solve --csv`), derived from the
    /// row's fields.
    pub fn csv_header() -> String {
        crate::csv::header(&ResultRow::default())
    }

    /// The row in `results.csv` (and in `solve --csv`).
    pub fn csv_line(&self) -> String {
        crate::csv::line(self)
    }
}

/// The MD5 of the bytes of the surface's file (and of its second body's,
/// joined by `+`), hex: what a case's key holds of its files.
pub fn content_of(path: &Path, second: Option<&Path>) -> std::io::Result<String> {
    let first = md5_file(path)?;
    Ok(match second {
        Some(b) => format!("{first}+{}", md5_file(b)?),
        None => first,
    })
}

/// MD5 of a regular file's bytes, read in pieces (a FIFO or a device is
/// refused before reading), hex.
pub fn md5_file(path: &Path) -> std::io::Result<String> {
    use std::io::Read;
    crate::files::regular_file(path)?;
    let mut file = std::fs::File::open(path)?;
    let mut hasher = Md5::new();
    let mut buffer = vec![0u8; 1 << 20];
    loop {
        let n = file.read(&mut buffer)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
    }
    Ok(hasher.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The key of the case of the surface `name` (its files' [`content_of`],
/// read as `spec` says) under `setup` at `value` (the mean pressure, Pa, or
/// the approach, m): MD5 of the name, of the content and of every parameter
/// that changes the answer.
pub fn case_key(setup: &CaseSetup, name: &str, content: &str, spec: &SurfaceSpec, value: f64) -> String {
    let o = &spec.overrides;
    let bits = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{:016x}", x.to_bits()));
    let text = format!(
        "asperity-case-2\n{}\n{}\n{} {} {} {} {}\n{} {} {}\n{} {} {} {} {}\n{}",
        name,
        content,
        bits(o.pixel_size),
        bits(o.size.map(|v| v.0)),
        bits(o.size.map(|v| v.1)),
        bits(o.height_scale),
        bits(o.height_unit),
        spec.page,
        spec.level.name(),
        spec.holes.name(),
        bits(Some(setup.material.modulus)),
        bits(setup.material.pmax),
        setup.periodic(),
        bits(Some(setup.options.tol)),
        setup.options.max_iter,
        bits(Some(value))
    );
    // The default restart, channel and control add nothing, so keys of
    // earlier runs stay valid.
    let text = match setup.control {
        Control::Load => text,
        Control::Approach => format!("{text}\ncontrol approach"),
    };
    // A row with the resolution check holds more than one without.
    let text = if setup.check_resolution { format!("{text}\ncheck resolution") } else { text };
    // So does a row with stresses, which depend on their depths and body.
    let text = match &setup.stress {
        None => text,
        Some(r) => {
            let depths = match &r.depths {
                Depths::Auto => "auto".to_string(),
                Depths::Given(d) => d.iter().map(|&z| bits(Some(z))).collect::<Vec<_>>().join(" "),
            };
            format!("{text}\nstress {depths} nu {} yield {}", bits(Some(r.nu)), bits(r.yield_strength))
        }
    };
    let text = match setup.options.restart {
        Restart::Never => text,
        other => format!("{text}\nrestart {}", other.name()),
    };
    let text = match &spec.channel {
        None => text,
        Some(c) => format!("{text}\nchannel {c}"),
    };
    Md5::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}
