//! Zygo MetroPro `.dat` of the NewView, GPI and Verifire interferometers.
//!
//! A big-endian header (magic 0x881B036F for header format 1 and
//! 0x881B0370 for format 2, both 834 bytes; 0x881B0371 for format 3, 4096
//! bytes) gives at byte 48 the intensity arrays (origin, width, height,
//! number of buckets, range, bytes) and at byte 64 the connected phase array
//! (origin, width, height, bytes). After the header come the intensity data
//! (unsigned 16-bit, one array per bucket) and then the phase data (signed
//! 32-bit, row after row from the top; 2147483640 and above mark invalid
//! points).
//!
//! Phase counts become metres through the header's chain:
//! `intf_scale_factor x obliquity_factor x wavelength_in / R`, with `R` =
//! 4096, 32768 or 131072 for `phase_res` 0, 1 or 2, negated when `sign` is
//! set. `lateral_res` (metres per pixel) gives the pixel size.

use super::binary::{Cursor, Endian, Invalid, MAX_POINTS, Sample};
use super::dates;
use super::{Channel, Format, Quantity, ReadProblem, Scan};

const MAGICS: [([u8; 4], u16, usize); 3] =
    [([0x88, 0x1b, 0x03, 0x6f], 1, 834), ([0x88, 0x1b, 0x03, 0x70], 2, 834), ([0x88, 0x1b, 0x03, 0x71], 3, 4096)];

/// The smallest header: every field read here lies before byte 834.
const MIN_HEADER: usize = 834;
/// Phase counts at and above this mark invalid points.
const INVALID_PHASE: f64 = 2_147_483_640.0;
/// Intensities at and above this mark invalid points.
const INVALID_INTENSITY: f64 = 65_412.0;

const BE: Endian = Endian::Big;

/// True for a MetroPro file (one of the three magic numbers).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    MAGICS.iter().any(|(m, _, _)| bytes.starts_with(m))
}

/// Reads the intensity and phase arrays of a MetroPro file.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let mut c = Cursor::new(bytes, Format::MetroPro);
    let magic = c.take(4)?;
    let &(_, format, expected_header) = MAGICS
        .iter()
        .find(|(m, _, _)| m == magic)
        .ok_or_else(|| c.problem("the file does not start with a MetroPro magic number"))?;
    if bytes.len() < MIN_HEADER {
        return Err(c.problem(format!(
            "the file has {} bytes, fewer than the {MIN_HEADER} of a MetroPro header: truncated?",
            bytes.len()
        )));
    }
    let header_format = c.u16(BE)?;
    let header_size = c.u32(BE)? as usize;
    let mut scan = Scan::new(Format::MetroPro);
    if header_size < MIN_HEADER {
        return Err(c.problem(format!(
            "header_size (byte 6) is {header_size}, fewer than the {MIN_HEADER} bytes of the fields read"
        )));
    }
    let software_type = c.i16(BE)?;
    let software_date = c.text(30)?;
    let version = (c.i16(BE)?, c.i16(BE)?, c.i16(BE)?);
    // Intensity arrays.
    let (ac_x, ac_y) = (c.i16(BE)?, c.i16(BE)?);
    let (ac_w, ac_h) = (usize::from(c.u16(BE)?), usize::from(c.u16(BE)?));
    let buckets = usize::from(c.u16(BE)?);
    let ac_range = c.i16(BE)?;
    let ac_bytes = c.u32(BE)? as usize;
    // Connected phase array.
    let (cn_x, cn_y) = (c.i16(BE)?, c.i16(BE)?);
    let (cn_w, cn_h) = (usize::from(c.u16(BE)?), usize::from(c.u16(BE)?));
    let cn_bytes = c.u32(BE)? as usize;
    let time_stamp = c.i32(BE)?;
    let comment = c.text(82)?;
    let _source = c.i16(BE)?;
    let intf_scale_factor = f64::from(c.f32(BE)?);
    let wavelength_in = f64::from(c.f32(BE)?);
    let numerical_aperture = c.f32(BE)?;
    let obliquity_factor = f64::from(c.f32(BE)?);
    let magnification = c.f32(BE)?;
    let lateral_res = f64::from(c.f32(BE)?);
    let phase_res = c.at(218)?.i16(BE)?;
    let sign = c.at(232)?.i16(BE)?;
    let mut at = c.at(238)?;
    let (sys_type, _sys_board, sys_serial) = (at.i16(BE)?, at.i16(BE)?, at.u16(BE)?);
    let objective = c.at(246)?.text(12)?;
    let part_name = c.at(258)?.text(40)?;
    let part_serial = c.at(320)?.text(40)?;
    let scan_description = c.at(408)?.text(20)?;

    let pixel_size = if lateral_res.is_finite() && lateral_res > 0.0 {
        Some((lateral_res, lateral_res))
    } else {
        scan.warnings.push(format!(
            "lateral_res (byte 184) is {lateral_res} m: the lateral calibration is unknown, no pixel size taken from the file"
        ));
        None
    };

    // Intensity data, one array per bucket.
    let ac_points = ac_w.checked_mul(ac_h).filter(|&n| n <= MAX_POINTS).ok_or_else(|| {
        c.problem(format!("the intensity arrays (bytes 52-55) are {ac_w} x {ac_h} points (a damaged header?)"))
    })?;
    let intensity_bytes = ac_points.checked_mul(2).and_then(|n| n.checked_mul(buckets)).ok_or_else(|| {
        c.problem(format!("{buckets} intensity buckets of {ac_w} x {ac_h} points (a damaged header?)"))
    })?;
    if intensity_bytes != ac_bytes {
        scan.warnings.push(format!(
            "ac_n_bytes (byte 60) says {ac_bytes} bytes of intensity data, {buckets} buckets of {ac_w} x {ac_h} points \
             take {intensity_bytes}; the phase data are taken after the latter"
        ));
    }
    let cn_points = cn_w.checked_mul(cn_h).filter(|&n| n <= MAX_POINTS).ok_or_else(|| {
        c.problem(format!("the phase array (bytes 68-71) is {cn_w} x {cn_h} points (a damaged header?)"))
    })?;
    // The data follow the header: at header_size, or where that leaves the
    // file too short or too long and the size of the magic number's format
    // fits it exactly, there.
    let data_len = intensity_bytes.checked_add(cn_points * 4);
    let fills = |start: usize| data_len.and_then(|n| n.checked_add(start)) == Some(bytes.len());
    let data_start = if !fills(header_size) && header_size != expected_header && fills(expected_header) {
        scan.warnings.push(format!(
            "header_size (byte 6) says {header_size} bytes, but the data fill the file after the {expected_header} \
             bytes of header format {format}: taken from there"
        ));
        expected_header
    } else {
        if header_size != expected_header || header_format != format {
            scan.warnings.push(format!(
                "header format {header_format} of {header_size} bytes, where the magic number says format {format} \
                 of {expected_header} bytes; the data are taken from byte {header_size}"
            ));
        }
        header_size
    };
    if data_start > bytes.len() {
        return Err(c.problem(format!(
            "header_size (byte 6) is {data_start}, past the end of the file ({} bytes): truncated?",
            bytes.len()
        )));
    }
    let mut data = c.at(data_start)?;
    if ac_points > 0 {
        for bucket in 0..buckets {
            let what = format!("intensity bucket {bucket} of {buckets}");
            let raw =
                data.raw_samples(ac_w, ac_h, Sample::U16, BE, &what)?.invalid(Invalid::AtLeast(INVALID_INTENSITY));
            let name = if buckets == 1 { "Intensity".to_string() } else { format!("Intensity {bucket}") };
            scan.channels.push(Channel {
                pixel_size,
                integer: true,
                quantity: Quantity::Other,
                ..Channel::raw(name, raw)
            });
        }
    }

    // Phase data, as heights.
    if cn_points > 0 {
        let steps = match phase_res {
            0 => 4096.0,
            1 => 32768.0,
            2 => 131072.0,
            r => return Err(c.problem(format!("phase_res (byte 218) is {r}, not 0, 1 or 2"))),
        };
        let factor = if sign != 0 { -1.0 } else { 1.0 } * intf_scale_factor * obliquity_factor * wavelength_in / steps;
        if !(factor.is_finite() && factor != 0.0) {
            return Err(c.problem(format!(
                "the phase-to-height chain gives no factor: intf_scale_factor {intf_scale_factor} (byte 164), \
                 wavelength_in {wavelength_in} m (byte 168), obliquity_factor {obliquity_factor} (byte 176)"
            )));
        }
        if cn_bytes != cn_points * 4 {
            scan.warnings.push(format!(
                "cn_n_bytes (byte 72) says {cn_bytes} bytes of phase data, {cn_w} x {cn_h} points take {}",
                cn_points * 4
            ));
        }
        data.seek(data_start.checked_add(intensity_bytes).filter(|&o| o <= bytes.len()).ok_or_else(|| {
            c.problem(format!(
                "the phase data should start after {intensity_bytes} bytes of intensity data at byte {data_start}, \
                 past the end of the file ({} bytes): truncated?",
                bytes.len()
            ))
        })?)?;
        let raw = data
            .raw_samples(cn_w, cn_h, Sample::I32, BE, "phase data")?
            .scaled(factor, 0.0)
            .invalid(Invalid::AtLeast(INVALID_PHASE));
        scan.channels.push(Channel {
            value_scale: Some(1.0),
            pixel_size,
            unit: Some("m".into()),
            ..Channel::raw("Phase", raw)
        });
        scan.notes.push(format!(
            "Zygo MetroPro header format {format}, phase {cn_w} x {cn_h} int32 to metres by {intf_scale_factor} x \
             {obliquity_factor} x {wavelength_in:e} m / {steps}{}",
            if sign != 0 { ", inverted" } else { "" }
        ));
    } else {
        scan.notes.push(format!("Zygo MetroPro header format {format} without phase data"));
    }
    if data.remaining() > 0 {
        scan.notes.push(format!("{} bytes after the data not read", data.remaining()));
    }
    if scan.channels.is_empty() {
        return Err(ReadProblem::NoData("the MetroPro file holds neither intensity nor phase data".into()));
    }
    if (cn_x, cn_y) != (0, 0) || (ac_x, ac_y) != (0, 0) {
        scan.notes.push(format!("arrays start on the camera at intensity ({ac_x}, {ac_y}), phase ({cn_x}, {cn_y})"));
    }

    let meta = &mut scan.metadata;
    meta.push(("vendor".into(), "Zygo".into()));
    let software = match software_type {
        1 => "MetroPro".to_string(),
        2 => "MetroBasic".to_string(),
        3 => "dbug".to_string(),
        t => format!("software type {t}"),
    };
    meta.push(("software".into(), format!("{software} {}.{}.{}", version.0, version.1, version.2)));
    let mut put = |key: &str, value: String| {
        if !value.trim().is_empty() {
            meta.push((key.into(), value.trim().to_string()));
        }
    };
    put("software date", software_date);
    put("date", format!("{} UTC", dates::civil(i64::from(time_stamp))));
    put("comment", comment);
    put("objective", objective);
    put("part", part_name);
    put("part serial number", part_serial);
    put("scan description", scan_description);
    put("system type", sys_type.to_string());
    put("system serial number", sys_serial.to_string());
    put("wavelength", format!("{:.2} nm", wavelength_in * 1e9));
    if numerical_aperture != 0.0 {
        put("numerical aperture", numerical_aperture.to_string());
    }
    if magnification != 0.0 {
        put("magnification", magnification.to_string());
    }
    put("intensity range", ac_range.to_string());
    Ok(scan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{damaged_copies, read_every_channel};

    /// A MetroPro file for tests.
    struct Spec {
        magic: usize,
        phase_res: i16,
        sign: i16,
        lateral_res: f32,
        buckets: u16,
        intensity: (u16, u16),
        phase: (u16, u16),
    }

    fn spec() -> Spec {
        Spec { magic: 0, phase_res: 1, sign: 0, lateral_res: 2e-6, buckets: 1, intensity: (3, 2), phase: (3, 2) }
    }

    const WAVELENGTH: f32 = 6.0e-7;

    fn dat_bytes(s: &Spec, phase: &[i32]) -> Vec<u8> {
        let (_, format, size) = MAGICS[s.magic];
        let mut h = vec![0u8; size];
        let mut put = |o: usize, b: &[u8]| h[o..o + b.len()].copy_from_slice(b);
        put(0, &MAGICS[s.magic].0);
        put(4, &format.to_be_bytes());
        put(6, &(size as u32).to_be_bytes());
        put(10, &1i16.to_be_bytes());
        put(12, b"Fri Jun 23 15:37:19 2006");
        put(42, &[0, 8, 0, 1, 0, 5]);
        let (iw, ih) = s.intensity;
        put(52, &iw.to_be_bytes());
        put(54, &ih.to_be_bytes());
        put(56, &s.buckets.to_be_bytes());
        put(58, &255i16.to_be_bytes());
        put(60, &(2 * u32::from(iw) * u32::from(ih) * u32::from(s.buckets)).to_be_bytes());
        let (pw, ph) = s.phase;
        put(68, &pw.to_be_bytes());
        put(70, &ph.to_be_bytes());
        put(72, &(4 * u32::from(pw) * u32::from(ph)).to_be_bytes());
        put(76, &1_311_439_776i32.to_be_bytes());
        put(80, b"a comment");
        put(164, &0.5f32.to_be_bytes());
        put(168, &WAVELENGTH.to_be_bytes());
        put(176, &1.0f32.to_be_bytes());
        put(184, &s.lateral_res.to_be_bytes());
        put(218, &s.phase_res.to_be_bytes());
        put(232, &s.sign.to_be_bytes());
        put(246, b" 20X  Mirau");
        put(408, b"100 um bipolar");
        let mut b = h;
        for bucket in 0..s.buckets {
            for k in 0..usize::from(iw) * usize::from(ih) {
                b.extend_from_slice(&(k as u16 * 10 + bucket).to_be_bytes());
            }
        }
        for v in phase {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b
    }

    const PHASE: [i32; 6] = [0, 1000, -2000, 2147483640, 32768, 7];

    #[test]
    fn phase_becomes_metres_through_the_header_chain() {
        for (phase_res, steps) in [(0, 4096.0), (1, 32768.0), (2, 131072.0)] {
            for sign in [0, 1] {
                let bytes = dat_bytes(&Spec { phase_res, sign, ..spec() }, &PHASE);
                assert!(sniff(&bytes));
                let scan = read(&bytes).unwrap();
                assert!(scan.warnings.is_empty(), "{:?}", scan.warnings);
                let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
                assert_eq!(names, ["Intensity", "Phase"]);
                let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
                assert_eq!(
                    (map.channel.as_str(), map.height_scale, map.unit.as_deref()),
                    ("Phase", Some(1.0), Some("m"))
                );
                assert_eq!(map.pixel_size, Some((f64::from(2e-6f32), f64::from(2e-6f32))));
                let q = if sign != 0 { -1.0 } else { 1.0 } * 0.5 * f64::from(WAVELENGTH) / steps;
                assert_eq!(map.values.dim(), (2, 3));
                assert_eq!(map.values[[0, 1]], 1000.0 * q);
                assert_eq!(map.values[[0, 2]], -2000.0 * q);
                assert!(map.values[[1, 0]].is_nan());
                assert_eq!(map.values.iter().filter(|v| v.is_nan()).count(), 1);
            }
        }
    }

    #[test]
    fn intensity_buckets_are_integer_channels_of_another_quantity() {
        let bytes = dat_bytes(&Spec { buckets: 2, ..spec() }, &PHASE);
        assert_eq!(read(&bytes).unwrap().channels.len(), 3);
        let scan = read(&bytes).unwrap();
        let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["Intensity 0", "Intensity 1", "Phase"]);
        assert_eq!(scan.default_channel(), 2);
        let c = &scan.channels[1];
        assert!(c.integer && c.quantity == Quantity::Other && c.value_scale.is_none());
        let map = scan.into_map(Some("Intensity 1"), SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!((map.values[[0, 0]], map.values[[1, 2]]), (1.0, 51.0));
    }

    #[test]
    fn format_3_headers_and_files_without_intensity_read() {
        let bytes = dat_bytes(&Spec { magic: 2, buckets: 0, intensity: (0, 0), ..spec() }, &PHASE);
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 1);
        let meta = |k: &str| scan.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
        assert_eq!(meta("objective"), Some("20X  Mirau"));
        assert_eq!(meta("date"), Some("2011-07-23 16:49:36 UTC"));
        assert_eq!(meta("software"), Some("MetroPro 8.1.5"));
        assert_eq!(meta("scan description"), Some("100 um bipolar"));
    }

    #[test]
    fn an_unknown_lateral_resolution_states_no_pixel_size() {
        let scan = read(&dat_bytes(&Spec { lateral_res: 0.0, ..spec() }, &PHASE)).unwrap();
        assert!(scan.channels.iter().all(|c| c.pixel_size.is_none()));
        assert!(scan.warnings.iter().any(|w| w.contains("lateral_res")), "{:?}", scan.warnings);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = dat_bytes(&spec(), &PHASE);
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "prefix of {n} bytes");
        }
        let e = read(&bytes[..bytes.len() - 1]).unwrap_err().to_string();
        assert!(e.contains("phase data") && e.contains("truncated"), "{e}");
        let e = read(&bytes[..840]).unwrap_err().to_string();
        assert!(e.contains("intensity bucket 0"), "{e}");
    }

    #[test]
    fn a_header_size_that_disagrees_with_the_magic_number_is_checked_against_the_file() {
        let mut bytes = dat_bytes(&spec(), &PHASE);
        bytes[6..10].copy_from_slice(&4096u32.to_be_bytes());
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("taken from there")), "{:?}", scan.warnings);
        let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(map.values[[0, 1]], 1000.0 * 0.5 * f64::from(WAVELENGTH) / 32768.0);
        // A header of 900 bytes whose data fill the file is taken as it is.
        let mut bytes = dat_bytes(&spec(), &PHASE);
        bytes[6..10].copy_from_slice(&900u32.to_be_bytes());
        bytes.splice(834..834, [0u8; 66]);
        let scan = read(&bytes).unwrap();
        assert!(scan.warnings.iter().any(|w| w.contains("taken from byte 900")), "{:?}", scan.warnings);
        let map = scan.into_map(None, SampleSource::Bytes(&bytes)).unwrap();
        assert_eq!(map.values[[0, 1]], 1000.0 * 0.5 * f64::from(WAVELENGTH) / 32768.0);
    }

    #[test]
    fn damaged_header_fields_are_named() {
        let e = read(&dat_bytes(&Spec { phase_res: 5, ..spec() }, &PHASE)).unwrap_err().to_string();
        assert!(e.contains("phase_res (byte 218) is 5"), "{e}");
        let mut bytes = dat_bytes(&spec(), &PHASE);
        bytes[6..10].copy_from_slice(&100u32.to_be_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("header_size (byte 6) is 100"), "{e}");
        let mut bytes = dat_bytes(&spec(), &PHASE);
        bytes[168..172].copy_from_slice(&0f32.to_be_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("wavelength_in 0 m (byte 168)"), "{e}");
        let mut bytes = dat_bytes(&spec(), &PHASE);
        bytes[68..70].copy_from_slice(&60000u16.to_be_bytes());
        let e = read(&bytes).unwrap_err().to_string();
        assert!(e.contains("phase data") && e.contains("60000 x 2"), "{e}");
    }

    #[test]
    fn detection_is_by_the_magic_numbers() {
        for m in MAGICS {
            assert!(sniff(&[&m.0[..], &[0u8; 8]].concat()));
        }
        for other in [&[0x88u8, 0x1b, 0x03, 0x72][..], b"II*\0\x08\0\0\0", b"CDF\x01", b"aISO-1.0", b"\x88\x1b"] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        // The header is where the damage matters; its fields lie in the first 420 bytes.
        let bytes = dat_bytes(&Spec { buckets: 2, ..spec() }, &PHASE);
        assert_eq!(read(&bytes).unwrap().channels.len(), 3);
        damaged_copies(&bytes[..420], 3000, |head| {
            let mut file = head.to_vec();
            file.extend_from_slice(&bytes[420..]);
            read_every_channel(&file, read);
        });
        damaged_copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
