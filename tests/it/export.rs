//! Pictures and maps: `solve --maps`, `render`, and the batch's maps and
//! plots.

use crate::common::{ok, run};

use std::path::Path;

use asperity::elastic::{Boundary, Grid};
use asperity::export::maps::{ELASTIC, LEGEND_SWATCH, NO_CONTACT, PLASTIC, geometry};
use asperity::export::scale::Colormap;
use asperity::io::{Quantity, ReadOptions, read_height_map};
use asperity::solver::{InitialPressure, Solver, SolverOptions};
use serde_json::Value;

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
    for f in ["pressure.png", "contact.png", "gap.png", "pressure.tiff", "gap.tiff", "displacement.tiff"] {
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
    let deflection = read_height_map(&maps.join("displacement.tiff"), &ReadOptions::default()).unwrap();
    assert_eq!(deflection.quantity, Quantity::Displacement);
    assert!(
        deflection.values.iter().zip(sol.deflection.iter()).all(|(a, b)| a.to_bits() == (*b as f32 as f64).to_bits())
    );
    // A deflection is not the heights of a surface.
    let out =
        run(&["solve", maps.join("displacement.tiff").to_str().unwrap(), "--modulus", "100GPa", "--pressure", "10MPa"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("elastic deflection (m) of a contact solution"));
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
    assert_eq!(e.status.code(), Some(2));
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
        "maps = true\nmap_size = 100\n[material]\nmodulus = \"100GPa\"\npmax = \"2GPa\"\n[loads]\npressures = [\"20MPa\", \"200MPa\"]\n[[surface]]\npath = \"s*.tiff\"\n",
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
    // map_size = 100: the contact map's pixels are 100 x 100, the three legend swatches aside.
    let contact = png(&out.join("maps/s0.tiff/200MPa/contact.png"));
    let coloured: usize = [NO_CONTACT, ELASTIC, PLASTIC].iter().map(|&c| count(&contact, c)).sum();
    assert_eq!(coloured, 100 * 100 + 3 * (LEGEND_SWATCH as usize).pow(2));
}

/// `(top, height)` of the panels of a plot's SVG.
fn panels(svg: &str) -> Vec<(f64, f64)> {
    svg.lines()
        .filter(|l| l.starts_with(r#"<rect class="panel""#))
        .map(|l| (attribute(l, "y"), attribute(l, "height")))
        .collect()
}

fn attribute(element: &str, name: &str) -> f64 {
    let v = element.split(&format!(r#" {name}=""#)).nth(1).unwrap_or_else(|| panic!("no {name} in {element}"));
    v[..v.find('"').unwrap()].parse().unwrap()
}

/// The y coordinates of the line whose legend text is `label`.
fn line_ys(svg: &str, label: &str) -> Vec<f64> {
    let group = svg.split(&format!("<g><title>{label}</title>")).nth(1).unwrap_or_else(|| panic!("no {label}"));
    let group = &group[..group.find("</g>").unwrap()];
    group
        .split(r#"points=""#)
        .skip(1)
        .flat_map(|p| p[..p.find('"').unwrap()].split(' ').map(|xy| xy.split(',').nth(1).unwrap().parse().unwrap()))
        .collect()
}

#[test]
fn load_area_plot_draws_the_plastic_fraction_on_its_own_linear_axis_and_units_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.tiff");
    ok(&run(&["generate", "-o", p.to_str().unwrap(), "--grid", "32", "--pixel-size", "1um", "--seed", "5"]));
    let m = dir.path().join("b.toml");
    std::fs::write(
        &m,
        "[material]\nmodulus = \"100GPa\"\npmax = \"1GPa\"\n[loads]\npressures = [\"10MPa\", \"100MPa\", \"500MPa\"]\n[[surface]]\npath = \"s.tiff\"\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&run(&["batch", m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]));
    let rows = std::fs::read_to_string(out.join("results.jsonl")).unwrap();
    let plastic: Vec<f64> =
        rows.lines().map(|l| serde_json::from_str::<Value>(l).unwrap()["plastic_fraction"].as_f64().unwrap()).collect();
    assert!(plastic.iter().any(|&f| f > 0.0), "{plastic:?}");
    let svg = std::fs::read_to_string(out.join("plots/area.svg")).unwrap();
    let frames = panels(&svg);
    assert_eq!(frames.len(), 2, "{svg}");
    let ((area_top, area_h), (top, h)) = (frames[0], frames[1]);
    // The area's points in the upper panel; every plastic point in the lower one, where
    // 0 is its bottom edge and 1 its top: y = bottom - fraction * height.
    assert!(line_ys(&svg, "s.tiff: area").iter().all(|&y| y >= area_top && y <= area_top + area_h));
    let mut ys = line_ys(&svg, "s.tiff: plastic");
    let mut expected: Vec<f64> = plastic.iter().map(|f| top + h - f * h).collect();
    ys.sort_by(f64::total_cmp);
    expected.sort_by(f64::total_cmp);
    assert_eq!(ys.len(), 3);
    assert!(ys.iter().zip(&expected).all(|(y, e)| (y - e).abs() <= 0.051), "{ys:?} against {expected:?}");
    // Ticks in MPa (and GPa); the axis title names no unit over them.
    assert!(svg.contains(">10 MPa</text>") && svg.contains(">100 MPa</text>"), "{svg}");
    assert!(svg.contains(">mean nominal pressure W / (Lx Ly)</text>"), "{svg}");
    assert!(!svg.contains("(Pa)"), "{svg}");
}

#[test]
fn render_writes_the_format_its_extension_names_and_refuses_others() {
    let dir = tempfile::tempdir().unwrap();
    let (_, maps) = solved_with_maps(dir.path());
    let pressure = maps.join("pressure.tiff");
    let svg_path = dir.path().join("r.svg");
    ok(&run(&["render", pressure.to_str().unwrap(), "-o", svg_path.to_str().unwrap(), "--range", "0:2GPa"]));
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\"") && svg.ends_with("</svg>\n"));
    assert!(svg.contains("data:image/png;base64,") && svg.contains("linearGradient"));
    // The colour bar's ends read as the range's ends, with units.
    assert!(svg.contains(">0 Pa</text>") && svg.contains(">2 GPa</text>"), "{svg}");
    // An extension in capitals is the same format.
    let png_path = dir.path().join("R.PNG");
    ok(&run(&["render", pressure.to_str().unwrap(), "-o", png_path.to_str().unwrap()]));
    assert!(std::fs::read(&png_path).unwrap().starts_with(b"\x89PNG\r\n"));
    for name in ["r.jpg", "r.tif", "r"] {
        let path = dir.path().join(name);
        let e = run(&["render", pressure.to_str().unwrap(), "-o", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&e.stderr);
        assert_eq!(e.status.code(), Some(2), "{name}: {stderr}");
        let line = stderr.lines().next().unwrap();
        assert!(line.contains(name) && line.contains(".png or .svg"), "{name}: {stderr}");
        assert!(!path.exists(), "{name} written");
    }
}

#[test]
fn map_size_sets_the_longer_side_of_the_drawn_map() {
    let dir = tempfile::tempdir().unwrap();
    let surface = dir.path().join("s.tiff");
    let s = surface.to_str().unwrap();
    ok(&run(&["generate", "-o", s, "--grid", "48x40", "--pixel-size", "0.5um", "--seed", "3"]));
    let maps = dir.path().join("maps");
    let m = maps.to_str().unwrap();
    let solve = ["solve", s, "--modulus", "100GPa", "--pmax", "2GPa", "--pressure", "150MPa", "--maps", m];
    ok(&run(&[&solve[..], &["--map-size", "300"]].concat()));
    let contact = png(&maps.join("150MPa/contact.png"));
    let coloured: usize = [NO_CONTACT, ELASTIC, PLASTIC].iter().map(|&c| count(&contact, c)).sum();
    assert_eq!(coloured, 300 * 250 + 3 * (LEGEND_SWATCH as usize).pow(2));
    // render: the frame around the map is the map's size and 1 px more on each side.
    let out = dir.path().join("r.png");
    ok(&run(&["render", s, "-o", out.to_str().unwrap(), "--map-size", "100"]));
    let img = png(&out);
    let top = 10 + 15 * 2 + 8;
    let frame_row: Vec<bool> = (0..img.width()).map(|x| img.get_pixel(x, top - 1).0 == [0, 0, 0]).collect();
    let run_length = frame_row[13..].iter().take_while(|&&b| b).count();
    assert_eq!(run_length, 100 + 2);
    let frame_column = (top - 1..img.height()).take_while(|&y| img.get_pixel(13, y).0 == [0, 0, 0]).count();
    assert_eq!(frame_column, 83 + 2);
    // Out of bounds, or without maps to draw: usage errors.
    for bad in ["8193", "15", "big"] {
        let e = run(&["render", s, "-o", out.to_str().unwrap(), "--map-size", bad]);
        assert_eq!(e.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&e.stderr).contains("--map-size"), "{bad}");
    }
    let e = run(&["solve", s, "--modulus", "100GPa", "--pressure", "150MPa", "--map-size", "300"]);
    assert_eq!(e.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&e.stderr).contains("--maps"));
}
