//! The batch manifest (TOML) and the plan it expands to.
//!
//! ```toml
//! maps = false          # true: maps of every case under OUTDIR/maps/<surface>/<load>/
//! map_size = 1024       # longer side of each map (px, 16 to 8192); default: the grid scaled by a whole factor
//! check_resolution = false  # true: every case again at half the resolution (area_fraction_half, ...)
//! stress = ["0.5um", "1um"] # or "auto": stresses below the surface (max_von_mises_pa, ...)
//! stress_body = 1       # whose stresses, with e1, nu1, e2, nu2 (with modulus: [material] nu)
//! [material]            # modulus (and nu for stress), or e1, nu1, e2, nu2; pmax, or yield_strength
//! modulus = "100GPa"
//! pmax = "3GPa"
//! [solver]              # periodic = false, tol = 1e-8, max_iter = 5000, restart = "never", warm_start = true
//! periodic = false
//! [loads]               # pressures = [...], or from / to / count (log-spaced), or
//! pressures = ["10MPa", "100MPa", "1GPa"]  # approaches = ["50nm", ...] (displacement control)
//! [[surface]]           # path (or glob), second, name, pixel_size, size, height_scale,
//! path = "scans/a.tiff" # height_unit, page, channel (a name or an index), level, holes
//! pixel_size = "0.39um"
//! ```
//!
//! `maps`, `map_size`, `check_resolution`, `stress` and `stress_body` are the keys outside the tables, so they come before the first
//! of them (in TOML a key after `[loads]` belongs to `[loads]`). Unknown
//! keys are errors naming the key and its line; relative paths are taken
//! from the manifest's folder.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};

use super::patterns::{self, is_pattern};
use crate::io::Overrides;
use crate::prepare::SurfaceSpec;
use crate::settings;
use crate::settings::Setting;
use crate::setup::{CaseSetup, Given, SetupError};
use crate::solver::{Control, Restart};
use crate::stress::Depths;
use crate::surface::{HolePolicy, Level};
use crate::units::{Dimension, Meaning, UnitError, length_unit_factor, parse_plausible};

/// Errors in reading a manifest.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file could not be read.
    #[error("{}: {problem}", path.display())]
    Io {
        /// The manifest.
        path: PathBuf,
        /// Why (in the message, not a `source()`: printed once).
        problem: std::io::Error,
    },
    /// TOML syntax, an unknown key, a bad value (with its line).
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The manifest.
        path: PathBuf,
        /// What and where.
        message: String,
    },
}

/// A quantity in the manifest: a string with a unit (`"100GPa"`), or a bare
/// number taken as SI where it is plausible for what the key stands for
/// (`MEANINGS[M]`): `modulus = 100` is an error, as `--modulus 100` is.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Quantity<const M: usize>(f64);

/// What each kind of quantity key stands for (the index is `Quantity`'s `M`).
const MEANINGS: [Meaning; 9] = [
    Meaning::CONTACT_MODULUS,
    Meaning::YOUNGS_MODULUS,
    Meaning::PRESSURE,
    Meaning::YIELD_PRESSURE,
    Meaning::YIELD_STRENGTH,
    Meaning::PIXEL_SIZE,
    Meaning::HEIGHT_SCALE,
    Meaning::APPROACH,
    Meaning::DEPTH,
];
const SCAN_SIDE: usize = 9;

impl<const M: usize> Quantity<M> {
    fn meaning() -> Meaning {
        MEANINGS.get(M).copied().unwrap_or(Meaning::SCAN_SIZE)
    }
}

impl<'de, const M: usize> Deserialize<'de> for Quantity<M> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V<const M: usize>;
        impl<const M: usize> V<M> {
            /// A TOML number: the same check as the command line's, worded
            /// for TOML (the unit goes inside a string).
            fn number<E: de::Error>(v: f64) -> Result<Quantity<M>, E> {
                let text = v.to_string();
                match parse_plausible(&text, Quantity::<M>::meaning()) {
                    Ok(v) => Ok(Quantity(v)),
                    Err(UnitError::Implausible { meaning, dimension, suggested, .. }) => {
                        let si = dimension.si_unit();
                        Err(E::custom(format!(
                            "{text} {si} is not a plausible {meaning}; write \"{text}{suggested}\", or \"{text}{si}\" if you mean it"
                        )))
                    }
                    Err(e) => Err(E::custom(e)),
                }
            }
        }
        impl<const M: usize> Visitor<'_> for V<M> {
            type Value = Quantity<M>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                let meaning = Quantity::<M>::meaning();
                let example = if meaning.dimension == Dimension::Length { "\"0.39um\"" } else { "\"3GPa\"" };
                write!(f, "a {} such as {example}", meaning.name)
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
                V::<M>::number(v)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                V::<M>::number(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                V::<M>::number(v as f64)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                parse_plausible(v, Quantity::<M>::meaning()).map(Quantity).map_err(E::custom)
            }
        }
        d.deserialize_any(V::<M>)
    }
}

type ContactModulus = Quantity<0>;
type YoungsModulus = Quantity<1>;
type Pressure = Quantity<2>;
type YieldPressure = Quantity<3>;
type YieldStrength = Quantity<4>;
type PixelSize = Quantity<5>;
type HeightScale = Quantity<6>;
type Approach = Quantity<7>;
type Depth = Quantity<8>;
type ScanSide = Quantity<SCAN_SIDE>;

/// `stress = "auto"` or `stress = ["0.5um", ...]`.
#[derive(Debug)]
enum RawDepths {
    Auto,
    Given(Vec<Depth>),
}

impl<'de> Deserialize<'de> for RawDepths {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawDepths;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("\"auto\" or a list of depths such as [\"0.5um\", \"1um\"]")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                if v == "auto" { Ok(RawDepths::Auto) } else { Err(E::invalid_value(de::Unexpected::Str(v), &self)) }
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut list = Vec::new();
                while let Some(depth) = seq.next_element::<Depth>()? {
                    list.push(depth);
                }
                Ok(RawDepths::Given(list))
            }
        }
        d.deserialize_any(V)
    }
}

/// A channel in the manifest: its name (`"ZSensor"`) or its index (`2`).
#[derive(Clone, Debug, PartialEq)]
struct ChannelName(String);

impl<'de> Deserialize<'de> for ChannelName {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ChannelName;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a channel name such as \"ZSensor\" or an index from 0")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(ChannelName(v.to_string()))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                if v < 0 {
                    return Err(E::custom(format!("channel index {v} is negative")));
                }
                Ok(ChannelName(v.to_string()))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                Ok(ChannelName(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawManifest {
    /// Write the maps of every case under `OUTDIR/maps/<surface>/<load>/`.
    maps: Option<bool>,
    /// Longer side of each map (px).
    map_size: Option<i64>,
    /// Solve every case again at half the resolution.
    check_resolution: Option<bool>,
    /// Depths of the stresses below the surface.
    stress: Option<RawDepths>,
    /// Whose stresses (1 or 2).
    stress_body: Option<u8>,
    material: RawMaterial,
    #[serde(default)]
    solver: RawSolver,
    loads: RawLoads,
    surface: Vec<toml::Spanned<RawSurface>>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    modulus: Option<ContactModulus>,
    e1: Option<YoungsModulus>,
    nu1: Option<f64>,
    e2: Option<YoungsModulus>,
    nu2: Option<f64>,
    /// Poisson's ratio of the body whose stresses `stress` asks for, with
    /// `modulus`.
    nu: Option<f64>,
    pmax: Option<YieldPressure>,
    yield_strength: Option<YieldStrength>,
}

#[derive(Deserialize, Debug, Default)]
#[serde(deny_unknown_fields)]
struct RawSolver {
    periodic: Option<bool>,
    tol: Option<f64>,
    max_iter: Option<usize>,
    restart: Option<String>,
    warm_start: Option<bool>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawRange {
    from: Pressure,
    to: Pressure,
    count: usize,
}

/// `pressures = ["10MPa", ...]` or `pressures = { from = ..., to = ..., count = ... }`.
#[derive(Debug)]
enum RawPressures {
    List(Vec<Pressure>),
    Range(RawRange),
}

// Written by hand rather than `#[serde(untagged)]`, whose error for a bad
// element ("did not match any variant") hides the element's own message.
impl<'de> Deserialize<'de> for RawPressures {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawPressures;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a list of pressures such as [\"10MPa\", \"1GPa\"] or { from = ..., to = ..., count = ... }",
                )
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut list = Vec::new();
                while let Some(p) = seq.next_element::<Pressure>()? {
                    list.push(p);
                }
                Ok(RawPressures::List(list))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, map: A) -> Result<Self::Value, A::Error> {
                RawRange::deserialize(de::value::MapAccessDeserializer::new(map)).map(RawPressures::Range)
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawLoads {
    pressures: Option<RawPressures>,
    approaches: Option<Vec<Approach>>,
    from: Option<Pressure>,
    to: Option<Pressure>,
    count: Option<usize>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct RawSurface {
    path: String,
    second: Option<String>,
    name: Option<String>,
    pixel_size: Option<PixelSize>,
    size: Option<[ScanSide; 2]>,
    height_scale: Option<HeightScale>,
    height_unit: Option<String>,
    page: Option<usize>,
    channel: Option<ChannelName>,
    level: Option<String>,
    holes: Option<String>,
}

/// One surface of a batch: what to read, and its name in the results.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedSurface {
    /// Name in the results: `name`, else the path as written (or as a glob
    /// expanded it), relative to the manifest's folder.
    pub name: String,
    /// Name of the second body's map, if any.
    pub second_name: Option<String>,
    /// What to read and how.
    pub spec: SurfaceSpec,
    /// MD5 of the first map's bytes (and of the second's), hex.
    pub content: String,
    /// Why the surface cannot be solved (a missing file, a pattern that
    /// matches nothing): it fails alone, the others are solved.
    pub problem: Option<String>,
    /// Line of its `[[surface]]` entry in the manifest.
    pub line: usize,
}

/// A manifest expanded: every surface, every load, the same material and
/// solver options for all.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The manifest file.
    pub manifest: PathBuf,
    /// How every case is solved: the material, the half-space, the solver
    /// options, the stresses, the loads (increasing, each once) or
    /// approaches.
    pub setup: CaseSetup,
    /// Surfaces in manifest order (globs expanded and sorted).
    pub surfaces: Vec<PlannedSurface>,
    /// Write the maps of every case.
    pub maps: bool,
    /// Longer side of each map (px); `None`: the grid scaled by a whole
    /// factor.
    pub map_size: Option<u32>,
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

/// A set-up's error in a manifest's words: a setting named by its table and
/// key (`[material] pmax`, `[solver] tol`, `[loads] pressure`), an error of
/// the material's table under `[material]`.
fn setup_message(e: &SetupError) -> String {
    let keyed = |s: Setting| {
        let table = match s {
            Setting::Modulus
            | Setting::E1
            | Setting::Nu1
            | Setting::E2
            | Setting::Nu2
            | Setting::Pmax
            | Setting::YieldStrength
            | Setting::Nu => "[material] ",
            Setting::Tol | Setting::MaxIter => "[solver] ",
            Setting::Pressure | Setting::Approach => "[loads] ",
            Setting::Stress | Setting::StressBody | Setting::Threads => "",
        };
        format!("{table}{}", s.name())
    };
    match e {
        SetupError::Stiffness | SetupError::BothYields | SetupError::Material(_) => {
            format!("[material]: {}", e.words(&|s| s.name().to_string()))
        }
        SetupError::Value(v) => v.named(keyed(v.setting)),
        // Several settings: by their keys, `nu` with its table (alone it
        // would not say whose).
        other => other.words(&|s| if s == Setting::Nu { keyed(s) } else { s.name().to_string() }),
    }
}

/// True for a path, below a results folder, that a batch writes: its maps,
/// curves and plots, its records and its lock.
fn written_by_a_batch(inside: &Path) -> bool {
    let mut parts = inside.components();
    let first = parts.next().map(|c| c.as_os_str().to_string_lossy().to_string()).unwrap_or_default();
    let in_folder = parts.next().is_some();
    if in_folder {
        return matches!(first.as_str(), "maps" | "curves" | "plots");
    }
    matches!(
        first.as_str(),
        "results.jsonl" | "results.csv" | "failed.csv" | super::sink::DAMAGED_LINES | ".asperity-lock"
    )
}

/// The most loads a manifest may list or generate.
const MAX_LOADS: usize = 100_000;

/// A TOML error on one line: `line 7, column 1: unknown field ...`.
fn toml_message(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim_end().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}

impl Plan {
    /// Reads and expands the manifest at `path`.
    pub fn from_file(path: &Path) -> Result<Plan, ManifestError> {
        Plan::from_file_skipping(path, None)
    }

    /// Reads and expands the manifest at `path`; patterns skip the files
    /// under `results` (the batch's own output folder, whose maps a pattern
    /// such as `**/*.tiff` would otherwise pick up).
    pub fn from_file_skipping(path: &Path, results: Option<&Path>) -> Result<Plan, ManifestError> {
        crate::files::regular_file(path).map_err(|problem| ManifestError::Io { path: path.to_path_buf(), problem })?;
        let text =
            std::fs::read_to_string(path).map_err(|problem| ManifestError::Io { path: path.to_path_buf(), problem })?;
        Plan::from_str_skipping(&text, path, results)
    }

    /// Expands manifest `text`; `path` names it in errors and gives the
    /// folder of relative paths.
    pub fn from_str(text: &str, path: &Path) -> Result<Plan, ManifestError> {
        Plan::from_str_skipping(text, path, None)
    }

    /// [`Plan::from_str`], patterns skipping the files under `results`.
    pub fn from_str_skipping(text: &str, path: &Path, results: Option<&Path>) -> Result<Plan, ManifestError> {
        let invalid = |message: String| ManifestError::Invalid { path: path.to_path_buf(), message };
        let raw: RawManifest = toml::from_str(text).map_err(|e| invalid(toml_message(text, &e)))?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();

        let map_size = match raw.map_size {
            Some(n) => Some(crate::export::maps::check_map_size(n).map_err(|e| invalid(format!("map_size {e}")))?),
            None => None,
        };

        let restart = match &raw.solver.restart {
            Some(r) => Some(r.parse::<Restart>().map_err(|e| invalid(format!("[solver] restart: {e}")))?),
            None => None,
        };

        let range = |from: f64, to: f64, count: usize| -> Result<Vec<f64>, ManifestError> {
            if count > MAX_LOADS {
                return Err(invalid(format!("[loads] count = {count}: at most {MAX_LOADS} loads")));
            }
            if count == 0 || !(from > 0.0 && to >= from && to.is_finite()) {
                return Err(invalid(format!(
                    "[loads] needs 0 < from <= to and count >= 1, got from {from} Pa, to {to} Pa, count {count}"
                )));
            }
            Ok((0..count)
                .map(|k| if count == 1 { from } else { from * (to / from).powf(k as f64 / (count - 1) as f64) })
                .collect())
        };
        let l = &raw.loads;
        let (control, pressures) = match (&l.pressures, l.from, l.to, l.count, &l.approaches) {
            (Some(RawPressures::List(v)), None, None, None, None) => (Control::Load, v.iter().map(|q| q.0).collect()),
            (Some(RawPressures::Range(r)), None, None, None, None) => {
                (Control::Load, range(r.from.0, r.to.0, r.count)?)
            }
            (None, Some(f), Some(t), Some(c), None) => (Control::Load, range(f.0, t.0, c)?),
            (None, None, None, None, Some(w)) => (Control::Approach, w.iter().map(|q| q.0).collect()),
            _ => {
                return Err(invalid(
                    "[loads] needs pressures = [...], or from, to and count, or approaches = [...]: one of them".into(),
                ));
            }
        };
        let what = match control {
            Control::Load => "pressure",
            Control::Approach => "approach",
        };
        if pressures.is_empty() {
            return Err(invalid(format!("[loads] lists no {what}")));
        }
        if pressures.len() > MAX_LOADS {
            return Err(invalid(format!("[loads] lists {} {what} values: at most {MAX_LOADS}", pressures.len())));
        }
        let depths = match &raw.stress {
            None => None,
            Some(RawDepths::Auto) => Some(Depths::Auto),
            Some(RawDepths::Given(list)) if list.is_empty() => return Err(invalid("stress lists no depth".into())),
            Some(RawDepths::Given(list)) => {
                if let Some(d) = list.iter().find(|d| d.0 <= 0.0) {
                    return Err(invalid(format!("stress: the depth {} m is not below the surface", d.0)));
                }
                Some(Depths::Given(list.iter().map(|d| d.0).collect()))
            }
        };
        let m = &raw.material;
        let mut setup = CaseSetup::new(Given {
            modulus: m.modulus.map(|q| q.0),
            e1: m.e1.map(|q| q.0),
            nu1: m.nu1,
            e2: m.e2.map(|q| q.0),
            nu2: m.nu2,
            pmax: m.pmax.map(|q| q.0),
            yield_strength: m.yield_strength.map(|q| q.0),
            stress: depths,
            nu: m.nu,
            stress_body: raw.stress_body,
            periodic: raw.solver.periodic.unwrap_or(false),
            tol: raw.solver.tol,
            max_iter: raw.solver.max_iter,
            restart,
            control,
            values: pressures,
            warm_start: raw.solver.warm_start.unwrap_or(true),
            check_resolution: raw.check_resolution.unwrap_or(false),
        })
        .map_err(|e| invalid(setup_message(&e)))?;
        setup.values.sort_by(f64::total_cmp);
        setup.values.dedup();
        let boundary = setup.boundary;

        if raw.surface.is_empty() {
            return Err(invalid("no [[surface]] entry".into()));
        }
        let mut surfaces = Vec::new();
        let mut seen: HashMap<String, usize> = HashMap::new();
        // Patterns never pick up what a batch writes into its results
        // folder (its maps, curves, plots and records), even when that
        // folder is the manifest's own (`-o .` beside the scans).
        let skipped = results.and_then(|r| r.canonicalize().ok());
        let outside_results = |p: &Path| match (&skipped, p.canonicalize()) {
            (Some(r), Ok(p)) => match p.strip_prefix(r) {
                Ok(inside) => !written_by_a_batch(inside),
                Err(_) => true,
            },
            _ => true,
        };
        for entry in &raw.surface {
            let line = line_of(text, entry.span().start);
            let s = entry.get_ref();
            let at = |m: String| invalid(format!("[[surface]] at line {line}: {m}"));
            let level = match &s.level {
                Some(l) => l.parse::<Level>().map_err(at)?,
                None => settings::default_level(boundary),
            };
            let holes = match &s.holes {
                Some(h) => h.parse::<HolePolicy>().map_err(at)?,
                None => HolePolicy::Fill,
            };
            let height_unit = match &s.height_unit {
                Some(u) => Some(length_unit_factor(u).ok_or_else(|| at(format!("'{u}' is not a length unit")))?),
                None => None,
            };
            let overrides = Overrides {
                pixel_size: s.pixel_size.map(|q| q.0),
                size: s.size.map(|[w, h]| (w.0, h.0)),
                height_scale: s.height_scale.map(|q| q.0),
                height_unit,
            };
            let mut unlisted = Vec::new();
            let paths: Vec<(String, PathBuf)> = if is_pattern(&s.path) {
                let found = patterns::expand(&base, &s.path, &|p| !outside_results(p))
                    .map_err(|e| at(format!("bad pattern '{}': {e}", s.path)))?;
                unlisted = found.unlisted;
                found.files.into_iter().map(|p| (patterns::file_name(&p, &base), p)).collect()
            } else {
                vec![(s.path.clone(), base.join(&s.path))]
            };
            // A pattern that matches nothing fails alone, as a surface of its own.
            let nothing = paths.is_empty();
            let paths = if nothing { vec![(s.path.clone(), base.join(&s.path))] } else { paths };
            if s.name.is_some() && paths.len() > 1 {
                return Err(at(format!("name is given but pattern '{}' matches {} files", s.path, paths.len())));
            }
            let second = s.second.as_ref().map(|p| base.join(p));
            for (shown, file) in paths {
                let mut problem = nothing.then(|| format!("pattern '{}' (line {line}) matches no file", s.path));
                let mut content = |f: &Path| match crate::record::md5_file(f) {
                    Ok(sum) => sum,
                    Err(e) => {
                        problem.get_or_insert_with(|| format!("{}: {e}", f.display()));
                        String::new()
                    }
                };
                let content_a = if nothing { String::new() } else { content(&file) };
                let content_b = second.as_ref().map(|b| content(b));
                let name = s.name.clone().unwrap_or(shown);
                if let Some(first) = seen.insert(name.clone(), line) {
                    return Err(at(format!(
                        "duplicate surface '{name}' (also at line {first}); give each entry its own name"
                    )));
                }
                surfaces.push(PlannedSurface {
                    name,
                    second_name: s.second.clone(),
                    spec: SurfaceSpec {
                        path: file,
                        second: second.clone(),
                        overrides,
                        page: s.page.unwrap_or(0),
                        channel: s.channel.as_ref().map(|c| c.0.clone()),
                        level,
                        holes,
                        force: false,
                    },
                    content: match content_b {
                        Some(b) => format!("{content_a}+{b}"),
                        None => content_a,
                    },
                    problem,
                    line,
                });
            }
            // A folder the pattern reaches into but cannot list fails as a
            // surface of its own, so that no file under it goes unsaid.
            for (dir, why) in unlisted {
                let name = format!("{}/", patterns::file_name(&dir, &base));
                if seen.insert(name.clone(), line).is_some() {
                    continue;
                }
                surfaces.push(PlannedSurface {
                    name,
                    second_name: None,
                    spec: SurfaceSpec {
                        path: dir.clone(),
                        second: None,
                        overrides,
                        page: 0,
                        channel: None,
                        level,
                        holes,
                        force: false,
                    },
                    content: String::new(),
                    problem: Some(format!(
                        "pattern '{}' (line {line}): the folder {} cannot be listed: {why}",
                        s.path,
                        dir.display()
                    )),
                    line,
                });
            }
        }
        Ok(Plan { manifest: path.to_path_buf(), setup, surfaces, maps: raw.maps.unwrap_or(false), map_size })
    }

    /// The keys of every case of the plan.
    pub fn case_keys(&self) -> std::collections::HashSet<String> {
        self.surfaces.iter().flat_map(|s| self.setup.values.iter().map(|&p| self.case_key(s, p))).collect()
    }

    /// The key of the case (surface `s`, pressure or approach)
    /// ([`crate::record::case_key`]).
    pub fn case_key(&self, s: &PlannedSurface, pressure: f64) -> String {
        crate::record::case_key(&self.setup, &s.name, &s.content, &s.spec, pressure)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_files(names: &[&str]) -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        for n in names {
            let p = dir.path().join(n);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, format!("1 2\n3 4 # {n}\n").replace(" # ", "\n# ")).unwrap();
        }
        dir
    }

    fn plan(dir: &Path, text: &str) -> Result<Plan, ManifestError> {
        Plan::from_str(text, &dir.join("m.toml"))
    }

    const BASE: &str =
        "[material]\nmodulus = \"100GPa\"\npmax = \"3GPa\"\n[loads]\npressures = [\"1GPa\", \"10MPa\"]\n";

    #[test]
    fn approaches_make_a_displacement_controlled_plan_with_keys_of_their_own() {
        let d = with_files(&["a.txt"]);
        let text = |loads: &str| {
            format!("[material]\nmodulus = \"100GPa\"\n[loads]\n{loads}\n[[surface]]\npath = \"a.txt\"\n")
        };
        let p = plan(d.path(), &text("approaches = [\"0.2um\", 5e-8]")).unwrap();
        assert_eq!((p.setup.control, p.setup.values.clone()), (Control::Approach, vec![5e-8, 2e-7]));
        // The same number as a load and as an approach: two cases.
        let load = plan(d.path(), &text("pressures = [\"1MPa\"]")).unwrap();
        assert_eq!(load.setup.control, Control::Load);
        assert_ne!(load.case_key(&load.surfaces[0], 5e-8), p.case_key(&p.surfaces[0], 5e-8));
        for (loads, needle) in [
            ("approaches = [0.1]", "0.1 m is not a plausible approach; write \"0.1um\""),
            ("approaches = [\"-5nm\"]", "[loads] approach must be positive"),
            ("approaches = []", "[loads] lists no approach"),
            ("approaches = [\"5nm\"]\npressures = [\"1MPa\"]", "one of them"),
        ] {
            let e = plan(d.path(), &text(loads)).unwrap_err().to_string();
            assert!(e.contains(needle), "{loads}: {e}");
        }
    }

    #[test]
    fn stress_takes_depths_or_auto_and_the_body_s_poisson_ratio_with_keys_of_its_own() {
        let d = with_files(&["a.txt"]);
        let text = |top: &str, material: &str| {
            format!(
                "{top}[material]\n{material}pmax = \"3GPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"a.txt\"\n"
            )
        };
        let given =
            plan(d.path(), &text("stress = [\"0.5um\", \"1um\"]\n", "modulus = \"100GPa\"\nnu = 0.3\n")).unwrap();
        let request = given.setup.stress.clone().unwrap();
        assert_eq!(request.depths, Depths::Given(vec![0.5e-6, 1e-6]));
        assert_eq!((request.nu, request.yield_strength), (0.3, Some(1e9)));
        let bodies = "e1 = \"200GPa\"\nnu1 = 0.3\ne2 = \"70GPa\"\nnu2 = 0.22\n";
        let second = plan(d.path(), &text("stress = \"auto\"\nstress_body = 2\n", bodies)).unwrap();
        assert_eq!(second.setup.stress.as_ref().map(|r| (&r.depths, r.nu)), Some((&Depths::Auto, 0.22)));
        let plain = plan(d.path(), &text("", "modulus = \"100GPa\"\n")).unwrap();
        let key = |p: &Plan| p.case_key(&p.surfaces[0], 1e7);
        assert_ne!(key(&given), key(&plain));
        assert!(plain.setup.stress.is_none());
        for (top, material, expected) in [
            ("stress = [\"1um\"]\n", "modulus = \"100GPa\"\n", "needs the Poisson's ratio of the body: [material] nu"),
            ("stress = [\"0um\"]\n", "modulus = \"100GPa\"\nnu = 0.3\n", "not below the surface"),
            ("stress = []\n", "modulus = \"100GPa\"\nnu = 0.3\n", "no depth"),
            ("stress = \"deep\"\n", "modulus = \"100GPa\"\nnu = 0.3\n", "\"auto\" or a list of depths"),
            ("stress = [\"1um\"]\n", "modulus = \"100GPa\"\nnu = 0.6\n", "must lie in (-1, 0.5], got 0.6"),
            ("stress = [\"1um\"]\nstress_body = 3\n", bodies, "the bodies are 1 and 2"),
            ("", "modulus = \"100GPa\"\nnu = 0.3\n", "go with stress"),
        ] {
            let e = plan(d.path(), &text(top, material)).unwrap_err().to_string();
            assert!(e.contains(expected), "{top} {material}: {e}");
        }
    }

    #[test]
    fn check_resolution_is_a_top_level_key_with_keys_of_its_own() {
        let d = with_files(&["a.txt"]);
        let body = format!("{BASE}[[surface]]\npath = \"a.txt\"\n");
        let checked = plan(d.path(), &format!("check_resolution = true\n{body}")).unwrap();
        let plain = plan(d.path(), &body).unwrap();
        assert!(checked.setup.check_resolution && !plain.setup.check_resolution);
        assert_ne!(checked.case_key(&checked.surfaces[0], 1e9), plain.case_key(&plain.surfaces[0], 1e9));
        let e = plan(d.path(), &format!("check_resolution = \"yes\"\n{body}")).unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("expected a boolean"), "{e}");
    }

    #[test]
    fn manifest_expands_to_a_plan() {
        let d = with_files(&["scans/a.txt", "scans/b.txt", "c.txt"]);
        let p = plan(d.path(), &format!("{BASE}[[surface]]\npath = \"scans/*.txt\"\npixel_size = \"0.5um\"\n[[surface]]\npath = \"c.txt\"\nlevel = \"none\"\n")).unwrap();
        assert_eq!((p.setup.material.modulus, p.setup.material.pmax), (100e9, Some(3e9)));
        assert_eq!(p.setup.values, vec![10e6, 1e9]);
        let names: Vec<&str> = p.surfaces.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, vec!["scans/a.txt", "scans/b.txt", "c.txt"]);
        assert_eq!(p.surfaces[0].spec.overrides.pixel_size, Some(0.5e-6));
        assert_eq!(p.surfaces[0].spec.level, Level::Plane);
        assert_eq!(p.surfaces[2].spec.level, Level::None);
        assert_eq!(p.surfaces[2].line, 9);
        assert!(p.setup.warm_start && !p.setup.periodic());
    }

    #[test]
    fn log_spaced_loads_and_materials_from_two_bodies() {
        let d = with_files(&["a.txt"]);
        let text = "[material]\ne1 = \"210GPa\"\nnu1 = 0.3\ne2 = \"210GPa\"\nnu2 = 0.3\nyield_strength = \"1GPa\"\n\
                    [loads]\nfrom = \"1MPa\"\nto = \"1GPa\"\ncount = 4\n[[surface]]\npath = \"a.txt\"\n";
        let p = plan(d.path(), text).unwrap();
        assert!((p.setup.material.modulus / (210e9 / 1.82) - 1.0).abs() < 1e-15);
        assert_eq!(p.setup.material.pmax, Some(3e9));
        let expect = [1e6, 1e7, 1e8, 1e9];
        assert!(p.setup.values.iter().zip(expect).all(|(a, b)| (a / b - 1.0).abs() < 1e-12), "{:?}", p.setup.values);
        let inline = "[material]\nmodulus = 1e11\n[loads]\npressures = { from = \"1MPa\", to = \"1GPa\", count = 4 }\n[[surface]]\npath = \"a.txt\"\n";
        assert_eq!(plan(d.path(), inline).unwrap().setup.values.len(), 4);
    }

    #[test]
    fn map_size_is_the_longer_side_of_the_maps_and_bounded() {
        let d = with_files(&["a.txt"]);
        let surface = "[[surface]]\npath = \"a.txt\"\n";
        assert_eq!(plan(d.path(), &format!("{BASE}{surface}")).unwrap().map_size, None);
        let p = plan(d.path(), &format!("maps = true\nmap_size = 800\n{BASE}{surface}")).unwrap();
        assert_eq!((p.maps, p.map_size), (true, Some(800)));
        for bad in ["8193", "15", "-1"] {
            let e = plan(d.path(), &format!("map_size = {bad}\n{BASE}{surface}")).unwrap_err().to_string();
            assert!(e.contains("map_size must be 16 to 8192 pixels") && e.contains(&format!("got {bad}")), "{e}");
        }
        let e = plan(d.path(), &format!("map_size = \"800px\"\n{BASE}{surface}")).unwrap_err().to_string();
        assert!(e.contains("line 1"), "{e}");
    }

    #[test]
    fn unknown_keys_name_the_key_and_line() {
        let d = with_files(&["a.txt"]);
        let e = plan(d.path(), &format!("{BASE}[[surface]]\npath = \"a.txt\"\npixelsize = \"1um\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("pixelsize") && e.contains("line 8"), "{e}");
        let e = plan(d.path(), &format!("[solver]\nperiodc = true\n{BASE}[[surface]]\npath = \"a.txt\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("periodc") && e.contains("line 2"), "{e}");
    }

    #[test]
    fn a_missing_file_or_an_empty_pattern_is_a_surface_that_fails_alone() {
        let d = with_files(&["a.txt"]);
        let text = format!(
            "{BASE}[[surface]]\npath = \"nope.txt\"\n[[surface]]\npath = \"*.tif\"\n[[surface]]\npath = \"a.txt\"\n"
        );
        let p = plan(d.path(), &text).unwrap();
        let problems: Vec<Option<&str>> = p.surfaces.iter().map(|s| s.problem.as_deref()).collect();
        assert!(problems[0].is_some_and(|m| m.contains("nope.txt")), "{problems:?}");
        assert!(problems[1].is_some_and(|m| m.contains("pattern '*.tif' (line 8) matches no file")), "{problems:?}");
        assert_eq!(problems[2], None);
    }

    #[test]
    fn load_counts_are_bounded_before_anything_is_allocated() {
        let d = with_files(&["a.txt"]);
        for count in ["18446744073709551615", "1000000000", "100001"] {
            let text = format!(
                "[material]\nmodulus = \"100GPa\"\n[loads]\nfrom = \"1MPa\"\nto = \"1GPa\"\ncount = {count}\n[[surface]]\npath = \"a.txt\"\n"
            );
            let e = plan(d.path(), &text).unwrap_err().to_string();
            assert!(e.contains("at most 100000 loads") || e.contains("count"), "{count}: {e}");
        }
    }

    #[test]
    fn patterns_skip_the_results_folder() {
        let d = with_files(&["a.txt", "out/maps/a.txt/10MPa/gap.txt"]);
        let path = d.path().join("m.toml");
        std::fs::write(&path, format!("{BASE}[[surface]]\npath = \"**/*.txt\"\n")).unwrap();
        let all = Plan::from_file(&path).unwrap();
        assert_eq!(all.surfaces.len(), 2);
        let p = Plan::from_file_skipping(&path, Some(&d.path().join("out"))).unwrap();
        let names: Vec<&str> = p.surfaces.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["a.txt"]);
    }

    #[test]
    fn bad_values_and_duplicates_are_errors() {
        let d = with_files(&["a.txt"]);
        let e = plan(d.path(), &format!("{BASE}[[surface]]\npath = \"a.txt\"\n[[surface]]\npath = \"a.txt\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("duplicate surface 'a.txt'") && e.contains("line 6"), "{e}");
        let e = plan(d.path(), &format!("{BASE}[[surface]]\npath = \"a.txt\"\npixel_size = \"3GPa\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown length unit"), "{e}");
        let e = plan(d.path(), "[material]\nmodulus = \"100GPa\"\npmax = \"1MPa\"\n[loads]\npressures = [\"10MPa\"]\n[[surface]]\npath = \"a.txt\"\n").unwrap_err().to_string();
        assert!(e.contains("exceeds p_max"), "{e}");
        let e = plan(d.path(), "[material]\nmodulus = \"100GPa\"\n[loads]\n[[surface]]\npath = \"a.txt\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[loads] needs"), "{e}");
        let e = plan(d.path(), "[material]\n[loads]\npressures = [1e6]\n[[surface]]\npath = \"a.txt\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("[material]: give modulus, or all of e1, nu1, e2 and nu2"), "{e}");
    }

    #[test]
    fn bare_numbers_are_si_only_where_plausible_and_unit_typos_read_like_the_cli() {
        let d = with_files(&["a.txt"]);
        let manifest = |material: &str, loads: &str, surface: &str| {
            format!("[material]\n{material}\n[loads]\n{loads}\n[[surface]]\npath = \"a.txt\"\n{surface}\n")
        };
        let error = |text: String| plan(d.path(), &text).unwrap_err().to_string();
        let e = error(manifest("modulus = 100", "pressures = [\"10MPa\"]", ""));
        assert!(e.contains("line 2, column 11: 100 Pa is not a plausible contact modulus; write \"100GPa\", or \"100Pa\" if you mean it"), "{e}");
        let e = error(manifest("modulus = \"100GPa\"", "pressures = [\"10MPA\"]", ""));
        assert!(
            e.contains("line 4, column 14: '10MPA': unknown pressure unit 'MPA' (use Pa, kPa, MPa, GPa or TPa)"),
            "{e}"
        );
        let e = error(manifest("modulus = \"100GPa\"", "pressures = { from = \"1MPa\", to = 10, count = 3 }", ""));
        assert!(e.contains("10 Pa is not a plausible mean pressure"), "{e}");
        let e = error(manifest("modulus = \"100GPa\"", "pressures = [\"10MPa\"]", "pixel_size = 39"));
        assert!(e.contains("39 m is not a plausible pixel size; write \"39um\""), "{e}");
        let e = error(manifest("e1 = 200\nnu1 = 0.3\ne2 = \"70GPa\"\nnu2 = 0.3", "pressures = [\"10MPa\"]", ""));
        assert!(e.contains("not a plausible Young's modulus"), "{e}");
        // Plausible bare numbers and anything with a unit are taken as written.
        let p = plan(
            d.path(),
            &manifest("modulus = 1e11\npmax = \"20kPa\"", "pressures = [1e3, \"5Pa\"]", "pixel_size = 1e-6"),
        )
        .unwrap();
        assert_eq!(p.setup.values, vec![5.0, 1e3]);
    }

    #[test]
    fn case_keys_change_with_content_and_parameters() {
        let d = with_files(&["a.txt", "b.txt"]);
        let p =
            plan(d.path(), &format!("{BASE}[[surface]]\npath = \"a.txt\"\n[[surface]]\npath = \"b.txt\"\n")).unwrap();
        let (a, b) = (&p.surfaces[0], &p.surfaces[1]);
        assert_ne!(p.case_key(a, 10e6), p.case_key(b, 10e6));
        assert_ne!(p.case_key(a, 10e6), p.case_key(a, 1e9));
        assert_eq!(p.case_key(a, 10e6), p.case_key(a, 10e6));
        let mut q = p.clone();
        q.setup.material.pmax = None;
        assert_ne!(q.case_key(a, 10e6), p.case_key(a, 10e6));
        let mut r = p.clone();
        r.setup.options.restart = crate::solver::Restart::OnEntry;
        assert_ne!(r.case_key(a, 10e6), p.case_key(a, 10e6));
    }

    #[test]
    fn restart_is_read_and_checked() {
        let d = with_files(&["a.txt"]);
        let p =
            plan(d.path(), &format!("[solver]\nrestart = \"entry\"\n{BASE}[[surface]]\npath = \"a.txt\"\n")).unwrap();
        assert_eq!(p.setup.options.restart, crate::solver::Restart::OnEntry);
        let e = plan(d.path(), &format!("[solver]\nrestart = \"sometimes\"\n{BASE}[[surface]]\npath = \"a.txt\"\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("[solver] restart: unknown restart 'sometimes' (never or entry)"), "{e}");
    }

    #[test]
    fn channel_is_a_name_or_an_index_and_changes_the_case_key() {
        let d = with_files(&["a.txt"]);
        let entry = |channel: &str| format!("{BASE}[[surface]]\npath = \"a.txt\"\n{channel}");
        let none = plan(d.path(), &entry("")).unwrap();
        let named = plan(d.path(), &entry("channel = \"ZSensor\"\n")).unwrap();
        let index = plan(d.path(), &entry("channel = 2\n")).unwrap();
        assert_eq!(none.surfaces[0].spec.channel, None);
        assert_eq!(named.surfaces[0].spec.channel.as_deref(), Some("ZSensor"));
        assert_eq!(index.surfaces[0].spec.channel.as_deref(), Some("2"));
        let key = |p: &Plan| p.case_key(&p.surfaces[0], 10e6);
        assert_ne!(key(&none), key(&named));
        assert_ne!(key(&named), key(&index));
        let e = plan(d.path(), &entry("channel = -1\n")).unwrap_err().to_string();
        assert!(e.contains("channel index -1 is negative"), "{e}");
    }
}
