//! The maps of a batch's case, tied to the case: every map records the
//! case's key, and `case.json`, written after them, lists them with it.
//!
//! A case's folder is named by its surface and load alone, so two runs of a
//! manifest with another material write the same folder: without a key a
//! later run could not tell that `pressure.tiff` holds another material's
//! solution. The key goes where each format keeps text: a `tEXt` chunk
//! (`asperity-case-key`) of a PNG, a line `asperity_case_key=` of a float
//! TIFF's ImageDescription, a comment at the head of an SVG.

use std::io::{Read, Seek};
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::ExportError;

/// The record of a case's maps in its folder.
pub const CASE_RECORD: &str = "case.json";

/// The PNG text keyword, and the TIFF and SVG key, of a map's case.
const PNG_KEYWORD: &str = "asperity-case-key";
const TEXT_KEY: &str = "asperity_case_key";

/// `case.json`: the case and the maps written for it.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
struct CaseRecord {
    /// The case key (a batch row's `key`).
    key: String,
    /// The maps' file names, in the case's folder.
    maps: Vec<String>,
}

/// `png` with a `tEXt` chunk holding `key` after its header chunk.
pub(super) fn png_with_key(png: Vec<u8>, key: &str) -> Vec<u8> {
    // Signature (8 bytes), then IHDR: length (4), type (4), 13 bytes, CRC (4).
    const AFTER_HEADER: usize = 8 + 4 + 4 + 13 + 4;
    if png.len() < AFTER_HEADER || &png[12..16] != b"IHDR" {
        return png;
    }
    let mut body = Vec::with_capacity(4 + PNG_KEYWORD.len() + 1 + key.len());
    body.extend_from_slice(b"tEXt");
    body.extend_from_slice(PNG_KEYWORD.as_bytes());
    body.push(0);
    body.extend_from_slice(key.as_bytes());
    let mut crc = flate2::Crc::new();
    crc.update(&body);
    let mut out = Vec::with_capacity(png.len() + body.len() + 8);
    out.extend_from_slice(&png[..AFTER_HEADER]);
    out.extend_from_slice(&((body.len() - 4) as u32).to_be_bytes());
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc.sum().to_be_bytes());
    out.extend_from_slice(&png[AFTER_HEADER..]);
    out
}

/// `svg` with a comment holding `key` after its first line.
pub(super) fn svg_with_key(svg: String, key: &str) -> String {
    match svg.split_once('\n') {
        Some((first, rest)) => format!("{first}\n<!-- {TEXT_KEY}={key} -->\n{rest}"),
        None => svg,
    }
}

/// The note a float TIFF of the case carries in its ImageDescription.
pub(super) fn tiff_note(key: &str) -> (&'static str, String) {
    (TEXT_KEY, key.to_string())
}

/// The case key a map file records, if it is a map asperity wrote for a
/// case of a batch (a regular file, not a link).
pub fn map_key(path: &Path) -> Option<String> {
    let meta = std::fs::symlink_metadata(path).ok()?;
    if !meta.is_file() {
        return None;
    }
    let extension = path.extension()?.to_str()?.to_ascii_lowercase();
    let mut file = std::fs::File::open(path).ok()?;
    match extension.as_str() {
        "png" => png_key(&mut file),
        "tif" | "tiff" => tiff_key(file),
        "svg" => {
            let mut head = vec![0u8; 4096];
            let n = file.read(&mut head).ok()?;
            let text = String::from_utf8_lossy(&head[..n]);
            let at = text.find(&format!("<!-- {TEXT_KEY}="))? + 5 + TEXT_KEY.len() + 1;
            Some(text[at..].split_once(" -->")?.0.to_string())
        }
        _ => None,
    }
}

/// The key in a PNG's `tEXt` chunks before its image data.
fn png_key(file: &mut std::fs::File) -> Option<String> {
    let mut signature = [0u8; 8];
    file.read_exact(&mut signature).ok()?;
    loop {
        let mut head = [0u8; 8];
        file.read_exact(&mut head).ok()?;
        let length = u32::from_be_bytes(head[..4].try_into().ok()?) as u64;
        match &head[4..] {
            b"IDAT" | b"IEND" => return None,
            b"tEXt" if length < 4096 => {
                let mut body = vec![0u8; length as usize];
                file.read_exact(&mut body).ok()?;
                if let Some(value) = body.strip_prefix(PNG_KEYWORD.as_bytes()).and_then(|b| b.strip_prefix(&[0])) {
                    return String::from_utf8(value.to_vec()).ok();
                }
                file.seek(std::io::SeekFrom::Current(4)).ok()?;
            }
            _ => {
                file.seek(std::io::SeekFrom::Current(length as i64 + 4)).ok()?;
            }
        }
    }
}

/// The key in a float TIFF's ImageDescription (its header and first
/// directory are read, not its samples).
fn tiff_key(file: std::fs::File) -> Option<String> {
    let mut decoder = tiff::decoder::Decoder::new(std::io::BufReader::new(file)).ok()?;
    let text = decoder.get_tag_ascii_string(tiff::tags::Tag::ImageDescription).ok()?;
    text.lines().find_map(|l| l.strip_prefix(TEXT_KEY)?.strip_prefix('=')).map(str::to_string)
}

/// The file names of the maps asperity writes into a case's folder: the
/// case's maps and profile plots, the von Mises planes and section.
fn is_map_name(name: &str) -> bool {
    super::CASE_MAP_FILES.contains(&name)
        || super::PROFILE_FILES.contains(&name)
        || (name.starts_with("von-mises-") && (name.ends_with(".png") || name.ends_with(".tiff")))
}

/// Writes `case.json` into the case folder `dir` once its maps are drawn:
/// the maps there that record `key` are the case's, listed; maps of another
/// case there (an earlier run's, of other depths or another material) are
/// removed, so that the folder holds this case's maps alone.
pub fn write_case_record(dir: &Path, key: &str) -> Result<(), ExportError> {
    let entries = std::fs::read_dir(dir).map_err(|problem| ExportError { path: dir.to_path_buf(), problem })?;
    let mut maps = Vec::new();
    for entry in entries.flatten() {
        let Some(name) = entry.file_name().to_str().map(str::to_string) else { continue };
        if !is_map_name(&name) {
            continue;
        }
        let path = entry.path();
        if map_key(&path).as_deref() == Some(key) {
            maps.push(name);
        } else if std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
            std::fs::remove_file(&path).map_err(|problem| ExportError { path: path.clone(), problem })?;
        }
    }
    maps.sort();
    let record = CaseRecord { key: key.to_string(), maps };
    let text = serde_json::to_string_pretty(&record).expect("a record serialises");
    super::write(&dir.join(CASE_RECORD), text.as_bytes())
}

/// What a case asks to be drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapsAsked {
    /// The stress maps too: at least one von Mises plane (PNG and TIFF)
    /// and the section.
    pub stresses: bool,
}

/// True when the case `key`'s maps are in its folder `dir`: `case.json`
/// (a file, not a link) records the key and lists the case's maps (its six
/// maps, or a profile's plots, and with `asked.stresses` its von Mises
/// planes and section), and every map it lists is a file that records the
/// key.
pub fn case_maps_done(dir: &Path, key: &str, asked: MapsAsked) -> bool {
    let path = dir.join(CASE_RECORD);
    if !std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file()) {
        return false;
    }
    let Some(record) = std::fs::read(&path).ok().and_then(|b| serde_json::from_slice::<CaseRecord>(&b).ok()) else {
        return false;
    };
    let has = |name: &str| record.maps.iter().any(|m| m == name);
    let drawn = super::CASE_MAP_FILES.iter().all(|f| has(f)) || super::PROFILE_FILES.iter().all(|f| has(f));
    let planes = record.maps.iter().filter(|m| m.starts_with("von-mises-") && m.ends_with(".tiff")).count();
    let stresses = !asked.stresses || (has("von-mises-section.png") && planes > 0);
    record.key == key && drawn && stresses && record.maps.iter().all(|m| map_key(&dir.join(m)).as_deref() == Some(key))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_record_their_key_in_each_format_and_a_link_records_none() {
        let dir = tempfile::tempdir().unwrap();
        let png = super::super::canvas::Canvas::new(4, 3).png();
        let keyed = png_with_key(png, "abc123");
        assert_eq!(image::load_from_memory(&keyed).unwrap().to_rgb8().dimensions(), (4, 3), "still a PNG");
        std::fs::write(dir.path().join("a.png"), &keyed).unwrap();
        assert_eq!(map_key(&dir.path().join("a.png")).as_deref(), Some("abc123"));
        std::fs::write(dir.path().join("b.svg"), svg_with_key("<svg>\n</svg>\n".into(), "k2")).unwrap();
        assert_eq!(map_key(&dir.path().join("b.svg")).as_deref(), Some("k2"));
        let mut tiff = std::io::Cursor::new(Vec::new());
        let values = ndarray::Array2::zeros((2, 3));
        let quantity = crate::io::Quantity::Pressure;
        crate::io::write_float_tiff_annotated(&mut tiff, &values, Some((1e-6, 1e-6)), quantity, &[tiff_note("k3")])
            .unwrap();
        std::fs::write(dir.path().join("c.tiff"), tiff.into_inner()).unwrap();
        assert_eq!(map_key(&dir.path().join("c.tiff")).as_deref(), Some("k3"));
        std::os::unix::fs::symlink(dir.path().join("a.png"), dir.path().join("link.png")).unwrap();
        assert_eq!(map_key(&dir.path().join("link.png")), None);
    }
}
