//! Every third-party scan and profile in `../shared/samples/` (MANIFEST.json
//! lists what SurfaceTopography 1.27 reads from each) is read with the
//! manifest's grid, physical size and undefined points, and its levelled
//! statistics agree: maps by plane-levelled Sq (0.1 %, 1 % with holes) and
//! Sdq (0.5 %, 2 % with holes), profiles by line-levelled Rq and Rdq. Files
//! whose manifest states no unit are read as the user would read them, with
//! the height unit m and the manifest's pixel size given.
//!
//! Where holes make two Sdq definitions the manifest lists both:
//! SurfaceTopography's default derivative evaluates the stencil through a
//! bilinear interpolator, so a NaN in a neighbouring cell poisons defined
//! differences too; its differences on the grid
//! (`derivative(1, interpolation='disable')`, every difference whose points
//! are defined) are asperity's definition. Where the manifest lists only the
//! interpolating value (the SUR and FRT scans), SurfaceTopography's value on
//! the grid is pinned in `ON_THE_GRID` (`bench/surfacetopography_sdq.py FILE`
//! prints both; docs/formats.md has the numbers).

use crate::common;
use crate::common::run;

use asperity::io::{Overrides, ReadOptions, read_height_map, to_profile, to_surface};
use asperity::surface::Level;
use asperity::units::length_unit_factor;
use serde_json::Value;

/// SurfaceTopography 1.27.1's rms gradient taken on the grid
/// (`derivative(1, interpolation='disable')` of the plane-levelled heights
/// with NaN at the undefined points) for the scans with holes whose manifest
/// entry lists only its interpolating value.
const ON_THE_GRID: &[(&str, f64)] =
    &[("ST__sur-2.sur", 0.0031058461517814643), ("ST__frt-1.frt", 0.012458149780914434)];

/// What one sample is checked against.
fn check_sample(dir: &std::path::Path, entry: &Value) -> Result<(), String> {
    let name = entry["file"].as_str().unwrap();
    let st = &entry["st"];
    let map = read_height_map(&dir.join(name), &ReadOptions::default()).map_err(|e| e.to_string())?;
    let unit = st["unit"].as_str();
    let overrides = match unit {
        Some(_) => Overrides::default(),
        None => Overrides {
            height_unit: Some(1.0),
            pixel_size: Some(st["pixel_size"][0].as_f64().unwrap()),
            ..Default::default()
        },
    };
    let k = unit.map_or(1.0, |u| length_unit_factor(u).unwrap());
    let holes_listed = st["n_undefined"].as_u64().unwrap() as usize;
    let (tq, td) = if holes_listed > 0 { (1e-2, 2e-2) } else { (1e-3, 5e-3) };
    let close = |got: f64, want: f64, tol: f64, floor: f64| (got - want).abs() <= (tol * want.abs()).max(floor);
    let mut wrong = Vec::new();
    if st["dim"] == 1 {
        let scaled = to_profile(map, &overrides).map_err(|e| e.to_string())?;
        let p = scaled.profile.level(Level::Plane).map_err(|e| e.to_string())?;
        let points = st["nb_grid_pts"][0].as_u64().unwrap() as usize;
        if p.heights().len() != points {
            wrong.push(format!("{} points, manifest {points}", p.heights().len()));
        }
        let length = st["physical_sizes"][0].as_f64().unwrap() * k;
        if !close(p.length(), length, 1e-6, 0.0) {
            wrong.push(format!("length {} m, manifest {length} m", p.length()));
        }
        let stats = p.stats();
        let rq = st["rms_height_Rq_line_detrended"].as_f64().unwrap() * k;
        if !close(stats.rq, rq, tq, 0.0) {
            wrong.push(format!("Rq {} m, manifest {rq} m", stats.rq));
        }
        let rdq = st["rms_slope_Rdq_line_detrended"].as_f64().unwrap();
        if !close(stats.rdq, rdq, td, 0.0) {
            wrong.push(format!("Rdq {}, manifest {rdq}", stats.rdq));
        }
    } else {
        let nb = &st["nb_grid_pts"];
        let (nx, ny) = (nb[0].as_u64().unwrap() as usize, nb[1].as_u64().unwrap() as usize);
        if map.values.dim() != (ny, nx) {
            return Err(format!("grid (ny, nx) = {:?}, manifest ({ny}, {nx})", map.values.dim()));
        }
        let scaled = to_surface(map, &overrides).map_err(|e| e.to_string())?;
        let (lx, ly) = scaled.surface.size();
        let size = &st["physical_sizes"];
        for (got, want) in [(lx, size[0].as_f64().unwrap() * k), (ly, size[1].as_f64().unwrap() * k)] {
            if !close(got, want, 1e-6, 0.0) {
                wrong.push(format!("size {got} m, manifest {want} m"));
            }
        }
        let holes = scaled.surface.undefined_points();
        if holes != holes_listed {
            wrong.push(format!("{holes} undefined points, manifest {holes_listed}"));
        }
        let stats = scaled.surface.level(Level::Plane).map_err(|e| e.to_string())?.surface.stats();
        let sq = st["rms_height_Sq_plane_detrended"].as_f64().unwrap() * k;
        // A plane levels to round-off, not to a ratio.
        let floor = 1e-9 * st["rms_height_Sq_raw"].as_f64().unwrap() * k;
        if !close(stats.moments.sq, sq, tq, floor) {
            wrong.push(format!("Sq {} m, manifest {sq} m", stats.moments.sq));
        }
        let sdqs: Vec<f64> = ["rms_gradient_Sdq_plane_detrended", "rms_gradient_Sdq_on_grid_plane_detrended"]
            .iter()
            .filter_map(|key| st[key].as_f64())
            .collect();
        let sfloor = 1e-9 * st["rms_gradient_Sdq_raw"].as_f64().unwrap();
        let pinned = ON_THE_GRID.iter().find(|(f, _)| *f == name).map(|&(_, v)| v);
        let matches_manifest = sdqs.iter().any(|&want| close(stats.slopes.sdq, want, td, sfloor));
        let matches_pinned = pinned.is_some_and(|want| close(stats.slopes.sdq, want, 1e-9, 0.0));
        if !(matches_manifest || matches_pinned) {
            wrong.push(format!("Sdq {}, manifest {sdqs:?}, on the grid {pinned:?}", stats.slopes.sdq));
        }
    }
    if wrong.is_empty() { Ok(()) } else { Err(wrong.join("; ")) }
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn every_sample_reads_with_the_grid_size_and_statistics_surfacetopography_reads() {
    let dir = common::samples_dir();
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("MANIFEST.json")).unwrap()).unwrap();
    let entries: Vec<&Value> = manifest["files"].as_array().unwrap().iter().filter(|e| e["st"].is_object()).collect();
    let failures: Vec<String> = entries
        .iter()
        .filter_map(|e| check_sample(&dir, e).err().map(|m| format!("{}: {m}", e["file"].as_str().unwrap())))
        .collect();
    assert!(entries.len() >= 31, "only {} samples in the manifest", entries.len());
    assert!(failures.is_empty(), "{} of {} samples:\n{}", failures.len(), entries.len(), failures.join("\n"));
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn sdq_of_the_scan_with_holes_matches_surfacetopography_on_the_grid() {
    let samples = common::samples_dir();
    let path = samples.join("x3ptools__sample-land_6ef46c1.x3p");
    let map = read_height_map(&path, &ReadOptions::default()).unwrap();
    let scaled = to_surface(map, &Overrides::default()).unwrap();
    assert_eq!(scaled.surface.undefined_points(), 25292);
    let stats = scaled.surface.level(Level::Plane).unwrap().surface.stats();
    // SurfaceTopography 1.27.1, plane-levelled, derivative(1, interpolation='disable'):
    // 203622 differences (bench/surfacetopography_sdq.py).
    let on_the_grid = 0.8564329646364427;
    assert!((stats.slopes.sdq / on_the_grid - 1.0).abs() < 1e-9, "Sdq {} against {on_the_grid}", stats.slopes.sdq);
    // Its default, interpolating derivative drops 4305 more differences: 199317 kept,
    // 0.7858718552450098 (the same script). That is the manifest's number for this file.
    let interpolated = 0.7858718552450098;
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(samples.join("MANIFEST.json")).unwrap()).unwrap();
    let entry = manifest["files"].as_array().unwrap().iter().find(|e| e["file"] == "x3ptools__sample-land_6ef46c1.x3p");
    let listed = entry.unwrap()["st"]["rms_gradient_Sdq_plane_detrended"].as_f64().unwrap();
    assert!(
        (listed / interpolated - 1.0).abs() < 1e-12,
        "manifest Sdq {listed}, interpolating derivative {interpolated}"
    );
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn park_tiff_gives_the_tag_50434_heights_not_the_preview() {
    let map = read_height_map(&common::samples_dir().join("ST__example_ps.tiff"), &ReadOptions::default()).unwrap();
    // The preview is 256 x 256 8-bit; the heights 512 x 512 floats.
    assert_eq!(map.values.dim(), (512, 512));
    assert_eq!(map.format.to_string(), "park-tiff");
    assert!(!map.integer);
    assert_eq!(map.height_scale, Some(1e-6));
    assert!(map.values.iter().any(|v| v.fract() != 0.0));
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn info_lists_every_channel_of_multi_channel_scans_and_channel_selects_each() {
    let dir = common::samples_dir();
    // (file, channels in the file's order, the default one)
    let files: [(&str, &[&str], usize); 3] = [
        ("ST__di-1.di", &["Height", "Height", "Phase", "AmplitudeError"], 0),
        (
            "ST__spot_1-1000nm.ibw",
            &[
                "HeightTrace",
                "HeightRetrace",
                "AmplitudeTrace",
                "AmplitudeRetrace",
                "PhaseTrace",
                "PhaseRetrace",
                "NapPotentialTrace",
                "NapPotentialRetrace",
            ],
            0,
        ),
        (
            "ST__nid-1.nid",
            &[
                "Scan forward (Deflection)",
                "Scan forward (Z-Axis)",
                "Scan forward (Friction force)",
                "Scan forward (Z-AxisSensor)",
                "Scan backward (Deflection)",
                "Scan backward (Z-Axis)",
                "Scan backward (Friction force)",
                "Scan backward (Z-AxisSensor)",
            ],
            1,
        ),
    ];
    for (file, names, default) in files {
        let path = dir.join(file);
        let p = path.to_str().unwrap();
        let out = run(&["info", p, "--json"]);
        assert!(out.status.success(), "{file}: {}", String::from_utf8_lossy(&out.stderr));
        let info: Value = serde_json::from_slice(&out.stdout).unwrap();
        let channels = info["channels"].as_array().unwrap();
        let listed: Vec<&str> = channels.iter().map(|c| c["name"].as_str().unwrap()).collect();
        assert_eq!(listed, names, "{file}");
        assert_eq!(channels.iter().position(|c| c["default"] == true), Some(default), "{file}");
        for (index, c) in channels.iter().enumerate() {
            let out = run(&["stats", p, "--channel", &index.to_string(), "--json"]);
            if c["quantity"] == "length" {
                assert!(out.status.success(), "{file} channel {index}: {}", String::from_utf8_lossy(&out.stderr));
                let stats: Value = serde_json::from_slice(&out.stdout).unwrap();
                assert_eq!(stats["channel"], c["name"], "{file} channel {index}");
            } else {
                // A channel of phases or volts is not heights: stats says so and names the channels.
                let err = String::from_utf8_lossy(&out.stderr);
                assert_eq!(out.status.code(), Some(1), "{file} channel {index}: {err}");
                assert!(err.contains("not heights") && err.contains(names[default]), "{err}");
            }
        }
    }
    // Two channels of one name need the index.
    let di = dir.join("ST__di-1.di");
    let out = run(&["stats", di.to_str().unwrap(), "--channel", "Height"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("channels 0, 1 are all named 'Height'"));
    // A channel that is not heights can still be drawn.
    let png = tempfile::tempdir().unwrap();
    let target = png.path().join("phase.png");
    let out = run(&["render", di.to_str().unwrap(), "--channel", "Phase", "-o", target.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
#[ignore = "needs ../shared/samples; run with --include-ignored"]
fn every_map_of_the_samples_solves_to_convergence() {
    let dir = common::samples_dir();
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("MANIFEST.json")).unwrap()).unwrap();
    let mut failures = Vec::new();
    for entry in manifest["files"].as_array().unwrap().iter().filter(|e| e["st"]["dim"] == 2) {
        let name = entry["file"].as_str().unwrap();
        let path = dir.join(name);
        let mut args =
            vec!["solve", path.to_str().unwrap(), "--modulus", "100GPa", "--pmax", "3GPa", "--pressure", "10MPa"];
        // Files that state no units are solved as a user would: with units given.
        if entry["st"]["unit"].is_null() {
            args.extend_from_slice(&["--height-unit", "nm", "--pixel-size", "1um"]);
        }
        args.push("--json");
        let out = run(&args);
        let report: Option<Value> = serde_json::from_slice(&out.stdout).ok();
        match report {
            Some(r) if out.status.success() && r["cases"][0]["converged"] == true => {}
            _ => {
                failures.push(format!("{name}: exit {:?}: {}", out.status.code(), String::from_utf8_lossy(&out.stderr)))
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
