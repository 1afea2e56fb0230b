//! Command-line parsing, error reporting and exit codes. No science here.

mod batch;
mod generate;
mod info;
mod input;
mod render;
mod solve;
mod solve_report;
mod stats;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use asperity::units::{Meaning, parse_plausible};

/// Exit code of a run in which some case did not converge.
pub const EXIT_NOT_CONVERGED: u8 = 3;

/// The exit codes, shown by `--help`.
const EXIT_CODES: &str = "Exit codes: 0 success; 1 error (bad input, unreadable file); 2 wrong usage; \
                          3 a case did not converge within --max-iter (its results are still reported); \
                          130, 143 stopped by SIGINT, SIGTERM (finished results kept).";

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
    Solve(Box<solve::SolveArgs>),
    /// Surface texture parameters (ISO 25178-2) and power spectral density.
    Stats(stats::StatsArgs),
    /// Many surfaces x many loads from a TOML manifest: tables, load-area curves, resumable.
    Batch(batch::BatchArgs),
    /// Merge the results folders of sharded batch runs.
    Merge(batch::MergeArgs),
    /// Write a synthetic surface: self-affine rough, or a sphere, cone or punch.
    Generate(generate::GenerateArgs),
    /// Draw any surface or map as a PNG or SVG picture with a colour bar and a scale bar.
    Render(render::RenderArgs),
    /// What a file holds: format, channels (name, unit, grid, size), instrument metadata.
    Info(info::InfoArgs),
}

/// A flag whose value is wrong, found after clap parsed it (`--pressure`
/// above p_max, `--tol 0.5`): exit code 2, as for clap's own usage errors.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// The error of a wrong flag value.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(message.into()))
}

/// 2 for a wrong flag value (a [`UsageError`], or a scale override that is
/// not positive or contradicts another), 1 for files and data.
fn exit_code(e: &anyhow::Error) -> u8 {
    use asperity::io::ScaleError;
    use asperity::prepare::PrepareError;
    let of_flags = |s: &ScaleError| matches!(s, ScaleError::NotPositive(..) | ScaleError::Conflict(..));
    let wrong_flag = e.chain().any(|c| {
        c.is::<UsageError>()
            || c.downcast_ref::<ScaleError>().is_some_and(of_flags)
            || matches!(c.downcast_ref::<PrepareError>(), Some(PrepareError::Scale { problem, .. }) if of_flags(problem))
    });
    if wrong_flag { 2 } else { 1 }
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

/// What a command still prints when a signal stops it (the JSON document of
/// the finished cases of `solve`), given the signal's name.
type OnStop = Box<dyn FnOnce(&'static str) + Send>;

static ON_STOP: std::sync::Mutex<Option<OnStop>> = std::sync::Mutex::new(None);

/// Sets what the command prints when SIGINT or SIGTERM stops it, before
/// it exits.
pub fn on_stop(finish: impl FnOnce(&'static str) + Send + 'static) {
    *ON_STOP.lock().unwrap_or_else(|e| e.into_inner()) = Some(Box::new(finish));
}

/// On SIGINT or SIGTERM: print what the command still owes for what it
/// finished ([`on_stop`]), remove the temporary files being written and exit
/// with 128 + the signal (130, 143). Rows and files already written stay
/// (every file asperity writes is replaced whole or appended a whole line at
/// a time, so none is left half-written).
fn exit_cleanly_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else { return };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let name = if signal == SIGINT { "SIGINT" } else { "SIGTERM" };
            let finish = ON_STOP.lock().unwrap_or_else(|e| e.into_inner()).take();
            if let Some(finish) = finish {
                finish(name);
            }
            asperity::files::remove_temporaries();
            eprintln!("asperity: stopped by {name}; what was finished is kept");
            std::process::exit(128 + signal);
        }
    });
}

/// A reader that closes the pipe early (`asperity solve ... --json | head`)
/// ends the command quietly, as it ends other Unix tools, instead of a panic
/// in the standard library's print on the write that fails. Rust ignores
/// SIGPIPE by default; this restores the system's default action.
fn stop_quietly_on_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: called at start-up before any other thread exists; SIG_DFL is
    // a valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// A write past the file-size limit (`ulimit -f`) fails with an error
/// (`File too large`) that asperity reports and recovers from like a full
/// disk, instead of the signal SIGXFSZ killing the process in the middle of
/// a write and leaving its temporary behind.
fn fail_writes_past_the_file_size_limit() {
    #[cfg(unix)]
    // SAFETY: called at start-up before any other thread exists; SIG_IGN is
    // a valid disposition for SIGXFSZ.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// Large arrays go back to the system as soon as they are freed. glibc's
/// malloc raises its threshold for mapping a block of its own each time such
/// a block is freed, up to 32 MiB, and serves later blocks below it from its
/// heap, which it keeps: one solve of 1024^2 nodes then peaks 16 MiB (27 %)
/// above what it holds, and the memory guard's estimate (what is held) would
/// be short by that much. A fixed threshold of 128 KiB, glibc's default,
/// keeps the mapping of every large block.
fn return_large_blocks_to_the_system() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets a tuning parameter of the allocator; called
    // at start-up before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

pub fn main() -> ExitCode {
    stop_quietly_on_closed_pipe();
    fail_writes_past_the_file_size_limit();
    return_large_blocks_to_the_system();
    let cli = Cli::parse();
    exit_cleanly_on_signals();
    let result = match cli.command {
        Command::Solve(args) => solve::run(*args),
        Command::Stats(args) => stats::run(args),
        Command::Batch(args) => batch::run_batch(args),
        Command::Merge(args) => batch::run_merge(args),
        Command::Generate(args) => generate::run(args),
        Command::Render(args) => render::run(args),
        Command::Info(args) => info::run(args),
    };
    match result {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::NotConverged) => ExitCode::from(EXIT_NOT_CONVERGED),
        Ok(Outcome::Failed) => ExitCode::FAILURE,
        Err(e) => {
            // One line, whatever text of a file or a name it quotes.
            eprintln!("asperity: error: {}", asperity::printable::escaped(&error_message(&e)));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The error and its causes joined by `: ` (each error of the library holds
/// its cause in its own message and does not give it again as its
/// `source()`), then the flags that would mend it, where the library's error
/// (worded for any caller) says what to give.
fn error_message(e: &anyhow::Error) -> String {
    match flag_hint(e) {
        Some(hint) => format!("{e:#} ({hint})"),
        None => format!("{e:#}"),
    }
}

/// The command-line flags that give what an error of the library asks for.
fn flag_hint(e: &anyhow::Error) -> Option<String> {
    use asperity::io::{ScaleError, Setting};
    use asperity::prepare::PrepareError;
    use asperity::surface::SurfaceError;
    let flag = |s: &Setting| match s {
        Setting::PixelSize => "--pixel-size",
        Setting::Size => "--size",
        Setting::HeightScale => "--height-scale",
        Setting::HeightUnit => "--height-unit",
    };
    for cause in e.chain() {
        let scale = match cause.downcast_ref::<PrepareError>() {
            Some(PrepareError::Scale { problem, .. }) => Some(problem),
            _ => cause.downcast_ref::<ScaleError>(),
        };
        if let Some(s) = scale {
            return match s {
                ScaleError::NoPixelSize(_) => Some("--pixel-size or --size".into()),
                ScaleError::IntegerNeedsScale => Some("--height-scale or --height-unit".into()),
                ScaleError::NoHeightUnit => Some("--height-unit or --height-scale".into()),
                ScaleError::Conflict(a, b, _) => Some(format!("{} and {}", flag(a), flag(b))),
                ScaleError::NotPositive(s, _) => Some(flag(s).into()),
                _ => None,
            };
        }
        let surface = match cause.downcast_ref::<PrepareError>() {
            Some(PrepareError::Surface { problem, .. }) => Some(problem),
            _ => cause.downcast_ref::<SurfaceError>(),
        };
        if let Some(SurfaceError::Holes { .. }) = surface {
            return Some("--holes fill or --holes low".into());
        }
        if let Some(PrepareError::NotHeights { hint, .. }) = cause.downcast_ref::<PrepareError>() {
            return hint.starts_with("choose a channel").then(|| "--channel".into());
        }
    }
    None
}

/// `n` and the word for it: `1 case`, `2 cases`.
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// clap value parser for a quantity that stands for `meaning` (`0.39um`,
/// `100GPa`), in SI units; a bare number only where it is plausible as SI
/// (`--modulus 100` is refused with both readings).
fn plausible(meaning: Meaning) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text| parse_plausible(text, meaning).map_err(|e| e.to_string())
}

/// clap value parser for a folder asperity writes into (`--maps`, `batch
/// -o`): refused at once, as a usage error naming it, when it cannot be one.
fn output_folder(text: &str) -> Result<std::path::PathBuf, String> {
    let path = std::path::PathBuf::from(text);
    match asperity::files::unusable_folder(&path) {
        Some(why) => Err(format!("{} cannot be the folder to write into: {why}", path.display())),
        None => Ok(path),
    }
}

/// clap value parser for a file asperity writes (`--psd`, `generate -o`,
/// `render -o`): refused at once, as a usage error naming it, when it cannot
/// be written.
fn output_file(text: &str) -> Result<std::path::PathBuf, String> {
    let path = std::path::PathBuf::from(text);
    match asperity::files::unusable_file(&path) {
        Some(why) => Err(format!("{} cannot be written: {why}", path.display())),
        None => Ok(path),
    }
}

/// clap value parser for map sizes: the longer side of a map in pixels.
fn map_size(text: &str) -> Result<u32, String> {
    let n: i64 = text.trim().parse().map_err(|_| format!("'{text}' is not a whole number of pixels"))?;
    asperity::export::maps::check_map_size(n)
}

#[cfg(test)]
mod tests {
    use super::error_message;
    use asperity::io::ScaleError;
    use asperity::prepare::PrepareError;

    #[test]
    fn each_cause_is_printed_once_and_the_flag_hint_found_inside_the_library_error() {
        let e = anyhow::Error::new(std::io::Error::other("disk full")).context("writing out.csv");
        assert_eq!(error_message(&e), "writing out.csv: disk full");
        let e =
            anyhow::Error::new(PrepareError::Scale { path: "scan.txt".into(), problem: ScaleError::IntegerNeedsScale });
        let message = error_message(&e);
        assert!(
            message.starts_with("scan.txt: ") && message.ends_with(" (--height-scale or --height-unit)"),
            "{message}"
        );
        let cause = ScaleError::IntegerNeedsScale.to_string();
        assert_eq!(message.matches(&cause).count(), 1, "{message}");
    }
}
