//! Pictures and data out: maps of a solution (PNG with colour scales, float
//! TIFF in SI units) and load-area plots (SVG and PNG). Export reads
//! solutions; it never looks into the solver.

pub mod canvas;
pub mod maps;
pub mod plots;
pub mod scale;

use std::path::{Path, PathBuf};

use crate::elastic::Grid;
use crate::io::{Quantity, write_atomically, write_float_tiff_annotated};
use crate::solver::ContactSolution;
use maps::{FieldStyle, contact_map, field_map};
use plots::{Axis, Plot, Series, palette};
use scale::{Colormap, si};

/// An error writing pictures or maps, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {problem}", path.display())]
pub struct ExportError {
    /// The file or folder.
    pub path: PathBuf,
    /// Why (in the message, not a `source()`: printed once).
    pub problem: std::io::Error,
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    write_atomically(path, bytes).map_err(|problem| ExportError { path: path.to_path_buf(), problem })
}

fn tiff_bytes(values: &ndarray::Array2<f64>, grid: Grid, quantity: Quantity, s: &ContactSolution) -> Vec<u8> {
    let notes = [
        ("asperity_converged", s.converged.to_string()),
        ("asperity_iterations", s.iterations.to_string()),
        ("asperity_error", format!("{:e}", s.error)),
        ("asperity_residual", format!("{:e}", s.residuals.max())),
    ];
    let mut buf = std::io::Cursor::new(Vec::new());
    write_float_tiff_annotated(&mut buf, values, Some((grid.dx, grid.dy)), quantity, &notes).expect("TIFF into memory");
    buf.into_inner()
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
}

impl CaseLabel {
    fn line(&self) -> String {
        let cap = self.pmax.map_or("elastic".to_string(), |c| format!("p_max = {}", si(c, "Pa", " ")));
        format!("p = {} (W = {}), {cap}", si(self.mean_pressure, "Pa", " "), si(self.load, "N", " "))
    }
}

/// The title lines of a solution's pictures: a non-converged case says so,
/// with its error and residual, on every picture.
fn titles(what: &str, label: &CaseLabel, s: &ContactSolution) -> Vec<String> {
    let mut t = vec![format!("{what}: {}", label.surface), label.line()];
    if !s.converged {
        t.push(format!(
            "NOT CONVERGED: error {:.1e} after {} iterations, residual {:.1e}",
            s.error,
            s.iterations,
            s.residuals.max()
        ));
    }
    t
}

/// The folder name of a load: `100MPa`, `31.62MPa`.
pub fn load_folder(mean_pressure: f64) -> String {
    si(mean_pressure, "Pa", "").replace('µ', "u")
}

/// The folders of the loads `pressures`, one per distinct load: their
/// [`load_folder`] names, with as many more digits as it takes for distinct
/// loads to get distinct names (`10MPa` and `10.0001MPa`).
pub fn load_folders(pressures: &[f64]) -> Vec<String> {
    for significant in 4..=17 {
        let names: Vec<String> =
            pressures.iter().map(|&p| scale::si_digits(p, "Pa", "", significant).replace('µ', "u")).collect();
        let distinct = pressures
            .iter()
            .enumerate()
            .all(|(i, &p)| pressures[..i].iter().zip(&names[..i]).all(|(&q, n)| q == p || *n != names[i]));
        if distinct {
            return names;
        }
    }
    // Seventeen digits tell every two doubles apart.
    pressures.iter().map(|p| format!("{p:e}Pa")).collect()
}

/// The files [`write_case_maps`] writes for one case.
pub const CASE_MAP_FILES: [&str; 5] = ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff"];

/// True when every map of a case is in `dir`.
pub fn case_maps_exist(dir: &Path) -> bool {
    CASE_MAP_FILES.iter().all(|f| dir.join(f).is_file())
}

/// Writes the maps of one case into `dir` (created if needed):
/// `pressure.png`, `contact.png`, `gap.png` and the data `pressure.tiff`
/// (Pa), `gap.tiff` (m; negative on plastic nodes, NaN on points kept out of
/// contact), float32 with the pixel size stored.
pub fn write_case_maps(dir: &Path, s: &ContactSolution, grid: Grid, label: &CaseLabel) -> Result<(), ExportError> {
    std::fs::create_dir_all(dir).map_err(|problem| ExportError { path: dir.to_path_buf(), problem })?;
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
        },
    );
    write(&dir.join("pressure.png"), &pressure.canvas.png())?;
    let contact = contact_map(&s.pressure, s.pmax, Some(&undefined), grid.dx, &{
        let mut t = titles("contact", label, s);
        t.insert(2, format!("area {:.4}, plastic {:.4} of the contact", s.area_fraction(), s.plastic_fraction()));
        t
    });
    write(&dir.join("contact.png"), &contact.canvas.png())?;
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
        },
    );
    write(&dir.join("gap.png"), &gap.canvas.png())?;
    write(&dir.join("pressure.tiff"), &tiff_bytes(&s.pressure, grid, Quantity::Pressure, s))?;
    write(&dir.join("gap.tiff"), &tiff_bytes(&s.gap, grid, Quantity::Gap, s))?;
    Ok(())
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

fn curve_plot(title: String, curves: &[(&str, Vec<&CurvePoint>)]) -> Plot {
    let mut series = Vec::new();
    let failed: Vec<(f64, f64)> = curves
        .iter()
        .flat_map(|(_, c)| c.iter().filter(|p| !p.converged).map(|p| (p.mean_pressure, p.area_fraction)))
        .collect();
    for (k, (name, points)) in curves.iter().enumerate() {
        let colour = palette(k);
        series.push(Series {
            label: format!("{name}: area"),
            points: points.iter().map(|p| (p.mean_pressure, p.area_fraction)).collect(),
            colour,
            dashed: false,
            markers: true,
        });
        if points.iter().any(|p| p.plastic_fraction > 0.0) {
            series.push(Series {
                label: format!("{name}: plastic"),
                points: points.iter().map(|p| (p.mean_pressure, p.plastic_fraction)).collect(),
                colour,
                dashed: true,
                markers: false,
            });
        }
    }
    if !failed.is_empty() {
        // Red markers, one run per point, on the cases that did not converge.
        series.push(Series {
            label: "not converged".into(),
            points: failed.into_iter().flat_map(|p| [p, (f64::NAN, f64::NAN)]).collect(),
            colour: [200, 0, 0],
            dashed: false,
            markers: true,
        });
    }
    Plot {
        title,
        x: Axis {
            label: "mean nominal pressure W / (Lx Ly) (Pa)".into(),
            unit: Some("Pa".into()),
            log: true,
            range: None,
        },
        y: Axis { label: "area fraction |A|/|D|, plastic fraction |P|/|A|".into(), unit: None, log: true, range: None },
        series,
    }
}

/// Writes `dir/area.svg`, `dir/area.png` (every surface: area fraction,
/// solid, and plastic fraction, dashed, against the mean pressure, log-log)
/// and `dir/<name>.png` for each surface, `name` from `file_name`.
pub fn write_load_area_plots(
    dir: &Path,
    points: &[CurvePoint],
    file_name: impl Fn(&str) -> String,
) -> Result<(), ExportError> {
    std::fs::create_dir_all(dir).map_err(|problem| ExportError { path: dir.to_path_buf(), problem })?;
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
    fn titles_of_a_case_that_did_not_converge_say_so_with_error_and_residual() {
        use crate::elastic::{Boundary, Grid};
        use crate::solver::{InitialPressure, Solver, SolverOptions};
        let grid = Grid { nx: 16, ny: 16, dx: 1e-6, dy: 1e-6 };
        let h = crate::surface::synthetic::paraboloid(16, 16, 1e-6, 1e-6, 1e-4);
        let mut solver = Solver::new(h.view(), grid, 1e11, Boundary::NonPeriodic).unwrap();
        let label = CaseLabel { surface: "s".into(), mean_pressure: 1e7, load: 1e7 * 2.56e-10, pmax: None };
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
