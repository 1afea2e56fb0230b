//! `asperity batch` and `asperity merge`.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use asperity::batch::{
    Observer, Plan, ResultRow, RunOptions, Shard, default_results_folder, merge, run_manifest, surface_folder,
};
use asperity::printable::escaped;
use asperity::units::format_pressure;

use super::{Outcome, count, usage};

#[derive(Args, Debug)]
#[command(after_help = super::EXIT_CODES)]
pub struct BatchArgs {
    /// The batch manifest (TOML): [material], [solver], [loads], [[surface]].
    pub manifest: PathBuf,
    /// Results folder [default: <manifest>-results beside the manifest].
    #[arg(short = 'o', long = "out", value_name = "OUTDIR", value_parser = super::output_folder)]
    pub out: Option<PathBuf>,
    /// Threads (0: every core; at most 64, and at most 4 times the cores).
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = jobs)]
    pub jobs: usize,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Run the share I/N of the surfaces (those whose index is I mod N), or `auto` for a
    /// Slurm job array (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) or a Kubernetes
    /// indexed job (JOB_COMPLETION_INDEX, ASPERITY_SHARD_COUNT).
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// Memory the solves may hold at once, in GiB [default: 3/4 of the available memory].
    #[arg(long, value_name = "GIB")]
    pub memory_gib: Option<f64>,
    /// Solve surfaces even when their estimated memory exceeds what the machine has.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// Results folders of the shards.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// The merged results folder.
    #[arg(short = 'o', long = "out", value_name = "OUTDIR", required = true, value_parser = super::output_folder)]
    pub out: PathBuf,
}

/// clap value parser for `--jobs`: 0 (every core) up to the library's bound
/// (`settings::check_threads`).
fn jobs(text: &str) -> Result<usize, String> {
    let n: usize = text.parse().map_err(|_| format!("'{text}' is not a number of threads"))?;
    asperity::settings::check_threads(n).map_err(|e| format!("{n} threads: {}", e.problem))?;
    Ok(n)
}

/// A surface's failure in one line: the library's error, which names the
/// file, after the surface's name only where the error does not already
/// name it: it starts with the file's path, which ends with the name, or it
/// quotes the name (`nope.tiff: No such file ...`, not `nope.tiff:
/// nope.tiff: ...`).
fn failure(surface: &str, error: &str) -> String {
    let (surface, error) = (escaped(surface), escaped(error));
    let file = error.split(": ").next().unwrap_or_default();
    let named = file.ends_with(surface.as_ref()) || error.contains(&format!("'{surface}'"));
    if named { error.into_owned() } else { format!("{surface}: {error}") }
}

/// Progress on stderr: hidden when stderr is not a terminal, or with --quiet.
struct Progress {
    bar: ProgressBar,
}

impl Observer for Progress {
    fn iteration(&self, surface: &str, case: &str, iteration: usize) {
        if iteration.is_multiple_of(10) {
            self.bar.set_message(format!("{surface} at {case}: iteration {iteration}"));
        }
    }
    fn case_done(&self, row: &ResultRow, _skipped: bool) {
        self.bar.inc(1);
        if let Some(why) = row.case.shortfall() {
            self.bar.suspend(|| {
                eprintln!(
                    "asperity: warning: {} at {}: the solve {why}",
                    escaped(&row.surface),
                    format_pressure(row.case.mean_pressure_pa)
                )
            });
        }
    }
    fn task_failed(&self, surface: &str, error: &str) {
        let failure = failure(surface, error);
        self.bar.suspend(|| eprintln!("asperity: error: {failure}; going on with the other surfaces"));
    }
    fn warning(&self, message: &str) {
        self.bar.suspend(|| eprintln!("asperity: warning: {}", escaped(message)));
    }
}

pub fn run_batch(args: BatchArgs) -> Result<Outcome> {
    let shard = match &args.shard {
        Some(s) => Shard::parse(s, |k| std::env::var(k).ok()).map_err(|e| usage(format!("--shard: {e}")))?,
        None => Shard::ALL,
    };
    let memory_budget = match args.memory_gib {
        Some(g) if g.is_finite() && g > 0.0 => Some((g * (1u64 << 30) as f64) as u64),
        Some(g) => return Err(usage(format!("--memory-gib must be positive, got {g}"))),
        None => None,
    };
    // The bar's length: the cases of this shard (the manifest is read again by the run).
    let out = args.out.clone().unwrap_or_else(|| default_results_folder(&args.manifest));
    let plan = Plan::from_file_skipping(&args.manifest, Some(&out))?;
    let owned = plan.surfaces.iter().enumerate().filter(|(i, _)| shard.owns(*i)).count();
    let total = (owned * plan.setup.values.len()) as u64;
    let bar = ProgressBar::with_draw_target(
        Some(total),
        if args.quiet { ProgressDrawTarget::hidden() } else { ProgressDrawTarget::stderr() },
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} cases, {per_sec}, ETA {eta} {msg}").expect("valid template"),
    );
    bar.enable_steady_tick(Duration::from_millis(250));
    let progress = Progress { bar };
    let options = RunOptions { jobs: args.jobs, shard, memory_budget, force: args.force };
    let report = run_manifest(&args.manifest, Some(&out), &options, &progress)?;
    progress.bar.finish_and_clear();
    let (rows, earlier, summary) = (report.rows, report.earlier_rows, report.summary);

    print_rows(&rows);
    if earlier > 0 {
        println!(
            "({earlier} rows of earlier runs with other surfaces or parameters are kept in results.csv, not in the curves)"
        );
    }
    println!(
        "\n{} in this run{} (asperity {}): {} solved, {} already done, {} not converged, {} lost with {}",
        count(summary.cases, "case", "cases"),
        if shard.count > 1 { format!(" (shard {}/{})", shard.index, shard.count) } else { String::new() },
        asperity::VERSION,
        summary.solved,
        summary.skipped,
        summary.not_converged,
        summary.failed,
        count(summary.failed_surfaces, "failed surface", "failed surfaces")
    );
    for (surface, reason) in &summary.failures {
        println!("failed: {}", failure(surface, reason));
    }
    if !summary.failures.is_empty() {
        println!("(the failed surfaces are listed in {})", out.join("failed.csv").display());
    }
    if summary.maps_failed > 0 {
        println!("{} solved without their maps (drawn on the next run)", count(summary.maps_failed, "case", "cases"));
    }
    // Names that are not safe file names get a distinct stem: say where their files are.
    for s in plan.surfaces.iter().enumerate().filter(|(i, _)| shard.owns(*i)).map(|(_, s)| s) {
        let stem = surface_folder(&s.name);
        if stem != s.name {
            println!("files of surface '{}' are named '{stem}' (maps/, curves/, plots/)", escaped(&s.name));
        }
    }
    println!("results: {} (results.csv, results.jsonl, curves/)", out.display());
    Ok(if summary.failed_surfaces > 0 || summary.maps_failed > 0 {
        Outcome::Failed
    } else if summary.not_converged > 0 {
        Outcome::NotConverged
    } else {
        Outcome::Success
    })
}

pub fn run_merge(args: MergeArgs) -> Result<Outcome> {
    let rows = merge(&args.dirs, &args.out)?;
    println!(
        "{} from {} merged into {}",
        count(rows.len(), "case", "cases"),
        count(args.dirs.len(), "folder", "folders"),
        args.out.display()
    );
    Ok(Outcome::Success)
}

fn print_rows(rows: &[ResultRow]) {
    const MAX_ROWS: usize = 60;
    println!(
        "{:<28} {:>14} {:>13} {:>16} {:>6} {:>5}",
        "surface", "mean pressure", "area fraction", "plastic fraction", "iter", "conv"
    );
    for r in rows.iter().take(MAX_ROWS) {
        println!(
            "{:<28} {:>14} {:>13.6} {:>16.6} {:>6} {:>5}",
            escaped(&r.surface),
            format_pressure(r.case.mean_pressure_pa),
            r.case.area_fraction,
            r.case.plastic_fraction,
            r.case.iterations,
            if r.case.converged { "yes" } else { "NO" }
        );
    }
    if rows.len() > MAX_ROWS {
        println!("... and {} more rows in results.csv", rows.len() - MAX_ROWS);
    }
}
