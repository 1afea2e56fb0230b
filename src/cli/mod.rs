//! Command-line parsing, error reporting and exit codes. No science here.

mod batch;
mod generate;
mod input;
mod render;
mod solve;
mod stats;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use asperity::units::{Dimension, parse_quantity};

/// Exit code of a run in which some case did not converge.
pub const EXIT_NOT_CONVERGED: u8 = 3;

/// The exit codes, shown by `--help`.
const EXIT_CODES: &str = "Exit codes: 0 success; 1 error (bad input, unreadable file); 2 wrong usage; \
                          3 a case did not converge within --max-iter (its results are still reported).";

#[derive(Parser, Debug)]
#[command(
    name = "asperity",
    version,
    about = "Contact of rough surfaces: real contact area and plastic fraction from measured scans",
    after_help = EXIT_CODES
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Solve the normal contact of a surface against a flat at one or more loads.
    Solve(solve::SolveArgs),
    /// Surface texture parameters (ISO 25178-2) and power spectral density.
    Stats(stats::StatsArgs),
    /// Many surfaces x many loads from a TOML manifest: tables, load-area curves, resumable.
    Batch(batch::BatchArgs),
    /// Merge the results folders of sharded batch runs.
    Merge(batch::MergeArgs),
    /// Write a synthetic surface: self-affine rough, or a sphere, cone or punch.
    Generate(generate::GenerateArgs),
    /// Draw any surface or map as a PNG with a colour bar and a scale bar.
    Render(render::RenderArgs),
}

/// Exit status of a command that ran to its end.
pub enum Outcome {
    /// Everything converged.
    Success,
    /// Results were reported, but some case did not converge.
    NotConverged,
    /// Results were written, but some surface failed (reported on stderr).
    Failed,
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(args) => solve::run(args),
        Command::Stats(args) => stats::run(args),
        Command::Batch(args) => batch::run_batch(args),
        Command::Merge(args) => batch::run_merge(args),
        Command::Generate(args) => generate::run(args),
        Command::Render(args) => render::run(args),
    };
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::NotConverged) => ExitCode::from(EXIT_NOT_CONVERGED),
        Ok(Outcome::Failed) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("asperity: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// clap value parser for lengths (`0.39um`, `1e-6`), in metres.
fn length(text: &str) -> Result<f64, String> {
    parse_quantity(text, Dimension::Length).map_err(|e| e.to_string())
}

/// clap value parser for pressures and moduli (`100GPa`, `10MPa`), in Pa.
fn pressure(text: &str) -> Result<f64, String> {
    parse_quantity(text, Dimension::Pressure).map_err(|e| e.to_string())
}
