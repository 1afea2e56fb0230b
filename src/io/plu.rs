//! Sensofar PLU (`.plu`, also `.apx`) of the PLu, S neox and DCM confocal,
//! interferometric and focus-variation profilers.
//!
//! The file has no magic: it starts with a 500-byte little-endian header
//! whose first field is the date as text (`Fri Mar 10 16:35:59 2023`, NUL
//! padded to 128 bytes), then the acquisition time (u32), the user comment
//! (256 bytes), the axes calibration at byte 388 (rows, columns, `N_tall`,
//! then float32 `dy_multip`, micrometres per pixel in x and y, offsets,
//! `mpp_tall`, z offset), the measure configuration at byte 428 (measurement
//! type, algorithm, method, objective, area type, then 40 bytes of scan
//! settings) and at byte 488 the layout bytes: restore, number of layers,
//! format version (0 for 2000, then counting down from 0xff for 2006 to
//! 0xfa for 2013), hardware configuration, images per layer, 3 reserved,
//! and the decimation factor (u32).
//!
//! Each layer follows: rows and columns (u32), the float32 heights in µm row
//! after row (1000001.0 marks a point not measured), their minimum and
//! maximum (two float32), and the layer's RGB images (3 bytes a pixel).
//! Topographies (type 3) are maps, single profiles (type 1) are profiles;
//! the other measurement types are refused.

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample, grid_size};
use super::{Channel, Format, ReadProblem, Scan};

/// Bytes of the header before the first layer.
const HEADER: usize = 500;
/// Offset of the measure configuration (measurement type first).
const MEASURE: usize = 428;
/// Offset of the layout bytes (restore, layers, version...).
const LAYOUT: usize = 488;
/// The height of a point that was not measured.
const NOT_MEASURED: f64 = 1_000_001.0;

const LE: Endian = Endian::Little;

/// True for a Sensofar PLU file: a date as text at the start, a known
/// measurement type and format version, and a first layer whose size fits
/// in the file.
pub(super) fn sniff(bytes: &[u8]) -> bool {
    let Some(header) = bytes.get(..HEADER + 8) else { return false };
    if !looks_like_a_date(&header[..128]) {
        return false;
    }
    let u32_at = |o: usize| u32::from_le_bytes([header[o], header[o + 1], header[o + 2], header[o + 3]]);
    let version = header[LAYOUT + 2];
    let (ny, nx) = (u32_at(HEADER) as usize, u32_at(HEADER + 4) as usize);
    u32_at(MEASURE) <= 6
        && (version == 0 || version >= 0xfa)
        && nx > 0
        && ny > 0
        && nx.checked_mul(ny).and_then(|n| n.checked_mul(4)).is_some_and(|n| n <= bytes.len() - (HEADER + 8))
}

/// True for a NUL-terminated field of printable text with a time (`16:35`)
/// and a four-digit year in it, as the date field of a PLU header is.
fn looks_like_a_date(field: &[u8]) -> bool {
    let Some(end) = field.iter().position(|&b| b == 0) else { return false };
    let text = &field[..end];
    // Printable ASCII, or Latin-1 letters of a localised date.
    let printable = |b: &u8| (0x20..0x7f).contains(b) || *b >= 0xa0;
    if !(8..=100).contains(&text.len()) || !text.iter().all(printable) {
        return false;
    }
    let digit = |i: usize| text.get(i).is_some_and(u8::is_ascii_digit);
    let time = (0..text.len()).any(|i| text[i] == b':' && i >= 1 && digit(i - 1) && digit(i + 1) && digit(i + 2));
    let year = (0..text.len()).any(|i| {
        (0..4).all(|k| digit(i + k)) && !digit(i + 4) && (i == 0 || !digit(i - 1)) && matches!(text[i], b'1' | b'2')
    });
    time && year
}

/// Reads every layer of a PLU file.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let mut c = Cursor::new(bytes, Format::Plu);
    if bytes.len() < HEADER + 8 {
        return Err(c.problem(format!(
            "the file has {} bytes, fewer than the {} of a PLU header and the size of its first layer: truncated?",
            bytes.len(),
            HEADER + 8
        )));
    }
    let date = c.text(128)?;
    let _time = c.u32(LE)?;
    let comment = c.text(256)?;
    // Axes calibration.
    let (_cal_rows, _cal_columns, _n_tall) = (c.u32(LE)?, c.u32(LE)?, c.u32(LE)?);
    let dy_multip = c.f32(LE)?;
    let (mppx, mppy) = (f64::from(c.f32(LE)?), f64::from(c.f32(LE)?));
    let (x0, y0) = (c.f32(LE)?, c.f32(LE)?);
    let (_mpp_tall, z0) = (c.f32(LE)?, c.f32(LE)?);
    // Measure configuration.
    let kind = c.u32(LE)?;
    let algorithm = c.u32(LE)?;
    let _method = c.u32(LE)?;
    let objective = c.u32(LE)?;
    let _area = c.u32(LE)?;
    c.skip(40)?; // scan settings: one of two layouts of the same size
    let _restore = c.u8()?;
    let declared_layers = c.u8()?;
    let version = c.u8()?;
    let hardware = c.u8()?;
    let images = c.u8()?;
    c.skip(3)?;
    let decimation = c.u32(LE)?;
    debug_assert_eq!(c.pos(), HEADER);

    let profile = match kind {
        3 => false,
        1 => true,
        _ => {
            return Err(ReadProblem::Unsupported(format!(
                "Sensofar PLU {} measurement (type {kind}): only topographies (3) and single profiles (1) are read",
                measurement_name(kind)
            )));
        }
    };
    let mut scan = Scan::new(Format::Plu);
    let pixel_size = lateral_step(mppx, mppy, profile, &mut scan);
    let layers = usize::from(declared_layers.max(1));
    if declared_layers == 0 {
        scan.warnings.push("the header gives 0 layers; one layer read".into());
    }
    let mut grid = (0, 0);
    for layer in 0..layers {
        let at = c.pos();
        let size_error = |e: ReadProblem| match e {
            ReadProblem::Malformed { format, message } => ReadProblem::Malformed {
                format,
                message: format!("layer {layer} of {layers}, its size at byte {at}: {message}"),
            },
            e => e,
        };
        let ny = c.u32(LE).map_err(size_error)?;
        let nx = c.u32(LE).map_err(size_error)?;
        let (nx, ny) = grid_size(
            Format::Plu,
            i64::from(nx),
            i64::from(ny),
            MAX_POINTS,
            &format!("layer {layer} size (byte {at})"),
        )?;
        if profile && ny != 1 {
            return Err(c.problem(format!(
                "layer {layer} (byte {at}) of a profile measurement has {ny} rows of {nx} points, not one"
            )));
        }
        let raw = c
            .raw_samples(nx, ny, Sample::F32, LE, &format!("layer {layer} heights"))?
            .invalid(Invalid::Equal(NOT_MEASURED));
        grid = (nx, ny);
        let name = if layers == 1 { "Default".to_string() } else { format!("Layer {layer}") };
        scan.channels.push(Channel {
            value_scale: Some(1e-6),
            pixel_size,
            unit: Some("µm".into()),
            ..Channel::raw(name, raw)
        });
        // The minimum and maximum, then the layer's RGB images; needed only
        // to find the next layer.
        let trailer = nx
            .checked_mul(ny)
            .and_then(|n| n.checked_mul(3))
            .and_then(|n| n.checked_mul(usize::from(images)))
            .and_then(|n| n.checked_add(8));
        let Some(trailer) = trailer else {
            return Err(c.problem(format!("layer {layer}: the size of its {images} images overflows")));
        };
        if layer + 1 < layers {
            c.skip(trailer).map_err(|_| {
                c.problem(format!(
                    "layer {layer} ends at byte {}, but its range and {images} images ({trailer} bytes) and a further \
                     layer should follow; the file has {} bytes: truncated?",
                    c.pos(),
                    c.len()
                ))
            })?;
        } else if c.remaining() < trailer {
            scan.notes.push("the range and images after the last layer are missing (not needed)".into());
        }
    }

    let (nx, ny) = grid;
    scan.notes.push(format!(
        "Sensofar PLU, format version {}, {} of {layers} layer{} of {nx} x {ny} float32 heights in µm (1000001 = not measured)",
        version_name(version),
        if profile { "profile" } else { "topography" },
        if layers == 1 { "" } else { "s" },
    ));
    let meta = &mut scan.metadata;
    meta.push(("vendor".into(), "Sensofar".into()));
    // The hardware configuration means something from format 2012 on only.
    if (0xfa..=0xfb).contains(&version) {
        let name =
            HARDWARE.get(usize::from(hardware)).map_or_else(|| format!("configuration {hardware}"), |n| n.to_string());
        meta.push(("instrument".into(), name));
    }
    if !date.trim().is_empty() {
        meta.push(("date".into(), date.trim().to_string()));
    }
    let comment = comment.trim();
    if !comment.is_empty() && comment != "(None)" {
        meta.push(("comment".into(), comment.to_string()));
    }
    meta.push(("measurement".into(), measurement_name(kind).into()));
    meta.push((
        "algorithm".into(),
        ALGORITHMS.get(algorithm as usize).map_or_else(|| format!("algorithm {algorithm}"), |a| a.to_string()),
    ));
    let objective_name = objective_name(objective).map_or_else(|| format!("objective {objective}"), str::to_string);
    meta.push(("objective".into(), objective_name));
    meta.push(("format version".into(), version_name(version)));
    meta.push(("images per layer".into(), images.to_string()));
    meta.push(("decimation factor".into(), decimation.to_string()));
    meta.push(("dy_multip".into(), dy_multip.to_string()));
    meta.push(("offsets (x, y, z)".into(), format!("{x0}, {y0}, {z0}")));
    Ok(scan)
}

/// The pixel size in metres from the steps in micrometres (a profile's dy
/// repeats dx); `None` with a warning when the header gives none.
fn lateral_step(mppx: f64, mppy: f64, profile: bool, scan: &mut Scan) -> Option<(f64, f64)> {
    let usable = |v: f64| v.is_finite() && v != 0.0;
    if (mppx < 0.0) || (!profile && mppy < 0.0) {
        scan.notes.push(format!("negative lateral step ({mppx}, {mppy} µm) taken as its magnitude"));
    }
    let (dx, dy) = (mppx.abs() * 1e-6, if profile { mppx.abs() * 1e-6 } else { mppy.abs() * 1e-6 });
    if usable(mppx) && (profile || usable(mppy)) {
        Some((dx, dy))
    } else {
        scan.warnings.push(format!(
            "the header gives a lateral step of {mppx} x {mppy} µm per pixel: no pixel size taken from the file"
        ));
        None
    }
}

fn measurement_name(kind: u32) -> &'static str {
    match kind {
        0 => "image",
        1 => "profile",
        2 => "multiple profile",
        3 => "topography",
        4 => "coordinates",
        5 => "thickness",
        6 => "custom",
        _ => "unknown",
    }
}

/// The format version byte as the year of the layout.
fn version_name(version: u8) -> String {
    match version {
        0x00 => "2000".into(),
        0xff => "2006".into(),
        0xfc => "2011B".into(),
        0xfb => "2012".into(),
        0xfa => "2013".into(),
        v => format!("0x{v:02x}"),
    }
}

const ALGORITHMS: [&str; 6] = [
    "confocal intensity",
    "confocal gradient",
    "interferometric PSI",
    "interferometric VSI / ePSI",
    "confocal thickness",
    "interferometric thickness",
];

/// Instruments by hardware configuration (format 2012 and later).
const HARDWARE: [&str; 12] = [
    "PLu",
    "PLu 2300 XGA",
    "PLu 2300 XGA T5",
    "PLu 2300 SXGA",
    "PLu 3300",
    "DCM 3D",
    "PLu neox",
    "DCM 3D rev. 2",
    "PLu Apex (prototype)",
    "S neox",
    "DCM8",
    "PLu Apex",
];

/// The objective of an objective id (ids 65 to 71 are not assigned).
fn objective_name(id: u32) -> Option<&'static str> {
    let id = id as usize;
    match id {
        0..=64 => OBJECTIVES_0.get(id).copied(),
        72..=92 => OBJECTIVES_72.get(id - 72).copied(),
        _ => None,
    }
}

const OBJECTIVES_0: [&str; 65] = [
    "Unknown",
    "Nikon CFI Fluor Plan EPI SLWD 20x",
    "Nikon CFI Fluor Plan EPI SLWD 50x",
    "Nikon CFI Fluor Plan EPI SLWD 100x",
    "Nikon CFI Fluor Plan EPI 20x",
    "Nikon CFI Fluor Plan EPI 50x",
    "Nikon CFI Fluor Plan EPI 10x",
    "Nikon CFI Fluor Plan EPI 100x",
    "Nikon CFI Fluor Plan EPI ELWD 10x",
    "Nikon CFI Fluor Plan EPI ELWD 20x",
    "Nikon CFI Fluor Plan EPI ELWD 50x",
    "Nikon CFI Fluor Plan EPI ELWD 100x",
    "Nikon CFI Plan Interferential 2.5X",
    "Nikon CFI Plan Interferential 5X T",
    "Nikon CFI Plan Interferential 10X",
    "Nikon CFI Plan Interferential 20X",
    "Nikon CFI Plan Interferential 50X",
    "Nikon CFI Fluor Plan EPI 5X",
    "Nikon CFI Fluor Plan EPI 150X",
    "Nikon CFI Fluor Plan Apo EPI 50X",
    "Nikon CFI Fluor Plan EPI 1.5X",
    "Nikon CFI Fluor Plan EPI 2.5X",
    "Nikon CFI Fluor Plan Apo EPI 100X",
    "Nikon CFI Fluor Plan EPI 200X",
    "Nikon CFI Plan Water Immersion 10X",
    "Nikon CFI Plan Water Immersion 20X",
    "Nikon CFI Plan Water Immersion 150X",
    "Nikon CFI Plan EPI CR ELWD 10X",
    "Nikon CFI Plan EPI CR 20X",
    "Nikon CFI Plan EPI CR 50X",
    "Nikon CFI Plan EPI CR 100X A",
    "Nikon CFI Plan EPI CR 100X B",
    "Leica HCX FL Plan 2.5X",
    "Leica HC PL Fluotar EPI 5X",
    "Leica HC PL Fluotar EPI 10X",
    "Leica HC PL Fluotar EPI 20X",
    "Leica HC PL Fluotar EPI 50X",
    "Leica HC PL Fluotar EPI 50X HNA",
    "Leica HC PL Fluotar EPI 100X",
    "Leica HC PL Fluotar EPI 50X",
    "Leica N Plan EPI LWD 10X",
    "Leica N Plan EPI LWD 20X",
    "Leica HCX PL Fluotar LWD 50X",
    "Leica HCX PL Fluotar LWD 100X",
    "Leica HC PL Fluotar Interferential Michelson MR 5X",
    "Leica HC PL Fluotar Interferential Mirau MR 10X",
    "Leica N PLAN H Interferential Mirau MR 20X",
    "Leica N PLAN H Interferential Mirau MR 50X",
    "Nikon Interferential Linnik EPI 20X",
    "Nikon CFI Plan Interferential 100X DI",
    "Leica HCX PL FLUOTAR 1.25X",
    "Leica N PLAN EPI 20X",
    "Leica N PLAN EPI 40X",
    "Leica N PLAN L 50X",
    "Leica PL APO 100X",
    "Leica HCX APO L U-V-I 20X",
    "Leica HCX APO L U-V-I 40X",
    "Leica HCX APO L U-V-I 63X",
    "Leica HCX PL FLUOTAR 20X",
    "Leica N PLAN L 40X",
    "Leica Interferential Mirau SR 5X",
    "Leica Interferential Mirau SR 10X",
    "Leica Interferential Mirau SR 20X",
    "Leica Interferential Mirau SR 50X",
    "Leica Interferential Mirau SR 100X",
];

const OBJECTIVES_72: [&str; 21] = [
    "Leica HC PL Fluotar EPI 50X 0.8",
    "Leica HC PL Fluotar EPI 100X 0.9",
    "Nikon CFI T Plan EPI 1X",
    "Nikon CFI T Plan EPI 2.5X",
    "Nikon CFI TU Plan Fluor EPI 5X",
    "Nikon CFI TU Plan Fluor EPI 10X",
    "Nikon CFI TU Plan Fluor EPI 20X",
    "Nikon CFI LU Plan Fluor EPI 50X",
    "Nikon CFI TU Plan Fluor EPI 100X",
    "Nikon CFI EPI Plan Apo 150X",
    "Nikon CFI T Plan EPI ELWD 20X (AV 3.5)",
    "Nikon CFI T Plan EPI ELWD 50X (AV 3.5)",
    "Nikon CFI T Plan EPI ELWD 100X (AV 3.5)",
    "Nikon CFI T Plan EPI SLWD 10X (AV 3.5)",
    "Nikon CFI T Plan EPI SLWD 20X (AV 3.5)",
    "Nikon CFI T Plan EPI SLWD 50X (AV 3.5)",
    "Nikon CFI T Plan EPI SLWD 100X (AV 3.5)",
    "Nikon CFI Fluor Water Immersion 63X",
    "Nikon CFI TU Plan Fluor EPI 50X",
    "Nikon CFI TU Plan Apo EPI 100X",
    "Nikon CFI TU Plan Apo EPI 150X",
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    /// A PLU file for tests.
    struct Spec {
        kind: u32,
        version: u8,
        hardware: u8,
        images: u8,
        objective: u32,
        mpp: (f32, f32),
        /// Each layer: rows of heights in µm.
        layers: Vec<Vec<Vec<f32>>>,
        /// Write the range and images after the last layer.
        trailer: bool,
    }

    fn spec(layers: Vec<Vec<Vec<f32>>>) -> Spec {
        Spec { kind: 3, version: 0xfb, hardware: 9, images: 1, objective: 14, mpp: (0.5, 0.25), layers, trailer: true }
    }

    fn plu_bytes(s: &Spec) -> Vec<u8> {
        let mut b = Vec::new();
        let mut date = b"Fri Mar 10 16:35:59 2023".to_vec();
        date.resize(128, 0);
        b.extend_from_slice(&date);
        b.extend_from_slice(&1_678_462_559u32.to_le_bytes());
        let mut comment = b"a test comment".to_vec();
        comment.resize(256, 0);
        b.extend_from_slice(&comment);
        let (ny, nx) = (s.layers[0].len() as u32, s.layers[0][0].len() as u32);
        for v in [ny, nx, nx] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [1.0f32, s.mpp.0, s.mpp.1, 0.0, 0.0, 1.0, 0.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [s.kind, 0, 0, s.objective, 3, nx, ny, nx, ny, 1] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&0.1f64.to_le_bytes());
        b.extend_from_slice(&10.0f32.to_le_bytes());
        b.extend_from_slice(&100u32.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&[0, s.layers.len() as u8, s.version, s.hardware, s.images, 0, 0, 0]);
        b.extend_from_slice(&1u32.to_le_bytes());
        assert_eq!(b.len(), HEADER);
        for (i, layer) in s.layers.iter().enumerate() {
            let (ny, nx) = (layer.len(), layer[0].len());
            b.extend_from_slice(&(ny as u32).to_le_bytes());
            b.extend_from_slice(&(nx as u32).to_le_bytes());
            for v in layer.iter().flatten() {
                b.extend_from_slice(&v.to_le_bytes());
            }
            if s.trailer || i + 1 < s.layers.len() {
                b.extend_from_slice(&[0u8; 8]);
                // Bytes that would be garbage heights if read as a layer.
                b.extend(std::iter::repeat_n(0x55 + i as u8, 3 * nx * ny * usize::from(s.images)));
            }
        }
        b
    }

    fn grid(ny: usize, nx: usize, f: impl Fn(usize, usize) -> f32) -> Vec<Vec<f32>> {
        (0..ny).map(|i| (0..nx).map(|j| f(i, j)).collect()).collect()
    }

    #[test]
    fn a_topography_reads_in_micrometres_with_its_step_and_metadata() {
        let bytes = plu_bytes(&spec(vec![grid(3, 4, |i, j| (i * 4 + j) as f32)]));
        assert!(sniff(&bytes));
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 1);
        let c = &scan.channels[0];
        assert_eq!((c.name.as_str(), c.points()), ("Default", (4, 3)));
        assert_eq!((c.value_scale, c.unit.as_deref(), c.integer), (Some(1e-6), Some("µm"), false));
        assert_eq!(c.pixel_size, Some((0.5e-6, 0.25e-6)));
        let meta = |k: &str| scan.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
        assert_eq!(meta("instrument"), Some("S neox"));
        assert_eq!(meta("objective"), Some("Nikon CFI Plan Interferential 10X"));
        assert_eq!(meta("date"), Some("Fri Mar 10 16:35:59 2023"));
        assert_eq!(meta("comment"), Some("a test comment"));
        assert_eq!(meta("format version"), Some("2012"));
        let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(map.values.dim(), (3, 4));
        assert_eq!((map.values[[0, 0]], map.values[[0, 3]], map.values[[2, 1]]), (0.0, 3.0, 9.0));
    }

    #[test]
    fn layers_after_rgb_images_are_found_and_unmeasured_points_are_nan() {
        let mut second = grid(3, 4, |i, j| -2.0 * (i * 4 + j) as f32);
        second[1][2] = 1_000_001.0;
        for images in [0, 2] {
            let bytes =
                plu_bytes(&Spec { images, ..spec(vec![grid(3, 4, |i, j| (i * 4 + j) as f32), second.clone()]) });
            let scan = read(&bytes).unwrap();
            let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
            assert_eq!(names, ["Layer 0", "Layer 1"]);
            let map = scan.clone().into_map(Some("Layer 1"), SampleSource::Bytes(&bytes)).unwrap();
            assert!(map.values[[1, 2]].is_nan());
            assert_eq!(map.values.iter().filter(|v| v.is_nan()).count(), 1);
            assert_eq!((map.values[[0, 1]], map.values[[2, 3]]), (-2.0, -22.0));
            let first = scan.into_map(Some("0"), SampleSource::Bytes(&bytes)).unwrap();
            assert!(first.values.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn a_single_profile_is_a_one_row_channel() {
        let bytes = plu_bytes(&Spec { kind: 1, mpp: (2.0, 0.0), ..spec(vec![grid(1, 6, |_, j| j as f32)]) });
        let scan = read(&bytes).unwrap();
        let c = &scan.channels[0];
        assert!(c.is_profile());
        assert_eq!(c.pixel_size, Some((2e-6, 2e-6)));
        // A profile measurement of several rows is damaged.
        let bytes = plu_bytes(&Spec { kind: 1, ..spec(vec![grid(2, 6, |_, j| j as f32)]) });
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("profile measurement has 2 rows"), "{e}");
    }

    #[test]
    fn older_versions_name_no_instrument_and_a_zero_step_states_no_pixel_size() {
        let bytes = plu_bytes(&Spec { version: 0, mpp: (0.0, 0.0), ..spec(vec![grid(2, 2, |_, _| 1.0)]) });
        assert!(sniff(&bytes));
        let scan = read(&bytes).unwrap();
        assert!(!scan.metadata.iter().any(|(k, _)| k == "instrument"));
        assert_eq!(scan.channels[0].pixel_size, None);
        assert!(scan.warnings.iter().any(|w| w.contains("no pixel size")), "{:?}", scan.warnings);
    }

    #[test]
    fn other_measurement_types_are_refused_by_name() {
        for (kind, what) in [(0, "image"), (2, "multiple profile"), (4, "coordinates"), (5, "thickness")] {
            let bytes = plu_bytes(&Spec { kind, ..spec(vec![grid(2, 2, |_, _| 1.0)]) });
            let e = read(&bytes).unwrap_err();
            assert!(matches!(e, ReadProblem::Unsupported(_)), "{e}");
            assert!(e.to_string().contains(what), "{e}");
        }
    }

    #[test]
    fn every_truncation_before_the_last_heights_end_is_an_error() {
        let s = spec(vec![grid(3, 4, |i, j| (i + j) as f32), grid(3, 4, |i, j| (i * j) as f32)]);
        let bytes = plu_bytes(&s);
        let heights_end = bytes.len() - 8 - 3 * 12;
        for n in 0..heights_end {
            assert!(read(&bytes[..n]).is_err(), "prefix of {n} bytes");
        }
        // The range and images after the last layer are not needed.
        let scan = read(&bytes[..heights_end]).unwrap();
        assert!(scan.notes.iter().any(|n| n.contains("missing")), "{:?}", scan.notes);
        let e = read(&bytes[..530]).unwrap_err().to_string();
        assert!(e.contains("layer 0 heights") && e.contains("truncated"), "{e}");
        let e = read(&bytes[..heights_end - 20]).unwrap_err().to_string();
        assert!(e.contains("layer 1"), "{e}");
    }

    #[test]
    fn a_damaged_layer_size_is_named() {
        let mut bytes = plu_bytes(&spec(vec![grid(3, 4, |_, _| 0.0)]));
        bytes[HEADER..HEADER + 4].copy_from_slice(&0u32.to_le_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("layer 0 size (byte 500)") && e.contains("4 x 0"), "{e}");
        bytes[HEADER..HEADER + 4].copy_from_slice(&70000u32.to_le_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("layer 0 heights") && e.contains("4 x 70000"), "{e}");
    }

    #[test]
    fn detection_needs_the_date_and_the_layout() {
        let bytes = plu_bytes(&spec(vec![grid(3, 4, |_, _| 0.0)]));
        assert!(sniff(&bytes));
        let mut no_date = bytes.clone();
        no_date[..24].copy_from_slice(b"Hello this is some text.");
        assert!(!sniff(&no_date));
        let mut bad_version = bytes.clone();
        bad_version[LAYOUT + 2] = 7;
        assert!(!sniff(&bad_version));
        let mut too_big = bytes.clone();
        too_big[HEADER + 4..HEADER + 8].copy_from_slice(&5000u32.to_le_bytes());
        assert!(!sniff(&too_big));
        for other in
            [&b"II*\0\x08\0\0\0"[..], b"Gwyddion Simple Field 1.0\n", b"aISO-1.0\n", b"CDF\x01\0\0\0\0", &[0u8; 600]]
        {
            assert!(!sniff(other));
        }
        // Text that starts with a date is not a PLU file either.
        let mut text = b"Fri Mar 10 16:35:59 2023\n1 2 3\n".repeat(40);
        text.truncate(700);
        assert!(!sniff(&text));
    }

    #[test]
    fn dates_are_told_from_other_text() {
        assert!(looks_like_a_date(b"Fri Mar 10 16:35:59 2023\0"));
        assert!(looks_like_a_date(b"10/03/2023 16:35\0"));
        assert!(looks_like_a_date(b"mi\xe9 mar 10 16:35:59 2023\0"));
        assert!(!looks_like_a_date(b"Fri Mar 10 16:35:59 2023"));
        assert!(!looks_like_a_date(b"version 12345 12:3\0"));
        assert!(!looks_like_a_date(b"\x01\x02\x03\x04 12:30 2020\0"));
    }

    #[test]
    fn damaged_bytes_never_panic() {
        let s = Spec { images: 1, ..spec(vec![grid(3, 4, |i, j| (i + j) as f32), grid(3, 4, |i, j| (i * j) as f32)]) };
        let bytes = plu_bytes(&s);
        assert_eq!(read(&bytes).unwrap().channels.len(), 2);
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
