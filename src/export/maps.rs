//! Pictures of maps: a field (pressure, gap, heights) through a colour map
//! with a colour bar, a scale bar and a title; the contact map in three
//! colours with a legend. Row 0 of the array is at the top, as files store
//! it. By default small grids are enlarged by a whole factor and large ones
//! reduced by one; a map size given in pixels scales the map to it. Where a
//! pixel shows several nodes it shows their mean (fields) or their strongest
//! state (contact).
//!
//! A picture is written as PNG, or as SVG: the map itself as an embedded
//! PNG, the titles, colour bar, legend and scale bar as vector shapes and
//! text, from the same drawing as the PNG.

use std::fmt::Write;
use std::ops::Range as Span;

use ndarray::Array2;

use super::canvas::{Anchor, BLACK, Canvas, Colour, GREY, Size, WHITE};
use super::scale::{Colormap, Range, si};

/// Colour of nodes out of contact.
pub const NO_CONTACT: Colour = [232, 232, 232];
/// Colour of nodes in elastic contact (`0 < p < p_max`).
pub const ELASTIC: Colour = [48, 104, 200];
/// Colour of nodes at the cap (plastic).
pub const PLASTIC: Colour = [222, 74, 38];
/// Colour of undefined points.
pub const UNDEFINED: Colour = [110, 110, 110];

/// Largest side of the map in pixels before it is reduced, by default.
const MAX_SIDE: usize = 1024;
/// Smallest side it is enlarged to, by default.
const MIN_SIDE: usize = 400;

/// The map sizes that may be asked for: the longer side of the drawn map
/// (px). Below 16 px a map shows nothing; above 8192 px a picture takes
/// hundreds of megabytes to draw.
pub const MAP_SIZES: std::ops::RangeInclusive<u32> = 16..=8192;

/// Checks a map size asked for (the longer side of the map, px); the error
/// is worded to follow the name of the flag or key: "must be ...".
pub fn check_map_size(pixels: i64) -> Result<u32, String> {
    match u32::try_from(pixels) {
        Ok(n) if MAP_SIZES.contains(&n) => Ok(n),
        _ => Err(format!(
            "must be {} to {} pixels (the longer side of a map), got {pixels}",
            MAP_SIZES.start(),
            MAP_SIZES.end()
        )),
    }
}

/// Where the map lies in the picture, and the grid it shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MapArea {
    /// Left edge (px).
    pub x: u32,
    /// Top edge (px).
    pub y: u32,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
}

/// The nodes (of `nodes`) that pixel `p` (of `pixels`) shows: one when the
/// map is enlarged, a block when reduced.
fn nodes_of_pixel(p: u32, pixels: u32, nodes: usize) -> Span<usize> {
    let lo = p as usize * nodes / pixels as usize;
    let hi = ((p as usize + 1) * nodes / pixels as usize).max(lo + 1);
    lo..hi.min(nodes)
}

/// A pixel (of `pixels`) that shows node `i` (of `nodes`).
fn pixel_of_node(i: usize, pixels: u32, nodes: usize) -> u32 {
    let w = pixels as usize;
    let p = if w >= nodes { (i * w).div_ceil(nodes) } else { ((i + 1) * w).div_ceil(nodes) - 1 };
    p.min(w - 1) as u32
}

/// The runs of consecutive pixels that show the same nodes, with those nodes.
fn runs(pixels: u32, nodes: usize) -> Vec<(Span<u32>, Span<usize>)> {
    let mut out: Vec<(Span<u32>, Span<usize>)> = Vec::new();
    for p in 0..pixels {
        let n = nodes_of_pixel(p, pixels, nodes);
        match out.last_mut() {
            Some((px, last)) if *last == n => px.end = p + 1,
            _ => out.push((p..p + 1, n)),
        }
    }
    out
}

impl MapArea {
    /// The pixel of the picture that shows node `(j, i)` (row, column).
    pub fn pixel_of(&self, j: usize, i: usize) -> (u32, u32) {
        (self.x + pixel_of_node(i, self.width, self.nx), self.y + pixel_of_node(j, self.height, self.ny))
    }
}

/// How something around the map was drawn, kept to be written again as SVG.
#[derive(Clone, Debug, PartialEq)]
enum Mark {
    /// A filled rectangle.
    Fill { x: i32, y: i32, w: i32, h: i32, colour: Colour },
    /// A rectangle's outline, one pixel wide, inside `[x, x + w) x [y, y + h)`.
    Frame { x: i32, y: i32, w: i32, h: i32 },
    /// A line of text.
    Text { x: i32, y: i32, text: String, size: Size, anchor: Anchor },
    /// A vertical colour scale, the top of the colour map at the top.
    Bar { x: i32, y: i32, w: i32, h: i32, colormap: Colormap },
}

/// A canvas that keeps what is drawn on it around the map.
struct Drawing {
    canvas: Canvas,
    marks: Vec<Mark>,
}

impl Drawing {
    fn fill(&mut self, x: i32, y: i32, w: i32, h: i32, colour: Colour) {
        self.canvas.fill(x, y, w, h, colour);
        self.marks.push(Mark::Fill { x, y, w, h, colour });
    }

    fn frame(&mut self, x: i32, y: i32, w: i32, h: i32) {
        self.canvas.frame(x, y, w, h, BLACK);
        self.marks.push(Mark::Frame { x, y, w, h });
    }

    fn text(&mut self, x: i32, y: i32, text: &str, size: Size, anchor: Anchor) {
        self.canvas.text(x, y, text, size, BLACK, anchor);
        self.marks.push(Mark::Text { x, y, text: text.to_string(), size, anchor });
    }

    fn bar(&mut self, x: i32, y: i32, w: i32, h: i32, colormap: Colormap) {
        for k in 0..h {
            let t = 1.0 - k as f64 / (h - 1).max(1) as f64;
            self.canvas.fill(x, y + k, w, 1, colormap.at(t));
        }
        self.marks.push(Mark::Bar { x, y, w, h, colormap });
    }
}

/// A rendered map.
pub struct MapPicture {
    /// The picture.
    pub canvas: Canvas,
    /// Where the map lies in it.
    pub area: MapArea,
    /// What was drawn around the map.
    marks: Vec<Mark>,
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
    /// Longer side of the drawn map (px, within [`MAP_SIZES`]); by default
    /// the grid enlarged or reduced by a whole factor ([`geometry`]).
    pub map_size: Option<u32>,
}

/// Side of a legend swatch (px).
pub const LEGEND_SWATCH: i32 = 16;

/// `(enlarge, reduce)`: pixels per node and nodes per pixel for a grid, by
/// default.
pub fn geometry(nx: usize, ny: usize) -> (u32, u32) {
    let side = nx.max(ny);
    if side > MAX_SIDE { (1, side.div_ceil(MAX_SIDE) as u32) } else { ((MIN_SIDE / side).max(1) as u32, 1) }
}

/// `(width, height)` of the drawn map of an `nx x ny` grid (px): the longer
/// side `map_size` pixels and the other in proportion, or by default the
/// grid scaled by the whole factor of [`geometry`].
pub fn map_pixels(nx: usize, ny: usize, map_size: Option<u32>) -> (u32, u32) {
    match map_size {
        Some(n) => {
            let long = nx.max(ny) as f64;
            let side = |k: usize| ((k as f64 * n as f64 / long).round() as u32).max(1);
            (side(nx), side(ny))
        }
        None => {
            let (enlarge, reduce) = geometry(nx, ny);
            ((nx as u32).div_ceil(reduce) * enlarge, (ny as u32).div_ceil(reduce) * enlarge)
        }
    }
}

/// A frame: title on top, map, colour bar or legend on the right, scale bar
/// below. Returns the drawing, the map area and the left edge of the column
/// on the right (px).
fn frame(
    nx: usize,
    ny: usize,
    dx: f64,
    title: &[String],
    side_width: i32,
    map_size: Option<u32>,
) -> (Drawing, MapArea, i32) {
    let (width, height) = map_pixels(nx, ny, map_size);
    let top = 10 + Size::Title.height() * title.len() as i32 + 8;
    let (left, bottom) = (14, 44);
    let scale = ScaleBar::new(nx as f64 * dx, width);
    // The column on the right clears the map and the scale bar's label
    // (longer than a small map is wide); the picture is wide enough for the
    // titles too.
    let side_x = left + (width as i32).max(scale.extent()) + 20;
    let titles = title.iter().map(|t| Size::Title.width(t)).max().unwrap_or(0) + 2 * left;
    let w = (side_x + side_width).max(titles);
    let h = top + height as i32 + bottom;
    let mut d = Drawing { canvas: Canvas::new(w as u32, h.max(top + 260) as u32), marks: Vec::new() };
    for (k, line) in title.iter().enumerate() {
        let size = if k == 0 { Size::Title } else { Size::Normal };
        d.text(left, 8 + k as i32 * Size::Title.height(), line, size, Anchor::TopLeft);
    }
    let area = MapArea { x: left as u32, y: top as u32, width, height, nx, ny };
    d.frame(left - 1, top - 1, width as i32 + 2, height as i32 + 2);
    scale.draw(&mut d, left, top + height as i32 + 12);
    (d, area, side_x)
}

/// A bar of a round physical length, about a fifth of the map's width.
struct ScaleBar {
    /// Length of the bar (px).
    px: i32,
    /// Its label: `20 µm`.
    label: String,
}

impl ScaleBar {
    /// The bar under a map `width_m` metres and `width_px` pixels wide.
    fn new(width_m: f64, width_px: u32) -> ScaleBar {
        let target = width_m / 5.0;
        let mag = 10f64.powf(target.log10().floor());
        let length = [5.0, 2.0, 1.0].iter().map(|m| m * mag).find(|l| *l <= target).unwrap_or(mag);
        let px = (length / width_m * width_px as f64).round().max(1.0) as i32;
        ScaleBar { px, label: si(length, "m", " ") }
    }

    /// Width of the bar and its label (px).
    fn extent(&self) -> i32 {
        self.px + 8 + Size::Normal.width(&self.label)
    }

    fn draw(&self, d: &mut Drawing, x: i32, y: i32) {
        d.fill(x, y, self.px, 6, BLACK);
        d.text(x + self.px + 8, y + 3, &self.label, Size::Normal, Anchor::MiddleLeft);
    }
}

/// Paints the map: each run of pixels that shows the same block of nodes
/// (`rows`, `columns`) with `colour_of(rows, columns)`.
fn paint(canvas: &mut Canvas, area: &MapArea, colour_of: impl Fn(Span<usize>, Span<usize>) -> Colour) {
    let columns = runs(area.width, area.nx);
    for (py, rows) in runs(area.height, area.ny) {
        for (px, cols) in &columns {
            let c = colour_of(rows.clone(), cols.clone());
            let (x, y) = ((area.x + px.start) as i32, (area.y + py.start) as i32);
            canvas.fill(x, y, px.len() as i32, py.len() as i32, c);
        }
    }
}

/// A field through a colour map, with a colour bar in SI units.
pub fn field_map(values: &Array2<f64>, dx: f64, style: &FieldStyle) -> MapPicture {
    let (ny, nx) = values.dim();
    let label_width = Size::Normal.width("-999.9 µPa") + 10;
    let (mut d, area, side_x) = frame(nx, ny, dx, &style.title, 24 + label_width, style.map_size);
    let range = match style.range {
        Some((lo, hi)) => Range { lo, hi, log: style.log },
        None => Range::of(values.iter(), style.log),
    };
    let mean = |rows: Span<usize>, cols: Span<usize>| -> f64 {
        let (mut s, mut n) = (0.0, 0usize);
        for j in rows {
            for i in cols.clone() {
                let v = values[[j, i]];
                if v.is_finite() {
                    s += v;
                    n += 1;
                }
            }
        }
        if n == 0 { f64::NAN } else { s / n as f64 }
    };
    paint(&mut d.canvas, &area, |rows, cols| {
        let v = mean(rows, cols);
        if !v.is_finite() || (range.log && v <= 0.0) { GREY } else { style.colormap.at(range.position(v)) }
    });
    colour_bar(&mut d, side_x, &area, &range, style);
    MapPicture { canvas: d.canvas, area, marks: d.marks }
}

/// Height of a colour bar beside a map `map_height` pixels tall (px).
fn bar_height(map_height: u32) -> i32 {
    map_height.max(200) as i32
}

/// The labels of a colour bar `bar_height` pixels tall, as `(position,
/// text)` with the position from 0 at the bottom to 1 at the top: the
/// lowest and highest values of the range at the two ends, and the round
/// ticks between them that keep a label's height clear of the ends.
pub fn colour_bar_labels(range: &Range, unit: &str, bar_height: i32) -> Vec<(f64, String)> {
    let clearance = Size::Normal.height() as f64 / (bar_height - 1).max(1) as f64;
    let mut labels = vec![(0.0, si(range.lo, unit, " "))];
    for v in range.ticks() {
        let t = range.position(v);
        if t >= clearance && t <= 1.0 - clearance {
            labels.push((t, si(v, unit, " ")));
        }
    }
    labels.push((1.0, si(range.hi, unit, " ")));
    labels
}

fn colour_bar(d: &mut Drawing, x: i32, area: &MapArea, range: &Range, style: &FieldStyle) {
    let (top, h) = (area.y as i32, bar_height(area.height));
    d.bar(x, top, 16, h, style.colormap);
    d.frame(x - 1, top - 1, 18, h + 2);
    for (t, label) in colour_bar_labels(range, &style.unit, h) {
        let y = top + ((1.0 - t) * (h - 1) as f64).round() as i32;
        d.fill(x + 16, y, 5, 1, BLACK);
        d.text(x + 24, y, &label, Size::Normal, Anchor::MiddleLeft);
    }
}

/// The contact map: out of contact, elastic contact, plastic contact (and
/// undefined points, when there are), with a legend. `map_size` as in
/// [`FieldStyle::map_size`].
pub fn contact_map(
    pressure: &Array2<f64>,
    pmax: Option<f64>,
    undefined: Option<&Array2<bool>>,
    dx: f64,
    title: &[String],
    map_size: Option<u32>,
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
    let (mut d, area, side_x) = frame(nx, ny, dx, title, legend_width, map_size);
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
    paint(&mut d.canvas, &area, |rows, cols| {
        let mut s = 0u8;
        for j in rows {
            for i in cols.clone() {
                s = s.max(state(j, i));
            }
        }
        [NO_CONTACT, ELASTIC, PLASTIC, UNDEFINED][s as usize]
    });
    let x = side_x;
    for (k, (c, label)) in entries.iter().enumerate() {
        let y = area.y as i32 + k as i32 * 22;
        d.fill(x, y, LEGEND_SWATCH, LEGEND_SWATCH, *c);
        d.frame(x - 1, y - 1, LEGEND_SWATCH + 2, LEGEND_SWATCH + 2);
        d.text(x + 24, y + 8, label, Size::Normal, Anchor::MiddleLeft);
    }
    MapPicture { canvas: d.canvas, area, marks: d.marks }
}

impl MapPicture {
    /// The picture as PNG.
    pub fn png(&self) -> Vec<u8> {
        self.canvas.png()
    }

    /// The picture as an SVG document of the same size: the map as an
    /// embedded PNG of its pixels, everything around it as shapes and text.
    pub fn svg(&self) -> String {
        let (w, h) = (self.canvas.image.width(), self.canvas.image.height());
        let a = &self.area;
        let map = image::imageops::crop_imm(&self.canvas.image, a.x, a.y, a.width, a.height).to_image();
        let mut png = std::io::Cursor::new(Vec::new());
        map.write_to(&mut png, image::ImageFormat::Png).expect("PNG encoding into memory");
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans Mono, Menlo, Consolas, monospace" font-size="13">"#
        );
        let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="{}"/>"#, hex(WHITE));
        let _ = writeln!(
            s,
            r#"<image x="{}" y="{}" width="{}" height="{}" image-rendering="pixelated" preserveAspectRatio="none" xlink:href="data:image/png;base64,{}"/>"#,
            a.x,
            a.y,
            a.width,
            a.height,
            base64(&png.into_inner())
        );
        for (k, mark) in self.marks.iter().enumerate() {
            match mark {
                Mark::Fill { x, y, w, h, colour } => {
                    let _ = writeln!(s, r#"<rect x="{x}" y="{y}" width="{w}" height="{h}" fill="{}"/>"#, hex(*colour));
                }
                Mark::Frame { x, y, w, h } => {
                    let _ = writeln!(
                        s,
                        r#"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="black" stroke-width="1"/>"#,
                        *x as f64 + 0.5,
                        *y as f64 + 0.5,
                        w - 1,
                        h - 1
                    );
                }
                Mark::Text { x, y, text, size, anchor } => s.push_str(&svg_text(*x, *y, text, *size, *anchor)),
                Mark::Bar { x, y, w, h, colormap } => {
                    // A gradient through 33 samples of the colour map, top to bottom.
                    let _ = writeln!(s, r#"<defs><linearGradient id="bar{k}" x1="0" y1="0" x2="0" y2="1">"#);
                    for n in 0..=32 {
                        let t = n as f64 / 32.0;
                        let _ = writeln!(s, r#"<stop offset="{t}" stop-color="{}"/>"#, hex(colormap.at(1.0 - t)));
                    }
                    s.push_str("</linearGradient></defs>\n");
                    let _ = writeln!(s, r#"<rect x="{x}" y="{y}" width="{w}" height="{h}" fill="url(#bar{k})"/>"#);
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }
}

/// A line of text in SVG, placed as [`Canvas::text`] places it: the font's
/// size is the bitmap font's line height less its leading, so a monospace
/// font of that size takes about the same room.
fn svg_text(x: i32, y: i32, text: &str, size: Size, anchor: Anchor) -> String {
    let font_size = size.height() - 2;
    let weight = if size == Size::Title { r#" font-weight="bold""# } else { "" };
    let text_anchor = match anchor {
        Anchor::TopLeft | Anchor::MiddleLeft => "start",
        Anchor::TopCentre => "middle",
        Anchor::TopRight | Anchor::MiddleRight => "end",
    };
    // From the anchor to the baseline: a cap height below the top, or half of one below the middle.
    let baseline = match anchor {
        Anchor::TopLeft | Anchor::TopCentre | Anchor::TopRight => y as f64 + 0.8 * size.height() as f64,
        Anchor::MiddleLeft | Anchor::MiddleRight => y as f64 + 0.36 * font_size as f64,
    };
    format!(
        "<text x=\"{x}\" y=\"{baseline:.1}\" font-size=\"{font_size}\"{weight} text-anchor=\"{text_anchor}\">{}</text>\n",
        text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
    )
}

fn hex(c: Colour) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Standard base64 (RFC 4648, with padding), for the PNG embedded in an SVG.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The pixel colour of node `(j, i)` in a picture (for tests and checks).
pub fn node_colour(p: &MapPicture, j: usize, i: usize) -> Colour {
    let (x, y) = p.area.pixel_of(j, i);
    p.canvas.image.get_pixel(x, y).0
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
            map_size: None,
        }
    }

    #[test]
    fn small_maps_are_enlarged_and_large_ones_reduced() {
        let p = field_map(&Array2::from_shape_fn((20, 40), |(i, j)| (i + j) as f64), 1e-6, &style());
        assert_eq!(geometry(40, 20), (10, 1));
        assert_eq!((p.area.width, p.area.height), (400, 200));
        assert_eq!(p.area.pixel_of(1, 2), (p.area.x + 20, p.area.y + 10));
        let big = field_map(&Array2::zeros((100, 2100)), 1e-6, &style());
        assert_eq!(geometry(2100, 100), (1, 3));
        assert_eq!((big.area.width, big.area.height), (700, 34));
    }

    #[test]
    fn a_map_size_sets_the_longer_side_and_keeps_the_proportions() {
        assert_eq!(map_pixels(48, 40, Some(300)), (300, 250));
        assert_eq!(map_pixels(40, 48, Some(16)), (13, 16));
        assert_eq!(map_pixels(2100, 100, Some(8192)), (8192, 390));
        let values = Array2::from_shape_fn((40, 48), |(j, i)| (j * 48 + i) as f64);
        let pic = field_map(&values, 1e-6, &FieldStyle { map_size: Some(300), ..style() });
        assert_eq!((pic.area.width, pic.area.height), (300, 250));
        // Reduced below the grid, each pixel still shows some node's block.
        let small = field_map(&values, 1e-6, &FieldStyle { map_size: Some(17), ..style() });
        assert_eq!((small.area.width, small.area.height), (17, 14));
        assert!(small.canvas.image.width() as i32 >= Size::Title.width("pressure"));
        // The colour bar starts right of the scale bar's label, which is wider than the map.
        let scale = ScaleBar::new(48e-6, 17);
        let bar_x = (small.area.x + small.area.width + 1..small.canvas.image.width())
            .find(|&x| small.canvas.image.get_pixel(x, small.area.y).0 == Colormap::Viridis.at(1.0))
            .unwrap() as i32;
        assert!(bar_x > small.area.x as i32 + scale.extent(), "{bar_x}");
        assert!(check_map_size(16).is_ok() && check_map_size(8192).is_ok());
        for bad in [0, 15, 8193, -3] {
            let e = check_map_size(bad).unwrap_err();
            assert!(e.contains("16 to 8192 pixels") && e.contains(&bad.to_string()), "{e}");
        }
    }

    #[test]
    fn every_node_is_shown_by_some_pixel_and_every_pixel_shows_a_node() {
        for (pixels, nodes) in [(5, 2), (2, 3), (400, 48), (17, 48), (700, 2100), (1024, 1000)] {
            let shown: Vec<usize> = (0..pixels).flat_map(|p| nodes_of_pixel(p, pixels, nodes)).collect();
            assert_eq!(shown.first(), Some(&0));
            assert_eq!(shown.last(), Some(&(nodes - 1)));
            assert!(shown.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1), "{pixels} px, {nodes} nodes");
            for i in 0..nodes {
                assert!(nodes_of_pixel(pixel_of_node(i, pixels, nodes), pixels, nodes).contains(&i));
            }
        }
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
        let pic = contact_map(&p, Some(2e9), None, 1e-6, &["contact".into()], None);
        let k = (geometry(50, 30).0 * geometry(50, 30).0) as usize;
        assert_eq!(count_in_map(&pic, NO_CONTACT), 10 * 30 * k);
        // Pressures of 2e9 in rows i >= 19 of the middle band reach the cap too.
        let plastic = p.iter().filter(|&&v| v >= 2e9 * (1.0 - 1e-9)).count();
        assert_eq!(count_in_map(&pic, PLASTIC), plastic * k);
        assert_eq!(count_in_map(&pic, ELASTIC), (30 * 50 - 300 - plastic) * k);
        assert_eq!(node_colour(&pic, 0, 0), NO_CONTACT);
        // At any size, the map's pixels are all of the three colours.
        let sized = contact_map(&p, Some(2e9), None, 1e-6, &["contact".into()], Some(333));
        let (w, h) = (sized.area.width as usize, sized.area.height as usize);
        assert_eq!((w, h), (333, 200));
        let n: usize = [NO_CONTACT, ELASTIC, PLASTIC].iter().map(|&c| count_in_map(&sized, c)).sum();
        assert_eq!(n, w * h);
        assert_eq!(node_colour(&sized, 29, 49), PLASTIC);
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

    #[test]
    fn colour_bar_ends_read_as_the_lowest_and_highest_values_with_units() {
        let r = Range { lo: 0.0, hi: 2.3141e9, log: false };
        let labels = colour_bar_labels(&r, "Pa", 320);
        assert_eq!(labels.first(), Some(&(0.0, "0 Pa".to_string())));
        assert_eq!(labels.last(), Some(&(1.0, "2.314 GPa".to_string())));
        // The round ticks between, none on top of an end label.
        let inner: Vec<&str> = labels[1..labels.len() - 1].iter().map(|l| l.1.as_str()).collect();
        assert_eq!(inner, ["500 MPa", "1 GPa", "1.5 GPa", "2 GPa"]);
        let gap = colour_bar_labels(&Range { lo: 1.2e-9, hi: 3.456e-7, log: false }, "m", 200);
        assert_eq!((gap[0].1.as_str(), gap.last().unwrap().1.as_str()), ("1.2 nm", "345.6 nm"));
        // A tick as close to an end as a label is tall is left out.
        let crowded = colour_bar_labels(&Range { lo: 0.0, hi: 1.01e9, log: false }, "Pa", 200);
        assert!(!crowded.iter().any(|l| l.1 == "1 GPa"), "{crowded:?}");
        // And the picture carries them, in the SVG as text.
        let values = Array2::from_shape_fn((8, 8), |(i, _)| i as f64 * 0.33e9);
        let svg = field_map(&values, 1e-6, &style()).svg();
        assert!(svg.contains(">0 Pa</text>") && svg.contains(">2.31 GPa</text>"), "{svg}");
    }

    #[test]
    fn svg_of_a_map_embeds_the_map_and_draws_the_rest_as_vectors() {
        let values = Array2::from_shape_fn((20, 40), |(i, j)| (i * j) as f64 * 1e-9);
        let pic =
            field_map(&values, 1e-6, &FieldStyle { unit: "m".into(), title: vec!["gap: a & b".into()], ..style() });
        let svg = pic.svg();
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\"") && svg.ends_with("</svg>\n"));
        let (w, h) = (pic.canvas.image.width(), pic.canvas.image.height());
        assert!(svg.contains(&format!(r#"width="{w}" height="{h}" viewBox="0 0 {w} {h}""#)));
        assert!(
            svg.contains(">gap: a &amp; b</text>") && svg.contains("linearGradient") && svg.contains(">5 µm</text>")
        );
        // The embedded raster is the map area of the PNG, pixel for pixel.
        let data = svg.split("base64,").nth(1).unwrap();
        let data = &data[..data.find('"').unwrap()];
        let png = decode_base64(data);
        let map = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(map.dimensions(), (400, 200));
        assert_eq!(map.get_pixel(399, 199).0, pic.canvas.image.get_pixel(pic.area.x + 399, pic.area.y + 199).0);
    }

    fn decode_base64(text: &str) -> Vec<u8> {
        const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let digits: Vec<u32> = text
            .bytes()
            .filter(|&b| b != b'=')
            .map(|b| ALPHABET.iter().position(|&a| a == b).unwrap() as u32)
            .collect();
        let mut out = Vec::new();
        for c in digits.chunks(4) {
            let n = c.iter().enumerate().fold(0u32, |n, (k, d)| n | (d << (18 - 6 * k)));
            out.extend_from_slice(&n.to_be_bytes()[1..c.len()]);
        }
        out
    }

    #[test]
    fn base64_pads_to_whole_quads() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
        assert_eq!(decode_base64(&base64(&[0, 255, 7, 128])), [0, 255, 7, 128]);
    }
}
