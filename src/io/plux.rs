//! Sensofar PLUx (`.plux`) of the S neox, S lynx and S mart profilers: a
//! zip archive with `index.xml` and one float32 file per layer.
//!
//! `index.xml` holds, under its root, `GENERAL` with `IMAGE_SIZE_X`,
//! `IMAGE_SIZE_Y` (points) and `FOV_X`, `FOV_Y` (despite the name, the
//! step between points in µm), `DATE`, `AUTHOR`...; `INFO` with
//! `ITEM_n` entries of `NAME` and `VALUE` (Device, Objective, Technique...);
//! and one `LAYER_n` per layer whose `FILENAME_Z` names the archive entry
//! of its heights: little-endian float32 in µm, row after row, NaN where
//! nothing was measured. Other entries (`recipe.txt`, RGB stacks) are not
//! read.

use std::io::Read;

use ndarray::Array2;

use super::archive::{find_entry, open, read_entry};
use super::binary::{Endian, MAX_POINTS, Sample, decode_samples, grid_size};
use super::{Channel, Format, ReadProblem, Scan};

/// The largest `index.xml` read.
const INDEX_LIMIT: u64 = 16 << 20;

fn bad(message: impl Into<String>) -> ReadProblem {
    ReadProblem::Malformed { format: Format::Plux, message: message.into() }
}

/// True for a zip archive whose `index.xml` gives an image size (a cheap
/// look at the first 64 KiB of that entry).
pub(super) fn sniff(bytes: &[u8]) -> bool {
    if !bytes.starts_with(b"PK\x03\x04") {
        return false;
    }
    let Ok((mut archive, names)) = open(bytes) else { return false };
    let Some(index) = find_entry(&names, "index.xml") else { return false };
    let Ok(entry) = archive.by_name(&index) else { return false };
    let mut head = Vec::new();
    if entry.take(64 << 10).read_to_end(&mut head).is_err() {
        return false;
    }
    head.windows(b"<IMAGE_SIZE_X>".len()).any(|w| w == b"<IMAGE_SIZE_X>")
}

/// The element child of `node` named `name`.
fn child<'a, 'i>(node: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == name)
}

/// The trimmed text of the child `name` of `node`, if not empty.
fn child_text<'a>(node: roxmltree::Node<'a, '_>, name: &str) -> Option<&'a str> {
    child(node, name).and_then(|n| n.text()).map(str::trim).filter(|t| !t.is_empty())
}

/// Reads every layer of a PLUx archive.
pub(super) fn read(bytes: &[u8]) -> Result<Scan, ReadProblem> {
    let (mut archive, names) = open(bytes).map_err(bad)?;
    let index = find_entry(&names, "index.xml")
        .ok_or_else(|| ReadProblem::Unsupported("zip archive without index.xml (not a Sensofar PLUx file)".into()))?;
    let xml = read_entry(&mut archive, &index, INDEX_LIMIT).map_err(bad)?;
    let xml = super::binary::latin1_or_utf8(&xml);
    let xml = xml.trim_start_matches('\u{feff}');
    let doc = roxmltree::Document::parse(xml).map_err(|e| bad(format!("index.xml: {e}")))?;
    let root = doc.root_element();
    let general = child(root, "GENERAL").ok_or_else(|| bad("index.xml has no GENERAL section"))?;
    let count = |key: &str| -> Result<i64, ReadProblem> {
        let text = child_text(general, key).ok_or_else(|| bad(format!("index.xml has no GENERAL/{key}")))?;
        text.parse::<i64>().map_err(|_| bad(format!("index.xml: GENERAL/{key} = '{text}' is not a number of points")))
    };
    let (nx, ny) = grid_size(
        Format::Plux,
        count("IMAGE_SIZE_X")?,
        count("IMAGE_SIZE_Y")?,
        MAX_POINTS,
        "index.xml GENERAL/IMAGE_SIZE_X, IMAGE_SIZE_Y",
    )?;
    let mut scan = Scan::new(Format::Plux);
    let pixel_size = step(general, ny == 1, &mut scan)?;

    let layers: Vec<roxmltree::Node> = root
        .children()
        .filter(|n| {
            n.is_element() && n.tag_name().name().strip_prefix("LAYER_").is_some_and(|i| i.parse::<u32>().is_ok())
        })
        .collect();
    let need = nx * ny * Sample::F32.size();
    // The entry each layer read: one named again is not decoded again.
    let mut read_for: std::collections::HashMap<String, &str> = std::collections::HashMap::new();
    for layer in &layers {
        let layer_name = layer.tag_name().name();
        let Some(file) = child_text(*layer, "FILENAME_Z") else {
            scan.notes.push(format!("{layer_name} has no FILENAME_Z (no heights); skipped"));
            continue;
        };
        let entry = if names.iter().any(|n| n == file) {
            file.to_string()
        } else {
            let last = file.rsplit(['/', '\\']).next().unwrap_or(file);
            find_entry(&names, last).ok_or_else(|| {
                bad(format!("{layer_name}/FILENAME_Z names '{file}', which the archive does not hold"))
            })?
        };
        if let Some(first) = read_for.get(&entry) {
            scan.warnings.push(format!("{layer_name}/FILENAME_Z names '{entry}', already read for {first}: skipped"));
            continue;
        }
        crate::memory::check(need as u64 * 3, || format!("decoding {layer_name} of {nx} x {ny} points"))?;
        let data = read_entry(&mut archive, &entry, need as u64).map_err(|e| bad(format!("{layer_name}: {e}")))?;
        if data.len() != need {
            return Err(bad(format!(
                "{entry} holds {} bytes, but {nx} x {ny} float32 heights (index.xml IMAGE_SIZE_X, IMAGE_SIZE_Y) need {need}",
                data.len()
            )));
        }
        let values = Array2::from_shape_vec((ny, nx), decode_samples(&data, Sample::F32, Endian::Little))
            .expect("nx * ny samples");
        scan.channels.push(Channel {
            value_scale: Some(1e-6),
            pixel_size,
            unit: Some("µm".into()),
            ..Channel::heights(layer_name, values)
        });
        read_for.insert(entry, layer_name);
    }
    if scan.channels.is_empty() {
        return Err(bad(format!(
            "index.xml names no layer heights (LAYER_n/FILENAME_Z); the archive holds {}",
            names.join(", ")
        )));
    }
    scan.notes.push(format!(
        "Sensofar PLUx, {} layer{} of {nx} x {ny} float32 heights in µm",
        scan.channels.len(),
        if scan.channels.len() == 1 { "" } else { "s" }
    ));
    scan.metadata.push(("vendor".into(), "Sensofar".into()));
    for (key, name) in [("DATE", "date"), ("AUTHOR", "operator")] {
        if let Some(v) = child_text(general, key) {
            scan.metadata.push((name.into(), v.to_string()));
        }
    }
    if let Some(info) = child(root, "INFO") {
        for item in info.children().filter(|n| n.is_element() && n.tag_name().name().starts_with("ITEM_")).take(200) {
            if let (Some(name), Some(value)) = (child_text(item, "NAME"), child_text(item, "VALUE")) {
                let key = if name == "Device" { "instrument".to_string() } else { name.to_string() };
                scan.metadata.push((key, value.to_string()));
            }
        }
    }
    Ok(scan)
}

/// The pixel size in metres from `FOV_X`, `FOV_Y` (µm per point); `None`
/// with a warning where they are missing or zero.
fn step(general: roxmltree::Node, profile: bool, scan: &mut Scan) -> Result<Option<(f64, f64)>, ReadProblem> {
    let number = |key: &str| -> Result<Option<f64>, ReadProblem> {
        child_text(general, key)
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("index.xml: GENERAL/{key} = '{t}' is not a step in µm")))
            })
            .transpose()
    };
    let (sx, sy) = (number("FOV_X")?, number("FOV_Y")?);
    let sy = if profile { sy.or(sx) } else { sy };
    match (sx, sy) {
        (Some(x), Some(y)) if x != 0.0 && y != 0.0 => Ok(Some((x.abs() * 1e-6, y.abs() * 1e-6))),
        _ => {
            scan.warnings.push(format!(
                "index.xml gives no step between points (FOV_X {sx:?}, FOV_Y {sy:?}): no pixel size taken from the file"
            ));
            Ok(None)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::SampleSource;
    use crate::io::testing::{Damage, read_every_channel};
    use std::io::{Cursor, Write};
    use zip::write::SimpleFileOptions;

    fn index_xml(nx: &str, ny: &str, layers: &[&str]) -> String {
        let layers: String = layers
            .iter()
            .enumerate()
            .map(|(i, f)| format!("\t<LAYER_{i}>\r\n\t\t<FILENAME_Z>{f}</FILENAME_Z>\r\n\t</LAYER_{i}>\r\n"))
            .collect();
        format!(
            "\u{feff}<?xml version=\"1.0\" encoding=\"utf-8\"?>\r\n<xml>\r\n\t<GENERAL>\r\n\t\t<AUTHOR>Someone</AUTHOR>\r\n\
             \t\t<DATE>2024-01-02 03:04:05</DATE>\r\n\t\t<FOV_X>0.5</FOV_X>\r\n\t\t<FOV_Y>0.25</FOV_Y>\r\n\
             \t\t<IMAGE_SIZE_X>{nx}</IMAGE_SIZE_X>\r\n\t\t<IMAGE_SIZE_Y>{ny}</IMAGE_SIZE_Y>\r\n\t</GENERAL>\r\n\
             \t<INFO>\r\n\t\t<SIZE>2</SIZE>\r\n\t\t<ITEM_0>\r\n\t\t\t<NAME>Device</NAME>\r\n\t\t\t<VALUE>S lynx</VALUE>\r\n\
             \t\t</ITEM_0>\r\n\t\t<ITEM_1>\r\n\t\t\t<NAME>Objective</NAME>\r\n\t\t\t<VALUE>EPI 20X</VALUE>\r\n\t\t</ITEM_1>\r\n\
             \t</INFO>\r\n{layers}</xml>\r\n"
        )
    }

    fn floats(values: &[f32]) -> Vec<u8> {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }

    /// A zip archive of the given entries, deflated or stored.
    fn archive(entries: &[(&str, &[u8])], deflate: bool) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        let mut zip = zip::ZipWriter::new(&mut buf);
        let method = if deflate { zip::CompressionMethod::Deflated } else { zip::CompressionMethod::Stored };
        let o = SimpleFileOptions::default().compression_method(method);
        for (name, data) in entries {
            zip.start_file(*name, o).unwrap();
            zip.write_all(data).unwrap();
        }
        zip.finish().unwrap();
        buf.into_inner()
    }

    fn heights() -> Vec<f32> {
        let mut h: Vec<f32> = (0..12).map(|k| k as f32).collect();
        h[6] = f32::NAN; // row 1, column 2
        h
    }

    #[test]
    fn layers_read_in_micrometres_with_their_step_nan_holes_and_metadata() {
        for deflate in [true, false] {
            let second: Vec<f32> = (0..12).map(|k| -(k as f32)).collect();
            let bytes = archive(
                &[
                    ("LAYER_0.raw", &floats(&heights())),
                    ("LAYER_1.raw", &floats(&second)),
                    ("index.xml", index_xml("4", "3", &["LAYER_0.raw", "LAYER_1.raw"]).as_bytes()),
                    ("recipe.txt", b"<xml/>"),
                ],
                deflate,
            );
            assert!(sniff(&bytes));
            let scan = read(&bytes).unwrap();
            let names: Vec<&str> = scan.channels.iter().map(|c| c.name.as_str()).collect();
            assert_eq!(names, ["LAYER_0", "LAYER_1"]);
            let c = &scan.channels[0];
            assert_eq!((c.points(), c.value_scale, c.unit.as_deref()), ((4, 3), Some(1e-6), Some("µm")));
            assert_eq!(c.pixel_size, Some((0.5e-6, 0.25e-6)));
            let meta = |k: &str| scan.metadata.iter().find(|(key, _)| key == k).map(|(_, v)| v.as_str());
            assert_eq!(meta("instrument"), Some("S lynx"));
            assert_eq!(meta("Objective"), Some("EPI 20X"));
            assert_eq!(meta("date"), Some("2024-01-02 03:04:05"));
            let map = scan.clone().into_map(None, SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!(map.values.dim(), (3, 4));
            assert!(map.values[[1, 2]].is_nan());
            assert_eq!((map.values[[0, 3]], map.values[[2, 3]]), (3.0, 11.0));
            let map = scan.into_map(Some("LAYER_1"), SampleSource::Bytes(&bytes)).unwrap();
            assert_eq!(map.values[[2, 0]], -8.0);
        }
    }

    #[test]
    fn a_single_row_is_a_profile_and_entries_are_found_in_folders() {
        let bytes = archive(
            &[
                ("scan/index.xml", index_xml("5", "1", &["data\\LAYER_0.raw"]).as_bytes()),
                ("scan/data/LAYER_0.raw", &floats(&[1.0, 2.0, 3.0, 4.0, 5.0])),
            ],
            true,
        );
        let scan = read(&bytes).unwrap();
        assert!(scan.channels[0].is_profile());
        assert_eq!(scan.channels[0].pixel_size, Some((0.5e-6, 0.25e-6)));
    }

    #[test]
    fn wrong_sizes_and_missing_entries_are_named() {
        let data = floats(&heights());
        let e = read(&archive(
            &[("index.xml", index_xml("4", "4", &["LAYER_0.raw"]).as_bytes()), ("LAYER_0.raw", &data)],
            true,
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("LAYER_0.raw holds 48 bytes") && e.contains("need 64"), "{e}");
        let e = read(&archive(
            &[("index.xml", index_xml("4", "2", &["LAYER_0.raw"]).as_bytes()), ("LAYER_0.raw", &data)],
            true,
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("more than the 32 bytes"), "{e}");
        let e = read(&archive(
            &[("index.xml", index_xml("4", "3", &["LAYER_9.raw"]).as_bytes()), ("LAYER_0.raw", &data)],
            true,
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("'LAYER_9.raw', which the archive does not hold"), "{e}");
        let e = read(&archive(
            &[("index.xml", index_xml("four", "3", &["LAYER_0.raw"]).as_bytes()), ("LAYER_0.raw", &data)],
            true,
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("GENERAL/IMAGE_SIZE_X = 'four'"), "{e}");
        let e = read(&archive(&[("index.xml", index_xml("0", "3", &["LAYER_0.raw"]).as_bytes())], true))
            .unwrap_err()
            .to_string();
        assert!(e.contains("IMAGE_SIZE_X, IMAGE_SIZE_Y") && e.contains("0 x 3"), "{e}");
        let e = read(&archive(&[("index.xml", index_xml("4", "3", &[]).as_bytes())], true)).unwrap_err().to_string();
        assert!(e.contains("no layer heights"), "{e}");
        let e = read(&archive(&[("index.xml", b"<xml><GENERAL><IMAGE_SIZE_X>4</IMAGE_SIZE_X></GENERAL")], true))
            .unwrap_err()
            .to_string();
        assert!(e.contains("index.xml:"), "{e}");
    }

    #[test]
    fn an_entry_named_by_two_layers_is_read_once() {
        // Each layer naming one deflated entry would decode it again: a
        // small archive, and a map of up to 2^28 points per layer.
        let layers = ["LAYER_0.raw", "LAYER_0.raw", "scan/LAYER_0.raw"];
        let bytes = archive(
            &[("index.xml", index_xml("4", "3", &layers).as_bytes()), ("LAYER_0.raw", &floats(&heights()))],
            true,
        );
        let scan = read(&bytes).unwrap();
        assert_eq!(scan.channels.len(), 1);
        let skipped = scan.warnings.iter().filter(|w| w.contains("already read for LAYER_0")).count();
        assert_eq!(skipped, 2, "{:?}", scan.warnings);
    }

    #[test]
    fn every_truncation_is_an_error() {
        let bytes = archive(
            &[("index.xml", index_xml("4", "3", &["LAYER_0.raw"]).as_bytes()), ("LAYER_0.raw", &floats(&heights()))],
            true,
        );
        assert!(read(&bytes).is_ok());
        for n in 0..bytes.len() {
            assert!(read(&bytes[..n]).is_err(), "prefix of {n} bytes");
        }
    }

    #[test]
    fn detection_needs_an_index_with_an_image_size() {
        let plux = archive(&[("index.xml", index_xml("4", "3", &["LAYER_0.raw"]).as_bytes())], true);
        assert!(sniff(&plux));
        let other_index = archive(&[("index.xml", b"<?xml version=\"1.0\"?><xml><Version>1</Version></xml>")], true);
        assert!(!sniff(&other_index));
        let x3p = archive(&[("main.xml", b"<ISO5436_2/>"), ("bindata/data.bin", b"\0\0")], true);
        assert!(!sniff(&x3p));
        for other in [&b"PK\x03\x04garbage"[..], b"II*\0\x08\0\0\0", b"CDF\x01\0\0\0\0", b""] {
            assert!(!sniff(other));
        }
    }

    #[test]
    fn damaged_bytes_never_panic() {
        // Stored, not deflated: the damage reaches index.xml and the heights.
        let bytes = archive(
            &[("index.xml", index_xml("4", "3", &["LAYER_0.raw"]).as_bytes()), ("LAYER_0.raw", &floats(&heights()))],
            false,
        );
        assert!(read(&bytes).is_ok());
        Damage::TEXT_HEADER.copies(&bytes, 3000, |b| read_every_channel(b, read));
    }
}
