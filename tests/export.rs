//! Pictures and maps: `solve --maps`, `render`, and the batch's maps and
//! plots.

use std::path::Path;
use std::process::{Command, Output};

use asperity::elastic::{Boundary, Grid};
use asperity::export::maps::{ELASTIC, LEGEND_SWATCH, NO_CONTACT, PLASTIC, geometry};
use asperity::export::scale::Colormap;
use asperity::io::{Quantity, ReadOptions, read_height_map};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use serde_json::Value;

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_asperity")).args(args).output().expect("run asperity")
}

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn png(path: &Path) -> image::RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8()
}

fn count(img: &image::RgbImage, c: [u8; 3]) -> usize {
    img.pixels().filter(|p| p.0 == c).count()
}

/// A 48 x 40 rough surface, solved at 150 MPa capped at 2 GPa with maps.
fn solved_with_maps(dir: &Path) -> (Value, std::path::PathBuf) {
    let surface = dir.join("s.tiff");
    ok(&run(&["generate", "-o", surface.to_str().unwrap(), "--grid", "48x40", "--pixel-size", "0.5um", "--seed", "3"]));
    let maps = dir.join("maps");
    let out = ok(&run(&[
        "solve",
        surface.to_str().unwrap(),
        "--modulus",
        "100GPa",
        "--pmax",
        "2GPa",
        "--pressure",
        "150MPa",
        "--json",
        "--maps",
        maps.to_str().unwrap(),
    ]));
    (serde_json::from_str(&out).unwrap(), maps.join("150MPa"))
}

#[test]
fn solve_writes_five_maps_of_the_expected_sizes_with_a_colour_bar() {
    let dir = tempfile::tempdir().unwrap();
    let (_, maps) = solved_with_maps(dir.path());
    for f in ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff"] {
        assert!(maps.join(f).is_file(), "{f} missing");
    }
    let (enlarge, reduce) = geometry(48, 40);
    assert_eq!((enlarge, reduce), (8, 1));
    let img = png(&maps.join("pressure.png"));
    // The map is 48 x 40 nodes of 8 x 8 px; title, colour bar and scale bar around it.
    assert!(img.width() > 48 * 8 + 80 && img.height() > 40 * 8 + 60, "{:?}", img.dimensions());
    // The colour bar: the top of its column is the top of the colour map, the bottom its bottom.
    let (x, top) = (14 + 48 * 8 + 28, {
        let title_lines = 2;
        10 + 15 * title_lines + 8
    });
    assert_eq!(img.get_pixel(x, top as u32).0, Colormap::Inferno.at(1.0));
    assert_eq!(img.get_pixel(x, top as u32 + 320 - 1).0, Colormap::Inferno.at(0.0));
    let gap = png(&maps.join("gap.png"));
    assert!(count(&gap, Colormap::Viridis.at(1.0)) > 0);
}

#[test]
fn contact_map_colours_count_the_contact_and_plastic_nodes() {
    let dir = tempfile::tempdir().unwrap();
    let (v, maps) = solved_with_maps(dir.path());
    let case = &v["cases"][0];
    let contact = case["contact_nodes"].as_u64().unwrap() as usize;
    let plastic = case["plastic_nodes"].as_u64().unwrap() as usize;
    assert!(plastic > 0 && contact > plastic);
    let img = png(&maps.join("contact.png"));
    let (k, swatch) = ((geometry(48, 40).0 as usize).pow(2), (LEGEND_SWATCH as usize).pow(2));
    assert_eq!(count(&img, PLASTIC), plastic * k + swatch);
    assert_eq!(count(&img, ELASTIC), (contact - plastic) * k + swatch);
    assert_eq!(count(&img, NO_CONTACT), (48 * 40 - contact) * k + swatch);
}

#[test]
fn float_tiff_maps_round_trip_bit_for_bit_against_the_solver() {
    let dir = tempfile::tempdir().unwrap();
    let (_, maps) = solved_with_maps(dir.path());
    let surface = read_height_map(&dir.path().join("s.tiff"), &ReadOptions::default()).unwrap();
    let (dx, _) = surface.pixel_size.unwrap();
    // The same solve in the library (plane levelling, as `solve` does by default).
    let s = asperity::surface::Surface::new(surface.values, dx, dx).unwrap();
    let z = s.level(asperity::surface::Level::Plane).unwrap().surface;
    let grid = Grid { nx: 48, ny: 40, dx, dy: dx };
    let mut solver = Solver::new(z.heights().view(), grid, 100e9, Boundary::NonPeriodic).unwrap();
    let sol = solver.solve(150e6, Some(2e9), &SolverOptions::default(), InitialPressure::Uniform).unwrap();
    let pressure = read_height_map(&maps.join("pressure.tiff"), &ReadOptions::default()).unwrap();
    assert_eq!(pressure.quantity, Quantity::Pressure);
    assert_eq!(pressure.pixel_size, Some((dx, dx)));
    assert!(pressure.values.iter().zip(sol.pressure.iter()).all(|(a, b)| a.to_bits() == (*b as f32 as f64).to_bits()));
    let gap = read_height_map(&maps.join("gap.tiff"), &ReadOptions::default()).unwrap();
    assert_eq!(gap.height_scale, Some(1.0));
    assert!(gap.values.iter().zip(sol.gap.iter()).all(|(a, b)| a.to_bits() == (*b as f32 as f64).to_bits()));
    // And `stats` reads the maps back with their pixel size.
    let stats: Value =
        serde_json::from_str(&ok(&run(&["stats", maps.join("gap.tiff").to_str().unwrap(), "--json"]))).unwrap();
    assert_eq!(stats["pixel_size_source"], "file");
}

#[test]
fn render_draws_any_surface_or_map() {
    let dir = tempfile::tempdir().unwrap();
    let (_, maps) = solved_with_maps(dir.path());
    let out = dir.path().join("r.png");
    let o = out.to_str().unwrap();
    ok(&run(&["render", dir.path().join("s.tiff").to_str().unwrap(), "-o", o, "--colormap", "cividis"]));
    let img = png(&out);
    assert!(count(&img, Colormap::Cividis.at(0.0)) > 0);
    ok(&run(&["render", maps.join("pressure.tiff").to_str().unwrap(), "-o", o, "--range", "0:2GPa"]));
    ok(&run(&["render", maps.join("pressure.tiff").to_str().unwrap(), "-o", o, "--log", "--range", "1MPa:2GPa"]));
    let e = run(&["render", maps.join("pressure.tiff").to_str().unwrap(), "-o", o, "--range", "2GPa:1GPa"]);
    assert_eq!(e.status.code(), Some(1));
    let e = run(&["render", maps.join("pressure.tiff").to_str().unwrap(), "-o", o, "--colormap", "jet"]);
    assert_eq!(e.status.code(), Some(2));
}

#[test]
fn batch_writes_maps_per_case_and_load_area_plots() {
    let dir = tempfile::tempdir().unwrap();
    for k in 0..2 {
        let p = dir.path().join(format!("s{k}.tiff"));
        let seed = (k + 1).to_string();
        ok(&run(&["generate", "-o", p.to_str().unwrap(), "--grid", "32", "--pixel-size", "1um", "--seed", &seed]));
    }
    let m = dir.path().join("b.toml");
    std::fs::write(
        &m,
        "maps = true\n[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\n[loads]\npressures = [\"20MPa\", \"200MPa\"]\n[[surface]]\npath = \"s*.tiff\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    for s in ["s0.tiff", "s1.tiff"] {
        for load in ["20MPa", "200MPa"] {
            for f in ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff"] {
                assert!(out.join("maps").join(s).join(load).join(f).is_file(), "{s}/{load}/{f}");
            }
        }
        assert!(out.join(format!("plots/{s}.png")).is_file());
    }
    let svg = std::fs::read_to_string(out.join("plots/area.svg")).unwrap();
    assert!(svg.contains("s0.tiff: area") && svg.contains("s1.tiff: plastic") && svg.contains("mean nominal pressure"));
    // Two panels: the area above, the plastic fraction below on its own axis.
    assert_eq!(png(&out.join("plots/area.png")).height(), 40 + 300 + 24 + 180 + 56);
}
