//! TrueMap TMD (`.tmd`) of the TrueMap software (TrueGage, GelSight).
//!
//! The file starts with the 32-byte field `Binary TrueMap Data File v2.0`,
//! CR, LF, NUL; then a comment ending with a NUL (`Created by TrueMap
//! v6\r\n`; Latin-1); then the little-endian header: columns and rows (u32),
//! the lengths in x and y and the offsets in x and y (float32, mm); then the
//! heights, float32 in mm, row after row.

use super::binary::{Cursor, Endian, MAX_POINTS, Sample, grid_size, latin1_or_utf8};
use super::{Channel, Format, ReadProblem, Scan};

/// The start of every TMD file; the version follows.
const PREFIX: &[u8] = b"Binary TrueMap Data File v";
const MAGIC: &[u8] = b"Binary TrueMap Data File v2.0";
/// The magic field with its CR, LF and NUL.
const MAGIC_FIELD: usize = 32;
/// The comment field of the files TrueMap v6 writes.
const FIXED_COMMENT: usize = 24;
/// Bytes of the header after the comment.
const HEADER: usize = 24;

const LE: Endian = Endian::Little;

/// True for a TrueMap data file (any version: other versions than 2.0 are
/// refused by name).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(PREFIX)
}

/// Where the header after the comment can start, with the comment: after
/// the comment's NUL, or (where the comment is NUL-padded to the 24-byte
/// field TrueMap v6 writes) after that field.
fn header_starts(bytes: &[u8]) -> Result<Vec<(usize, String)>, ReadProblem> {
    let Some(tail) = bytes.get(MAGIC_FIELD..) else {
        return Err(ReadProblem::Malformed {
            format: Format::Tmd,
            message: format!(
                "the file has {} bytes, fewer than the {MAGIC_FIELD} of its magic field: truncated?",
                bytes.len()
            ),
        });
    };
    let end = tail.iter().position(|&b| b == 0).ok_or_else(|| ReadProblem::Malformed {
        format: Format::Tmd,
        message: format!("the comment from byte {MAGIC_FIELD} has no NUL byte ending it: truncated?"),
    })?;
    let comment = latin1_or_utf8(&tail[..end]).trim().to_string();
    let mut starts = vec![(MAGIC_FIELD + end + 1, comment.clone())];
    if end + 1 < FIXED_COMMENT && tail.get(end..FIXED_COMMENT).is_some_and(|pad| pad.iter().all(|&b| b == 0)) {
        starts.push((MAGIC_FIELD + FIXED_COMMENT, comment));
    }
    Ok(starts)
}

/// Reads a TMD file.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let c = Cursor::new(bytes, Format::Tmd);
    if !bytes.starts_with(MAGIC) {
        let version: String = latin1_or_utf8(bytes.get(PREFIX.len()..MAGIC_FIELD.min(bytes.len())).unwrap_or(&[]))
            .chars()
            .take_while(|ch| !ch.is_control())
            .collect();
        return Err(ReadProblem::Unsupported(format!(
            "TrueMap data file version '{version}': only version 2.0 is read"
        )));
    }
    // The first layout whose data fill the file exactly, else the first
    // whose data fit; where none fits, the problem of the last tried (the
    // padded comment field, where the comment is padded).
    let mut chosen = None;
    let mut last_problem = None;
    for (start, comment) in header_starts(bytes)? {
        match layout(&c, start) {
            Ok(l) if l.end == bytes.len() => {
                chosen = Some((l, comment));
                break;
            }
            Ok(l) => {
                if chosen.is_none() {
                    chosen = Some((l, comment));
                }
            }
            Err(e) => last_problem = Some(e),
        }
    }
    let Some((l, comment)) = chosen else {
        return Err(last_problem.expect("at least one header start"));
    };
    let mut scan = Scan::new(Format::Tmd);
    let (nx, ny) = (l.raw.nx, l.raw.ny);
    let usable = |v: f64| v.is_finite() && v > 0.0;
    let pixel_size = if usable(l.lengths.0) && usable(l.lengths.1) {
        Some((l.lengths.0 * 1e-3 / nx as f64, l.lengths.1 * 1e-3 / ny as f64))
    } else {
        scan.warnings.push(format!(
            "the lengths (x {}, y {} mm) are not positive lengths: no pixel size taken from the file",
            l.lengths.0, l.lengths.1
        ));
        None
    };
    scan.notes.push(format!("TrueMap TMD v2.0, {nx} x {ny} float32 heights in mm, header at byte {}", l.start));
    if l.end < bytes.len() {
        scan.notes.push(format!("{} bytes after the heights not read", bytes.len() - l.end));
    }
    scan.metadata.push(("vendor".into(), "TrueMap".into()));
    if !comment.is_empty() {
        scan.metadata.push(("comment".into(), comment));
    }
    scan.metadata.push(("offsets (x, y)".into(), format!("{} mm, {} mm", l.offsets.0, l.offsets.1)));
    scan.channels.push(Channel {
        value_scale: Some(1e-3),
        pixel_size,
        unit: Some("mm".into()),
        ..Channel::raw("Default", l.raw)
    });
    Ok(scan)
}

/// The header and heights read from `start`.
struct Layout {
    start: usize,
    lengths: (f64, f64),
    offsets: (f32, f32),
    raw: super::RawSamples,
    end: usize,
}

fn layout(c: &Cursor, start: usize) -> Result<Layout, ReadProblem> {
    let mut c = c.at(start)?;
    if c.remaining() < HEADER {
        return Err(c.problem(format!(
            "the header at byte {start} needs {HEADER} bytes, the file has {} left: truncated?",
            c.remaining()
        )));
    }
    let (nx, ny) = (c.u32(LE)?, c.u32(LE)?);
    let (nx, ny) = grid_size(
        Format::Tmd,
        i64::from(nx),
        i64::from(ny),
        MAX_POINTS,
        &format!("the columns and rows at byte {start}"),
    )?;
    let lengths = (f64::from(c.f32(LE)?), f64::from(c.f32(LE)?));
    let offsets = (c.f32(LE)?, c.f32(LE)?);
    let raw = c.raw_samples(nx, ny, Sample::F32, LE, "heights")?;
    Ok(Layout { start, lengths, offsets, raw, end: c.pos() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    fn tmd_bytes(comment: &[u8], nx: u32, ny: u32, lengths: (f32, f32), heights: &[f32]) -> Vec<u8> {
        let mut b = b"Binary TrueMap Data File v2.0\r\n\0".to_vec();
        b.extend_from_slice(comment);
        for v in [nx, ny] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [lengths.0, lengths.1, 0.5, 0.25] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in heights {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    const HEIGHTS: [f32; 6] = [0.0, 0.1, 0.2, 0.3, f32::NAN, 0.5];

    #[test]
    fn heights_and_lengths_read_in_millimetres_after_comments_of_any_length() {
        for comment in [
            &b"Created by TrueMap v6\r\n\0"[..],
            b"\0",
            b"a longer comment than the usual one\0",
            b"short\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0",
        ] {
            let bytes = tmd_bytes(comment, 3, 2, (1.5, 1.0), &HEIGHTS);
            assert!(read(&bytes).is_ok());
            assert!(sniff(&bytes));
            let scan = read(&bytes).unwrap();
            let c = &scan.channels[0];
            assert_eq!((c.points(), c.value_scale, c.unit.as_deref()), ((3, 2), Some(1e-3), Some("mm")));
            let (dx, dy) = c.pixel_size.unwrap();
            assert!((dx - 0.5e-3).abs() < 1e-15 && (dy - 0.5e-3).abs() < 1e-15);
            let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!((map.values[[0, 1]], map.values[[1, 2]]), (f64::from(0.1f32), f64::from(0.5f32)));
            assert!(map.values[[1, 1]].is_nan());
        }
        let scan = read(&tmd_bytes(b"Created by TrueMap v6\r\n\0", 3, 2, (1.5, 1.0), &HEIGHTS)).unwrap();
        assert!(scan.metadata.contains(&("comment".into(), "Created by TrueMap v6".into())), "{:?}", scan.metadata);
    }

    #[test]
    fn zero_infinite_or_undefined_lengths_state_no_pixel_size() {
        for lengths in [(0.0, 1.0), (f32::INFINITY, 1.0), (1.0, f32::NAN), (-1.5, 1.0)] {
            let scan = read(&tmd_bytes(b"\0", 3, 2, lengths, &HEIGHTS)).unwrap();
            assert_eq!(scan.channels[0].pixel_size, None, "{lengths:?}");
            assert!(scan.warnings.iter().any(|w| w.contains("no pixel size")), "{lengths:?}: {:?}", scan.warnings);
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = tmd_bytes(b"Created by TrueMap v6\r\n\0", 3, 2, (1.5, 1.0), &HEIGHTS);
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "prefix of {n} bytes");
        }
        let e = read(&bytes[..bytes.len() - 2]).unwrap_err().to_string();
        assert!(e.contains("heights") && e.contains("truncated"), "{e}");
        let e = read(&bytes[..40]).unwrap_err().to_string();
        assert!(e.contains("no NUL"), "{e}");
    }

    #[test]
    fn a_damaged_grid_and_other_versions_are_named() {
        let e = read(&tmd_bytes(b"\0", 0, 2, (1.5, 1.0), &HEIGHTS)).unwrap_err().to_string();
        assert!(e.contains("columns and rows at byte 33") && e.contains("0 x 2"), "{e}");
        let e = read(&tmd_bytes(b"\0", 3000, 2, (1.5, 1.0), &HEIGHTS)).unwrap_err().to_string();
        assert!(e.contains("heights") && e.contains("3000 x 2"), "{e}");
        let mut v1 = tmd_bytes(b"\0", 3, 2, (1.5, 1.0), &HEIGHTS);
        v1[26..29].copy_from_slice(b"1.0");
        let e = read(&v1).unwrap_err();
        assert!(matches!(e, ReadProblem::Unsupported(_)) && e.to_string().contains("version '1.0'"), "{e}");
    }

    #[test]
    fn detection_is_by_the_magic() {
        assert!(sniff(b"Binary TrueMap Data File v2.0\r\n\0"));
        for other in [&b"Binary TrueMap Data File \\ Ambios File Format\r\n"[..], b"II*\0", b"aISO-1.0", b"Binary"] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        for comment in [&b"Created by TrueMap v6\r\n\0"[..], b"x\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0\0"] {
            let bytes = tmd_bytes(comment, 3, 2, (1.5, 1.0), &HEIGHTS);
            assert!(read(&bytes).is_ok());
            damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
        }
    }
}
