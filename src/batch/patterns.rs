//! The files a manifest's pattern (`path = "scans/*.tiff"`) names.
//!
//! A pattern's components are matched one folder at a time, with the rules
//! of the `glob` crate's `Pattern` (`*`, `?`, `[...]`, `**` for any number
//! of folders; `*` matches a leading dot). The folders are listed here
//! rather than by `glob::glob`, which passes over names that are not UTF-8
//! without a word: a file is either found, whatever bytes its name holds,
//! or its folder is reported as one that could not be listed.

use std::ffi::OsString;
use std::path::{Component, Path, PathBuf};

use glob::{MatchOptions, Pattern};

/// What a pattern found: the files, sorted, and the folders that could not
/// be listed (with why).
#[derive(Debug, Default)]
pub struct Found {
    /// The regular files whose path matches, sorted.
    pub files: Vec<PathBuf>,
    /// Folders the pattern reaches into that could not be listed: `(folder,
    /// why)`.
    pub unlisted: Vec<(PathBuf, String)>,
}

/// True when `text` holds a pattern character (`*`, `?`, `[`).
pub fn is_pattern(text: &str) -> bool {
    text.contains(['*', '?', '['])
}

/// The files under `base` (the manifest's folder; an absolute pattern
/// ignores it) that `pattern` names; `skip` leaves out what it says
/// (the results folder's own files).
pub fn expand(base: &Path, pattern: &str, skip: &dyn Fn(&Path) -> bool) -> Result<Found, glob::PatternError> {
    let full = Path::new(pattern);
    let mut root = if full.is_absolute() { PathBuf::from("/") } else { base.to_path_buf() };
    let mut parts: Vec<String> = Vec::new();
    for c in full.components() {
        match c {
            Component::Normal(s) => parts.push(s.to_string_lossy().to_string()),
            Component::ParentDir => parts.push("..".into()),
            Component::CurDir | Component::RootDir | Component::Prefix(_) => {}
        }
    }
    // The literal folders before the first component with a pattern.
    let literal = parts.iter().take_while(|p| !is_pattern(p)).count().min(parts.len().saturating_sub(1));
    for p in &parts[..literal] {
        root.push(p);
    }
    let rest = &parts[literal..];
    let matcher = Pattern::new(&rest.join("/"))?;
    let deep = rest.iter().any(|p| p == "**");
    let mut found = Found::default();
    let mut walk = Walk { matcher: &matcher, deep, depth: rest.len(), skip, found: &mut found };
    walk.visit(&root, &mut Vec::new());
    found.files.sort();
    Ok(found)
}

/// A walk of the folders under a pattern's literal root.
struct Walk<'a> {
    matcher: &'a Pattern,
    /// The pattern has `**`: any depth.
    deep: bool,
    /// The pattern's components below the root.
    depth: usize,
    skip: &'a dyn Fn(&Path) -> bool,
    found: &'a mut Found,
}

impl Walk<'_> {
    /// Lists `dir`, whose path below the root is `below`.
    fn visit(&mut self, dir: &Path, below: &mut Vec<OsString>) {
        // The folder of a manifest named without one (`batch m.toml`) is
        // the empty path: listed as `.`, its files named without `./`.
        let listed = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
        let entries = match std::fs::read_dir(listed) {
            Ok(e) => e,
            Err(e) => {
                // The root of a pattern that names no existing folder
                // matches nothing, as `glob` has it; a folder found and not
                // listed is said.
                if !below.is_empty() || listed.exists() {
                    self.found.unlisted.push((dir.to_path_buf(), e.to_string()));
                }
                return;
            }
        };
        let mut names: Vec<OsString> = entries.flatten().map(|e| e.file_name()).collect();
        names.sort();
        for name in names {
            let path = dir.join(&name);
            below.push(name);
            let shown: Vec<String> = below.iter().map(|n| n.to_string_lossy().to_string()).collect();
            let rel = shown.join("/");
            let options = MatchOptions { case_sensitive: true, require_literal_separator: true, ..Default::default() };
            if path.is_file() {
                let within = below.len() <= self.depth.max(1) || self.deep;
                if within && self.matcher.matches_with(&rel, options) && !(self.skip)(&path) {
                    self.found.files.push(path);
                }
            } else if path.is_dir() && (below.len() < self.depth || self.deep) {
                // Under `**` a link to a folder is not followed: it could
                // lead back up and round for ever.
                let link = std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink());
                if !(self.deep && link) {
                    self.visit(&path, below);
                }
            }
            below.pop();
        }
    }
}

/// The name a file found by a pattern goes by: its path below the
/// manifest's folder, `/`-separated, with any bytes that are not UTF-8
/// written as `\xNN` (so that two such names never read alike).
pub fn file_name(path: &Path, base: &Path) -> String {
    let rel = path.strip_prefix(base).unwrap_or(path);
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStrExt;
        let bytes = rel.as_os_str().as_bytes();
        let mut out = String::with_capacity(bytes.len());
        for chunk in bytes.utf8_chunks() {
            out.push_str(chunk.valid());
            for b in chunk.invalid() {
                out.push_str(&format!("\\x{b:02x}"));
            }
        }
        out
    }
    #[cfg(not(unix))]
    {
        rel.to_string_lossy().to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::ffi::OsStrExt;

    fn names(found: &Found, base: &Path) -> Vec<String> {
        found.files.iter().map(|f| file_name(f, base)).collect()
    }

    #[test]
    fn names_that_are_not_utf8_are_found_and_named_by_their_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let base = dir.path();
        let odd = std::ffi::OsStr::from_bytes(b"a\xff.tiff");
        std::fs::write(base.join(odd), "x").unwrap();
        std::fs::write(base.join("b.tiff"), "x").unwrap();
        std::fs::write(base.join("c.txt"), "x").unwrap();
        let sub = base.join(std::ffi::OsStr::from_bytes(b"s\xfe"));
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("d.tiff"), "x").unwrap();
        std::fs::create_dir_all(base.join("deep/er")).unwrap();
        std::fs::write(base.join("deep/er/e.tiff"), "x").unwrap();
        let keep = |_: &Path| false;
        let found = expand(base, "*.tiff", &keep).unwrap();
        assert_eq!(names(&found, base), ["a\\xff.tiff", "b.tiff"]);
        assert_eq!(names(&expand(base, "*/*.tiff", &keep).unwrap(), base), ["s\\xfe/d.tiff"]);
        let all = names(&expand(base, "**/*.tiff", &keep).unwrap(), base);
        assert_eq!(all, ["a\\xff.tiff", "b.tiff", "deep/er/e.tiff", "s\\xfe/d.tiff"]);
        assert_eq!(names(&expand(base, "deep/*/?.tiff", &keep).unwrap(), base), ["deep/er/e.tiff"]);
        assert_eq!(names(&expand(base, "[ab]*.tiff", &keep).unwrap(), base), ["a\\xff.tiff", "b.tiff"]);
        // Absolute patterns, and the skipping of the results' files.
        let absolute = format!("{}/*.tiff", base.display());
        let skip = |p: &Path| p.ends_with("b.tiff");
        assert_eq!(names(&expand(Path::new("/elsewhere"), &absolute, &skip).unwrap(), base), ["a\\xff.tiff"]);
        assert!(expand(base, "none/*.tiff", &keep).unwrap().files.is_empty());
        assert!(expand(base, "[", &keep).is_err());
    }
}
