//! XYZ point lists on a regular grid: `x y z` per line, any order of points.

use ndarray::Array2;

use super::{Channel, Format, ReadProblem, Scan};

/// The distinct values of one coordinate as grid indices: `(indices, count,
/// step)`, or `None` when they are not evenly spaced.
fn axis(coords: &[f64]) -> Option<(Vec<usize>, usize, f64)> {
    let mut sorted: Vec<f64> = coords.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = (sorted[0], sorted[sorted.len() - 1]);
    let range = hi - lo;
    if range.is_nan() || range <= 0.0 || !range.is_finite() {
        return None;
    }
    // Distinct values: gaps above a millionth of the range.
    let mut distinct = vec![lo];
    for &v in &sorted[1..] {
        if v - distinct[distinct.len() - 1] > 1e-6 * range {
            distinct.push(v);
        }
    }
    let n = distinct.len();
    if n < 2 {
        return None;
    }
    let step = range / (n - 1) as f64;
    // Evenly spaced to a thousandth of the step (printed coordinates round).
    if distinct.iter().enumerate().any(|(k, &v)| (v - (lo + k as f64 * step)).abs() > 1e-3 * step) {
        return None;
    }
    let indices = coords.iter().map(|&v| ((v - lo) / step).round() as usize).collect();
    Some((indices, n, step))
}

/// Grids three columns `x y z` (`values` row-major, `nrows` points); an
/// error when they are not a complete regular grid.
pub(super) fn grid(
    values: &[f64],
    nrows: usize,
    lateral_unit: Option<f64>,
    height_unit: Option<f64>,
) -> Result<Scan, ReadProblem> {
    let x: Vec<f64> = values.chunks_exact(3).map(|r| r[0]).collect();
    let y: Vec<f64> = values.chunks_exact(3).map(|r| r[1]).collect();
    if let Some(k) = x.iter().zip(&y).position(|(a, b)| a.is_nan() || b.is_nan()) {
        return Err(ReadProblem::Unsupported(format!(
            "three columns are read as an x y z list, and point {} has no x or y",
            k + 1
        )));
    }
    let (Some((ix, nx, dx)), Some((iy, ny, dy))) = (axis(&x), axis(&y)) else {
        return Err(ReadProblem::Unsupported(format!(
            "irregular XYZ point cloud ({nrows} points whose x or y values are not evenly spaced): \
             only points on a regular grid can be read (three columns are always read as x y z)"
        )));
    };
    if nx * ny != nrows {
        return Err(ReadProblem::Unsupported(format!(
            "irregular XYZ point cloud: {nrows} points, but {nx} distinct x and {ny} distinct y values \
             (a regular grid has {} points)",
            nx * ny
        )));
    }
    let mut heights = Array2::from_elem((ny, nx), f64::NAN);
    let mut seen = Array2::from_elem((ny, nx), false);
    for (k, row) in values.chunks_exact(3).enumerate() {
        let (i, j) = (iy[k], ix[k]);
        if seen[[i, j]] {
            return Err(ReadProblem::Unsupported(format!(
                "XYZ point list with the point (x = {}, y = {}) twice",
                row[0], row[1]
            )));
        }
        seen[[i, j]] = true;
        heights[[i, j]] = row[2];
    }
    let fast = if nrows > 1 && iy[0] == iy[1] { "x" } else { "y" };
    let mut notes = vec![format!("XYZ list of {nx} x {ny} points, {fast} fastest, spacing {dx:e} x {dy:e}")];
    let pixel_size = lateral_unit.map(|u| (dx * u, dy * u));
    if pixel_size.is_none() {
        notes.push("the file states no unit for x and y".into());
    }
    let channel = Channel { value_scale: height_unit, pixel_size, ..Channel::heights("Default", heights) };
    let mut scan = Scan::single(Format::Xyz, channel);
    scan.notes = notes;
    Ok(scan)
}

#[cfg(test)]
mod tests {
    use super::super::ascii::parse_text;
    use super::*;

    fn xyz_text(nx: usize, ny: usize, x_fastest: bool, header: &str) -> String {
        let mut s = String::from(header);
        let point = |i: usize, j: usize| format!("{} {} {}\n", j as f64 * 0.5, i as f64 * 0.25, (i * 10 + j) as f64);
        if x_fastest {
            (0..ny).for_each(|i| (0..nx).for_each(|j| s.push_str(&point(i, j))));
        } else {
            (0..nx).for_each(|j| (0..ny).for_each(|i| s.push_str(&point(i, j))));
        }
        s
    }

    #[test]
    fn xyz_grids_in_either_axis_order() {
        for x_fastest in [true, false] {
            let s = parse_text(&xyz_text(4, 3, x_fastest, "# x-unit: um\n")).unwrap();
            assert_eq!(s.format, Format::Xyz);
            let m = s.into_map(None, crate::io::SampleSource::Bytes(&[])).unwrap();
            assert_eq!(m.values.dim(), (3, 4));
            assert_eq!(m.values[[2, 3]], 23.0);
            assert_eq!(m.values[[1, 0]], 10.0);
            let (dx, dy) = m.pixel_size.unwrap();
            assert!((dx - 0.5e-6).abs() < 1e-18 && (dy - 0.25e-6).abs() < 1e-18);
        }
    }

    #[test]
    fn xyz_without_unit_states_no_pixel_size() {
        let m = parse_text(&xyz_text(3, 3, true, "")).unwrap();
        assert_eq!(m.channels[0].pixel_size, None);
        assert!(m.notes.iter().any(|n| n.contains("no unit")));
    }

    #[test]
    fn irregular_point_cloud_is_refused_clearly() {
        let mut t = xyz_text(4, 4, true, "");
        t = t.replace("1.5 0.75 33", "1.37 0.75 33");
        let e = parse_text(&t).unwrap_err().to_string();
        assert!(e.contains("irregular XYZ point cloud"), "{e}");
        // A missing point.
        let t: String = xyz_text(4, 4, true, "").lines().skip(1).map(|l| format!("{l}\n")).collect();
        let e = parse_text(&t).unwrap_err().to_string();
        assert!(e.contains("irregular XYZ point cloud") && e.contains("15 points"), "{e}");
    }

    #[test]
    fn three_columns_that_are_no_grid_are_refused_not_read_as_a_matrix() {
        let e = parse_text("0.1 0.7 0.3\n0.5 0.2 0.9\n0.4 0.8 0.6\n0.15 0.25 0.35\n").unwrap_err().to_string();
        assert!(e.contains("irregular XYZ point cloud") && e.contains("always read as x y z"), "{e}");
    }
}
