//! `asperity solve`: one surface (or the composite of two), one or more loads.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use asperity::contact::Contact;
use asperity::material::Stiffness;
use asperity::memory::check_contact;
use asperity::record::{ResultRow, case_key, content_of};
use asperity::settings::Setting;
use asperity::setup::{CaseSetup, Given};
use asperity::solver::{ContactSolution, Control, Restart, SolverOptions};
use asperity::summary::CaseSummary;
use asperity::surface::{HolePolicy, Level};
use asperity::units::{Meaning, format_length};

use asperity::export::{CaseLabel, StressMaps, case_folders, imposed_text, stresses_below, write_case_maps};
use asperity::prepare::{SurfaceSpec, prepare};
use asperity::stress::{Depths, check_request};

use super::input::{InputArgs, warn};
use super::solve_report::{Materials, Printer, Report, StressReport, Style};
use super::{Outcome, plausible, usage};

#[derive(Args, Debug)]
#[command(after_help = super::EXIT_CODES)]
#[command(group(clap::ArgGroup::new("loading").required(true).args(["pressures", "approaches"])))]
pub struct SolveArgs {
    /// Height map in any format asperity reads (detected from the content; `asperity info` lists
    /// a file's channels).
    pub surface: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
    /// Height map of the second body: the composite surface is the sum of both levelled maps.
    #[arg(long, value_name = "FILE")]
    pub second: Option<PathBuf>,
    /// Composite contact modulus E*, 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2, e.g. 100GPa.
    #[arg(long, value_name = "PA", value_parser = plausible(Meaning::CONTACT_MODULUS), allow_hyphen_values = true,
          required_unless_present_any = ["e1", "e2"])]
    pub modulus: Option<f64>,
    /// Young's modulus of body 1 (with --nu1, --e2, --nu2, instead of --modulus).
    #[arg(long, value_name = "PA", value_parser = plausible(Meaning::YOUNGS_MODULUS), allow_hyphen_values = true,
          requires_all = ["nu1", "e2", "nu2"], conflicts_with = "modulus")]
    pub e1: Option<f64>,
    /// Poisson's ratio of body 1.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub nu1: Option<f64>,
    /// Young's modulus of body 2 (`inf` for a rigid body).
    #[arg(long, value_name = "PA", value_parser = modulus_or_inf, allow_hyphen_values = true,
          requires_all = ["e1", "nu1", "nu2"], conflicts_with = "modulus")]
    pub e2: Option<f64>,
    /// Poisson's ratio of body 2.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub nu2: Option<f64>,
    /// Yield pressure p_max (about 3x the yield strength of the softer body); elastic without it.
    #[arg(long, value_name = "PA", value_parser = plausible(Meaning::YIELD_PRESSURE), allow_hyphen_values = true)]
    pub pmax: Option<f64>,
    /// Yield strength S of the softer body: p_max = 3 S (instead of --pmax).
    #[arg(long, value_name = "PA", value_parser = plausible(Meaning::YIELD_STRENGTH), allow_hyphen_values = true,
          conflicts_with = "pmax")]
    pub yield_strength: Option<f64>,
    /// Mean nominal pressure W / (Lx Ly); repeat for several loads (solved in increasing
    /// order with warm start, reported in the order given).
    #[arg(long = "pressure", value_name = "PA", value_parser = plausible(Meaning::PRESSURE),
          conflicts_with = "approaches", allow_hyphen_values = true)]
    pub pressures: Vec<f64>,
    /// Rigid approach instead of a load (displacement control; the load follows): the distance
    /// the flat moves in from first touching the highest point of the composite surface as
    /// solved (levelled, holes filled). Periodic: with the elastic deflection of zero mean, so
    /// that the approach of full contact is the mean separation. ContactMechanics' offset of the
    /// same contact is this approach minus the highest height, plus (periodic only) the mean of
    /// its displacement. Repeat for several (solved in increasing order with warm start, reported
    /// in the order given).
    #[arg(long = "approach", value_name = "LEN", value_parser = plausible(Meaning::APPROACH),
          allow_hyphen_values = true)]
    pub approaches: Vec<f64>,
    /// Periodic surface (Fourier kernel 2/(E*|q|)); default: non-periodic (DC-FFT).
    #[arg(long)]
    pub periodic: bool,
    /// Levelling before the solve: none, mean, plane or quadratic [default: plane; mean with --periodic,
    /// since removing a tilt breaks periodicity].
    #[arg(long, value_name = "MODE")]
    pub level: Option<Level>,
    /// Undefined points: fill (Laplace interpolation), low (never touch) or error.
    #[arg(long, value_name = "POLICY", default_value = "fill")]
    pub holes: HolePolicy,
    /// Accuracy goal on the relative pressure change per iteration (paper eq. 17).
    #[arg(long, value_name = "X", default_value = "1e-8")]
    pub tol: f64,
    /// Largest number of iterations per load.
    #[arg(long, value_name = "N", default_value_t = SolverOptions::default().max_iter)]
    pub max_iter: usize,
    /// When the conjugate direction restarts: never or entry (whenever a node enters
    /// the contact or leaves the cap, the paper's re-entry flag).
    #[arg(long, value_name = "WHEN", default_value = "never")]
    pub restart: Restart,
    /// No progress line on stderr (it is shown only on a terminal, once a solve has taken a second).
    #[arg(long)]
    pub quiet: bool,
    /// Print one JSON document on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Print the cases as CSV on stdout instead of a table: the header of a batch's
    /// results.csv, then one row per load, as a batch records it.
    #[arg(long, conflicts_with = "json")]
    pub csv: bool,
    /// Solve even when the estimated memory exceeds what the machine has.
    #[arg(long)]
    pub force: bool,
    /// Solve every case again on every second point of the surface (same size, half the
    /// resolution) and report its area and plastic fractions and their relative change
    /// (area_fraction_half, plastic_fraction_half, ..._change): whether the scan resolves the
    /// contact. The coarse grid has a quarter of the nodes: a quarter more work at most.
    #[arg(long)]
    pub check_resolution: bool,
    /// Stresses below the surface, in the body --stress-body names, on planes at these depths:
    /// comma-separated lengths (0.1um,0.5um,1um), or auto (0.1, 0.25, 0.5, 1 and 2 times the
    /// radius of the largest contact patch). Reports per case the largest von Mises stress, its
    /// depth and position, the largest shear, and the share of the sampled points (every node of
    /// every plane) above the yield strength (--yield-strength, or p_max / 3); with --maps, a von
    /// Mises map per depth. Needs the body's Poisson's ratio: --nu with --modulus, or --nu1/--nu2.
    #[arg(long, value_name = "DEPTHS|auto", value_parser = stress_depths, allow_hyphen_values = true)]
    pub stress: Option<Depths>,
    /// The body whose stresses --stress gives, 1 or 2 [default: 1], with --e1 --nu1 --e2 --nu2.
    #[arg(long, value_name = "1|2", requires = "stress", value_parser = clap::value_parser!(u8).range(1..=2),
          conflicts_with = "nu")]
    pub stress_body: Option<u8>,
    /// Poisson's ratio of the body whose stresses --stress gives, with --modulus (the stresses
    /// depend on it alone, not on the Young's modulus).
    #[arg(long, value_name = "X", requires = "stress", conflicts_with = "e1", allow_hyphen_values = true)]
    pub nu: Option<f64>,
    /// Write the maps of every case into DIR/<load>/: pressure.png, contact.png, gap.png,
    /// pressure.tiff (Pa), gap.tiff (m), displacement.tiff (the elastic deflection u = K p, m).
    #[arg(long, value_name = "DIR", value_parser = super::output_folder)]
    pub maps: Option<PathBuf>,
    /// Longer side of each drawn map in pixels, 16 to 8192 [default: the grid scaled by a whole
    /// factor: enlarged within 400 pixels, or reduced to within 1024].
    #[arg(long, value_name = "PIXELS", value_parser = super::map_size, requires = "maps")]
    pub map_size: Option<u32>,
}

/// clap value parser for `--stress`: `auto`, or comma-separated depths.
fn stress_depths(text: &str) -> Result<Depths, String> {
    if text.trim() == "auto" {
        return Ok(Depths::Auto);
    }
    let depths = text
        .split(',')
        .map(|d| {
            let depth = plausible(Meaning::DEPTH)(d)?;
            if depth > 0.0 { Ok(depth) } else { Err(format!("the depth {} is not below the surface", d.trim())) }
        })
        .collect::<Result<Vec<f64>, String>>()?;
    Ok(Depths::Given(depths))
}

fn modulus_or_inf(text: &str) -> Result<f64, String> {
    if text == "inf" || text == "rigid" { Ok(f64::INFINITY) } else { plausible(Meaning::YOUNGS_MODULUS)(text) }
}

/// The flag of a setting of the library's (`--yield-strength`).
fn flag(setting: Setting) -> String {
    format!("--{}", setting.name().replace('_', "-"))
}

/// The set-up the flags give, checked once by the library; its errors name
/// the flags.
fn setup(args: &SolveArgs) -> Result<CaseSetup> {
    let (control, values) = if args.approaches.is_empty() {
        (Control::Load, args.pressures.clone())
    } else {
        (Control::Approach, args.approaches.clone())
    };
    CaseSetup::new(Given {
        modulus: args.modulus,
        e1: args.e1,
        nu1: args.nu1,
        e2: args.e2,
        nu2: args.nu2,
        pmax: args.pmax,
        yield_strength: args.yield_strength,
        stress: args.stress.clone(),
        nu: args.nu,
        stress_body: args.stress_body,
        periodic: args.periodic,
        tol: Some(args.tol),
        max_iter: Some(args.max_iter),
        restart: Some(args.restart),
        control,
        values,
        warm_start: true,
        check_resolution: args.check_resolution,
    })
    .map_err(|e| usage(e.words(&flag)))
}

pub fn run(args: SolveArgs) -> Result<Outcome> {
    // The set-up first: nothing is read before the parameters are known good.
    let setup = setup(&args)?;
    let (modulus, pmax, boundary, control) =
        (setup.material.modulus, setup.material.pmax, setup.boundary, setup.control);
    let imposed = &setup.values;
    let materials = match setup.material.stiffness {
        Stiffness::Bodies { e1, nu1, e2, nu2 } => {
            Some(Materials { e1_pa: e1, nu1, e2_pa: e2.is_finite().then_some(e2), nu2 })
        }
        Stiffness::Modulus(_) => None,
    };
    let level = setup.level(args.level);

    // Reading, levelling and hole filling count in the set-up time.
    let started = Instant::now();
    let spec = SurfaceSpec {
        path: args.surface.clone(),
        second: args.second.clone(),
        overrides: args.input.overrides(),
        page: args.input.page,
        channel: args.input.channel.clone(),
        level,
        holes: args.holes,
        force: args.force,
    };
    let prepared = prepare(&spec).map_err(|e| {
        if e.is_too_large() { anyhow::anyhow!("{e}; use a smaller scan, or --force to try anyway") } else { e.into() }
    })?;
    warn(&prepared.warnings);
    let (grid, undefined_points) = (prepared.grid, prepared.undefined_points);
    if !args.force {
        check_contact(grid, boundary, setup.extras()).map_err(|e| {
            anyhow::anyhow!("{}: {e}; use a smaller scan, or --force to try anyway", args.surface.display())
        })?;
    }
    if let Some(request) = &setup.stress {
        check_request(&request.depths, grid)
            .map_err(|e| usage(format!("{}: --stress: {e}", args.surface.display())))?;
    }
    if let Some(Depths::Given(depths)) = setup.stress.as_ref().map(|r| &r.depths) {
        let pixel = grid.dx.max(grid.dy);
        if let Some(&shallow) = depths.iter().find(|&&d| d < 0.5 * pixel) {
            eprintln!(
                "asperity: warning: --stress depth {} is less than half the pixel ({}): so near the surface the \
                 stresses show the steps of the pressure from node to node",
                format_length(shallow),
                format_length(pixel)
            );
        }
    }
    let surface = prepared.surface;
    let mut contact = Contact::new(&surface)
        .setup(&setup)
        .holes(prepared.holes)
        .build()
        .with_context(|| args.surface.display().to_string())?;
    let flag = match control {
        Control::Load => "--pressure",
        Control::Approach => "--approach",
    };
    contact.check_scale(control, imposed).map_err(|e| usage(format!("{flag}: {e}")))?;
    // The contact keeps what it needs of the surface (its separation and
    // statistics): the heights need not stay beside it through the solves.
    drop(surface);
    let setup_seconds = started.elapsed().as_secs_f64();

    warn(&contact.warnings().iter().map(|w| format!("{}: {w}", args.surface.display())).collect::<Vec<_>>());
    let report = Report {
        version: asperity::VERSION,
        surface: args.surface.display().to_string(),
        format: prepared.format.to_string(),
        channel: prepared.channel.clone(),
        second: args.second.as_ref().map(|p| p.display().to_string()),
        second_format: prepared.second_format.map(|f| f.to_string()),
        nx: grid.nx,
        ny: grid.ny,
        pixel_size_m: [grid.dx, grid.dy],
        size_m: grid.size().into(),
        pixel_size_source: prepared.pixel_source.to_string(),
        height_scale_source: prepared.height_source.to_string(),
        undefined_points,
        levelling: level.to_string(),
        holes: args.holes.name().to_string(),
        periodic: args.periodic,
        modulus_pa: modulus,
        materials,
        pmax_pa: pmax,
        yield_strength_pa: args.yield_strength.filter(|_| args.pmax.is_none()),
        tol: args.tol,
        max_iter: args.max_iter,
        restart: args.restart.name(),
        control: control.name(),
        check_resolution: args.check_resolution,
        stress: setup.stress.as_ref().map(|request| StressReport {
            body: setup.stress_body,
            poisson_ratio: request.nu,
            yield_strength_pa: request.yield_strength,
            depths: match request.depths {
                Depths::Auto => "auto",
                Depths::Given(_) => "given",
            },
            depths_m: Vec::new(),
        }),
        setup_seconds,
        stopped_by: None,
        cases: Vec::new(),
    };
    let style = if args.json {
        Style::Json
    } else if args.csv {
        Style::Csv
    } else {
        Style::Table
    };
    // A progress line on stderr once a solve has taken a second (indicatif
    // draws nothing when stderr is not a terminal).
    let progress = ProgressBar::with_draw_target(Some(imposed.len() as u64), ProgressDrawTarget::hidden());
    progress.set_style(
        ProgressStyle::with_template("{spinner} load {pos}/{len} {msg} ({elapsed})").expect("valid template"),
    );
    let printer = Arc::new(Mutex::new(Printer::new(style, report, imposed.len(), progress.clone())));
    // Stopped by a signal, the output still ends as it should, with the
    // cases finished.
    let on_signal = Arc::clone(&printer);
    super::on_stop(move |signal| {
        let _ = on_signal.lock().unwrap_or_else(|e| e.into_inner()).finish(Some(signal));
    });
    let solving = Instant::now();
    let mut shown = false;
    let mut current = None;
    let mut observer = |k: usize, iteration: usize, error: f64| {
        if !shown && !args.quiet && solving.elapsed() > Duration::from_secs(1) {
            shown = true;
            progress.set_draw_target(ProgressDrawTarget::stderr());
            progress.enable_steady_tick(Duration::from_millis(200));
        }
        if current != Some(k) {
            current = Some(k);
            progress.inc(1);
        }
        progress
            .set_message(format!("at {}: iteration {iteration}, error {error:.1e}", imposed_text(control, imposed[k])));
        std::ops::ControlFlow::Continue(())
    };
    // What the record holds of the case beside its answer; the key names it
    // as a batch's row of the same surface, name and settings would.
    let content =
        content_of(&args.surface, args.second.as_deref()).with_context(|| args.surface.display().to_string())?;
    let row = |case: CaseSummary, value: f64| ResultRow {
        surface: args.surface.display().to_string(),
        second: args.second.as_ref().map(|p| p.display().to_string()),
        nx: grid.nx,
        ny: grid.ny,
        pixel_size_m: [grid.dx, grid.dy],
        modulus_pa: modulus,
        pmax_pa: pmax,
        periodic: setup.periodic(),
        case,
        levelling: level.name().to_string(),
        holes: args.holes.name().to_string(),
        undefined_points,
        key: case_key(&setup, &args.surface.display().to_string(), &content, &spec, value),
        channel: prepared.channel.clone(),
        version: asperity::VERSION.to_string(),
        control: control.name().to_string(),
    };
    // Increasing loads, each warm-started from the previous solution. Each
    // solution is summarised, its maps written and its row printed as soon
    // as it is solved, then dropped: a curve holds one set of maps at a time.
    let name = args
        .surface
        .file_name()
        .map_or_else(|| args.surface.display().to_string(), |n| n.to_string_lossy().to_string());
    let folders = case_folders(control, imposed);
    let summarise = |contact: &Contact, k: usize, s: ContactSolution| -> anyhow::Result<()> {
        let mut case = contact.summary(&s);
        let label =
            CaseLabel { surface: name.clone(), mean_pressure: s.mean_pressure, load: case.load_n, pmax, key: None };
        if let Some(dir) = &args.maps {
            write_case_maps(&dir.join(&folders[k]), &s, grid, &label, args.map_size)?;
        }
        let mut depths = Vec::new();
        if let Some(request) = &setup.stress {
            let folder = args.maps.as_ref().map(|dir| dir.join(&folders[k]));
            let maps = folder.as_deref().map(|dir| StressMaps { dir, label: &label, map_size: args.map_size });
            let (below, at) = stresses_below(request, &s, grid, boundary, maps.as_ref())
                .with_context(|| format!("{}: stresses below the surface", args.surface.display()))?;
            case = case.with_stress(&below);
            depths = at;
        }
        printer.lock().expect("printer lock").case(k, row(case, imposed[k]), depths);
        Ok(())
    };
    contact
        .solve_each(control, imposed, &mut observer, summarise)
        .with_context(|| format!("{}: solving", args.surface.display()))?;
    let mut printer = printer.lock().expect("printer lock");
    printer.finish(None)?;
    Ok(if printer.all_converged() { Outcome::Success } else { Outcome::NotConverged })
}
