//! FRT MicroProf `.frt` (FRT / FormFactor optical profilometers): the magic
//! `FRTM_GLIDERV`, a version (`1.00`: block sizes u32; `1.01`: u64), the
//! number of blocks (u16), then blocks of a tag (u16), a size and the
//! contents, little-endian.
//!
//! Read: the grid (tag 0x66: points x, y and bits per point, 16 unsigned or
//! 32 signed), the scan size (0x67: x and y ranges in metres, float64), the
//! z scale (0x6C: metres per count, float64 after the range code), the
//! topography (0x0B) and the buffers of the multi-image block (0x7D: four
//! u16 buffer ids, then images, each its data type flags, points x and y,
//! bits per point and samples); where the multi-image block is present its
//! buffers are the channels (its first topography is what 0x0B holds).
//! Rows are stored from the bottom up, x fastest; the value 1 marks an
//! undefined point. Heights (topography, thickness, AFM buffers) are in
//! metres after the z scale; other buffers (intensity, phase...) are read as
//! stored.

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, grid_size};
use super::dates;
use super::{Channel, Format, Quantity, ReadProblem, Scan};

const MAGIC: &[u8] = b"FRTM_GLIDERV";
const TAG_DATA: u16 = 0x000B;
const TAG_DESCRIPTION: u16 = 0x0065;
const TAG_GRID: u16 = 0x0066;
const TAG_SIZE: u16 = 0x0067;
const TAG_Z_SCALE: u16 = 0x006C;
const TAG_VALID: u16 = 0x0070;
const TAG_TIME: u16 = 0x0072;
const TAG_PARAMETER_SET: u16 = 0x0077;
const TAG_IMAGES: u16 = 0x007D;
/// The stored value of an undefined point.
const UNDEFINED: f64 = 1.0;

/// Buffer data type flags (block 0x7D).
const TYPE_MASK: u32 = 0x0000_FFDF;
const HEIGHT_TYPES: u32 = 0x0004 | 0x0080 | 0x0800 | 0x1000;
const BOTTOM_SENSOR: u32 = 0x1000_0000;
const COUNTER_MASK: u32 = 0x0F00_0000;
const EXTENDED: u32 = 0x0001_0000;
const COMPUTED: u32 = 0x0002_0000;
const FILTERED: u32 = 0x0000_0020;

/// True for an FRT MicroProf file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    bytes.starts_with(MAGIC)
}

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Frt, message: message.into() }
}

/// A block: its tag and where its contents are.
#[derive(Clone, Copy)]
struct Block {
    tag: u16,
    offset: usize,
    len: usize,
}

fn type_name(kind: u32) -> &'static str {
    match kind & TYPE_MASK {
        0x0001 => "Piezo",
        0x0002 => "Intensity",
        0x0004 => "Topography",
        0x0008 => "Real part",
        0x0010 => "Imaginary part",
        0x0040 => "Camera",
        0x0080 => "Thickness",
        0x0100 => "DIB from file",
        0x0200 => "Absolute value",
        0x0400 => "Phase",
        0x0800 => "Sample thickness",
        0x1000 => "AFM",
        0x2000 => "Quality",
        0x4001 => "Fit",
        _ => "Unknown",
    }
}

/// The name of a buffer: its type, sensor, number and processing
/// (`Topography (top sensor) 1`, `Intensity (bottom sensor) 2, filtered`).
fn buffer_name(kind: u32) -> String {
    let sensor = if kind & BOTTOM_SENSOR != 0 { "bottom" } else { "top" };
    let mut name = format!("{} ({sensor} sensor) {}", type_name(kind), ((kind & COUNTER_MASK) >> 24) + 1);
    for (flag, what) in [(EXTENDED, "extended"), (COMPUTED, "computed"), (FILTERED, "filtered")] {
        if kind & flag != 0 {
            name.push_str(", ");
            name.push_str(what);
        }
    }
    name
}

/// The blocks of the file, each inside it.
fn blocks(bytes: &[u8]) -> Result<(Vec<Block>, &'static str), ReadProblem> {
    let mut c = Cursor::new(bytes, Format::Frt);
    if bytes.len() < 18 {
        return Err(bad(format!("the file ends at byte {} inside its 18-byte header: truncated?", bytes.len())));
    }
    c.skip(MAGIC.len())?;
    let version = c.take(4)?;
    let (wide, version) = match version {
        b"1.00" => (false, "1.00"),
        b"1.01" => (true, "1.01"),
        v => {
            return Err(ReadProblem::Unsupported(format!(
                "FRT MicroProf file of version '{}' (byte 12; 1.00 and 1.01 are read)",
                String::from_utf8_lossy(v)
            )));
        }
    };
    let count = c.u16(Endian::Little)?;
    let mut out = Vec::new();
    for k in 0..count {
        let at = c.pos();
        if c.remaining() == 0 {
            return Err(bad(format!("the file ends at byte {at} after {k} of its {count} blocks: truncated?")));
        }
        let head = if wide { 10 } else { 6 };
        if c.remaining() < head {
            return Err(bad(format!("block {k} at byte {at}: the file ends inside its header: truncated?")));
        }
        let tag = c.u16(Endian::Little)?;
        let len = if wide { c.u64(Endian::Little)? } else { u64::from(c.u32(Endian::Little)?) };
        let offset = c.pos();
        let len = usize::try_from(len).ok().filter(|&l| l <= c.remaining()).ok_or_else(|| {
            bad(format!(
                "block {k} (tag 0x{tag:04X}) at byte {at}: {len} bytes from byte {offset} run past the end of the file \
                 ({} bytes): truncated?",
                bytes.len()
            ))
        })?;
        c.skip(len)?;
        out.push(Block { tag, offset, len });
    }
    Ok((out, version))
}

/// One image: its type flags, grid, sample type and where its samples are.
struct Image {
    kind: u32,
    nx: usize,
    ny: usize,
    sample: Sample,
    offset: usize,
}

fn sample_of(bits: u32, what: &str) -> Result<Sample, ReadProblem> {
    match bits {
        16 => Ok(Sample::U16),
        32 => Ok(Sample::I32),
        b => Err(ReadProblem::Unsupported(format!("FRT MicroProf {what} of {b} bits per point (16 and 32 are read)"))),
    }
}

/// The images of the multi-image block.
fn images(bytes: &[u8], b: Block) -> Result<Vec<Image>, ReadProblem> {
    let mut c = Cursor::new(&bytes[..b.offset + b.len], Format::Frt);
    c.seek(b.offset)?;
    if b.len < 8 {
        return Err(bad(format!(
            "the multi-image block at byte {} has {} bytes, fewer than its 8-byte head",
            b.offset, b.len
        )));
    }
    c.skip(8)?;
    let mut out = Vec::new();
    while c.remaining() > 16 {
        let at = c.pos();
        let what = format!("buffer {} (byte {at})", out.len());
        let e = Endian::Little;
        let kind = c.u32(e)?;
        let (nx, ny) = (c.u32(e)?, c.u32(e)?);
        let (nx, ny) = grid_size(Format::Frt, i64::from(nx), i64::from(ny), MAX_POINTS, &format!("{what}: points"))?;
        let sample = sample_of(c.u32(e)?, &what)?;
        let need = nx * ny * sample.size();
        if need > c.remaining() {
            return Err(bad(format!(
                "{what}: {nx} x {ny} samples need {need} bytes, the multi-image block has {} left",
                c.remaining()
            )));
        }
        out.push(Image { kind, nx, ny, sample, offset: c.pos() });
        c.skip(need)?;
    }
    Ok(out)
}

/// Reads an FRT file: every buffer a channel.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let (blocks, version) = blocks(bytes)?;
    let find = |tag: u16| blocks.iter().copied().find(|b| b.tag == tag);
    let reader = |b: Block, need: usize, what: &str| -> Result<Cursor<'_>, ReadProblem> {
        if b.len < need {
            return Err(bad(format!(
                "the {what} block (tag 0x{:04X}) at byte {} has {} bytes, not {need}",
                b.tag, b.offset, b.len
            )));
        }
        Cursor::new(bytes, Format::Frt).at(b.offset)
    };
    let mut scan = Scan::new(Format::Frt);
    scan.metadata.push(("format version".into(), version.into()));
    let e = Endian::Little;
    // Scan size and z scale.
    let pixel_range = match find(TAG_SIZE) {
        Some(b) => {
            let mut c = reader(b, 16, "scan size")?;
            Some((c.f64(e)?, c.f64(e)?))
        }
        None => None,
    };
    let z_scale = match find(TAG_Z_SCALE) {
        Some(b) => {
            let mut c = reader(b, 12, "z scale")?;
            let _range = c.u32(e)?;
            Some(c.f64(e)?).filter(|z| z.is_finite() && *z != 0.0)
        }
        None => None,
    };
    if z_scale.is_none() {
        scan.warnings.push("the file states no z scale (block 0x6C): heights are in counts".into());
    }
    metadata(bytes, &find, &mut scan.metadata);
    let mut images = match find(TAG_IMAGES) {
        Some(b) => images(bytes, b)?,
        None => Vec::new(),
    };
    if images.is_empty() {
        let data = find(TAG_DATA).ok_or_else(|| {
            ReadProblem::NoData("the FRT file has no topography block (0x0B) and no buffers (0x7D)".into())
        })?;
        let g = find(TAG_GRID).ok_or_else(|| bad("the file has topography (block 0x0B) but no grid block (0x66)"))?;
        let mut c = reader(g, 12, "grid")?;
        let (nx, ny) = (c.u32(e)?, c.u32(e)?);
        let (nx, ny) = grid_size(
            Format::Frt,
            i64::from(nx),
            i64::from(ny),
            MAX_POINTS,
            &format!("grid block (byte {})", g.offset),
        )?;
        let sample = sample_of(c.u32(e)?, &format!("grid block (byte {})", g.offset + 8))?;
        if nx * ny * sample.size() > data.len {
            return Err(bad(format!(
                "the topography block at byte {} has {} bytes, {nx} x {ny} samples of {} bits need {}",
                data.offset,
                data.len,
                sample.size() * 8,
                nx * ny * sample.size()
            )));
        }
        images.push(Image { kind: 0x0004, nx, ny, sample, offset: data.offset });
    } else if find(TAG_DATA).is_some() {
        scan.notes.push("the topography block 0x0B repeats the first topography buffer and is not listed".into());
    }
    let single = find(TAG_IMAGES).is_none();
    for image in images {
        let name = if single { "Default".to_string() } else { buffer_name(image.kind) };
        let mut c = Cursor::new(bytes, Format::Frt);
        c.seek(image.offset)?;
        let raw =
            c.raw_samples(image.nx, image.ny, image.sample, e, &name)?.bottom_up().invalid(Invalid::Equal(UNDEFINED));
        let heights = image.kind & TYPE_MASK & HEIGHT_TYPES != 0;
        let pixel_size = pixel_range.and_then(|(lx, ly)| {
            let (dx, dy) = (lx / image.nx as f64, ly / image.ny as f64);
            (dx.is_finite() && dx > 0.0 && dy.is_finite() && dy > 0.0).then_some((dx, dy))
        });
        let bits = image.sample.size() * 8;
        scan.notes.push(format!("{name}: {} x {} points of {bits} bits", image.nx, image.ny));
        let channel = match (heights, z_scale) {
            (true, Some(z)) => {
                Channel { value_scale: Some(1.0), unit: Some("m".into()), ..Channel::raw(name, raw.scaled(z, 0.0)) }
            }
            (true, None) => Channel::raw(name, raw),
            (false, _) => Channel { quantity: Quantity::Other, ..Channel::raw(name, raw) },
        };
        scan.channels.push(Channel { pixel_size, integer: true, ..channel });
    }
    if scan.channels[0].pixel_size.is_none() {
        scan.warnings.push("the file states no scan size (block 0x67): the pixel size is not known".into());
    }
    Ok(scan)
}

/// Instrument facts: the description, the parameter set, the valid range and
/// the time of the measurement.
fn metadata(bytes: &[u8], find: &dyn Fn(u16) -> Option<Block>, out: &mut Vec<(String, String)>) {
    let text = |b: Block| -> Option<String> {
        let s = Cursor::new(bytes, Format::Frt).at(b.offset).ok()?.text(b.len.min(4096)).ok()?;
        let s = s.trim().to_string();
        (!s.is_empty()).then_some(s)
    };
    if let Some(s) = find(TAG_DESCRIPTION).and_then(text) {
        out.push(("description".into(), s));
    }
    if let Some(s) = find(TAG_PARAMETER_SET).and_then(text) {
        out.push(("parameter set".into(), s));
    }
    let e = Endian::Little;
    let at = |tag: u16, len: usize| {
        find(tag).filter(|b| b.len >= len).and_then(|b| Cursor::new(bytes, Format::Frt).at(b.offset).ok())
    };
    if let Some(mut c) = at(TAG_VALID, 8)
        && let (Ok(lo), Ok(hi)) = (c.u32(e), c.u32(e))
    {
        out.push(("valid values".into(), format!("{lo} to {hi}")));
    }
    if let Some(mut c) = at(TAG_TIME, 12)
        && let (Ok(start), Ok(_end), Ok(seconds)) = (c.u32(e), c.u32(e), c.u32(e))
    {
        if start != 0 && start != u32::MAX {
            out.push(("date".into(), format!("{} UTC", dates::civil(i64::from(start)))));
        }
        if seconds != 0 && seconds != u32::MAX {
            out.push(("measurement duration".into(), format!("{seconds} s")));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    fn block(wide: bool, tag: u16, contents: &[u8]) -> Vec<u8> {
        let mut b = tag.to_le_bytes().to_vec();
        if wide {
            b.extend((contents.len() as u64).to_le_bytes());
        } else {
            b.extend((contents.len() as u32).to_le_bytes());
        }
        b.extend(contents);
        b
    }

    fn file(wide: bool, blocks: &[Vec<u8>]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend(if wide { b"1.01" } else { b"1.00" });
        out.extend((blocks.len() as u16).to_le_bytes());
        for b in blocks {
            out.extend(b);
        }
        out
    }

    fn grid(nx: u32, ny: u32, bits: u32) -> Vec<u8> {
        [nx, ny, bits].iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    fn size(lx: f64, ly: f64) -> Vec<u8> {
        let mut b: Vec<u8> = [lx, ly, 0.0, 0.0, ly / lx].iter().flat_map(|v| v.to_le_bytes()).collect();
        b.extend(1u32.to_le_bytes());
        b
    }

    fn z_scale(z: f64) -> Vec<u8> {
        let mut b = 5u32.to_le_bytes().to_vec();
        b.extend(z.to_le_bytes());
        b
    }

    /// Samples of `f(x, y)` with y = 0 the top row, stored bottom row first.
    fn samples(nx: usize, ny: usize, bits: u32, f: impl Fn(usize, usize) -> i64) -> Vec<u8> {
        let mut out = Vec::new();
        for y in (0..ny).rev() {
            for x in 0..nx {
                let v = f(x, y);
                if bits == 16 {
                    out.extend((v as u16).to_le_bytes());
                } else {
                    out.extend((v as i32).to_le_bytes());
                }
            }
        }
        out
    }

    fn single(wide: bool, bits: u32) -> Vec<u8> {
        let f = |x: usize, y: usize| if (x, y) == (1, 0) { 1 } else { 100 * y as i64 + x as i64 + 2 };
        let mut time = 1_678_463_840u32.to_le_bytes().to_vec();
        time.extend(u32::MAX.to_le_bytes());
        time.extend(42u32.to_le_bytes());
        file(
            wide,
            &[
                block(wide, TAG_DESCRIPTION, b"steel\0"),
                block(wide, TAG_GRID, &grid(3, 2, bits)),
                block(wide, TAG_SIZE, &size(3e-3, 4e-3)),
                block(wide, TAG_Z_SCALE, &z_scale(1e-8)),
                block(wide, TAG_DATA, &samples(3, 2, bits, f)),
                block(wide, TAG_TIME, &time),
                block(wide, 0x0093, &[0; 12]),
            ],
        )
    }

    #[test]
    fn the_topography_reads_in_metres_bottom_row_last_in_both_versions() {
        for wide in [false, true] {
            for bits in [16, 32] {
                let bytes = single(wide, bits);
                let scan = read(&bytes).unwrap();
                assert!(
                    scan.metadata.iter().any(|(k, v)| k == "date" && v == "2023-03-10 15:57:20 UTC"),
                    "{:?}",
                    scan.metadata
                );
                assert!(scan.metadata.iter().any(|(k, v)| k == "description" && v == "steel"));
                let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
                assert_eq!(m.channel, "Default");
                assert_eq!(m.values.dim(), (2, 3));
                assert!(m.values[[0, 1]].is_nan());
                assert_eq!(m.values.iter().filter(|v| v.is_nan()).count(), 1);
                assert!((m.values[[1, 2]] - 104e-8).abs() < 1e-20);
                assert!((m.values[[0, 0]] - 2e-8).abs() < 1e-20);
                assert_eq!((m.height_scale, m.unit.as_deref()), (Some(1.0), Some("m")));
                assert_eq!(m.pixel_size, Some((1e-3, 2e-3)));
            }
        }
    }

    #[test]
    fn the_buffers_of_the_multi_image_block_are_channels() {
        let (nx, ny) = (2usize, 2usize);
        let mut multi = [0u16, 0, 4, 0].iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>();
        for (kind, bits, base) in [(0x0002u32, 16u32, 50i64), (0x1000_0004, 32, -7), (0x0102_0024, 16, 9)] {
            multi.extend(kind.to_le_bytes());
            multi.extend(grid(nx as u32, ny as u32, bits));
            multi.extend(samples(nx, ny, bits, |x, y| base + (2 * y + x) as i64));
        }
        let bytes = file(
            false,
            &[
                block(false, TAG_GRID, &grid(2, 2, 16)),
                block(false, TAG_DATA, &samples(2, 2, 16, |_, _| 3)),
                block(false, TAG_SIZE, &size(2e-6, 2e-6)),
                block(false, TAG_Z_SCALE, &z_scale(2.0)),
                block(false, TAG_IMAGES, &multi),
            ],
        );
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "Intensity (top sensor) 1",
                "Topography (bottom sensor) 1",
                "Topography (top sensor) 2, computed, filtered"
            ]
        );
        assert_eq!(scan.channels[0].quantity, Quantity::Other);
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(m.channel, "Topography (bottom sensor) 1");
        assert_eq!(m.values[[1, 1]], 2.0 * -4.0);
        assert_eq!(m.pixel_size, Some((1e-6, 1e-6)));
    }

    #[test]
    fn a_file_without_z_scale_or_scan_size_states_neither() {
        let bytes = file(
            false,
            &[block(false, TAG_GRID, &grid(2, 1, 16)), block(false, TAG_DATA, &samples(2, 1, 16, |x, _| x as i64))],
        );
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.warnings.len(), 2, "{:?}", scan.warnings);
        let m = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((m.height_scale, m.pixel_size), (None, None));
        assert!(m.values[[0, 1]].is_nan());
    }

    #[test]
    fn every_prefix_of_a_file_is_an_error() {
        for wide in [false, true] {
            let bytes = single(wide, 16);
            assert!(read(&bytes).is_ok());
            for n in 0..bytes.len() {
                assert!(read(&bytes[..n]).is_err(), "a prefix of {n} bytes read");
            }
        }
    }

    #[test]
    fn damaged_fields_are_named() {
        let bytes = file(false, &[block(false, TAG_GRID, &grid(3, 0, 16)), block(false, TAG_DATA, &[0; 12])]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("grid block") && e.contains("3 x 0"), "{e}");
        let bytes = file(false, &[block(false, TAG_GRID, &grid(3, 2, 16)), block(false, TAG_DATA, &[0; 10])]);
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("topography block") && e.contains("need 12"), "{e}");
        let bytes = file(false, &[block(false, TAG_GRID, &grid(3, 2, 8)), block(false, TAG_DATA, &[0; 12])]);
        assert!(read(&bytes).unwrap_err().to_string().contains("8 bits"));
        let mut bytes = single(false, 16);
        bytes[12..16].copy_from_slice(b"2.00");
        assert!(matches!(read(&bytes), Err(ReadProblem::Unsupported(_))));
        let mut bytes = single(false, 16);
        bytes[16] = 9;
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("after 7 of its 9 blocks"), "{e}");
    }

    #[test]
    fn frt_files_are_told_from_other_formats() {
        assert!(sniff(&single(false, 16)));
        for other in [&b"DIGITAL SURF"[..], b"\x01\x00Directory", b"VCA DATA\x01\x00\x00U", b"FRTM_", b"HeaderLines=7"]
        {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let bytes = single(true, 32);
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
