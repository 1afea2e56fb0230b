//! Line plots (load-area curves, pressure profiles) as SVG and as PNG from
//! one layout: one or more panels stacked over a shared horizontal axis,
//! each with its own vertical axis. SVG text is left to the viewer's fonts;
//! PNG text uses the embedded bitmap font.

use std::fmt::Write;

use super::canvas::{Anchor, BLACK, Canvas, Colour, Size};
use super::scale::{Range, si};

/// One line of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points; non-finite ones (and non-positive ones on a log
    /// axis) break the line.
    pub points: Vec<(f64, f64)>,
    /// Line colour.
    pub colour: Colour,
    /// Dashed line.
    pub dashed: bool,
    /// Draw a marker at each point.
    pub markers: bool,
}

/// How the tick labels of an axis carry the unit, and so what the axis title
/// says: the unit is written once, either on every tick or in the title,
/// never in the title over ticks in another unit.
#[derive(Clone, Debug, PartialEq)]
pub enum Unit {
    /// Plain numbers of a quantity without a unit (fractions, ratios).
    None,
    /// Every tick with an SI prefix and the unit (`10 MPa`, `1 GPa`); the
    /// title names the quantity alone, since no one unit fits every tick.
    Prefixed(String),
    /// Plain numbers in this unit (the values are given in it); the title
    /// ends with it: `x through the centre (mm)`.
    Stated(String),
}

/// An axis of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// What the axis shows, without its unit: `mean nominal pressure`.
    pub quantity: String,
    /// How the ticks carry the unit.
    pub unit: Unit,
    /// Logarithmic.
    pub log: bool,
    /// Fixed range, else the data's.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// The axis title: the quantity, followed by the unit only when the
    /// ticks are plain numbers in it.
    pub fn title(&self) -> String {
        match &self.unit {
            Unit::Stated(u) if !u.is_empty() => format!("{} ({u})", self.quantity),
            _ => self.quantity.clone(),
        }
    }

    /// The label of the tick at `v`.
    pub fn tick_label(&self, v: f64) -> String {
        match &self.unit {
            Unit::Prefixed(u) => si(v, u, " "),
            Unit::None | Unit::Stated(_) => plain_number(v),
        }
    }
}

/// `0`, `0.25`, `1000`, `1e-5`: at most three decimals, no trailing zeros.
fn plain_number(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.0e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// One panel of a plot: a vertical axis and its lines. The panels of a plot
/// are stacked and share the horizontal axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Panel {
    /// Vertical axis.
    pub y: Axis,
    /// The lines.
    pub series: Vec<Series>,
    /// Height of the plotting area (px).
    pub height: i32,
}

/// A plot: one or more panels over one horizontal axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// Horizontal axis, shared by the panels.
    pub x: Axis,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Plot {
    /// A plot of one panel of the full height.
    pub fn single(title: String, x: Axis, y: Axis, series: Vec<Series>) -> Plot {
        Plot { title, x, panels: vec![Panel { y, series, height: PANEL_HEIGHT }] }
    }

    fn series(&self) -> impl Iterator<Item = &Series> {
        self.panels.iter().flat_map(|p| &p.series)
    }
}

/// Line colours for series (Tableau 10).
pub fn palette(k: usize) -> Colour {
    let c = colorous::TABLEAU10[k % colorous::TABLEAU10.len()];
    [c.r, c.g, c.b]
}

const PLOT_WIDTH: i32 = 520;
/// Height of the plotting area of a plot of one panel (px).
pub const PANEL_HEIGHT: i32 = 404;
/// Space between stacked panels (px).
const PANEL_GAP: i32 = 24;
const LEFT: i32 = 84;
const TOP: i32 = 40;
const BOTTOM: i32 = 56;

/// Where a panel lies and what range its vertical axis spans.
struct PanelLayout {
    yr: Range,
    /// Top edge of the plotting area (px).
    top: i32,
    /// Height of the plotting area (px).
    h: i32,
}

struct Layout {
    xr: Range,
    panels: Vec<PanelLayout>,
    plot_w: i32,
    /// Whole width of the picture, the legend included.
    width: i32,
    /// Whole height of the picture.
    height: i32,
}

/// Widens a log range to whole decades.
fn decades(r: Range) -> Range {
    Range { lo: 10f64.powf(r.lo.log10().floor()), hi: 10f64.powf(r.hi.log10().ceil()), log: true }
}

/// The range of `axis`: fixed, else the data's (whole decades on log axes,
/// a little room on linear ones).
fn axis_range(axis: &Axis, values: Vec<f64>) -> Range {
    match axis.range {
        Some((lo, hi)) => Range { lo, hi, log: axis.log },
        None => {
            let r = Range::of(values.iter(), axis.log);
            if axis.log {
                decades(r)
            } else {
                Range { lo: r.lo - 0.04 * (r.hi - r.lo), hi: r.hi + 0.04 * (r.hi - r.lo), log: false }
            }
        }
    }
}

impl Layout {
    fn new(p: &Plot) -> Layout {
        let legend = p.series().map(|s| Size::Normal.width(&s.label)).max().unwrap_or(0) + 64;
        let xr = axis_range(&p.x, p.series().flat_map(|s| s.points.iter().map(|q| q.0)).collect());
        let mut top = TOP;
        let mut panels = Vec::new();
        for panel in &p.panels {
            let yr = axis_range(&panel.y, panel.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)).collect());
            panels.push(PanelLayout { yr, top, h: panel.height });
            top += panel.height + PANEL_GAP;
        }
        Layout { xr, panels, plot_w: PLOT_WIDTH, width: LEFT + PLOT_WIDTH + legend, height: top - PANEL_GAP + BOTTOM }
    }

    /// Bottom edge of the lowest panel, where the horizontal axis is labelled.
    fn bottom(&self) -> i32 {
        self.panels.last().map_or(TOP, |p| p.top + p.h)
    }

    /// Left edge of the legend.
    fn legend_x(&self) -> i32 {
        LEFT + self.plot_w + 20
    }

    fn px(&self, x: f64) -> f64 {
        LEFT as f64 + self.xr.position(x) * self.plot_w as f64
    }

    fn visible(&self, panel: &PanelLayout, (x, y): (f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.xr.log || x > 0.0) && (!panel.yr.log || y > 0.0)
    }

    /// Runs of consecutive visible points, in pixels, clipped to the panel.
    fn runs(&self, panel: &PanelLayout, s: &Series) -> Vec<Vec<(f64, f64)>> {
        let mut runs = vec![Vec::new()];
        for &q in &s.points {
            if self.visible(panel, q) {
                let (x, y) = (self.px(q.0), panel.py(q.1));
                let clip = |v: f64, lo: i32, len: i32| v.clamp(lo as f64 - 2.0, (lo + len) as f64 + 2.0);
                runs.last_mut().expect("one run").push((clip(x, LEFT, self.plot_w), clip(y, panel.top, panel.h)));
            } else if !runs.last().expect("one run").is_empty() {
                runs.push(Vec::new());
            }
        }
        runs.retain(|r| !r.is_empty());
        runs
    }
}

impl PanelLayout {
    fn py(&self, y: f64) -> f64 {
        (self.top + self.h) as f64 - self.yr.position(y) * self.h as f64
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn hex(c: Colour) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The plot as an SVG document. Each panel's frame is a `<rect>` of class
/// `panel`; each line, with its markers, a `<g>` whose `<title>` is its
/// legend text (shown by viewers on hover).
pub fn to_svg(p: &Plot) -> String {
    let l = Layout::new(p);
    let (w, h) = (l.width, l.height);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(s, r#"<text x="{LEFT}" y="24" font-size="15" font-weight="bold">{}</text>"#, escape(&p.title));
    for (panel, pl) in p.panels.iter().zip(&l.panels) {
        let _ = writeln!(
            s,
            r#"<rect class="panel" x="{LEFT}" y="{}" width="{}" height="{}" fill="none" stroke="black"/>"#,
            pl.top, l.plot_w, pl.h
        );
        for v in l.xr.ticks() {
            let x = l.px(v);
            let _ = writeln!(
                s,
                r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#dddddd"/>"##,
                pl.top,
                pl.top + pl.h
            );
        }
        for v in pl.yr.ticks() {
            let y = pl.py(v);
            let _ = writeln!(
                s,
                r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#dddddd"/>"##,
                LEFT + l.plot_w
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
                LEFT - 6,
                y + 4.0,
                escape(&panel.y.tick_label(v))
            );
        }
        let middle = pl.top + pl.h / 2;
        let _ = writeln!(
            s,
            r#"<text x="18" y="{middle}" text-anchor="middle" transform="rotate(-90 18 {middle})">{}</text>"#,
            escape(&panel.y.title())
        );
        for series in &panel.series {
            let dash = if series.dashed { r#" stroke-dasharray="7 5""# } else { "" };
            let colour = hex(series.colour);
            let _ = writeln!(s, "<g><title>{}</title>", escape(&series.label));
            for run in l.runs(pl, series) {
                let pts: Vec<String> = run.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
                let _ = writeln!(
                    s,
                    r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="2"{dash}/>"#,
                    pts.join(" ")
                );
                if series.markers {
                    for (x, y) in run {
                        let _ = writeln!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{colour}"/>"#);
                    }
                }
            }
            s.push_str("</g>\n");
        }
        for (k, series) in panel.series.iter().enumerate() {
            let (x, y) = (l.legend_x(), pl.top + 8 + 20 * k as i32);
            let dash = if series.dashed { r#" stroke-dasharray="7 5""# } else { "" };
            let _ = writeln!(
                s,
                r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="2"{dash}/>"#,
                x + 28,
                hex(series.colour)
            );
            let _ = writeln!(s, r#"<text x="{}" y="{}">{}</text>"#, x + 36, y + 4, escape(&series.label));
        }
    }
    let bottom = l.bottom();
    for v in l.xr.ticks() {
        let _ = writeln!(
            s,
            r#"<text x="{:.1}" y="{}" text-anchor="middle">{}</text>"#,
            l.px(v),
            bottom + 18,
            escape(&p.x.tick_label(v))
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        LEFT + l.plot_w / 2,
        h - 14,
        escape(&p.x.title())
    );
    s.push_str("</svg>\n");
    s
}

/// The plot drawn on a canvas (for PNG).
pub fn to_canvas(p: &Plot) -> Canvas {
    let l = Layout::new(p);
    let mut c = Canvas::new(l.width as u32, l.height as u32);
    let grid = [221, 221, 221];
    c.text(LEFT, 12, &p.title, Size::Title, BLACK, Anchor::TopLeft);
    for (panel, pl) in p.panels.iter().zip(&l.panels) {
        for v in l.xr.ticks() {
            c.fill(l.px(v).round() as i32, pl.top, 1, pl.h, grid);
        }
        for v in pl.yr.ticks() {
            let y = pl.py(v).round() as i32;
            c.fill(LEFT, y, l.plot_w, 1, grid);
            c.text(LEFT - 6, y, &panel.y.tick_label(v), Size::Normal, BLACK, Anchor::MiddleRight);
        }
        c.frame(LEFT, pl.top, l.plot_w + 1, pl.h + 1, BLACK);
        c.text_vertical(16, pl.top + pl.h / 2, &panel.y.title(), Size::Normal, BLACK);
        for series in &panel.series {
            let dash = if series.dashed { 6.0 } else { 0.0 };
            for run in l.runs(pl, series) {
                for w in run.windows(2) {
                    c.line(w[0], w[1], 2.0, series.colour, dash);
                }
                if series.markers {
                    for &(x, y) in &run {
                        c.line((x, y), (x, y), 6.0, series.colour, 0.0);
                    }
                }
            }
        }
        for (k, series) in panel.series.iter().enumerate() {
            let (x, y) = (l.legend_x(), pl.top + 8 + 20 * k as i32);
            c.line(
                (x as f64, y as f64),
                ((x + 28) as f64, y as f64),
                2.0,
                series.colour,
                if series.dashed { 6.0 } else { 0.0 },
            );
            c.text(x + 36, y, &series.label, Size::Normal, BLACK, Anchor::MiddleLeft);
        }
    }
    let bottom = l.bottom();
    for v in l.xr.ticks() {
        let x = l.px(v).round() as i32;
        c.text(x, bottom + 6, &p.x.tick_label(v), Size::Normal, BLACK, Anchor::TopCentre);
    }
    c.text(LEFT + l.plot_w / 2, l.height - 24, &p.x.title(), Size::Normal, BLACK, Anchor::TopCentre);
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pressure_axis() -> Axis {
        Axis { quantity: "mean pressure".into(), unit: Unit::Prefixed("Pa".into()), log: true, range: None }
    }

    fn fraction_axis(log: bool, range: Option<(f64, f64)>) -> Axis {
        Axis { quantity: "fraction".into(), unit: Unit::None, log, range }
    }

    fn series(label: &str, points: Vec<(f64, f64)>, dashed: bool) -> Series {
        Series { label: label.into(), points, colour: palette(0), dashed, markers: !dashed }
    }

    fn plot() -> Plot {
        Plot::single(
            "load-area curves".into(),
            pressure_axis(),
            fraction_axis(true, None),
            vec![
                series("a <1>", vec![(1e7, 0.004), (1e8, 0.04), (1e9, 0.35)], false),
                series("plastic", vec![(1e7, 0.0), (1e8, 0.8), (1e9, 0.9)], true),
            ],
        )
    }

    /// The `points` of the polylines in the `<g>` titled `label`, as (x, y).
    fn polyline_points(svg: &str, label: &str) -> Vec<(f64, f64)> {
        let group = svg.split(&format!("<g><title>{label}</title>")).nth(1).expect("the series' group");
        let group = &group[..group.find("</g>").expect("end of group")];
        group
            .split(r#"points=""#)
            .skip(1)
            .flat_map(|p| p[..p.find('"').unwrap()].split(' ').map(|xy| xy.to_string()).collect::<Vec<_>>())
            .map(|xy| {
                let (x, y) = xy.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    /// `(top, height)` of the `<rect class="panel">`s.
    fn panel_frames(svg: &str) -> Vec<(f64, f64)> {
        let attr = |r: &str, name: &str| -> f64 {
            let v = r.split(&format!(r#" {name}=""#)).nth(1).unwrap();
            v[..v.find('"').unwrap()].parse().unwrap()
        };
        svg.lines()
            .filter(|l| l.starts_with(r#"<rect class="panel""#))
            .map(|r| (attr(r, "y"), attr(r, "height")))
            .collect()
    }

    #[test]
    fn svg_has_axes_ticks_lines_and_escaped_labels() {
        let s = to_svg(&plot());
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        for t in ["10 MPa", "100 MPa", "1 GPa", ">mean pressure<", "a &lt;1&gt;", "stroke-dasharray"] {
            assert!(s.contains(t), "{t} missing");
        }
        // The zero plastic fraction is off a log axis: its line has 2 points.
        assert_eq!(s.matches("<polyline").count(), 2);
        assert_eq!(polyline_points(&s, "plastic").len(), 2);
    }

    #[test]
    fn axis_titles_name_the_unit_only_where_the_ticks_do_not() {
        // Ticks in MPa and GPa: the unit is on each tick, never "(Pa)" in the title.
        let a = pressure_axis();
        assert_eq!(a.title(), "mean pressure");
        assert_eq!([a.tick_label(1e7), a.tick_label(1e9)], ["10 MPa", "1 GPa"]);
        let s = to_svg(&plot());
        assert!(!s.contains("(Pa)"), "{s}");
        // Plain numbers in one unit: the unit is in the title, not on the ticks.
        let mm = Axis { quantity: "x".into(), unit: Unit::Stated("mm".into()), log: false, range: None };
        assert_eq!(mm.title(), "x (mm)");
        assert_eq!([mm.tick_label(-0.5), mm.tick_label(2.0)], ["-0.5", "2"]);
        let none = fraction_axis(false, None);
        assert_eq!((none.title().as_str(), none.tick_label(0.25).as_str()), ("fraction", "0.25"));
    }

    #[test]
    fn a_second_panel_has_its_own_linear_axis_under_the_first() {
        let mut p = plot();
        let plastic = p.panels[0].series.pop().unwrap();
        p.panels[0].height = 300;
        p.panels.push(Panel { y: fraction_axis(false, Some((0.0, 1.0))), series: vec![plastic], height: 180 });
        let s = to_svg(&p);
        let frames = panel_frames(&s);
        assert_eq!(frames, vec![(TOP as f64, 300.0), ((TOP + 300 + PANEL_GAP) as f64, 180.0)]);
        // Every plastic point, the zero one too, lies in the lower panel, linearly:
        // y = bottom - fraction * height.
        let (top, h) = frames[1];
        let ys: Vec<f64> = polyline_points(&s, "plastic").iter().map(|q| q.1).collect();
        let expected = [top + h, top + h - 0.8 * h, top + h - 0.9 * h];
        assert!(ys.len() == 3 && ys.iter().zip(expected).all(|(y, e)| (y - e).abs() < 0.06), "{ys:?}");
        // The linear axis is ticked 0 to 1 in plain numbers; the pressure ticks are under the lower panel only.
        for t in [">0<", ">0.2<", ">0.8<", ">1<"] {
            assert!(s.contains(t), "{t} missing");
        }
        assert_eq!(s.matches(">1 GPa<").count(), 1);
        let tick_y = |t: &str| -> f64 {
            let line = s.lines().find(|l| l.contains(t)).unwrap();
            line.split(r#"y=""#).nth(1).unwrap().split('"').next().unwrap().parse().unwrap()
        };
        assert!(tick_y(">1 GPa<") > top + h);
        let c = to_canvas(&p);
        assert_eq!(c.image.height() as i32, TOP + 300 + PANEL_GAP + 180 + BOTTOM);
    }

    #[test]
    fn png_canvas_draws_the_series_colour() {
        let c = to_canvas(&plot());
        assert_eq!(c.image.height(), (TOP + PANEL_HEIGHT + BOTTOM) as u32);
        assert!(c.image.width() as i32 >= LEFT + PLOT_WIDTH + Size::Normal.width("plastic"));
        let n = c.image.pixels().filter(|p| p.0 == palette(0)).count();
        assert!(n > 200, "{n}");
    }
}
