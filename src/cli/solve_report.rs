//! What `asperity solve` prints: a table, CSV rows or one JSON document.
//! Each case is printed as soon as it is solved (its table or CSV row, and
//! the warnings about it on stderr), so that what was printed stays when the
//! command is stopped; the end of the output (the table's sections below the
//! rows, the JSON document of every finished case) is printed at the end, or
//! when SIGINT or SIGTERM stops the command.

use std::io::Write;

use indicatif::ProgressBar;
use serde::Serialize;

use asperity::record::ResultRow;
use asperity::summary::CaseSummary;
use asperity::units::{format_length, format_pressure};

use super::count;

/// The JSON document of `asperity solve --json`: the case's set-up, then
/// `cases`, every finished case in the order the loads were given, each the
/// record a batch writes of it ([`ResultRow`]).
#[derive(Serialize)]
pub struct Report {
    /// The version of asperity that solved it.
    pub version: &'static str,
    pub surface: String,
    pub format: String,
    pub channel: String,
    pub second: Option<String>,
    pub second_format: Option<String>,
    pub nx: usize,
    pub ny: usize,
    pub pixel_size_m: [f64; 2],
    pub size_m: [f64; 2],
    pub pixel_size_source: String,
    pub height_scale_source: String,
    pub undefined_points: usize,
    pub levelling: String,
    pub holes: String,
    pub periodic: bool,
    pub modulus_pa: f64,
    pub materials: Option<Materials>,
    pub pmax_pa: Option<f64>,
    pub yield_strength_pa: Option<f64>,
    pub tol: f64,
    pub max_iter: usize,
    pub restart: &'static str,
    /// What the solves held fixed: `load` (--pressure) or `approach` (--approach).
    pub control: &'static str,
    /// Every case was solved again at half the resolution (--check-resolution).
    pub check_resolution: bool,
    /// The stresses below the surface (--stress), if asked for.
    pub stress: Option<StressReport>,
    pub setup_seconds: f64,
    /// The signal that stopped the command before every case was solved
    /// (`SIGINT`, `SIGTERM`), else null: `cases` then holds the finished ones.
    pub stopped_by: Option<&'static str>,
    pub cases: Vec<ResultRow>,
}

/// What `--stress` computed the stresses of.
#[derive(Serialize)]
pub struct StressReport {
    /// The body (1 or 2).
    pub body: u8,
    pub poisson_ratio: f64,
    /// The yield strength the yielded share is read against (Pa).
    pub yield_strength_pa: Option<f64>,
    /// `auto` or `given`.
    pub depths: &'static str,
    /// The depths of each case (m), in the order of `cases`.
    pub depths_m: Vec<Vec<f64>>,
}

/// The two bodies' elastic constants, when given instead of E*.
#[derive(Serialize)]
pub struct Materials {
    pub e1_pa: f64,
    pub nu1: f64,
    pub e2_pa: Option<f64>,
    pub nu2: f64,
}

/// How the cases are printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    Table,
    Csv,
    Json,
}

/// The output of one `solve`, printed as the cases are solved.
pub struct Printer {
    style: Style,
    /// The set-up; its `cases` are filled in at the end.
    report: Report,
    /// The cases, in the order the loads were given, as they are solved,
    /// with the stress depths of each.
    cases: Vec<Option<(ResultRow, Vec<f64>)>>,
    /// The tolerance, for the warning of a case that fell short of it.
    tol: f64,
    /// The progress line on stderr, suspended while a row is printed.
    progress: ProgressBar,
    started: bool,
    finished: bool,
}

impl Printer {
    /// A printer of `cases` cases of the set-up `report`.
    pub fn new(style: Style, report: Report, cases: usize, progress: ProgressBar) -> Printer {
        let tol = report.tol;
        Printer { style, report, cases: vec![None; cases], tol, progress, started: false, finished: false }
    }

    /// Case `k` (in the order given) is solved: prints its row and its
    /// warnings now.
    pub fn case(&mut self, k: usize, row: ResultRow, depths: Vec<f64>) {
        let (style, tol, first) = (self.style, self.tol, !self.started);
        self.started = true;
        let report = &self.report;
        self.progress.suspend(|| {
            match style {
                Style::Table if first => print_table_head(report, &row.case),
                Style::Csv if first => println!("{}", ResultRow::csv_header()),
                _ => {}
            }
            match style {
                Style::Table => print_table_row(&row.case),
                Style::Csv => println!("{}", row.csv_line()),
                Style::Json => {}
            }
            warn_case(&row.case, tol);
        });
        self.cases[k] = Some((row, depths));
    }

    /// Prints the end of the output for the cases solved so far (all of
    /// them, or those finished when `stopped_by` a signal), once.
    pub fn finish(&mut self, stopped_by: Option<&'static str>) -> std::io::Result<()> {
        if std::mem::replace(&mut self.finished, true) {
            return Ok(());
        }
        self.progress.finish_and_clear();
        let (cases, depths): (Vec<ResultRow>, Vec<Vec<f64>>) = self.cases.drain(..).flatten().unzip();
        self.report.cases = cases;
        self.report.stopped_by = stopped_by;
        if let Some(stress) = &mut self.report.stress {
            stress.depths_m = depths;
        }
        let mut out = std::io::stdout().lock();
        match self.style {
            Style::Json => {
                let text = serde_json::to_string_pretty(&self.report).map_err(std::io::Error::other)?;
                writeln!(out, "{text}")?;
            }
            Style::Table => print_table_foot(&mut out, &self.report)?,
            Style::Csv => {}
        }
        out.flush()
    }

    /// True when every case converged.
    pub fn all_converged(&self) -> bool {
        self.report.cases.iter().all(|c| c.case.converged)
    }
}

/// The warnings about one solved case, on stderr.
fn warn_case(c: &CaseSummary, tol: f64) {
    let at = format_pressure(c.mean_pressure_pa);
    for w in [c.edge_warning(), c.filled_contact_warning()].into_iter().flatten() {
        eprintln!("asperity: warning: at {at}: {}", asperity::printable::escaped(&w));
    }
    if let Some(why) = c.shortfall() {
        eprintln!("asperity: warning: at {at} the solve {why} (tolerance {tol:.1e})");
    }
}

/// The lines above the table's rows: the surface, the material and the
/// column heads (Sq and Sdq are the surface's, the same in every case).
fn print_table_head(r: &Report, first: &CaseSummary) {
    let shown = asperity::printable::escaped;
    let second = r.second.as_ref().map(|s| format!(" + {}", shown(s))).unwrap_or_default();
    println!(
        "surface   {}{second} ({}, channel '{}', {} x {} points, pixel {} x {})",
        shown(&r.surface),
        r.format,
        shown(&r.channel),
        r.nx,
        r.ny,
        format_length(r.pixel_size_m[0]),
        format_length(r.pixel_size_m[1])
    );
    println!(
        "          levelling {}, {} (holes: {})",
        r.levelling,
        count(r.undefined_points, "undefined point", "undefined points"),
        r.holes
    );
    println!("          Sq {}, Sdq {:.4} (levelled, defined points)", format_length(first.sq_m), first.sdq);
    println!(
        "material  E* = {}, p_max = {}; {} half-space",
        format_pressure(r.modulus_pa),
        r.pmax_pa.map_or("none (elastic)".to_string(), format_pressure),
        if r.periodic { "periodic" } else { "non-periodic (DC-FFT)" }
    );
    println!();
    println!(
        "{:>14} {:>13} {:>16} {:>9} {:>9} {:>13} {:>13} {:>13} {:>6} {:>5} {:>8}",
        "mean pressure",
        "area fraction",
        "plastic fraction",
        "contact",
        "plastic",
        "approach",
        "mean gap",
        "max pressure",
        "iter",
        "conv",
        "seconds"
    );
}

fn print_table_row(c: &CaseSummary) {
    println!(
        "{:>14} {:>13.6} {:>16.6} {:>9} {:>9} {:>13} {:>13} {:>13} {:>6} {:>5} {:>8.3}",
        format_pressure(c.mean_pressure_pa),
        c.area_fraction,
        c.plastic_fraction,
        c.contact_nodes,
        c.plastic_nodes,
        format_length(c.approach_m),
        format_length(c.mean_gap_m),
        format_pressure(c.max_pressure_pa),
        c.iterations,
        if c.converged { "yes" } else { "NO" },
        c.seconds
    );
}

/// The sections below the table's rows: the stresses and the resolution
/// check of each finished case, and a line when a signal stopped the run.
fn print_table_foot(out: &mut impl Write, r: &Report) -> std::io::Result<()> {
    if let Some(signal) = r.stopped_by {
        writeln!(out, "(stopped by {signal}: {} solved)", count(r.cases.len(), "case", "cases"))?;
    }
    if let Some(st) = r.stress.as_ref().filter(|_| !r.cases.is_empty()) {
        writeln!(out)?;
        let strength =
            st.yield_strength_pa.map_or(String::new(), |y| format!(", yield strength {}", format_pressure(y)));
        writeln!(out, "below the surface (body {}, Poisson's ratio {}{strength}):", st.body, st.poisson_ratio)?;
        for (c, depths) in r.cases.iter().map(|row| &row.case).zip(&st.depths_m) {
            let depths: Vec<String> = depths.iter().map(|&d| format_length(d)).collect();
            match (
                c.stress.max_von_mises_pa,
                c.stress.max_von_mises_depth_m,
                c.stress.max_von_mises_x_m,
                c.stress.max_von_mises_y_m,
            ) {
                (Some(vm), Some(z), Some(x), Some(y)) => writeln!(
                    out,
                    "{:>14} largest von Mises {} at depth {} (x {}, y {}), largest shear {}, {} above the yield \
                     strength; depths {}",
                    format_pressure(c.mean_pressure_pa),
                    format_pressure(vm),
                    format_length(z),
                    format_length(x),
                    format_length(y),
                    c.stress.max_shear_pa.map_or("-".into(), format_pressure),
                    c.stress.yielded_volume_fraction.map_or("-".into(), |f| format!("{:.3} %", 100.0 * f)),
                    depths.join(", ")
                )?,
                _ => writeln!(out, "{:>14} no stresses", format_pressure(c.mean_pressure_pa))?,
            }
        }
    }
    if r.check_resolution && !r.cases.is_empty() {
        writeln!(out)?;
        writeln!(
            out,
            "at half the resolution (every second point, pixel {}):",
            format_length(2.0 * r.pixel_size_m[0])
        )?;
        for c in r.cases.iter().map(|row| &row.case) {
            let percent = |change: Option<f64>| change.map_or("-".to_string(), |x| format!("{:+.1} %", 100.0 * x));
            match (c.area_fraction_half, c.plastic_fraction_half) {
                (Some(area), Some(plastic)) => writeln!(
                    out,
                    "{:>14} area fraction {area:.6} ({}), plastic fraction {plastic:.6} ({})",
                    format_pressure(c.mean_pressure_pa),
                    percent(c.area_fraction_half_change),
                    percent(c.plastic_fraction_half_change)
                )?,
                _ => writeln!(
                    out,
                    "{:>14} not checked: the solve at half the resolution did not converge",
                    format_pressure(c.mean_pressure_pa)
                )?,
            }
        }
    }
    Ok(())
}
