//! Batches: many surfaces x many loads from a TOML manifest, solved in
//! parallel, recorded so that a stopped run resumes, sharded for clusters.
//!
//! The batch orchestrates; the physics is the solver's, the reading is
//! `prepare`'s, and the results folder is `sink`'s.

mod manifest;
mod patterns;
mod run;
mod sink;

pub use manifest::{ManifestError, Plan, PlannedSurface};
pub use run::{Observer, RunError, RunOptions, RunSummary, Shard, Silent, run};
pub use sink::{
    DAMAGED_LINES, ResultRow, ResultsDir, SinkError, curve_file_name, merge, surface_folder, write_atomically,
};

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Why a batch could not run.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// The manifest is wrong.
    #[error(transparent)]
    Manifest(#[from] ManifestError),
    /// The results folder failed.
    #[error(transparent)]
    Sink(#[from] SinkError),
    /// The run failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// What a whole batch did.
#[derive(Clone, Debug)]
pub struct BatchReport {
    /// The results folder.
    pub out: PathBuf,
    /// The rows of the manifest's cases, sorted by surface, then pressure.
    pub rows: Vec<ResultRow>,
    /// Rows of earlier runs (other surfaces or parameters) kept in the folder.
    pub earlier_rows: usize,
    /// The counts of the run and its failures.
    pub summary: RunSummary,
}

/// The default results folder of a manifest: `<stem>-results` beside it.
pub fn default_results_folder(manifest: &Path) -> PathBuf {
    let stem = manifest.file_stem().map(|s| s.to_string_lossy().to_string()).unwrap_or_else(|| "batch".into());
    manifest.with_file_name(format!("{stem}-results"))
}

/// Runs the batch of the manifest at `manifest` into `out` (the default
/// folder when `None`): reads and expands the manifest (patterns skipping the
/// results folder), opens the folder (locked, resumed), solves what is not
/// done, writes `failed.csv`, the sorted results, the curves and the plots.
/// What the command line's `asperity batch` does, without printing.
pub fn run_manifest(
    manifest: &Path,
    out: Option<&Path>,
    options: &RunOptions,
    observer: &dyn Observer,
) -> Result<BatchReport, BatchError> {
    let out = out.map_or_else(|| default_results_folder(manifest), Path::to_path_buf);
    let plan = Plan::from_file_skipping(manifest, Some(&out))?;
    let sink = ResultsDir::open(&out)?;
    if sink.torn_line_dropped {
        observer.warning(&format!(
            "{}: a torn last line (an interrupted write) was dropped; its case is solved again",
            out.join("results.jsonl").display()
        ));
    }
    if !sink.set_aside.is_empty() {
        let lines: Vec<String> = sink.set_aside.iter().map(|(line, why)| format!("line {line} ({why})")).collect();
        observer.warning(&format!(
            "{}: damaged {} set aside in {}; {} solved again",
            out.join("results.jsonl").display(),
            lines.join(", "),
            sink::DAMAGED_LINES,
            if lines.len() == 1 { "its case is" } else { "their cases are" }
        ));
    }
    let sink = Mutex::new(sink);
    let summary = run(&plan, &sink, options, observer)?;
    let current = plan.case_keys();
    let sink = sink.into_inner().expect("no task holds the results folder after the run");
    sink.write_failures(&summary.failures)?;
    let rows = sink.finish(&current)?;
    let earlier_rows = rows.iter().filter(|r| !current.contains(&r.key)).count();
    let rows = rows.into_iter().filter(|r| current.contains(&r.key)).collect();
    Ok(BatchReport { out, rows, earlier_rows, summary })
}
