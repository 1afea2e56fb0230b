//! Zip archives (X3P, Sensofar PLUx): which entries they hold, and an
//! entry's bytes read with a bound, never trusting the size the archive
//! states for the allocation.

use std::io::{Cursor, Read};

/// A zip archive held in memory.
pub(super) type Archive<'a> = zip::ZipArchive<Cursor<&'a [u8]>>;

/// The zip archive in `bytes` and the names of its entries, or why it
/// cannot be read.
pub(super) fn open(bytes: &[u8]) -> Result<(Archive<'_>, Vec<String>), String> {
    let archive = zip::ZipArchive::new(Cursor::new(bytes)).map_err(|e| format!("not a readable zip archive: {e}"))?;
    let names = archive.file_names().filter_map(|n| n.ok().map(|n| n.to_string())).collect();
    Ok((archive, names))
}

/// The names of the entries of the zip archive in `bytes`, or `None` when
/// the bytes are not a readable zip archive.
pub(super) fn entry_names(bytes: &[u8]) -> Option<Vec<String>> {
    if !bytes.starts_with(b"PK\x03\x04") {
        return None;
    }
    open(bytes).ok().map(|(_, names)| names)
}

/// The entry whose last path component is `file` (any case), if any.
pub(super) fn find_entry(names: &[String], file: &str) -> Option<String> {
    names.iter().find(|n| n.rsplit('/').next().is_some_and(|f| f.eq_ignore_ascii_case(file))).cloned()
}

/// Reads at most `limit` bytes of the entry `name`; more is an error (a
/// message naming the entry). The size the zip header states is not trusted.
pub(super) fn read_entry(archive: &mut Archive<'_>, name: &str, limit: u64) -> Result<Vec<u8>, String> {
    let file = archive.by_name(name).map_err(|e| format!("{name}: {e}"))?;
    let mut out = Vec::new();
    file.take(limit + 1).read_to_end(&mut out).map_err(|e| format!("{name}: {e}"))?;
    if out.len() as u64 > limit {
        return Err(format!("{name} holds more than the {limit} bytes expected"));
    }
    Ok(out)
}
