//! Pictures and data out: maps of a solution (PNG or SVG with colour
//! scales, float TIFF in SI units) and load-area plots (SVG and PNG).
//! Export reads solutions; it never looks into the solver.

pub mod canvas;
pub mod maps;
pub mod plots;
mod record;
pub mod scale;

use std::path::{Path, PathBuf};

use crate::elastic::Boundary;
use crate::elastic::Grid;
use crate::io::{Quantity, write_atomically, write_float_tiff_annotated};
use crate::solver::{ContactSolution, Control};
use crate::stress::{Section, SectionVisitor, StressError, StressPlane, StressRequest, StressSummary};
use maps::{FieldStyle, contact_map, field_map};
use plots::{Axis, Panel, Plot, Series, Unit, palette};
use scale::{Colormap, si};

pub use record::{CASE_RECORD, MapsAsked, case_maps_done, map_key, write_case_record};

/// An error writing pictures or maps, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct ExportError {
    /// The file or folder.
    pub path: PathBuf,
    /// Why (in the message, not a `source()`: printed once).
    pub problem: std::io::Error,
}

fn create_folder(dir: &Path) -> Result<(), ExportError> {
    std::fs::create_dir_all(dir).map_err(|problem| ExportError { path: dir.to_path_buf(), problem })
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    write_atomically(path, bytes).map_err(|problem| ExportError { path: path.to_path_buf(), problem })
}

/// Writes the PNG `png` of a case's map, with the case's key when it has one.
fn write_png(path: &Path, png: Vec<u8>, label: &CaseLabel) -> Result<(), ExportError> {
    match &label.key {
        Some(key) => write(path, &record::png_with_key(png, key)),
        None => write(path, &png),
    }
}

fn tiff_bytes(
    values: &ndarray::Array2<f64>,
    grid: Grid,
    quantity: Quantity,
    s: &ContactSolution,
    label: &CaseLabel,
) -> Vec<u8> {
    let mut notes = vec![
        ("asperity_converged", s.converged.to_string()),
        ("asperity_iterations", s.iterations.to_string()),
        ("asperity_error", format!("{:e}", s.error)),
        ("asperity_residual", format!("{:e}", s.residuals.max())),
    ];
    notes.extend(label.key.as_deref().map(record::tiff_note));
    let mut buf = std::io::Cursor::new(Vec::new());
    write_float_tiff_annotated(&mut buf, values, Some((grid.dx, grid.dy)), quantity, &notes).expect("TIFF into memory");
    buf.into_inner()
}

/// The formats asperity draws pictures in, named by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PictureFormat {
    /// `.png`.
    Png,
    /// `.svg`.
    Svg,
}

impl PictureFormat {
    /// The format that `path`'s extension names (`.png` or `.svg`, in any
    /// case), or what is wrong, worded to follow the file's name.
    pub fn of(path: &Path) -> Result<PictureFormat, String> {
        let extension = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("png") => Ok(PictureFormat::Png),
            Some("svg") => Ok(PictureFormat::Svg),
            Some(other) => Err(format!(".{other} is not a format asperity draws: name the picture .png or .svg")),
            None => Err("no extension to name the format: name the picture .png or .svg".into()),
        }
    }
}

/// What the titles of a case's pictures say.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseLabel {
    /// Surface name.
    pub surface: String,
    /// Mean nominal pressure (Pa).
    pub mean_pressure: f64,
    /// Load (N).
    pub load: f64,
    /// Yield pressure (Pa), if capped.
    pub pmax: Option<f64>,
    /// The case key of a batch's case, recorded in every map drawn for it
    /// (see [`case_maps_done`]); `None` for maps of no batch.
    pub key: Option<String>,
}

impl CaseLabel {
    fn line(&self) -> String {
        format!("p = {} (W = {}), {}", si(self.mean_pressure, "Pa", " "), si(self.load, "N", " "), self.cap())
    }

    /// `p_max = 3 GPa`, or `elastic`.
    fn cap(&self) -> String {
        self.pmax.map_or("elastic".to_string(), |c| format!("p_max = {}", si(c, "Pa", " ")))
    }
}

/// The title lines of a solution's pictures: a non-converged case says so,
/// with its error and residual, on every picture.
fn titles(what: &str, label: &CaseLabel, s: &ContactSolution) -> Vec<String> {
    let mut t = vec![format!("{what}: {}", label.surface), label.line()];
    t.extend(not_converged(s));
    t
}

/// The title line of a case that did not converge: its error, iterations and
/// residual.
fn not_converged(s: &ContactSolution) -> Option<String> {
    (!s.converged).then(|| {
        format!(
            "NOT CONVERGED: error {:.1e} after {} iterations, residual {:.1e}",
            s.error,
            s.iterations,
            s.residuals.max()
        )
    })
}

/// The folder name of a load: `100MPa`, `31.62MPa`.
pub fn load_folder(mean_pressure: f64) -> String {
    si(mean_pressure, "Pa", "").replace('µ', "u")
}

/// The folders of the loads `pressures`, one per distinct load: their
/// [`load_folder`] names, with as many more digits as it takes for distinct
/// loads to get distinct names (`10MPa` and `10.0001MPa`).
pub fn load_folders(pressures: &[f64]) -> Vec<String> {
    distinct_folders(pressures, "Pa", "")
}

/// The folders of the rigid approaches `approaches` (m) of a
/// displacement-controlled solve, as [`load_folders`]: `approach-100nm`.
pub fn approach_folders(approaches: &[f64]) -> Vec<String> {
    distinct_folders(approaches, "m", "approach-")
}

/// The folders of the cases of a curve: [`load_folders`] of the mean
/// pressures (Pa) under load control, [`approach_folders`] of the
/// approaches (m) under displacement control.
pub fn case_folders(control: Control, values: &[f64]) -> Vec<String> {
    match control {
        Control::Load => load_folders(values),
        Control::Approach => approach_folders(values),
    }
}

/// What a case imposes, in words for messages: `100.000 MPa` (a mean
/// pressure, Pa) or `approach 50.000 nm` (m).
pub fn imposed_text(control: Control, value: f64) -> String {
    match control {
        Control::Load => crate::units::format_pressure(value),
        Control::Approach => format!("approach {}", crate::units::format_length(value)),
    }
}

/// `prefix` and each value in `unit` with SI prefixes, with as many digits
/// as it takes for distinct values to get distinct names.
fn distinct_folders(values: &[f64], unit: &str, prefix: &str) -> Vec<String> {
    for significant in 4..=17 {
        let names: Vec<String> = values
            .iter()
            .map(|&v| format!("{prefix}{}", scale::si_digits(v, unit, "", significant).replace('µ', "u")))
            .collect();
        let distinct = values
            .iter()
            .enumerate()
            .all(|(i, &p)| values[..i].iter().zip(&names[..i]).all(|(&q, n)| q == p || *n != names[i]));
        if distinct {
            return names;
        }
    }
    // Seventeen digits tell every two doubles apart.
    values.iter().map(|v| format!("{prefix}{v:e}{unit}")).collect()
}

/// The files [`write_case_maps`] writes for one case.
pub const CASE_MAP_FILES: [&str; 6] =
    ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff", "displacement.tiff"];

/// The files [`write_case_maps`] writes for a profile.
pub const PROFILE_FILES: [&str; 4] = ["profile.png", "profile.svg", "pressure.tiff", "gap.tiff"];

/// Writes the maps of one case into `dir` (created if needed):
/// `pressure.png`, `contact.png`, `gap.png` and the data `pressure.tiff`
/// (Pa), `gap.tiff` (m; negative on plastic nodes, NaN on points kept out of
/// contact), float32 with the pixel size stored. `map_size` is the longer
/// side of the drawn maps (px, checked by [`maps::check_map_size`]); `None`
/// scales the grid by a whole factor ([`maps::geometry`]).
pub fn write_case_maps(
    dir: &Path,
    s: &ContactSolution,
    grid: Grid,
    label: &CaseLabel,
    map_size: Option<u32>,
) -> Result<(), ExportError> {
    create_folder(dir)?;
    if grid.is_profile() {
        return write_profile_plots(dir, s, grid, label);
    }
    let undefined = s.gap.mapv(f64::is_nan);
    let pressure = field_map(
        &s.pressure,
        grid.dx,
        &FieldStyle {
            colormap: Colormap::Inferno,
            range: Some((0.0, label.pmax.unwrap_or_else(|| s.max_pressure()).max(f64::MIN_POSITIVE))),
            log: false,
            unit: "Pa".into(),
            title: titles("pressure", label, s),
            map_size,
        },
    );
    write_png(&dir.join("pressure.png"), pressure.png(), label)?;
    let mut contact_title = titles("contact", label, s);
    contact_title
        .insert(2, format!("area {:.4}, plastic {:.4} of the contact", s.area_fraction(), s.plastic_fraction()));
    let contact = contact_map(&s.pressure, s.pmax, Some(&undefined), grid.dx, &contact_title, map_size);
    write_png(&dir.join("contact.png"), contact.png(), label)?;
    let open = s.gap.mapv(|g| if g.is_nan() { g } else { g.max(0.0) });
    let gap = field_map(
        &open,
        grid.dx,
        &FieldStyle {
            colormap: Colormap::Viridis,
            range: None,
            log: false,
            unit: "m".into(),
            title: titles("gap", label, s),
            map_size,
        },
    );
    write_png(&dir.join("gap.png"), gap.png(), label)?;
    write(&dir.join("pressure.tiff"), &tiff_bytes(&s.pressure, grid, Quantity::Pressure, s, label))?;
    write(&dir.join("gap.tiff"), &tiff_bytes(&s.gap, grid, Quantity::Gap, s, label))?;
    write(&dir.join("displacement.tiff"), &tiff_bytes(&s.deflection, grid, Quantity::Displacement, s, label))?;
    Ok(())
}

/// The case `s` of a profile drawn along it into `dir`: `profile.svg` and
/// `profile.png`, the pressure (Pa) in the upper panel and the gap (m, the
/// open gap, 0 on contact) in the lower one, against x; and the data as
/// `pressure.tiff` and `gap.tiff` (one row).
fn write_profile_plots(dir: &Path, s: &ContactSolution, grid: Grid, label: &CaseLabel) -> Result<(), ExportError> {
    let along = |values: ndarray::ArrayView1<f64>| -> Vec<(f64, f64)> {
        values.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(j, &v)| (j as f64 * grid.dx, v)).collect()
    };
    let line = |label: &str, points, k| Series {
        label: label.into(),
        points,
        colour: palette(k),
        dashed: false,
        markers: false,
    };
    let axis = |quantity: &str, unit: &str| Axis {
        quantity: quantity.into(),
        unit: Unit::Prefixed(unit.into()),
        log: false,
        range: None,
    };
    let open = s.gap.row(0).mapv(|g| if g.is_nan() { g } else { g.max(0.0) });
    // One title line: the load per unit length in place of a map's load.
    let per_length = si(label.mean_pressure * grid.size().0, "N", " ");
    let mut title =
        format!("{}: p = {}, W = {per_length}/m, {}", label.surface, si(label.mean_pressure, "Pa", " "), label.cap());
    if let Some(line) = not_converged(s) {
        title = format!("{title}; {line}");
    }
    let plot = Plot {
        title,
        x: axis("x", "m"),
        panels: vec![
            Panel {
                y: axis("pressure", "Pa"),
                series: vec![line("pressure", along(s.pressure.row(0)), 0)],
                height: plots::PANEL_HEIGHT,
            },
            Panel {
                y: axis("gap", "m"),
                series: vec![line("gap", along(open.view()), 1)],
                height: plots::PANEL_HEIGHT,
            },
        ],
    };
    let svg = plots::to_svg(&plot);
    let svg = match &label.key {
        Some(key) => record::svg_with_key(svg, key),
        None => svg,
    };
    write(&dir.join("profile.svg"), svg.as_bytes())?;
    write_png(&dir.join("profile.png"), plots::to_canvas(&plot).png(), label)?;
    write(&dir.join("pressure.tiff"), &tiff_bytes(&s.pressure, grid, Quantity::Pressure, s, label))?;
    write(&dir.join("gap.tiff"), &tiff_bytes(&s.gap, grid, Quantity::Gap, s, label))
}

/// A von Mises stress field (Pa) on square cells of `cell` (m), coloured
/// from 0 to its `largest` value.
fn von_mises_picture(
    values: &ndarray::Array2<f64>,
    cell: f64,
    largest: f64,
    title: Vec<String>,
    map_size: Option<u32>,
) -> maps::MapPicture {
    let style = FieldStyle {
        colormap: Colormap::Inferno,
        range: Some((0.0, largest.max(f64::MIN_POSITIVE))),
        log: false,
        unit: "Pa".into(),
        title,
        map_size,
    };
    field_map(values, cell, &style)
}

/// The file stem of the von Mises map at `depth` (m): `von-mises-500nm`.
pub fn von_mises_stem(depth: f64) -> String {
    format!("von-mises-{}", si(depth, "m", "").replace('µ', "u"))
}

/// The von Mises stress on one plane below a case, to draw.
pub struct VonMisesPlane<'a> {
    /// Depth of the plane (m).
    pub depth: f64,
    /// The von Mises stress (Pa), of the grid's shape.
    pub values: &'a ndarray::Array2<f64>,
    /// The yield strength it is read against (Pa), named in the title.
    pub yield_strength: Option<f64>,
}

/// Writes the von Mises stress of `plane` below the case `s` into `dir`:
/// `von-mises-<depth>.png` (a map with its colour bar and scale bar) and
/// `von-mises-<depth>.tiff` (float32, Pa).
pub fn write_von_mises_map(
    dir: &Path,
    plane: &VonMisesPlane,
    s: &ContactSolution,
    grid: Grid,
    label: &CaseLabel,
    map_size: Option<u32>,
) -> Result<(), ExportError> {
    let (depth, von_mises, yield_strength) = (plane.depth, plane.values, plane.yield_strength);
    create_folder(dir)?;
    let mut title = titles(&format!("von Mises stress at depth {}", si(depth, "m", " ")), label, s);
    let largest = von_mises.iter().fold(0.0f64, |m, &v| m.max(v));
    title.insert(
        2,
        match yield_strength {
            Some(y) => format!("largest {}, yield strength {}", si(largest, "Pa", " "), si(y, "Pa", " ")),
            None => format!("largest {}", si(largest, "Pa", " ")),
        },
    );
    let picture = von_mises_picture(von_mises, grid.dx, largest, title, map_size);
    let stem = von_mises_stem(depth);
    write_png(&dir.join(format!("{stem}.png")), picture.png(), label)?;
    write(&dir.join(format!("{stem}.tiff")), &tiff_bytes(von_mises, grid, Quantity::Pressure, s, label))
}

/// The most cells along each side of a vertical section's picture values.
const SECTION_CELLS: f64 = 2048.0;

/// Writes `von-mises-section.png` into `dir`: the von Mises stress of
/// `section` (Pa) below the case `s`, around grid column `column` (the
/// largest stress), depth growing downwards to the deepest row. The
/// picture's cells are square, the smaller of the pixel size and the depth
/// step, each showing the nearest node and depth, so that the scale bar
/// holds both ways (at most [`SECTION_CELLS`] a side); the window is four
/// times the depth wide, or the scan.
pub fn write_von_mises_section(
    dir: &Path,
    section: &Section,
    column: usize,
    s: &ContactSolution,
    grid: Grid,
    label: &CaseLabel,
    map_size: Option<u32>,
) -> Result<(), ExportError> {
    create_folder(dir)?;
    let deepest = section.depths.iter().fold(0.0f64, |m, &d| m.max(d));
    let step = deepest / section.depths.len().max(1) as f64;
    let width_m = (4.0 * deepest).min(grid.nx as f64 * grid.dx);
    // At most SECTION_CELLS cells each way: a picture of at most 8192
    // pixels shows no more, and a depth of metres below a scan of
    // micrometres would otherwise ask for more cells than memory holds.
    let cell = grid.dx.min(step).max(deepest.max(width_m) / SECTION_CELLS);
    let (columns, rows) = (((width_m / cell).round() as usize).max(1), ((deepest / cell).round() as usize).max(1));
    let left = column as f64 * grid.dx - 0.5 * width_m;
    let left = left.clamp(0.0, ((grid.nx as f64 - 1.0) * grid.dx - width_m).max(0.0));
    let nearest_depth = |z: f64| {
        (0..section.depths.len())
            .min_by(|&a, &b| (section.depths[a] - z).abs().total_cmp(&(section.depths[b] - z).abs()))
            .unwrap_or(0)
    };
    let picture_values = ndarray::Array2::from_shape_fn((rows, columns), |(r, c)| {
        let z = (r as f64 + 0.5) * cell;
        let x = left + (c as f64 + 0.5) * cell;
        let j = ((x / grid.dx).round() as usize).min(grid.nx - 1);
        section.von_mises[[nearest_depth(z), j]]
    });
    let largest = section.von_mises.iter().fold(0.0f64, |m, &v| m.max(v));
    let mut title = titles("von Mises stress, vertical section", label, s);
    title.insert(
        2,
        format!(
            "through y = {}, x from {} to {}, depth 0 to {} downwards; largest {}",
            si(section.row as f64 * grid.dy, "m", " "),
            si(left, "m", " "),
            si(left + width_m, "m", " "),
            si(deepest, "m", " "),
            si(largest, "Pa", " ")
        ),
    );
    let picture = von_mises_picture(&picture_values, cell, largest, title, map_size);
    write_png(&dir.join("von-mises-section.png"), picture.png(), label)
}

/// An error computing or drawing the stresses below a case.
#[derive(Debug, thiserror::Error)]
pub enum StressMapsError {
    /// The stresses could not be computed.
    #[error(transparent)]
    Stress(#[from] StressError),
    /// A map could not be written.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// Where and how the stress maps of a case are drawn.
pub struct StressMaps<'a> {
    /// The case's folder.
    pub dir: &'a Path,
    /// Its label.
    pub label: &'a CaseLabel,
    /// Longer side of each map (px).
    pub map_size: Option<u32>,
}

/// The stresses below the case `s` (solved on `grid` with `boundary`) that
/// `request` asks for ([`crate::stress::below_case`]): their summary and
/// the depths sampled (m). With `maps`, each plane drawn as it comes
/// ([`write_von_mises_map`]) and the vertical section through the largest
/// stress ([`write_von_mises_section`]).
pub fn stresses_below(
    request: &StressRequest,
    s: &ContactSolution,
    grid: Grid,
    boundary: Boundary,
    maps: Option<&StressMaps>,
) -> Result<(StressSummary, Vec<f64>), StressMapsError> {
    let draw_plane = |plane: &StressPlane, von_mises: &ndarray::Array2<f64>| -> Result<(), StressMapsError> {
        if let Some(m) = maps {
            let picture =
                VonMisesPlane { depth: plane.depth, values: von_mises, yield_strength: request.yield_strength };
            write_von_mises_map(m.dir, &picture, s, grid, m.label, m.map_size)?;
        }
        Ok(())
    };
    let mut draw_section = |section: &Section, column: usize| -> Result<(), StressMapsError> {
        if let Some(m) = maps {
            write_von_mises_section(m.dir, section, column, s, grid, m.label, m.map_size)?;
        }
        Ok(())
    };
    let section: Option<&mut SectionVisitor<StressMapsError>> =
        if maps.is_some() { Some(&mut draw_section) } else { None };
    crate::stress::below_case(request, &s.pressure, grid, boundary, draw_plane, section)
}

/// One point of a load-area curve.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    /// Surface name.
    pub surface: String,
    /// Mean nominal pressure (Pa).
    pub mean_pressure: f64,
    /// `|A| / |D|`.
    pub area_fraction: f64,
    /// `|P| / |A|`.
    pub plastic_fraction: f64,
    /// The solve converged (plots ring the points that did not).
    pub converged: bool,
}

/// Height of the area panel of a load-area plot with a plastic panel (px).
const AREA_PANEL_HEIGHT: i32 = 300;
/// Height of the plastic panel (px): room for its rotated axis title.
const PLASTIC_PANEL_HEIGHT: i32 = 180;

/// The load-area plot: the area fraction against the mean pressure, log-log,
/// and, when any contact has yielded, the plastic fraction in a second panel
/// below on a linear axis from 0 to 1, over the same pressure axis. A panel
/// of its own rather than a right-hand axis: with several surfaces the two
/// families of lines would cross on one frame, and each line would have to be
/// matched to its axis by its dash; stacked, each is read against its own
/// ticks and both against the same pressures.
fn curve_plot(title: String, curves: &[(&str, Vec<&CurvePoint>)]) -> Plot {
    let (mut area, mut plastic) = (Vec::new(), Vec::new());
    for (k, (name, points)) in curves.iter().enumerate() {
        let colour = palette(k);
        area.push(Series {
            label: format!("{name}: area"),
            points: points.iter().map(|p| (p.mean_pressure, p.area_fraction)).collect(),
            colour,
            dashed: false,
            markers: true,
        });
        if points.iter().any(|p| p.plastic_fraction > 0.0) {
            plastic.push(Series {
                label: format!("{name}: plastic"),
                points: points.iter().map(|p| (p.mean_pressure, p.plastic_fraction)).collect(),
                colour,
                dashed: true,
                markers: true,
            });
        }
    }
    // Red markers, one run per point, on the cases that did not converge.
    let not_converged = |value: fn(&CurvePoint) -> f64| -> Option<Series> {
        let points: Vec<(f64, f64)> = curves
            .iter()
            .flat_map(|(_, c)| c.iter().filter(|p| !p.converged))
            .flat_map(|p| [(p.mean_pressure, value(p)), (f64::NAN, f64::NAN)])
            .collect();
        (!points.is_empty()).then(|| Series {
            label: "not converged".into(),
            points,
            colour: [200, 0, 0],
            dashed: false,
            markers: true,
        })
    };
    area.extend(not_converged(|p| p.area_fraction));
    let area_axis = Axis { quantity: "area fraction |A|/|D|".into(), unit: Unit::None, log: true, range: None };
    let mut panels = vec![Panel { y: area_axis, series: area, height: plots::PANEL_HEIGHT }];
    if !plastic.is_empty() {
        plastic.extend(not_converged(|p| p.plastic_fraction));
        panels[0].height = AREA_PANEL_HEIGHT;
        panels.push(Panel {
            y: Axis {
                quantity: "plastic fraction |P|/|A|".into(),
                unit: Unit::None,
                log: false,
                range: Some((0.0, 1.0)),
            },
            series: plastic,
            height: PLASTIC_PANEL_HEIGHT,
        });
    }
    Plot {
        title,
        x: Axis {
            quantity: "mean nominal pressure W / (Lx Ly)".into(),
            unit: Unit::Prefixed("Pa".into()),
            log: true,
            range: None,
        },
        panels,
    }
}

/// Writes `dir/area.svg`, `dir/area.png` (every surface: the area fraction
/// against the mean pressure, log-log, and below it the plastic fraction on
/// a linear axis from 0 to 1, dashed) and `dir/<name>.png` for each surface,
/// `name` from `file_name`.
pub fn write_load_area_plots(
    dir: &Path,
    points: &[CurvePoint],
    file_name: impl Fn(&str) -> String,
) -> Result<(), ExportError> {
    create_folder(dir)?;
    let mut names: Vec<&str> = points.iter().map(|p| p.surface.as_str()).collect();
    names.dedup();
    names.sort();
    names.dedup();
    let curves: Vec<(&str, Vec<&CurvePoint>)> = names
        .iter()
        .map(|n| {
            let mut c: Vec<&CurvePoint> = points.iter().filter(|p| p.surface == *n).collect();
            c.sort_by(|a, b| a.mean_pressure.total_cmp(&b.mean_pressure));
            (*n, c)
        })
        .collect();
    let all = curve_plot("real contact area against load".into(), &curves);
    write(&dir.join("area.svg"), plots::to_svg(&all).as_bytes())?;
    write(&dir.join("area.png"), &plots::to_canvas(&all).png())?;
    for (name, c) in &curves {
        let one = curve_plot(format!("real contact area against load: {name}"), &[(name, c.clone())]);
        write(&dir.join(format!("{}.png", file_name(name))), &plots::to_canvas(&one).png())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(surface: &str, mean_pressure: f64, area_fraction: f64, plastic_fraction: f64) -> CurvePoint {
        CurvePoint { surface: surface.into(), mean_pressure, area_fraction, plastic_fraction, converged: true }
    }

    #[test]
    fn the_plastic_fraction_has_its_own_linear_panel_from_0_to_1() {
        let a = [point("a", 1e7, 0.01, 0.0), point("a", 1e8, 0.1, 0.5), point("a", 1e9, 0.6, 0.97)];
        let b = [point("b", 1e7, 0.02, 0.0), point("b", 1e9, 0.7, 0.0)];
        let plot = curve_plot("t".into(), &[("a", a.iter().collect()), ("b", b.iter().collect())]);
        assert_eq!(plot.panels.len(), 2);
        let (area, plastic) = (&plot.panels[0], &plot.panels[1]);
        assert!(area.y.log && area.y.quantity.starts_with("area fraction"));
        assert_eq!(area.series.iter().map(|s| s.label.as_str()).collect::<Vec<_>>(), ["a: area", "b: area"]);
        assert!(!plastic.y.log && plastic.y.range == Some((0.0, 1.0)));
        assert!(plastic.y.quantity.starts_with("plastic fraction"));
        // b never yields: no plastic line of its own; nothing plastic is on the area's axis.
        assert_eq!(plastic.series.iter().map(|s| s.label.as_str()).collect::<Vec<_>>(), ["a: plastic"]);
        assert_eq!(plastic.series[0].points, vec![(1e7, 0.0), (1e8, 0.5), (1e9, 0.97)]);
        // Ticks in MPa and GPa, no unit in the pressure axis' title.
        assert_eq!(plot.x.title(), "mean nominal pressure W / (Lx Ly)");
        assert_eq!(plot.x.tick_label(1e8), "100 MPa");
        // Elastic curves only: one panel, of the full height.
        let elastic = curve_plot("t".into(), &[("b", b.iter().collect())]);
        assert_eq!(elastic.panels.len(), 1);
        assert_eq!(elastic.panels[0].height, plots::PANEL_HEIGHT);
    }

    #[test]
    fn picture_formats_come_from_the_extension_and_others_are_refused() {
        assert_eq!(PictureFormat::of(Path::new("a/r.png")), Ok(PictureFormat::Png));
        assert_eq!(PictureFormat::of(Path::new("R.SVG")), Ok(PictureFormat::Svg));
        for bad in ["r.jpg", "r.tif", "r", "png"] {
            let e = PictureFormat::of(Path::new(bad)).unwrap_err();
            assert!(e.contains(".png or .svg"), "{bad}: {e}");
        }
        assert!(PictureFormat::of(Path::new("r.jpg")).unwrap_err().starts_with(".jpg "));
    }

    #[test]
    fn load_folders_of_loads_that_round_alike_are_distinct() {
        assert_eq!(load_folders(&[1e7, 1e8]), ["10MPa", "100MPa"]);
        assert_eq!(load_folders(&[1e7, 10.0001e6, 1e7]), ["10MPa", "10.0001MPa", "10MPa"]);
        // Two neighbouring floats: 10^7.5 Pa and the next one up.
        let close = [10f64.powf(7.5), 10f64.powf(7.5).next_up()];
        let names = load_folders(&close);
        assert_ne!(names[0], names[1], "{names:?}");
    }

    #[test]
    fn load_folders_are_short_and_safe() {
        assert_eq!(load_folder(1e8), "100MPa");
        assert_eq!(load_folder(31622776.6), "31.62MPa");
        assert_eq!(load_folder(5e-6), "5uPa");
    }

    #[test]
    fn a_profile_that_did_not_converge_says_so_in_its_plot_as_a_map_does() {
        use crate::elastic::{Boundary, Grid};
        use crate::solver::{InitialPressure, Solver, SolverOptions};
        let grid = Grid { nx: 64, ny: 1, dx: 1e-6, dy: 1e-6 };
        let h = ndarray::Array2::from_shape_fn((1, 64), |(_, j)| -((j as f64 - 31.5) * 1e-6).powi(2) / 2e-4);
        let mut solver = Solver::new(h.view(), grid, 1e11, Boundary::NonPeriodic).unwrap();
        let label = CaseLabel { surface: "s".into(), mean_pressure: 1e7, load: 0.0, pmax: None, key: None };
        let dir = tempfile::tempdir().unwrap();
        for (max_iter, flagged) in [(1, true), (5000, false)] {
            let options = SolverOptions { max_iter, ..Default::default() };
            let s = solver.solve(1e7, None, &options, InitialPressure::Uniform).unwrap();
            assert_eq!(s.converged, !flagged);
            write_case_maps(dir.path(), &s, grid, &label, None).unwrap();
            let svg = std::fs::read_to_string(dir.path().join("profile.svg")).unwrap();
            assert_eq!(svg.contains(&not_converged(&s).unwrap_or("NOT CONVERGED".into())), flagged);
            assert_eq!(svg.contains("after 1 iterations, residual"), flagged);
        }
    }

    #[test]
    fn titles_of_a_case_that_did_not_converge_say_so_with_error_and_residual() {
        use crate::elastic::{Boundary, Grid};
        use crate::solver::{InitialPressure, Solver, SolverOptions};
        let grid = Grid { nx: 16, ny: 16, dx: 1e-6, dy: 1e-6 };
        let h = crate::surface::synthetic::paraboloid(16, 16, 1e-6, 1e-6, 1e-4);
        let mut solver = Solver::new(h.view(), grid, 1e11, Boundary::NonPeriodic).unwrap();
        let label = CaseLabel { surface: "s".into(), mean_pressure: 1e7, load: 1e7 * 2.56e-10, pmax: None, key: None };
        for (max_iter, flagged) in [(1, true), (5000, false)] {
            let options = SolverOptions { max_iter, ..Default::default() };
            let s = solver.solve(1e7, None, &options, InitialPressure::Uniform).unwrap();
            assert_eq!(s.converged, !flagged);
            let t = titles("pressure", &label, &s);
            assert_eq!(
                t.iter().any(|l| l.starts_with("NOT CONVERGED: error") && l.contains("residual")),
                flagged,
                "{t:?}"
            );
        }
    }
}
