//! Pictures of maps: a field (pressure, gap, heights) through a colour map
//! with a colour bar, a scale bar and a title; the contact map in three
//! colours with a legend. Row 0 of the array is at the top, as files store
//! it. Small grids are enlarged by a whole factor, large ones reduced by one
//! (block mean for fields, the strongest state for contact).

use ndarray::Array2;

use super::canvas::{Anchor, BLACK, Canvas, Colour, GREY, Size};
use super::scale::{Colormap, Range, si};

/// Colour of nodes out of contact.
pub const NO_CONTACT: Colour = [232, 232, 232];
/// Colour of nodes in elastic contact (`0 < p < p_max`).
pub const ELASTIC: Colour = [48, 104, 200];
/// Colour of nodes at the cap (plastic).
pub const PLASTIC: Colour = [222, 74, 38];
/// Colour of undefined points.
pub const UNDEFINED: Colour = [110, 110, 110];

/// Largest side of the map in pixels before it is reduced.
const MAX_SIDE: usize = 1024;
/// Smallest side it is enlarged to.
const MIN_SIDE: usize = 400;

/// Where the map lies in the picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapArea {
    /// Left edge (px).
    pub x: u32,
    /// Top edge (px).
    pub y: u32,
    /// Pixels per node along each side (>= 1), or 1 when reduced.
    pub enlarge: u32,
    /// Nodes per pixel along each side (>= 1), or 1 when enlarged.
    pub reduce: u32,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
}

/// A rendered map.
pub struct MapPicture {
    /// The picture.
    pub canvas: Canvas,
    /// Where the map lies in it.
    pub area: MapArea,
}

/// How to draw a field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldStyle {
    /// The colour map.
    pub colormap: Colormap,
    /// Fixed range of values, else the data's.
    pub range: Option<(f64, f64)>,
    /// Logarithmic colour scale (positive values only).
    pub log: bool,
    /// SI unit of the values for the colour bar (`Pa`, `m`).
    pub unit: String,
    /// Title lines.
    pub title: Vec<String>,
}

/// Side of a legend swatch (px).
pub const LEGEND_SWATCH: i32 = 16;

/// `(enlarge, reduce)`: pixels per node and nodes per pixel for a grid.
pub fn geometry(nx: usize, ny: usize) -> (u32, u32) {
    let side = nx.max(ny);
    if side > MAX_SIDE { (1, side.div_ceil(MAX_SIDE) as u32) } else { ((MIN_SIDE / side).max(1) as u32, 1) }
}

/// A frame: title on top, map, colour bar or legend on the right, scale bar
/// below. Returns the canvas and the map area.
fn frame(nx: usize, ny: usize, dx: f64, title: &[String], side_width: i32) -> (Canvas, MapArea) {
    let (enlarge, reduce) = geometry(nx, ny);
    let width = (nx as u32).div_ceil(reduce) * enlarge;
    let height = (ny as u32).div_ceil(reduce) * enlarge;
    let top = 10 + Size::Title.height() * title.len() as i32 + 8;
    let (left, bottom) = (14, 44);
    let w = left + width as i32 + 20 + side_width;
    let h = top + height as i32 + bottom;
    let mut canvas = Canvas::new(w as u32, h.max(top + 260) as u32);
    for (k, line) in title.iter().enumerate() {
        let size = if k == 0 { Size::Title } else { Size::Normal };
        canvas.text(left, 8 + k as i32 * Size::Title.height(), line, size, BLACK, Anchor::TopLeft);
    }
    let area = MapArea { x: left as u32, y: top as u32, enlarge, reduce, width, height };
    canvas.frame(left - 1, top - 1, width as i32 + 2, height as i32 + 2, BLACK);
    scale_bar(&mut canvas, &area, nx, dx);
    (canvas, area)
}

/// A bar of a round physical length (about a fifth of the width) below the map.
fn scale_bar(canvas: &mut Canvas, area: &MapArea, nx: usize, dx: f64) {
    let width_m = nx as f64 * dx;
    let target = width_m / 5.0;
    let mag = 10f64.powf(target.log10().floor());
    let length = [5.0, 2.0, 1.0].iter().map(|m| m * mag).find(|l| *l <= target).unwrap_or(mag);
    let px = (length / width_m * area.width as f64).round().max(1.0) as i32;
    let (x, y) = (area.x as i32, (area.y + area.height) as i32 + 12);
    canvas.fill(x, y, px, 6, BLACK);
    canvas.text(x + px + 8, y + 3, &si(length, "m", " "), Size::Normal, BLACK, Anchor::MiddleLeft);
}

/// Paints every node of the map with `colour_of(i, j)`.
fn paint(canvas: &mut Canvas, area: &MapArea, nx: usize, ny: usize, colour_of: impl Fn(usize, usize) -> Colour) {
    let (e, r) = (area.enlarge as usize, area.reduce as usize);
    for bj in 0..ny.div_ceil(r) {
        for bi in 0..nx.div_ceil(r) {
            let c = colour_of(bj, bi);
            canvas.fill(area.x as i32 + (bi * e) as i32, area.y as i32 + (bj * e) as i32, e as i32, e as i32, c);
        }
    }
}

/// A field through a colour map, with a colour bar in SI units.
pub fn field_map(values: &Array2<f64>, dx: f64, style: &FieldStyle) -> MapPicture {
    let (ny, nx) = values.dim();
    let label_width = Size::Normal.width("-999.9 µPa") + 10;
    let (mut canvas, area) = frame(nx, ny, dx, &style.title, 24 + label_width);
    let range = match style.range {
        Some((lo, hi)) => Range { lo, hi, log: style.log },
        None => Range::of(values.iter(), style.log),
    };
    let r = area.reduce as usize;
    let block = |bj: usize, bi: usize| -> f64 {
        let (mut s, mut n) = (0.0, 0usize);
        for j in bj * r..((bj + 1) * r).min(ny) {
            for i in bi * r..((bi + 1) * r).min(nx) {
                let v = values[[j, i]];
                if v.is_finite() {
                    s += v;
                    n += 1;
                }
            }
        }
        if n == 0 { f64::NAN } else { s / n as f64 }
    };
    paint(&mut canvas, &area, nx, ny, |j, i| {
        let v = block(j, i);
        if !v.is_finite() || (range.log && v <= 0.0) { GREY } else { style.colormap.at(range.position(v)) }
    });
    colour_bar(&mut canvas, &area, &range, style);
    MapPicture { canvas, area }
}

fn colour_bar(canvas: &mut Canvas, area: &MapArea, range: &Range, style: &FieldStyle) {
    let x = (area.x + area.width) as i32 + 20;
    let (top, h) = (area.y as i32, area.height.max(200) as i32);
    for k in 0..h {
        let t = 1.0 - k as f64 / (h - 1).max(1) as f64;
        canvas.fill(x, top + k, 16, 1, style.colormap.at(t));
    }
    canvas.frame(x - 1, top - 1, 18, h + 2, BLACK);
    for v in range.ticks() {
        let t = range.position(v);
        if !(0.0..=1.0).contains(&t) {
            continue;
        }
        let y = top + ((1.0 - t) * (h - 1) as f64).round() as i32;
        canvas.fill(x + 16, y, 5, 1, BLACK);
        canvas.text(x + 24, y, &si(v, &style.unit, " "), Size::Normal, BLACK, Anchor::MiddleLeft);
    }
}

/// The contact map: out of contact, elastic contact, plastic contact (and
/// undefined points, when there are), with a legend.
pub fn contact_map(
    pressure: &Array2<f64>,
    pmax: Option<f64>,
    undefined: Option<&Array2<bool>>,
    dx: f64,
    title: &[String],
) -> MapPicture {
    let (ny, nx) = pressure.dim();
    let cap = pmax.map_or(f64::INFINITY, |c| c * (1.0 - crate::solver::PLASTIC_MARGIN));
    let entries: Vec<(Colour, &str)> = {
        let mut e = vec![(NO_CONTACT, "no contact"), (ELASTIC, "elastic contact")];
        if pmax.is_some() {
            e.push((PLASTIC, "plastic (p = p_max)"));
        }
        if undefined.is_some_and(|u| u.iter().any(|&b| b)) {
            e.push((UNDEFINED, "undefined point"));
        }
        e
    };
    let legend_width = 26 + entries.iter().map(|(_, l)| Size::Normal.width(l)).max().unwrap_or(0);
    let (mut canvas, area) = frame(nx, ny, dx, title, legend_width);
    let r = area.reduce as usize;
    // 0 none, 1 elastic, 2 plastic, 3 undefined; the strongest state of a block wins.
    let state = |j: usize, i: usize| -> u8 {
        if undefined.is_some_and(|u| u[[j, i]]) {
            3
        } else if pressure[[j, i]] >= cap {
            2
        } else if pressure[[j, i]] > 0.0 {
            1
        } else {
            0
        }
    };
    paint(&mut canvas, &area, nx, ny, |bj, bi| {
        let mut s = 0u8;
        for j in bj * r..((bj + 1) * r).min(ny) {
            for i in bi * r..((bi + 1) * r).min(nx) {
                s = s.max(state(j, i));
            }
        }
        [NO_CONTACT, ELASTIC, PLASTIC, UNDEFINED][s as usize]
    });
    let x = (area.x + area.width) as i32 + 20;
    for (k, (c, label)) in entries.iter().enumerate() {
        let y = area.y as i32 + k as i32 * 22;
        canvas.fill(x, y, LEGEND_SWATCH, LEGEND_SWATCH, *c);
        canvas.frame(x - 1, y - 1, LEGEND_SWATCH + 2, LEGEND_SWATCH + 2, BLACK);
        canvas.text(x + 24, y + 8, label, Size::Normal, BLACK, Anchor::MiddleLeft);
    }
    MapPicture { canvas, area }
}

/// The pixel colour of node `(j, i)` in a picture (for tests and checks).
pub fn node_colour(p: &MapPicture, j: usize, i: usize) -> Colour {
    let a = &p.area;
    let (x, y) = (
        a.x as usize + i / a.reduce as usize * a.enlarge as usize,
        a.y as usize + j / a.reduce as usize * a.enlarge as usize,
    );
    p.canvas.image.get_pixel(x as u32, y as u32).0
}

/// Counts the pixels of colour `c` inside the map area.
pub fn count_in_map(p: &MapPicture, c: Colour) -> usize {
    let a = &p.area;
    let mut n = 0;
    for y in a.y..a.y + a.height {
        for x in a.x..a.x + a.width {
            if p.canvas.image.get_pixel(x, y).0 == c {
                n += 1;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn style() -> FieldStyle {
        FieldStyle {
            colormap: Colormap::Viridis,
            range: None,
            log: false,
            unit: "Pa".into(),
            title: vec!["pressure".into()],
        }
    }

    #[test]
    fn small_maps_are_enlarged_and_large_ones_reduced() {
        let p = field_map(&Array2::from_shape_fn((20, 40), |(i, j)| (i + j) as f64), 1e-6, &style());
        assert_eq!((p.area.enlarge, p.area.reduce), (10, 1));
        assert_eq!((p.area.width, p.area.height), (400, 200));
        let big = field_map(&Array2::zeros((100, 2100)), 1e-6, &style());
        assert_eq!((big.area.enlarge, big.area.reduce, big.area.width), (1, 3, 700));
    }

    #[test]
    fn contact_map_colours_count_the_nodes() {
        let p = Array2::from_shape_fn((30, 50), |(i, j)| {
            if j < 10 {
                0.0
            } else if j < 40 {
                1e8 * (i + 1) as f64
            } else {
                2e9
            }
        });
        let pic = contact_map(&p, Some(2e9), None, 1e-6, &["contact".into()]);
        let k = (pic.area.enlarge * pic.area.enlarge) as usize;
        assert_eq!(count_in_map(&pic, NO_CONTACT), 10 * 30 * k);
        // Pressures of 2e9 in rows i >= 19 of the middle band reach the cap too.
        let plastic = p.iter().filter(|&&v| v >= 2e9 * (1.0 - 1e-9)).count();
        assert_eq!(count_in_map(&pic, PLASTIC), plastic * k);
        assert_eq!(count_in_map(&pic, ELASTIC), (30 * 50 - 300 - plastic) * k);
        assert_eq!(node_colour(&pic, 0, 0), NO_CONTACT);
    }

    #[test]
    fn colour_bar_spans_the_colour_map() {
        let pic = field_map(&Array2::from_shape_fn((8, 8), |(i, _)| i as f64 * 1e9), 1e-6, &style());
        let x = pic.area.x + pic.area.width + 28;
        let top = pic.canvas.image.get_pixel(x, pic.area.y).0;
        let bottom = pic.canvas.image.get_pixel(x, pic.area.y + pic.area.height.max(200) - 1).0;
        assert_eq!(top, Colormap::Viridis.at(1.0));
        assert_eq!(bottom, Colormap::Viridis.at(0.0));
    }
}
