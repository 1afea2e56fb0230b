//! Writes the seed corpora of the fuzz targets (`fuzz/corpus/<target>/`):
//! `cargo run --release --example fuzz_seeds`. The formats asperity writes
//! are generated here; the instrument formats are seeded from the shared
//! samples (`../shared/samples`, or `$ASPERITY_SHARED/samples`), each file
//! under the target of the format it is detected as, and cut to its first
//! 64 kB when larger (the header is what a mutation explores; the corpus is
//! not committed).

use std::io::Write;
use std::path::Path;

use asperity::io::{write_float_tiff, write_gsf};
use asperity::surface::synthetic::{SelfAffine, self_affine};
use md5::{Digest, Md5};
use tiff::encoder::{Compression, TiffEncoder, colortype};

fn put(dir: &Path, name: &str, bytes: &[u8]) {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join(name), bytes).unwrap();
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    let z = self_affine(&SelfAffine::square(8, 0.8, 1)) * 1e-7;

    // TIFF: float with pixel size, integers in strips with compression, BigTIFF.
    let dir = root.join("tiff");
    let mut buf = std::io::Cursor::new(Vec::new());
    write_float_tiff(&mut buf, &z, Some((1e-6, 1e-6))).unwrap();
    put(&dir, "float.tiff", buf.get_ref());
    let counts: Vec<u16> = (0..64).map(|k| (k * 37 % 1000) as u16).collect();
    for (name, c) in [
        ("u16.tiff", Compression::Uncompressed),
        ("u16-lzw.tiff", Compression::Lzw),
        ("u16-packbits.tiff", Compression::Packbits),
    ] {
        let mut buf = std::io::Cursor::new(Vec::new());
        TiffEncoder::new(&mut buf)
            .unwrap()
            .with_compression(c)
            .write_image::<colortype::Gray16>(8, 8, &counts)
            .unwrap();
        put(&dir, name, buf.get_ref());
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    let f: Vec<f32> = z.iter().map(|&v| v as f32).collect();
    TiffEncoder::new_big(&mut buf).unwrap().write_image::<colortype::Gray32Float>(8, 8, &f).unwrap();
    put(&dir, "big.tiff", buf.get_ref());

    // Text matrices.
    let dir = root.join("ascii");
    let rows: Vec<String> =
        z.rows().into_iter().map(|r| r.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(" ")).collect();
    put(
        &dir,
        "gwyddion.txt",
        format!("# Channel: Z\n# Width: 8 um\n# Height: 8 um\n# Value units: m\n{}\n", rows.join("\n")).as_bytes(),
    );
    put(&dir, "csv.txt", b"1,2,3\n4,5,6\n7,8,9\n");
    put(&dir, "semicolon.txt", b"1,5;2,5;NaN\n3;4;5\n");
    put(&dir, "tabs.txt", b"# x-pixels: 2\n1\t2\n3\tbad\n");

    // XYZ lists.
    let dir = root.join("xyz");
    let mut s = String::from("# x-unit: um\n# z-unit: nm\n");
    for i in 0..4 {
        for j in 0..5 {
            s.push_str(&format!("{} {} {}\n", j as f64 * 0.5, i as f64 * 0.5, (i * 5 + j) as f64));
        }
    }
    put(&dir, "grid.xyz", s.as_bytes());
    put(&dir, "line.txt", b"0 1\n0.1 2\n0.2 1.5\n0.3 2\n");

    // GSF.
    let mut g = Vec::new();
    write_gsf(&mut g, &z, 1e-6, 1e-6).unwrap();
    put(&root.join("gsf"), "s.gsf", &g);

    // X3P, with a valid-points mask.
    let data: Vec<u8> = (0..16).flat_map(|k: i16| k.to_le_bytes()).collect();
    let valid = [0xffu8, 0xfe];
    let md5 = |b: &[u8]| Md5::digest(b).iter().map(|x| format!("{x:02x}")).collect::<String>();
    let xml = format!(
        "<?xml version=\"1.0\"?><p:ISO5436_2 xmlns:p=\"http://www.opengps.eu/2008/ISO5436_2\"><Record1><Axes>\
         <CX><AxisType>I</AxisType><DataType>D</DataType><Increment>1e-6</Increment><Offset>0</Offset></CX>\
         <CY><AxisType>I</AxisType><DataType>D</DataType><Increment>1e-6</Increment><Offset/></CY>\
         <CZ><AxisType>A</AxisType><DataType>I</DataType><Increment>1e-9</Increment><Offset/></CZ></Axes></Record1>\
         <Record3><MatrixDimension><SizeX>4</SizeX><SizeY>4</SizeY><SizeZ>1</SizeZ></MatrixDimension>\
         <DataLink><PointDataLink>bindata/data.bin</PointDataLink><MD5ChecksumPointData>{}</MD5ChecksumPointData>\
         <ValidPointsLink>bindata/valid.bin</ValidPointsLink><MD5ChecksumValidPoints>{}</MD5ChecksumValidPoints></DataLink>\
         </Record3></p:ISO5436_2>",
        md5(&data),
        md5(&valid)
    );
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut zip = zip::ZipWriter::new(&mut buf);
    let o = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in
        [("main.xml", xml.as_bytes()), ("bindata/data.bin", &data[..]), ("bindata/valid.bin", &valid[..])]
    {
        zip.start_file(name, o).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
    put(&root.join("x3p"), "s.x3p", buf.get_ref());

    // Manifests.
    let dir = root.join("manifest");
    put(&dir, "example.toml", include_bytes!("../data/example.toml"));
    put(
        &dir,
        "full.toml",
        b"maps = false\n[material]\ne1 = \"210GPa\"\nnu1 = 0.3\ne2 = 70e9\nnu2 = 0.33\nyield_strength = \"1GPa\"\n\
          [solver]\nperiodic = false\ntol = 1e-8\nmax_iter = 100\nwarm_start = false\n\
          [loads]\nfrom = \"1MPa\"\nto = \"1GPa\"\ncount = 3\n\
          [[surface]]\npath = \"a.tiff\"\nsecond = \"b.tiff\"\nname = \"ab\"\npixel_size = \"0.39um\"\nsize = [\"1mm\", \"1mm\"]\n\
          height_unit = \"nm\"\npage = 0\nlevel = \"plane\"\nholes = \"low\"\n",
    );
    // Manifests with absurd numbers: counts, pages, channels, tolerances.
    for (name, text) in [
        (
            "count-max.toml",
            "[material]\nmodulus = 1e11\n[loads]\nfrom = \"1MPa\"\nto = \"1GPa\"\ncount = 18446744073709551615\n[[surface]]\npath = \"a.tiff\"\n",
        ),
        (
            "count-1e9.toml",
            "[material]\nmodulus = 1e11\n[loads]\nfrom = 1e6\nto = 1e9\ncount = 1000000000\n[[surface]]\npath = \"a.tiff\"\n",
        ),
        (
            "huge.toml",
            "[material]\nmodulus = \"1e400GPa\"\npmax = -0\n[solver]\ntol = 1e-400\nmax_iter = 18446744073709551615\n[loads]\npressures = [\"1e308TPa\"]\n[[surface]]\npath = \"a.tiff\"\npage = 18446744073709551615\nchannel = -9223372036854775808\npixel_size = 1e-320\n",
        ),
    ] {
        put(&root.join("manifest"), name, text.as_bytes());
    }
    put(&root.join("opdx"), "map-and-profile.OPDx", &opdx_seed());
    put(&root.join("plux"), "layer.plux", &plux_seed());
    seed_from_samples(&root);
    println!("seeds written to {}", root.display());
}

/// A Dektak OPDx file with a 3 x 2 map and a 4-point profile (no sample of
/// the format is shared): the item tree of names with 4-byte lengths, type
/// bytes, variable lengths, containers ended by an empty name, 0x7f and two
/// bytes.
fn opdx_seed() -> Vec<u8> {
    fn name(s: &str) -> Vec<u8> {
        let mut b = (s.len() as u32).to_le_bytes().to_vec();
        b.extend_from_slice(s.as_bytes());
        b
    }
    fn varlen(n: usize) -> Vec<u8> {
        let mut b = vec![4];
        b.extend_from_slice(&(n as u32).to_le_bytes());
        b
    }
    fn item(n: &str, kind: u8, value: &[u8]) -> Vec<u8> {
        [name(n), vec![kind], value.to_vec()].concat()
    }
    fn end() -> Vec<u8> {
        [name(""), vec![0x7f, 0xff, 0xff]].concat()
    }
    fn container(n: &str, items: &[Vec<u8>]) -> Vec<u8> {
        let content = [items.concat(), end()].concat();
        item(n, 0x7d, &[varlen(content.len()), content].concat())
    }
    fn quantity(n: &str, v: f64, unit: &str) -> Vec<u8> {
        let content = [v.to_le_bytes().to_vec(), name("Unit"), name(unit)].concat();
        item(n, 0x13, &[varlen(content.len()), content].concat())
    }
    let matrix_data: Vec<u8> = [
        2u32.to_le_bytes().to_vec(),
        3u32.to_le_bytes().to_vec(),
        (0..6).flat_map(|k| (k as f32).to_le_bytes()).collect(),
    ]
    .concat();
    let matrix = [
        name("Matrix<float>"),
        0u32.to_le_bytes().to_vec(),
        name("WykoData.dll"),
        varlen(matrix_data.len()),
        matrix_data,
    ]
    .concat();
    let array_data: Vec<u8> =
        [vec![4u8], 32u32.to_le_bytes().to_vec(), (0..4).flat_map(|k| (k as f64).to_le_bytes()).collect()].concat();
    let array = [name("DoubleArray"), varlen(array_data.len()), array_data].concat();
    let map = container(
        "Height",
        &[
            item("Dimension1Points", 0x07, &2u32.to_le_bytes()),
            item("Dimension2Points", 0x07, &3u32.to_le_bytes()),
            quantity("Dimension1Extent", 1.0, "um"),
            quantity("Dimension2Extent", 2.0, "um"),
            quantity("DataScale", 1.0, "nm"),
            item("Matrix", 0x00, &matrix),
        ],
    );
    let profile = container(
        "Raw",
        &[
            item("NumPoints", 0x0b, &4u64.to_le_bytes()),
            quantity("DataScale", 1.0, "um"),
            quantity("Extent", 3.0, "um"),
            item("Array", 0x40, &array),
        ],
    );
    let mut file = b"VCA DATA\x01\x00\x00U".to_vec();
    file.extend(container("2D_Data", &[map]));
    file.extend(container("1D_Data", &[profile]));
    file.extend(end());
    file
}

/// A Sensofar PLUx archive: index.xml and one 3 x 2 float32 layer.
fn plux_seed() -> Vec<u8> {
    let index = "<xml><GENERAL><IMAGE_SIZE_X>3</IMAGE_SIZE_X><IMAGE_SIZE_Y>2</IMAGE_SIZE_Y>\
                 <FOV_X>0.5</FOV_X><FOV_Y>0.5</FOV_Y></GENERAL><LAYER_0><FILENAME_Z>LAYER_0.raw</FILENAME_Z></LAYER_0></xml>";
    let layer: Vec<u8> = (0..6).flat_map(|k| (k as f32).to_le_bytes()).collect();
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut zip = zip::ZipWriter::new(&mut buf);
    let o = zip::write::SimpleFileOptions::default();
    for (name, bytes) in [("index.xml", index.as_bytes()), ("LAYER_0.raw", &layer[..])] {
        zip.start_file(name, o).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
    buf.into_inner()
}

/// The shared samples, each under the target of its format.
fn seed_from_samples(root: &Path) {
    let shared = std::env::var_os("ASPERITY_SHARED")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let Ok(entries) = std::fs::read_dir(shared.join("samples")) else {
        println!("no shared samples at {}: instrument formats have no seeds", shared.display());
        return;
    };
    for entry in entries.flatten() {
        let Ok(bytes) = std::fs::read(entry.path()) else { continue };
        let Some(format) = asperity::io::detect_format(&bytes) else { continue };
        let target = match format.to_string().as_str() {
            "park-tiff" => "tiff".to_string(),
            other => other.to_string(),
        };
        let cut = &bytes[..bytes.len().min(64 << 10)];
        put(&root.join(target), &entry.file_name().to_string_lossy(), cut);
    }
}
