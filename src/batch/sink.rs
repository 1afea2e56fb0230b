//! Results of a batch on disk: `results.jsonl` (the record, one JSON object
//! per case), `results.csv` (the same rows as a table) and
//! `curves/<surface>.csv` (one load-area curve per surface), and
//! `plots/area.svg`, `plots/area.png`, `plots/<surface>.png`.
//!
//! Rows are appended and flushed as cases finish, so a killed run loses no
//! finished case. When a folder is opened again its `results.jsonl` is read
//! back (a torn last line, from a kill in the middle of a write, is dropped;
//! damage elsewhere is an error), `results.csv` is rebuilt from it, and
//! finished cases are skipped. At the end both files are rewritten sorted by
//! surface, then pressure, through a temporary file and a rename; so is each
//! curve. The same writer serves `merge`, so merging shards gives the bytes
//! an unsharded run gives.

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::csv::{self, text};
pub use crate::record::ResultRow;
use crate::summary::CaseSummary;

/// Errors of the results folder.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// A file could not be created, read or written.
    #[error("{}: {problem}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why (in the message, not a `source()`: printed once).
        problem: std::io::Error,
    },
    /// Another run holds the folder.
    #[error(
        "{}: the results folder is in use by another asperity run{}; wait for it, or give this run a \
         folder of its own (shards of one batch each write their own folder and `asperity merge` joins them, \
         docs/cluster.md)",
        path.display(),
        pid.map(|p| format!(" (PID {p})")).unwrap_or_default()
    )]
    Busy {
        /// The folder.
        path: PathBuf,
        /// The process holding it, where its lock file names it.
        pid: Option<u32>,
    },
    /// A line of a results file that `merge` reads, other than the last,
    /// does not parse (a run of the batch on that folder sets it aside).
    #[error(
        "{}: line {line} is damaged ({message}); run the batch on that folder again to set the line aside \
         (in results.jsonl.damaged) and solve its case again, then merge",
        path.display()
    )]
    Damaged {
        /// The file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// The parse error.
        message: String,
    },
    /// An earlier write to the folder failed in this run: nothing more is
    /// appended, so that no row lands after a torn one.
    #[error("{}: an earlier write to the results failed; nothing more is written in this run", path.display())]
    Stopped {
        /// The folder.
        path: PathBuf,
    },
}

/// The columns of a curve file beyond the case summary's: the parameters
/// that make the rows of a surface one curve ([`ResultRow::curve_signature`]).
const CURVE_PARAMETERS: [&str; 6] = ["modulus_pa", "pmax_pa", "periodic", "levelling", "holes", "channel"];

impl ResultRow {
    /// The columns of a curve file, names and fields: the case summary's
    /// but its wall times (so that a curve is the same bytes however the
    /// batch was run, sharded or not), then the curve's parameters.
    fn curve_columns(&self) -> Vec<(String, String)> {
        let mut columns: Vec<(String, String)> = csv::columns(&self.case)
            .into_iter()
            .filter(|(name, _)| !CaseSummary::WALL_TIMES.contains(&name.as_str()))
            .collect();
        let row = csv::columns(self);
        for name in CURVE_PARAMETERS {
            let column = row.iter().find(|(n, _)| n == name).expect("a curve parameter is a row column");
            columns.push(column.clone());
        }
        columns.push(("version".to_string(), self.version.clone()));
        columns
    }

    /// The header of a curve file.
    fn curve_header() -> String {
        ResultRow::default().curve_columns().into_iter().map(|(n, _)| n).collect::<Vec<_>>().join(",")
    }

    /// The row in a curve file.
    fn curve_line(&self) -> String {
        self.curve_columns().into_iter().map(|(_, f)| f).collect::<Vec<_>>().join(",")
    }

    /// What makes the rows of one surface one curve: the material, the
    /// half-space and how the surface was prepared.
    fn curve_signature(&self) -> String {
        let bits = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{:016x}", x.to_bits()));
        format!(
            "{} {} {} {} {} {}",
            bits(Some(self.modulus_pa)),
            bits(self.pmax_pa),
            self.periodic,
            self.levelling,
            self.holes,
            self.channel
        )
    }

    /// The curve's parameters for people.
    fn curve_parameters(&self) -> String {
        format!(
            "E* = {}, p_max = {}, {}, levelling {}, holes {}{}",
            crate::units::format_pressure(self.modulus_pa),
            self.pmax_pa.map_or("none (elastic)".to_string(), crate::units::format_pressure),
            if self.periodic { "periodic" } else { "non-periodic" },
            self.levelling,
            self.holes,
            if self.channel.is_empty() { String::new() } else { format!(", channel '{}'", self.channel) }
        )
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SinkError + '_ {
    move |problem| SinkError::Io { path: path.to_path_buf(), problem }
}

/// Writes `bytes` atomically (`io::write_atomically`), naming the file in errors.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SinkError> {
    crate::io::write_atomically(path, bytes).map_err(io_err(path))
}

/// Refuses a symbolic link at `path` in a results folder.
fn refuse_link(path: &Path) -> Result<(), SinkError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(SinkError::Io {
            path: path.to_path_buf(),
            problem: std::io::Error::other("a symbolic link: asperity does not follow links in a results folder"),
        }),
        _ => Ok(()),
    }
}

/// What a `results.jsonl` holds.
#[derive(Debug, Default)]
struct RecordFile {
    /// The rows of the complete lines that parse, in the file's order.
    rows: Vec<ResultRow>,
    /// Those lines as they are in the file (with their line ends).
    lines: Vec<Vec<u8>>,
    /// The byte offset of a torn last line (no line end, or a line end
    /// missing its row: an interrupted write), to cut off.
    torn_at: Option<u64>,
    /// Lines before the last that do not parse: `(line number, the line as
    /// it is, why)`.
    damaged: Vec<(usize, Vec<u8>, String)>,
}

/// Reads the rows of a `results.jsonl` (none when there is no such file),
/// telling a torn last line from damage before it.
fn read_rows(path: &Path) -> Result<RecordFile, SinkError> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(RecordFile::default()),
        Err(e) => return Err(io_err(path)(e)),
    };
    let mut reader = BufReader::new(file);
    let mut record = RecordFile::default();
    let (mut offset, mut number) = (0u64, 0usize);
    let mut line = Vec::new();
    loop {
        line.clear();
        // Bytes, not text: a line of binary garbage is damage, not a
        // reason to give up the whole file.
        let n = reader.read_until(b'\n', &mut line).map_err(io_err(path))?;
        if n == 0 {
            return Ok(record);
        }
        number += 1;
        let complete = line.ends_with(b"\n");
        let parsed = std::str::from_utf8(&line)
            .map_err(|e| e.to_string())
            .and_then(|text| serde_json::from_str::<ResultRow>(text.trim_end()).map_err(|e| e.to_string()));
        let at_end = reader.fill_buf().map_err(io_err(path))?.is_empty();
        match parsed {
            Ok(row) if complete => {
                record.rows.push(row);
                record.lines.push(line.clone());
            }
            Err(why) if !at_end => record.damaged.push((number, line.clone(), why)),
            // The last line, without its line end or not parsing: torn.
            _ => {
                record.torn_at = Some(offset);
                return Ok(record);
            }
        }
        offset += n as u64;
    }
}

/// Moves the damaged lines of `dir/results.jsonl` to `results.jsonl.damaged`
/// (appended, synced), then rewrites the record with its complete rows as
/// they were, through a temporary and a rename; a torn last line goes too.
fn set_aside(dir: &Path, record: &RecordFile) -> Result<(), SinkError> {
    let damaged_path = dir.join(DAMAGED_LINES);
    let mut damaged = crate::files::open_appending(&damaged_path).map_err(io_err(&damaged_path))?;
    let mut text = Vec::new();
    for (_, line, _) in &record.damaged {
        text.extend_from_slice(line);
        if !line.ends_with(b"\n") {
            text.push(b'\n');
        }
    }
    damaged.write_all(&text).and_then(|_| damaged.sync_all()).map_err(io_err(&damaged_path))?;
    write_atomically(&dir.join("results.jsonl"), &record.lines.concat())
}

/// The name of the lock file in a results folder.
const LOCK: &str = ".asperity-lock";

/// Takes the advisory lock of the results folder `dir` for this process,
/// writing its PID in the lock file; `Busy` when another process holds it.
/// The lock is released when the file is closed (at the end of the run, or
/// when the process dies).
fn lock_folder(dir: &Path) -> Result<File, SinkError> {
    let path = dir.join(LOCK);
    let mut options = OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW);
    }
    let mut file = options.open(&path).map_err(io_err(&path))?;
    match file.try_lock() {
        Ok(()) => {
            file.set_len(0).map_err(io_err(&path))?;
            write!(file, "{}", std::process::id()).and_then(|_| file.flush()).map_err(io_err(&path))?;
            Ok(file)
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut text = String::new();
            let _ = std::io::Read::read_to_string(&mut file, &mut text);
            Err(SinkError::Busy { path: dir.to_path_buf(), pid: text.trim().parse().ok() })
        }
        Err(std::fs::TryLockError::Error(e)) => Err(io_err(&path)(e)),
    }
}

/// The results folder of a running batch.
pub struct ResultsDir {
    dir: PathBuf,
    /// Held while the folder is open: one writer per folder.
    _lock: File,
    jsonl: AppendedFile,
    csv: AppendedFile,
    rows: Vec<ResultRow>,
    keys: HashSet<String>,
    /// A write failed: nothing more is appended in this run.
    stopped: bool,
    /// Rows found in the folder when it was opened.
    pub resumed: usize,
    /// A torn last line dropped when it was opened.
    pub torn_line_dropped: bool,
    /// Damaged lines found before the last one when the folder was opened,
    /// `(line number, why)`: moved to `results.jsonl.damaged`, their cases
    /// solved again.
    pub set_aside: Vec<(usize, String)>,
}

/// A file that whole lines are appended to, and its length after the last
/// complete line.
struct AppendedFile {
    path: PathBuf,
    file: File,
    length: u64,
}

impl AppendedFile {
    fn open(path: PathBuf) -> Result<AppendedFile, SinkError> {
        let mut file = crate::files::open_appending(&path).map_err(io_err(&path))?;
        let length = file.seek(SeekFrom::End(0)).map_err(io_err(&path))?;
        Ok(AppendedFile { path, file, length })
    }

    /// Appends `line` whole or not at all: after a failed write (a full
    /// disk, a file-size limit) the part written is cut off again, so that
    /// the file still ends with a complete line.
    fn append(&mut self, line: &str) -> Result<(), SinkError> {
        match self.file.write_all(line.as_bytes()).and_then(|_| self.file.flush()) {
            Ok(()) => {
                self.length += line.len() as u64;
                Ok(())
            }
            Err(problem) => {
                // Best effort: if even this fails, the torn line is the
                // last one, which the next run drops.
                let _ = crate::files::open_writing(&self.path).and_then(|f| f.set_len(self.length));
                Err(SinkError::Io { path: self.path.clone(), problem })
            }
        }
    }
}

/// The name of the file that damaged lines of `results.jsonl` are moved to.
pub const DAMAGED_LINES: &str = "results.jsonl.damaged";

impl ResultsDir {
    /// Opens (creating it if needed) the results folder `dir` and reads back
    /// what an earlier run of the same command left there: a torn last line
    /// is cut off, and damaged lines before it are moved, as they are, to
    /// `results.jsonl.damaged` (appended to what it holds), so that their
    /// cases are solved again and no byte of the record is lost.
    pub fn open(dir: &Path) -> Result<ResultsDir, SinkError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let lock = lock_folder(dir)?;
        let jsonl_path = dir.join("results.jsonl");
        refuse_link(&jsonl_path)?;
        let record = read_rows(&jsonl_path)?;
        if !record.damaged.is_empty() {
            set_aside(dir, &record)?;
        } else if let Some(offset) = record.torn_at {
            let f = crate::files::open_writing(&jsonl_path).map_err(io_err(&jsonl_path))?;
            f.set_len(offset).map_err(io_err(&jsonl_path))?;
        }
        let mut rows = record.rows;
        let mut keys = HashSet::new();
        rows.retain(|r| keys.insert(r.key.clone()));
        let jsonl = AppendedFile::open(jsonl_path)?;
        let csv_path = dir.join("results.csv");
        write_atomically(&csv_path, csv_text(&rows).as_bytes())?;
        let csv = AppendedFile::open(csv_path)?;
        Ok(ResultsDir {
            dir: dir.to_path_buf(),
            _lock: lock,
            jsonl,
            csv,
            stopped: false,
            resumed: rows.len(),
            torn_line_dropped: record.torn_at.is_some(),
            set_aside: record.damaged.into_iter().map(|(line, _, why)| (line, why)).collect(),
            rows,
            keys,
        })
    }

    /// True when the case `key` is already in the folder.
    pub fn contains(&self, key: &str) -> bool {
        self.keys.contains(key)
    }

    /// True when a write failed in this run: the run should stop.
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// Appends a finished case to both files and flushes them. After a
    /// failed write nothing more is appended ([`SinkError::Stopped`]): the
    /// folder ends with complete lines, and the next run resumes from them.
    pub fn append(&mut self, row: ResultRow) -> Result<(), SinkError> {
        if self.stopped {
            return Err(SinkError::Stopped { path: self.dir.clone() });
        }
        if self.keys.contains(&row.key) {
            return Ok(());
        }
        // One write of the whole line on a file opened to append: rows of
        // concurrent writers (there should be none: the folder is locked)
        // cannot interleave within a line.
        let line = format!("{}\n", serde_json::to_string(&row).expect("rows serialise"));
        if let Err(e) = self.jsonl.append(&line) {
            self.stopped = true;
            return Err(e);
        }
        self.keys.insert(row.key.clone());
        let csv_line = format!("{}\n", row.csv_line());
        self.rows.push(row);
        // The record has the row; the table is rebuilt from the record when
        // the folder is opened again.
        self.csv.append(&csv_line).inspect_err(|_| self.stopped = true)
    }

    /// The folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The rows so far.
    pub fn rows(&self) -> &[ResultRow] {
        &self.rows
    }

    /// Writes `failed.csv` (surface, reason) with the surfaces that failed in
    /// this run, or removes it when none did.
    pub fn write_failures(&self, failures: &[(String, String)]) -> Result<(), SinkError> {
        let path = self.dir.join("failed.csv");
        if failures.is_empty() {
            return match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(io_err(&path)(e)),
                _ => Ok(()),
            };
        }
        let mut text = String::from("surface,reason\n");
        for (surface, reason) in failures {
            text.push_str(&format!("{},{}\n", self::text(surface), self::text(reason)));
        }
        write_atomically(&path, text.as_bytes())
    }

    /// Rewrites the results sorted (every row the folder holds), and the
    /// curves and plots of the cases in `current` (the keys of the manifest
    /// run: rows of earlier manifests never join a curve); returns the rows.
    pub fn finish(self, current: &HashSet<String>) -> Result<Vec<ResultRow>, SinkError> {
        write_all(&self.dir, self.rows, Some(current))
    }
}

/// Sorts by surface, then pressure, then key.
fn sort(rows: &mut [ResultRow]) {
    rows.sort_by(|a, b| {
        a.surface
            .cmp(&b.surface)
            .then(a.case.mean_pressure_pa.total_cmp(&b.case.mean_pressure_pa))
            .then_with(|| a.key.cmp(&b.key))
    });
}

fn csv_text(rows: &[ResultRow]) -> String {
    let mut s = String::with_capacity(256 * (rows.len() + 1));
    s.push_str(&ResultRow::csv_header());
    s.push('\n');
    for r in rows {
        s.push_str(&r.csv_line());
        s.push('\n');
    }
    s
}

/// A file name for a surface's curve: its [`surface_folder`] name with
/// `.csv`.
pub fn curve_file_name(surface: &str) -> String {
    format!("{}.csv", surface_folder(surface))
}

/// Writes `results.jsonl`, `results.csv` (sorted, every row) into `dir`,
/// and `curves/` and `plots/` from the rows whose key is in `current` (all
/// rows when `None`). The rows of a surface make one curve per set of
/// parameters (material, half-space, preparation): where a surface has
/// several, each is its own curve, file and plot, named with its parameters.
/// Curve files and plots asperity wrote before and did not write now are
/// removed, so that the folder shows only the current curves.
fn write_all(
    dir: &Path,
    mut rows: Vec<ResultRow>,
    current: Option<&HashSet<String>>,
) -> Result<Vec<ResultRow>, SinkError> {
    sort(&mut rows);
    let mut jsonl = String::new();
    for r in &rows {
        jsonl.push_str(&serde_json::to_string(r).expect("rows serialise"));
        jsonl.push('\n');
    }
    write_atomically(&dir.join("results.jsonl"), jsonl.as_bytes())?;
    write_atomically(&dir.join("results.csv"), csv_text(&rows).as_bytes())?;
    let curves = crate::files::create_folder_within(dir, Path::new("curves")).map_err(io_err(&dir.join("curves")))?;
    // (surface, signature) -> rows, in the sorted order.
    let mut groups: std::collections::BTreeMap<(&str, String), Vec<&ResultRow>> = std::collections::BTreeMap::new();
    for r in rows.iter().filter(|r| current.is_none_or(|keys| keys.contains(&r.key))) {
        groups.entry((r.surface.as_str(), r.curve_signature())).or_default().push(r);
    }
    let several = |surface: &str| groups.keys().filter(|(s, _)| *s == surface).count() > 1;
    let mut written = HashSet::new();
    let mut points = Vec::new();
    for ((surface, signature), members) in &groups {
        let (label, file) = if several(surface) {
            use md5::{Digest, Md5};
            let d = Md5::digest(signature.as_bytes());
            let tag = format!("{:02x}{:02x}{:02x}{:02x}", d[0], d[1], d[2], d[3]);
            (format!("{surface} ({})", members[0].curve_parameters()), format!("{}~{tag}.csv", surface_folder(surface)))
        } else {
            (surface.to_string(), curve_file_name(surface))
        };
        let mut text = format!(
            "# load-area curve of {}: {}\n{}\n",
            // One line, whatever the name holds.
            crate::printable::escaped(surface),
            members[0].curve_parameters(),
            ResultRow::curve_header()
        );
        for r in members {
            text.push_str(&r.curve_line());
            text.push('\n');
        }
        write_atomically(&curves.join(&file), text.as_bytes())?;
        written.insert(file);
        points.extend(members.iter().map(|r| crate::export::CurvePoint {
            surface: label.clone(),
            mean_pressure: r.case.mean_pressure_pa,
            area_fraction: r.case.area_fraction,
            plastic_fraction: r.case.plastic_fraction,
            converged: r.case.converged,
        }));
    }
    remove_stale(&curves, &written, |path| {
        std::fs::read_to_string(path).is_ok_and(|t| t.starts_with("# load-area curve of "))
    })?;
    let plots = crate::files::create_folder_within(dir, Path::new("plots")).map_err(io_err(&dir.join("plots")))?;
    let mut drawn: HashSet<String> = ["area.svg".to_string(), "area.png".to_string()].into();
    if !points.is_empty() {
        crate::export::write_load_area_plots(&plots, &points, surface_folder)
            .map_err(|e| SinkError::Io { path: e.path, problem: e.problem })?;
        drawn.extend(points.iter().map(|p| format!("{}.png", surface_folder(&p.surface))));
    }
    remove_stale(&plots, &drawn, |path| path.extension().is_some_and(|e| e == "png"))?;
    Ok(rows)
}

/// Removes the files of `folder` not in `keep` that `is_ours` says asperity
/// wrote (the curves and plots of cases no longer run).
fn remove_stale(folder: &Path, keep: &HashSet<String>, is_ours: impl Fn(&Path) -> bool) -> Result<(), SinkError> {
    let entries = std::fs::read_dir(folder).map_err(io_err(folder))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let path = entry.path();
        let file = entry.file_type().is_ok_and(|t| t.is_file());
        if file && !keep.contains(&name) && !name.starts_with('.') && is_ours(&path) {
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
    }
    Ok(())
}

/// A folder or file stem for a surface, distinct for distinct names: the
/// name itself when it holds only letters, digits, `-`, `_` and `.`; else the
/// name with the other characters replaced by `_`, then `~` and eight hex
/// digits of the MD5 of the whole name (`scans/a b.tiff` is
/// `scans_a_b.tiff~1f0b35c4`), so that `a b` and `a_b` never share a file and
/// the same name always gets the same folder.
pub fn surface_folder(surface: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_.".contains(c);
    let clean: String = surface.chars().map(|c| if safe(c) { c } else { '_' }).collect();
    // `.` and `..` name folders of their own.
    if clean == surface && !surface.is_empty() && surface.chars().any(|c| c != '.') {
        return clean;
    }
    use md5::{Digest, Md5};
    let digest = Md5::digest(surface.as_bytes());
    format!("{clean}~{:02x}{:02x}{:02x}{:02x}", digest[0], digest[1], digest[2], digest[3])
}

/// Merges the results folders `dirs` (shards of one batch) into `out`: the
/// union of their rows by case key, written as one run writes them. When
/// `out` already holds results, its rows are part of the union (they come
/// first, so none of them is ever replaced or dropped). A folder whose
/// record is damaged before its last line is refused: `merge` cannot solve
/// the case again, a run of the batch on that folder can.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Vec<ResultRow>, SinkError> {
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let _lock = lock_folder(out)?;
    let destination = out.join("results.jsonl");
    refuse_link(&destination)?;
    let mut keys = HashSet::new();
    let mut rows = Vec::new();
    let mut take = |path: &Path| -> Result<(), SinkError> {
        let record = read_rows(path)?;
        if let Some((line, _, why)) = record.damaged.into_iter().next() {
            return Err(SinkError::Damaged { path: path.to_path_buf(), line, message: why });
        }
        rows.extend(record.rows.into_iter().filter(|r| keys.insert(r.key.clone())));
        Ok(())
    };
    take(&destination)?;
    for d in dirs {
        let path = d.join("results.jsonl");
        if !path.is_file() {
            return Err(SinkError::Io {
                path,
                problem: std::io::Error::new(std::io::ErrorKind::NotFound, "no results.jsonl in this folder"),
            });
        }
        take(&path)?;
    }
    write_all(out, rows, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn row(surface: &str, p: f64) -> ResultRow {
        ResultRow {
            surface: surface.into(),
            second: None,
            nx: 4,
            ny: 4,
            pixel_size_m: [1e-6, 1e-6],
            modulus_pa: 1e11,
            pmax_pa: None,
            periodic: false,
            case: CaseSummary {
                mean_pressure_pa: p,
                load_n: p * 1.6e-11,
                area_fraction: 0.25,
                plastic_fraction: 0.0,
                contact_nodes: 4,
                plastic_nodes: 0,
                approach_m: 1e-7,
                mean_gap_m: 2e-7,
                iterations: 10,
                converged: true,
                seconds: 0.01,
                max_pressure_pa: 3e9,
                error: 1e-9,
                residual: 1e-9,
                edge_contact_nodes: 0,
                termination: Some(crate::solver::Termination::Converged),
                load_error: 1e-12,
                iteration_seconds: 0.009,
                convolutions: Some(11),
                convolution_seconds: 0.008,
                residuals: crate::summary::Residuals {
                    gap_on_contact: 1e-9,
                    penetration_outside: 0.0,
                    opening_on_capped: 0.0,
                },
                contact_area_m2: 0.25 * 1.6e-11,
                sq_m: 1e-7,
                sdq: 0.1,
                reduced_pressure: p / 1e10,
                kappa: 0.25 / (p / 1e10),
                contact_on_filled_nodes: Some(0),
                elastic_energy_j: 1e-12,
                area_fraction_half: None,
                plastic_fraction_half: None,
                area_fraction_half_change: None,
                plastic_fraction_half_change: None,
                load_n_per_m: None,
                stress: crate::summary::StressFields::default(),
            },
            levelling: "plane".into(),
            holes: "fill".into(),
            undefined_points: 0,
            key: format!("{surface}-{p}"),
            channel: "Height".into(),
            version: crate::VERSION.into(),
            control: "load".into(),
        }
    }

    #[test]
    fn rows_written_by_earlier_versions_still_read() {
        // Before channels, termination, timings and the three residuals were kept.
        let mut json = serde_json::to_value(row("a", 1.0)).unwrap();
        for later in [
            "channel",
            "termination",
            "load_error",
            "iteration_seconds",
            "convolutions",
            "convolution_seconds",
            "residuals",
            "contact_area_m2",
            "sq_m",
            "sdq",
            "reduced_pressure",
            "kappa",
            "contact_on_filled_nodes",
            "elastic_energy_j",
            "version",
            "control",
        ] {
            json.as_object_mut().unwrap().remove(later).expect(later);
        }
        let old: ResultRow = serde_json::from_value(json).unwrap();
        assert_eq!(old.channel, "");
        assert_eq!(old.case.termination, None, "not recorded then");
        assert!(old.case.load_error.is_nan() && old.case.kappa.is_nan());
        assert_eq!((old.case.contact_on_filled_nodes, old.version.as_str(), old.control.as_str()), (None, "", ""));
        let header = ResultRow::csv_header();
        assert!(header.ends_with(",key,channel,version,control"), "{header}");
        assert_eq!(old.csv_line().split(',').count(), header.split(',').count());
        assert!(old.csv_line().contains(",plane,fill,0,a-1,"), "not recorded is empty: {}", old.csv_line());
    }

    #[test]
    fn the_csv_header_keeps_the_columns_scripts_read() {
        let header = ResultRow::csv_header();
        let names: Vec<&str> = header.split(',').collect();
        for name in [
            "surface",
            "second",
            "nx",
            "ny",
            "pixel_size_m",
            "pixel_size_y_m",
            "modulus_pa",
            "pmax_pa",
            "periodic",
            "mean_pressure_pa",
            "load_n",
            "area_fraction",
            "plastic_fraction",
            "contact_nodes",
            "plastic_nodes",
            "approach_m",
            "mean_gap_m",
            "iterations",
            "converged",
            "seconds",
            "max_pressure_pa",
            "error",
            "residual",
            "edge_contact_nodes",
            "levelling",
            "holes",
            "undefined_points",
            "key",
            "channel",
            "termination",
            "residuals_gap_on_contact",
            "contact_area_m2",
            "sq_m",
            "sdq",
            "reduced_pressure",
            "kappa",
            "contact_on_filled_nodes",
            "elastic_energy_j",
            "version",
        ] {
            assert_eq!(names.iter().filter(|n| **n == name).count(), 1, "{name} in {header}");
        }
        let line = row("a", 1.0).csv_line();
        assert_eq!(line.split(',').count(), names.len());
        let field = |name: &str| line.split(',').nth(names.iter().position(|n| *n == name).unwrap()).unwrap();
        assert_eq!(field("pixel_size_y_m"), "1e-6");
        assert_eq!(field("termination"), "converged");
        assert_eq!(field("pmax_pa"), "", "elastic: no p_max");
        assert_eq!(field("convolutions"), "11");
        let curve = ResultRow::curve_header();
        assert!(curve.starts_with("mean_pressure_pa,load_n,area_fraction,plastic_fraction,"), "{curve}");
        assert!(
            !curve.contains("seconds")
                && curve.ends_with(",modulus_pa,pmax_pa,periodic,levelling,holes,channel,version")
        );
    }

    /// The keys of the test rows of these cases.
    fn keys(cases: &[(&str, f64)]) -> HashSet<String> {
        cases.iter().map(|&(s, p)| row(s, p).key).collect()
    }

    #[test]
    fn curves_hold_only_the_current_cases_and_keep_other_parameters_apart() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = ResultsDir::open(dir.path()).unwrap();
        sink.append(row("a", 1.0)).unwrap();
        sink.append(row("a", 2.0)).unwrap();
        // An earlier manifest's case of "a" with another modulus and key.
        let mut other = row("a", 1.0);
        other.modulus_pa = 2e11;
        other.key = "old".into();
        sink.append(other.clone()).unwrap();
        let rows = sink.finish(&keys(&[("a", 1.0), ("a", 2.0)])).unwrap();
        assert_eq!(rows.len(), 3, "every row stays in the results");
        let curve = std::fs::read_to_string(dir.path().join("curves/a.csv")).unwrap();
        assert_eq!(curve.lines().count(), 4, "{curve}");
        assert!(
            curve.starts_with("# load-area curve of a: E* = 100.000 GPa") && curve.contains(",modulus_pa,"),
            "{curve}"
        );
        // Merged without a manifest, the two moduli make two curves.
        let out = tempfile::tempdir().unwrap();
        merge(&[dir.path().to_path_buf()], out.path()).unwrap();
        let mut files: Vec<String> = std::fs::read_dir(out.path().join("curves"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        files.sort();
        assert_eq!(files.len(), 2, "{files:?}");
        assert!(files.iter().all(|f| f.starts_with("a~")), "{files:?}");
        // Curves of cases no longer run are removed from the folder.
        let sink = ResultsDir::open(dir.path()).unwrap();
        sink.finish(&HashSet::new()).unwrap();
        assert!(!dir.path().join("curves/a.csv").exists());
        assert!(!dir.path().join("plots/a.png").exists());
    }

    #[test]
    fn a_second_writer_is_refused_naming_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let first = ResultsDir::open(dir.path()).unwrap();
        let e = ResultsDir::open(dir.path()).err().unwrap().to_string();
        assert!(
            e.contains("in use by another asperity run") && e.contains(&format!("PID {}", std::process::id())),
            "{e}"
        );
        assert!(e.contains("docs/cluster.md"), "{e}");
        drop(first);
        assert!(ResultsDir::open(dir.path()).is_ok(), "the lock goes with the run");
    }

    #[test]
    fn a_results_file_that_is_a_link_is_refused_and_its_target_left_alone() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        let precious = elsewhere.path().join("precious.txt");
        std::fs::write(&precious, "keep me").unwrap();
        std::os::unix::fs::symlink(&precious, dir.path().join("results.jsonl")).unwrap();
        let e = ResultsDir::open(dir.path()).err().unwrap().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(std::fs::read_to_string(&precious).unwrap(), "keep me");
    }

    #[test]
    fn rows_are_appended_then_rewritten_sorted_with_curves() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = ResultsDir::open(dir.path()).unwrap();
        for (s, p) in [("b", 2.0), ("a", 3.0), ("a", 1.0)] {
            sink.append(row(s, p)).unwrap();
        }
        let before = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
        assert_eq!(before.lines().count(), 4);
        let rows = sink.finish(&keys(&[("b", 2.0), ("a", 3.0), ("a", 1.0)])).unwrap();
        let order: Vec<(String, f64)> = rows.iter().map(|r| (r.surface.clone(), r.case.mean_pressure_pa)).collect();
        assert_eq!(order, vec![("a".into(), 1.0), ("a".into(), 3.0), ("b".into(), 2.0)]);
        let csv = std::fs::read_to_string(dir.path().join("results.csv")).unwrap();
        assert!(csv.lines().nth(1).unwrap().starts_with("a,,4,4,"), "{csv}");
        assert!(dir.path().join("curves/a.csv").is_file() && dir.path().join("curves/b.csv").is_file());
    }

    #[test]
    fn reopening_resumes_and_a_torn_last_line_is_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = ResultsDir::open(dir.path()).unwrap();
        sink.append(row("a", 1.0)).unwrap();
        sink.append(row("a", 2.0)).unwrap();
        drop(sink);
        let path = dir.path().join("results.jsonl");
        let mut f = OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"{\"surface\":\"a\",\"nx\":").unwrap();
        drop(f);
        let sink = ResultsDir::open(dir.path()).unwrap();
        assert_eq!(sink.resumed, 2);
        assert!(sink.torn_line_dropped);
        assert!(sink.contains("a-1") && sink.contains("a-2") && !sink.contains("a-3"));
        assert_eq!(std::fs::read_to_string(&path).unwrap().lines().count(), 2);
        // The CSV is rebuilt from the record.
        assert_eq!(std::fs::read_to_string(dir.path().join("results.csv")).unwrap().lines().count(), 3);
    }

    #[test]
    fn a_complete_last_line_without_line_end_is_dropped_and_redone() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("results.jsonl");
        let json = serde_json::to_string(&row("a", 1.0)).unwrap();
        std::fs::write(&path, format!("{json}\n{json}")).unwrap();
        let sink = ResultsDir::open(dir.path()).unwrap();
        assert_eq!(sink.resumed, 1);
        assert!(sink.torn_line_dropped);
    }

    #[test]
    fn a_damaged_line_before_the_last_is_set_aside_and_its_case_solved_again() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (serde_json::to_string(&row("a", 1.0)).unwrap(), serde_json::to_string(&row("a", 2.0)).unwrap());
        let path = dir.path().join("results.jsonl");
        let garbage = b"{\"surface\":\"a\",\"nx\":4\xff\n";
        let mut text = format!("{a}\n").into_bytes();
        text.extend_from_slice(garbage);
        text.extend_from_slice(format!("{b}\n{{\"torn").as_bytes());
        std::fs::write(&path, &text).unwrap();
        std::fs::write(dir.path().join(DAMAGED_LINES), "an earlier damaged line\n").unwrap();
        let sink = ResultsDir::open(dir.path()).unwrap();
        assert_eq!(sink.resumed, 2);
        assert_eq!(sink.set_aside.len(), 1);
        assert_eq!(sink.set_aside[0].0, 2, "{:?}", sink.set_aside);
        assert!(sink.contains("a-1") && sink.contains("a-2"));
        // The record keeps its complete rows as they were; the damaged line
        // is kept, byte for byte, after what the file held before.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{a}\n{b}\n"));
        let mut kept = b"an earlier damaged line\n".to_vec();
        kept.extend_from_slice(garbage);
        assert_eq!(std::fs::read(dir.path().join(DAMAGED_LINES)).unwrap(), kept);
        assert_eq!(std::fs::read_to_string(dir.path().join("results.csv")).unwrap().lines().count(), 3);
    }

    #[test]
    fn after_a_failed_append_the_file_ends_with_a_complete_line_and_nothing_more_is_appended() {
        let dir = tempfile::tempdir().unwrap();
        let mut sink = ResultsDir::open(dir.path()).unwrap();
        sink.append(row("a", 1.0)).unwrap();
        let path = dir.path().join("results.jsonl");
        let before = std::fs::read(&path).unwrap();
        // A write that puts part of its line down, then fails (a disk full
        // in the middle of the line).
        let mut torn = OpenOptions::new().append(true).open(&path).unwrap();
        torn.write_all(b"{\"surface\":\"a\",\"nx").unwrap();
        sink.jsonl.file = OpenOptions::new().write(true).open("/dev/full").unwrap();
        let e = sink.append(row("a", 2.0)).unwrap_err().to_string();
        assert!(e.contains("results.jsonl") && e.contains("No space left"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), before, "the part written is cut off again");
        assert!(sink.is_stopped() && !sink.contains("a-2"));
        // The disk has room again, but this run appends nothing more.
        sink.jsonl.file = crate::files::open_appending(&path).unwrap();
        let e = sink.append(row("a", 3.0)).unwrap_err().to_string();
        assert!(e.contains("nothing more is written"), "{e}");
        assert_eq!(std::fs::read(&path).unwrap(), before);
        drop(sink);
        let sink = ResultsDir::open(dir.path()).unwrap();
        assert_eq!((sink.resumed, sink.torn_line_dropped, sink.set_aside.len()), (1, false, 0));
    }

    #[test]
    fn merging_into_a_folder_that_holds_results_keeps_every_row_and_curve() {
        let (a, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let mut sa = ResultsDir::open(a.path()).unwrap();
        sa.append(row("x", 1.0)).unwrap();
        sa.append(row("y", 2.0)).unwrap();
        sa.finish(&keys(&[("x", 1.0), ("y", 2.0)])).unwrap();
        let mut so = ResultsDir::open(out.path()).unwrap();
        so.append(row("z", 3.0)).unwrap();
        so.append(row("x", 1.0)).unwrap();
        so.finish(&keys(&[("z", 3.0), ("x", 1.0)])).unwrap();
        let rows = merge(&[a.path().to_path_buf()], out.path()).unwrap();
        let cases: Vec<(&str, f64)> = rows.iter().map(|r| (r.surface.as_str(), r.case.mean_pressure_pa)).collect();
        assert_eq!(cases, [("x", 1.0), ("y", 2.0), ("z", 3.0)]);
        assert_eq!(std::fs::read_to_string(out.path().join("results.jsonl")).unwrap().lines().count(), 3);
        for curve in ["x.csv", "y.csv", "z.csv"] {
            assert!(out.path().join("curves").join(curve).is_file(), "{curve}");
        }
        // A source damaged before its last line is refused, naming it; the
        // destination is left as it was.
        let json = serde_json::to_string(&row("w", 1.0)).unwrap();
        std::fs::write(a.path().join("results.jsonl"), format!("{json}\ngarbage\n{json}\n")).unwrap();
        let before = std::fs::read(out.path().join("results.jsonl")).unwrap();
        let e = merge(&[a.path().to_path_buf()], out.path()).unwrap_err().to_string();
        assert!(e.contains("line 2 is damaged") && e.contains(&a.path().display().to_string()), "{e}");
        assert_eq!(std::fs::read(out.path().join("results.jsonl")).unwrap(), before);
    }

    #[test]
    fn merge_is_the_union_by_key_written_like_a_run() {
        let (a, b, all, out) = (
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
            tempfile::tempdir().unwrap(),
        );
        let rows = [row("x", 1.0), row("y", 2.0), row("x", 3.0)];
        let mut sa = ResultsDir::open(a.path()).unwrap();
        sa.append(rows[0].clone()).unwrap();
        sa.append(rows[1].clone()).unwrap();
        sa.finish(&keys(&[("x", 1.0), ("y", 2.0)])).unwrap();
        let mut sb = ResultsDir::open(b.path()).unwrap();
        sb.append(rows[2].clone()).unwrap();
        sb.append(rows[0].clone()).unwrap();
        sb.finish(&keys(&[("x", 3.0), ("x", 1.0)])).unwrap();
        let mut s = ResultsDir::open(all.path()).unwrap();
        for r in rows {
            s.append(r).unwrap();
        }
        s.finish(&keys(&[("x", 1.0), ("y", 2.0), ("x", 3.0)])).unwrap();
        merge(&[a.path().to_path_buf(), b.path().to_path_buf()], out.path()).unwrap();
        for f in ["results.csv", "results.jsonl", "curves/x.csv", "curves/y.csv"] {
            assert_eq!(std::fs::read(all.path().join(f)).unwrap(), std::fs::read(out.path().join(f)).unwrap(), "{f}");
        }
    }

    #[test]
    fn rows_round_trip_exactly_through_results_jsonl() {
        // Values whose shortest decimal form a best-effort parser rounds wrong.
        let mut r = row("a", 1e9);
        r.case.load_n = 1e9 * 2e-5 * 2e-5;
        r.case.approach_m = 1.1089222658566388e-7;
        r.case.error = 3.0433318288996816e-9;
        r.case.plastic_fraction = 0.9046483909415971;
        let dir = tempfile::tempdir().unwrap();
        let mut sink = ResultsDir::open(dir.path()).unwrap();
        sink.append(r.clone()).unwrap();
        drop(sink);
        let back = ResultsDir::open(dir.path()).unwrap();
        assert_eq!(back.rows()[0], r);
    }

    #[test]
    fn csv_fields_are_quoted_when_needed_and_curve_names_are_safe() {
        let mut r = row("scans/a,b \"x\".tiff", 1.0);
        r.second = Some("b.tiff".into());
        let line = r.csv_line();
        assert!(line.starts_with("\"scans/a,b \"\"x\"\".tiff\",b.tiff,"), "{line}");
        assert!(curve_file_name("scans/a b.tiff").starts_with("scans_a_b.tiff~"));
        assert_eq!(curve_file_name("rough-256.tiff"), "rough-256.tiff.csv");
    }

    #[test]
    fn names_that_sanitise_alike_get_distinct_folders() {
        let names = ["a b", "a_b", "a/b", "a\\b", "..", ".", "x~y"];
        let folders: HashSet<String> = names.iter().map(|n| surface_folder(n)).collect();
        assert_eq!(folders.len(), names.len(), "{folders:?}");
        assert_eq!(surface_folder("a_b"), "a_b");
        assert_eq!(surface_folder("a b"), surface_folder("a b"), "stable");
        assert!(folders.iter().all(|f| f != "." && f != ".." && !f.contains('/')));
    }
}
