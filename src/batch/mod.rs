//! Batches: many surfaces x many loads from a TOML manifest, solved in
//! parallel, recorded so that a stopped run resumes, sharded for clusters.
//!
//! The batch orchestrates; the physics is the solver's, the reading is
//! `prepare`'s, and the results folder is `sink`'s.

mod manifest;
mod run;
mod sink;

pub use manifest::{ManifestError, Plan, PlannedSurface};
pub use run::{Observer, RunError, RunOptions, RunSummary, Shard, Silent, run};
pub use sink::{ResultRow, ResultsDir, SinkError, curve_file_name, merge, write_atomically};
