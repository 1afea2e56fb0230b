//! Writing files so that nothing a user has is lost or half-written.
//!
//! * [`write_atomically`] writes a whole file through a temporary created
//!   exclusively, under an unpredictable name, in the same folder, then
//!   renames it into place: a reader sees the old file or the new one, a
//!   failed write leaves the old file and no temporary, and a symbolic link
//!   at the destination is replaced, never followed.
//! * [`open_appending`] opens a file to append records to, refusing a
//!   symbolic link.
//! * [`remove_temporaries`] deletes the temporaries still being written, for
//!   a signal handler to call before the process exits.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporaries being written now, removed by [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the list was held leaves it usable: it is only paths.
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Writes `bytes` to `path` atomically (see the module's documentation).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_else(|| "out".into());
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // Created as `touch` would create the file (0666 less the umask), not
    // the temporary's private 0600: the result is for colleagues too.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut temp = builder.tempfile_in(folder).map_err(message_only)?;
    let temp_path = temp.path().to_path_buf();
    temporaries().push(temp_path.clone());
    let result = (|| {
        // A file replaced keeps its mode, as a file written over in place
        // would (a link is replaced, and its target's mode is not taken).
        if let Some(existing) = std::fs::symlink_metadata(path).ok().filter(|m| m.is_file()) {
            temp.as_file().set_permissions(existing.permissions())?;
        }
        temp.write_all(bytes)?;
        temp.as_file().sync_all()?;
        temp.persist(path).map(|_| ()).map_err(|e| e.error)
    })();
    temporaries().retain(|p| p != &temp_path);
    result
}

/// The error with its message alone: tempfile's errors name the temporary
/// file in their message and give the bare OS error again as their
/// `source()`, which a printer of the chain of causes would print twice.
fn message_only(e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), e.to_string())
}

/// Opens `path` to append to, creating it; a symbolic link is refused
/// (the error names it), so appending never writes through a link.
pub fn open_appending(path: &Path) -> std::io::Result<File> {
    let mut options = OpenOptions::new();
    options.create(true).append(true);
    no_follow(&mut options);
    options.open(path).map_err(|e| link_error(path, e))
}

/// Opens an existing `path` to write in place (to cut a torn line), refusing
/// a symbolic link.
pub fn open_writing(path: &Path) -> std::io::Result<File> {
    let mut options = OpenOptions::new();
    options.write(true);
    no_follow(&mut options);
    options.open(path).map_err(|e| link_error(path, e))
}

#[cfg(unix)]
fn no_follow(options: &mut OpenOptions) {
    use std::os::unix::fs::OpenOptionsExt;
    options.custom_flags(libc::O_NOFOLLOW);
}

#[cfg(not(unix))]
fn no_follow(_: &mut OpenOptions) {}

/// The error of opening a symbolic link with `O_NOFOLLOW`, said plainly.
fn link_error(path: &Path, e: std::io::Error) -> std::io::Error {
    let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
    if is_link {
        std::io::Error::other(format!(
            "{} is a symbolic link: asperity does not write through links in a results folder",
            path.display()
        ))
    } else {
        e
    }
}

/// Creates the folder `root/relative` and every folder between, refusing a
/// symbolic link at any of them (so nothing is written through a link
/// planted inside `root`); `root` itself may be a link the user chose.
pub fn create_folder_within(root: &Path, relative: &Path) -> std::io::Result<PathBuf> {
    let mut at = root.to_path_buf();
    for part in relative.components() {
        at.push(part);
        match std::fs::symlink_metadata(&at) {
            Ok(m) if m.file_type().is_symlink() => {
                return Err(std::io::Error::other(format!(
                    "{} is a symbolic link: asperity does not write through links in a results folder",
                    at.display()
                )));
            }
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(std::io::Error::other(format!("{} is a file, where a folder is needed", at.display())));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => match std::fs::create_dir(&at) {
                Ok(()) => {}
                // Another thread made it meanwhile.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && at.is_dir() => {}
                Err(e) => return Err(e),
            },
            Err(e) => return Err(e),
        }
    }
    Ok(at)
}

/// The length of `path` if it is a regular file (following a link the user
/// gave); a FIFO, a device, a socket or a folder is refused before anything
/// is read from it (a FIFO would block, `/dev/zero` never ends).
pub fn regular_file(path: &Path) -> std::io::Result<u64> {
    let meta = std::fs::metadata(path)?;
    if meta.is_file() {
        return Ok(meta.len());
    }
    let what = if meta.is_dir() {
        "a folder"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            let t = meta.file_type();
            if t.is_fifo() {
                "a FIFO"
            } else if t.is_char_device() || t.is_block_device() {
                "a device"
            } else if t.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        }
        #[cfg(not(unix))]
        {
            "not a regular file"
        }
    };
    Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, format!("{what}, not a file asperity can read")))
}

/// Why `path` cannot be a folder that asperity makes (with the folders
/// above it) and writes into, checked before any work whose results would
/// go there: a file in its place, an existing folder above it that is not a
/// folder (a file, a device), or one that cannot be written to. `None` when
/// it can be. Nothing is created.
pub fn unusable_folder(path: &Path) -> Option<String> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => return unwritable(path),
        Ok(_) => return Some("a file is there, where a folder is needed".into()),
        Err(_) => {}
    }
    // The nearest folder above that exists must be a folder, writable.
    let mut above = path.parent();
    while let Some(p) = above {
        let p = if p.as_os_str().is_empty() { Path::new(".") } else { p };
        match std::fs::metadata(p) {
            Ok(m) if m.is_dir() => return unwritable(p),
            Ok(_) => return Some(format!("{} is not a folder", p.display())),
            Err(_) => above = p.parent(),
        }
    }
    None
}

/// Why `path` cannot be a file that asperity writes (through a temporary
/// beside it): a folder in its place, or a folder to hold it that does not
/// exist, is not a folder or cannot be written to. `None` when it can be.
pub fn unusable_file(path: &Path) -> Option<String> {
    if path.is_dir() {
        return Some("a folder is there, where a file is to be written".into());
    }
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match std::fs::metadata(folder) {
        Ok(m) if m.is_dir() => unwritable(folder),
        Ok(_) => Some(format!("{} is not a folder", folder.display())),
        Err(e) => Some(format!("its folder {}: {}", folder.display(), message_only(e))),
    }
}

/// Why the folder `dir` cannot be written to, if it cannot.
fn unwritable(dir: &Path) -> Option<String> {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        // SAFETY: `c` is a valid NUL-terminated path for the call's duration.
        if unsafe { libc::access(c.as_ptr(), libc::W_OK) } != 0 {
            let e = std::io::Error::last_os_error();
            return Some(format!("{} cannot be written to: {e}", dir.display()));
        }
    }
    #[cfg(not(unix))]
    let _ = dir;
    None
}

/// Deletes every temporary being written; for a signal handler, before the
/// process exits.
pub fn remove_temporaries() {
    for path in temporaries().drain(..) {
        let _ = std::fs::remove_file(path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_replaces_a_link_and_leaves_its_target_alone() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("precious.txt");
        std::fs::write(&target, "keep me").unwrap();
        let link = dir.path().join("results.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_atomically(&link, b"rows").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
        assert!(!std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&link).unwrap(), "rows");
        // No temporary is left, and none has a predictable name.
        let names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    #[test]
    fn files_written_are_as_readable_as_the_umask_allows_and_replaced_files_keep_their_mode() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        // The umask of this process, as the kernel applies it to a new file.
        let probe = dir.path().join("probe");
        std::fs::File::create(&probe).unwrap();
        let touched = mode(&probe);
        let new = dir.path().join("new.csv");
        write_atomically(&new, b"rows").unwrap();
        assert_eq!(mode(&new), touched, "as touch would make it");
        let old = dir.path().join("old.csv");
        std::fs::write(&old, "old").unwrap();
        std::fs::set_permissions(&old, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomically(&old, b"new").unwrap();
        assert_eq!((mode(&old), std::fs::read_to_string(&old).unwrap().as_str()), (0o640, "new"));
    }

    #[test]
    fn appending_refuses_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("precious.txt");
        std::fs::write(&target, "keep me").unwrap();
        let link = dir.path().join("results.jsonl");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        let e = open_appending(&link).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert!(open_writing(&link).is_err());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep me");
    }

    #[test]
    fn folders_are_made_without_following_a_planted_link() {
        let dir = tempfile::tempdir().unwrap();
        let elsewhere = tempfile::tempdir().unwrap();
        std::os::unix::fs::symlink(elsewhere.path(), dir.path().join("maps")).unwrap();
        let e = create_folder_within(dir.path(), Path::new("maps/a/10MPa")).unwrap_err().to_string();
        assert!(e.contains("symbolic link"), "{e}");
        assert_eq!(std::fs::read_dir(elsewhere.path()).unwrap().count(), 0);
        let made = create_folder_within(dir.path(), Path::new("curves/x")).unwrap();
        assert!(made.is_dir());
    }

    #[test]
    fn only_regular_files_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.txt");
        std::fs::write(&file, "1 2").unwrap();
        assert_eq!(regular_file(&file).unwrap(), 3);
        assert!(regular_file(dir.path()).unwrap_err().to_string().contains("a folder"));
        assert!(regular_file(Path::new("/dev/zero")).unwrap_err().to_string().contains("a device"));
        let fifo = dir.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        assert!(regular_file(&fifo).unwrap_err().to_string().contains("a FIFO"));
    }

    #[test]
    fn a_temporary_that_cannot_be_made_gives_its_cause_once() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("file"), "not a folder").unwrap();
        let e = write_atomically(&dir.path().join("file/out.csv"), b"rows").unwrap_err();
        let message = e.to_string();
        // The message names the temporary; the OS error is in it, not again
        // as a source.
        assert!(message.contains("at path") && message.contains("os error"), "{message}");
        assert!(std::error::Error::source(&e).is_none(), "{message}");
    }

    #[test]
    fn output_paths_that_cannot_be_a_folder_or_a_file_are_told_before_anything_is_written() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("file");
        std::fs::write(&file, "x").unwrap();
        assert_eq!(unusable_folder(&dir.path().join("new/deeper")), None);
        assert_eq!(unusable_folder(dir.path()), None);
        assert!(unusable_folder(&file).unwrap().contains("a file is there"));
        let e = unusable_folder(&file.join("maps")).unwrap();
        assert!(e.contains("is not a folder") && e.contains("file"), "{e}");
        assert!(unusable_folder(Path::new("/dev/null/maps")).unwrap().contains("/dev/null is not a folder"));
        assert!(!dir.path().join("new").exists(), "nothing is created");
        assert_eq!(unusable_file(&dir.path().join("psd.csv")), None);
        assert_eq!(unusable_file(&file), None, "an existing file is replaced");
        assert!(unusable_file(dir.path()).unwrap().contains("a folder is there"));
        assert!(unusable_file(&dir.path().join("none/psd.csv")).unwrap().contains("No such file"));
        assert!(unusable_file(&file.join("psd.csv")).unwrap().contains("is not a folder"));
    }

    #[test]
    fn a_failed_write_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        // The destination is a folder: the rename fails.
        let blocked = dir.path().join("blocked");
        std::fs::create_dir(blocked.join("x").parent().unwrap()).unwrap();
        std::fs::write(blocked.join("x"), "in the way").unwrap();
        assert!(write_atomically(&blocked, b"data").is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // The list is shared by every test writing at the same time: only
        // this write's own temporary must be gone from it.
        assert!(!temporaries().iter().any(|p| p.starts_with(dir.path())));
    }
}
