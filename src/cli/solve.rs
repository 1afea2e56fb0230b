//! `asperity solve`: one surface, one or more loads.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;

use asperity::elastic::Boundary;
use asperity::io::read_height_map;
use asperity::solver::{ContactSolution, InitialPressure, Solver, SolverOptions};
use asperity::surface::Surface;
use asperity::units::{format_length, format_pressure};

use super::{Outcome, length, pressure};

#[derive(Args, Debug)]
#[command(after_help = super::EXIT_CODES)]
pub struct SolveArgs {
    /// Height map: 32-bit float TIFF or ASCII matrix (rows = y), heights in metres.
    pub surface: PathBuf,
    /// Pixel size (square pixels), e.g. 0.39um or 3.9e-7.
    #[arg(long, value_name = "LEN", value_parser = length, allow_hyphen_values = true)]
    pub pixel_size: f64,
    /// Composite contact modulus E*, 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2, e.g. 100GPa.
    #[arg(long, value_name = "PA", value_parser = pressure, allow_hyphen_values = true)]
    pub modulus: f64,
    /// Yield pressure p_max (about 3x the yield strength of the softer body); elastic without it.
    #[arg(long, value_name = "PA", value_parser = pressure, allow_hyphen_values = true)]
    pub pmax: Option<f64>,
    /// Mean nominal pressure W / (Lx Ly); repeat for several loads (solved in increasing
    /// order with warm start, reported in the order given).
    #[arg(long = "pressure", value_name = "PA", value_parser = pressure, required = true, allow_hyphen_values = true)]
    pub pressures: Vec<f64>,
    /// Periodic surface (Fourier kernel 2/(E*|q|)); default: non-periodic (DC-FFT).
    #[arg(long)]
    pub periodic: bool,
    /// Accuracy goal on the relative pressure change per iteration (paper eq. 17).
    #[arg(long, value_name = "X", default_value = "1e-8")]
    pub tol: f64,
    /// Largest number of iterations per load.
    #[arg(long, value_name = "N", default_value_t = SolverOptions::default().max_iter)]
    pub max_iter: usize,
    /// Print one JSON document on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// The JSON document of `asperity solve --json`.
#[derive(Serialize)]
struct Report {
    surface: String,
    format: String,
    nx: usize,
    ny: usize,
    pixel_size_m: [f64; 2],
    size_m: [f64; 2],
    periodic: bool,
    modulus_pa: f64,
    pmax_pa: Option<f64>,
    tol: f64,
    max_iter: usize,
    setup_seconds: f64,
    cases: Vec<CaseReport>,
}

#[derive(Serialize)]
struct CaseReport {
    mean_pressure_pa: f64,
    load_n: f64,
    area_fraction: f64,
    plastic_fraction: f64,
    contact_nodes: usize,
    plastic_nodes: usize,
    approach_m: f64,
    mean_gap_m: f64,
    max_pressure_pa: f64,
    iterations: usize,
    converged: bool,
    error: f64,
    seconds: f64,
    convolutions: usize,
    convolution_seconds: f64,
    edge_contact_nodes: usize,
    residuals: Residuals,
}

/// Complementarity residuals relative to the height range.
#[derive(Serialize)]
struct Residuals {
    gap_on_contact: f64,
    penetration_outside: f64,
    opening_on_capped: f64,
}

fn check_positive(flag: &str, value: f64, unit: &str) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{flag} must be positive, got {value} {unit}");
    }
    Ok(())
}

pub fn run(args: SolveArgs) -> Result<Outcome> {
    check_positive("--pixel-size", args.pixel_size, "m")?;
    check_positive("--modulus", args.modulus, "Pa")?;
    if let Some(c) = args.pmax {
        check_positive("--pmax", c, "Pa")?;
    }
    for &p in &args.pressures {
        check_positive("--pressure", p, "Pa")?;
        if let Some(c) = args.pmax.filter(|&c| p > c) {
            bail!(
                "--pressure {} exceeds --pmax {}: the load cannot be carried even in full contact",
                format_pressure(p),
                format_pressure(c)
            );
        }
    }
    if !(args.tol.is_finite() && args.tol > 0.0) {
        bail!("--tol must be positive, got {}", args.tol);
    }
    if args.max_iter == 0 {
        bail!("--max-iter must be at least 1");
    }

    let map = read_height_map(&args.surface)?;
    let surface = Surface::new(map.heights, args.pixel_size, args.pixel_size)
        .with_context(|| args.surface.display().to_string())?;
    let grid = surface.grid();
    let boundary = if args.periodic {
        Boundary::Periodic
    } else {
        Boundary::NonPeriodic
    };
    let started = Instant::now();
    let mut solver = Solver::new(surface.heights().view(), grid, args.modulus, boundary)
        .with_context(|| args.surface.display().to_string())?;
    let setup_seconds = started.elapsed().as_secs_f64();
    let options = SolverOptions {
        tol: args.tol,
        max_iter: args.max_iter,
    };

    // Increasing loads, each warm-started from the previous solution.
    let mut order: Vec<usize> = (0..args.pressures.len()).collect();
    order.sort_by(|&a, &b| args.pressures[a].total_cmp(&args.pressures[b]));
    let mut results: Vec<Option<(ContactSolution, f64)>> = (0..args.pressures.len()).map(|_| None).collect();
    let mut previous: Option<usize> = None;
    for &i in &order {
        let start = Instant::now();
        let initial = match previous.and_then(|j| results[j].as_ref()) {
            Some((prev, _)) => InitialPressure::Given(prev.pressure.view()),
            None => InitialPressure::Uniform,
        };
        let solution = solver
            .solve(args.pressures[i], args.pmax, &options, initial)
            .with_context(|| format!("solving at {}", format_pressure(args.pressures[i])))?;
        results[i] = Some((solution, start.elapsed().as_secs_f64()));
        previous = Some(i);
    }
    let results: Vec<(ContactSolution, f64)> = results.into_iter().map(|r| r.expect("every load solved")).collect();

    let (lx, ly) = grid.size();
    let cases: Vec<CaseReport> = results
        .iter()
        .map(|(s, seconds)| CaseReport {
            mean_pressure_pa: s.mean_pressure,
            load_n: s.mean_pressure * lx * ly,
            area_fraction: s.area_fraction(),
            plastic_fraction: s.plastic_fraction(),
            contact_nodes: s.contact_nodes,
            plastic_nodes: s.plastic_nodes,
            approach_m: s.approach,
            mean_gap_m: s.mean_gap(),
            max_pressure_pa: s.max_pressure(),
            iterations: s.iterations,
            converged: s.converged,
            error: s.error,
            seconds: *seconds,
            convolutions: s.timings.convolutions,
            convolution_seconds: s.timings.convolution_seconds,
            edge_contact_nodes: s.edge_contact_nodes,
            residuals: Residuals {
                gap_on_contact: s.residuals.gap_on_contact,
                penetration_outside: s.residuals.penetration_outside,
                opening_on_capped: s.residuals.opening_on_capped,
            },
        })
        .collect();
    for c in &cases {
        if c.edge_contact_nodes > 0 {
            eprintln!(
                "asperity: warning: at {} the contact reaches the edge of the scan ({} nodes); the \
                 non-periodic half-space is unloaded beyond the scan: use a larger scan, or --periodic",
                format_pressure(c.mean_pressure_pa),
                c.edge_contact_nodes
            );
        }
        if !c.converged {
            eprintln!(
                "asperity: warning: at {} the solve did not converge in {} iterations (error {:.2e}, tolerance {:.1e})",
                format_pressure(c.mean_pressure_pa),
                c.iterations,
                c.error,
                args.tol
            );
        }
    }
    let all_converged = cases.iter().all(|c| c.converged);
    let report = Report {
        surface: args.surface.display().to_string(),
        format: map.format.to_string(),
        nx: grid.nx,
        ny: grid.ny,
        pixel_size_m: [grid.dx, grid.dy],
        size_m: [lx, ly],
        periodic: args.periodic,
        modulus_pa: args.modulus,
        pmax_pa: args.pmax,
        tol: args.tol,
        max_iter: args.max_iter,
        setup_seconds,
        cases,
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(if all_converged {
        Outcome::Success
    } else {
        Outcome::NotConverged
    })
}

fn print_table(r: &Report) {
    println!(
        "surface   {} ({}, {} x {} points, pixel {})",
        r.surface,
        r.format,
        r.nx,
        r.ny,
        format_length(r.pixel_size_m[0])
    );
    println!(
        "material  E* = {}, p_max = {}; {} half-space",
        format_pressure(r.modulus_pa),
        r.pmax_pa.map_or("none (elastic)".to_string(), format_pressure),
        if r.periodic {
            "periodic"
        } else {
            "non-periodic (DC-FFT)"
        }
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
    for c in &r.cases {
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
}
