//! Line plots (load-area curves, pressure profiles) as SVG and as PNG from
//! one layout. SVG text is left to the viewer's fonts; PNG text uses the
//! embedded bitmap font.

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

/// An axis of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label, with its unit: `mean pressure (Pa)`.
    pub label: String,
    /// SI unit for tick labels with prefixes (`Pa`, `m`); none for plain numbers.
    pub unit: Option<String>,
    /// Logarithmic.
    pub log: bool,
    /// Fixed range, else the data's.
    pub range: Option<(f64, f64)>,
}

/// A plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// The lines.
    pub series: Vec<Series>,
}

/// Line colours for series (Tableau 10).
pub fn palette(k: usize) -> Colour {
    let c = colorous::TABLEAU10[k % colorous::TABLEAU10.len()];
    [c.r, c.g, c.b]
}

const PLOT_WIDTH: i32 = 520;
const HEIGHT: i32 = 500;
const LEFT: i32 = 84;
const TOP: i32 = 40;
const BOTTOM: i32 = 56;

struct Layout {
    xr: Range,
    yr: Range,
    plot_w: i32,
    plot_h: i32,
    /// Whole width of the picture, the legend included.
    width: i32,
}

/// Widens a log range to whole decades.
fn decades(r: Range) -> Range {
    Range { lo: 10f64.powf(r.lo.log10().floor()), hi: 10f64.powf(r.hi.log10().ceil()), log: true }
}

impl Layout {
    fn new(p: &Plot) -> Layout {
        let range = |a: &Axis, pick: fn(&(f64, f64)) -> f64| match a.range {
            Some((lo, hi)) => Range { lo, hi, log: a.log },
            None => {
                let v: Vec<f64> = p.series.iter().flat_map(|s| s.points.iter().map(pick)).collect();
                let r = Range::of(v.iter(), a.log);
                // Whole decades on log axes, a little room on linear ones.
                if a.log {
                    decades(r)
                } else {
                    Range { lo: r.lo - 0.04 * (r.hi - r.lo), hi: r.hi + 0.04 * (r.hi - r.lo), log: false }
                }
            }
        };
        let legend = p.series.iter().map(|s| Size::Normal.width(&s.label)).max().unwrap_or(0) + 64;
        Layout {
            xr: range(&p.x, |q| q.0),
            yr: range(&p.y, |q| q.1),
            plot_w: PLOT_WIDTH,
            plot_h: HEIGHT - TOP - BOTTOM,
            width: LEFT + PLOT_WIDTH + legend,
        }
    }

    /// Left edge of the legend.
    fn legend_x(&self) -> i32 {
        LEFT + self.plot_w + 20
    }

    fn px(&self, x: f64) -> f64 {
        LEFT as f64 + self.xr.position(x) * self.plot_w as f64
    }

    fn py(&self, y: f64) -> f64 {
        (TOP + self.plot_h) as f64 - self.yr.position(y) * self.plot_h as f64
    }

    fn visible(&self, (x, y): (f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.xr.log || x > 0.0) && (!self.yr.log || y > 0.0)
    }

    /// Runs of consecutive visible points, in pixels, clipped to the plot.
    fn runs(&self, s: &Series) -> Vec<Vec<(f64, f64)>> {
        let mut runs = vec![Vec::new()];
        for &q in &s.points {
            if self.visible(q) {
                let (x, y) = (self.px(q.0), self.py(q.1));
                let clip = |v: f64, lo: i32, len: i32| v.clamp(lo as f64 - 2.0, (lo + len) as f64 + 2.0);
                runs.last_mut().expect("one run").push((clip(x, LEFT, self.plot_w), clip(y, TOP, self.plot_h)));
            } else if !runs.last().expect("one run").is_empty() {
                runs.push(Vec::new());
            }
        }
        runs.retain(|r| !r.is_empty());
        runs
    }
}

fn tick_label(v: f64, axis: &Axis) -> String {
    match &axis.unit {
        Some(u) => si(v, u, " "),
        None => {
            if v == 0.0 {
                "0".into()
            } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
                format!("{v:.0e}")
            } else {
                let s = format!("{v:.3}");
                s.trim_end_matches('0').trim_end_matches('.').to_string()
            }
        }
    }
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

fn hex(c: Colour) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The plot as an SVG document.
pub fn to_svg(p: &Plot) -> String {
    let l = Layout::new(p);
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{HEIGHT}" viewBox="0 0 {w} {HEIGHT}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif" font-size="13">"#,
        w = l.width
    );
    let _ = writeln!(s, r#"<rect width="{}" height="{HEIGHT}" fill="white"/>"#, l.width);
    let _ = writeln!(s, r#"<text x="{LEFT}" y="24" font-size="15" font-weight="bold">{}</text>"#, escape(&p.title));
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        l.plot_w, l.plot_h
    );
    for v in l.xr.ticks() {
        let x = l.px(v);
        let _ =
            writeln!(s, r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#dddddd"/>"##, TOP, TOP + l.plot_h);
        let _ = writeln!(
            s,
            r#"<text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"#,
            TOP + l.plot_h + 18,
            escape(&tick_label(v, &p.x))
        );
    }
    for v in l.yr.ticks() {
        let y = l.py(v);
        let _ =
            writeln!(s, r##"<line x1="{LEFT}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#dddddd"/>"##, LEFT + l.plot_w);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{:.1}" text-anchor="end">{}</text>"#,
            LEFT - 6,
            y + 4.0,
            escape(&tick_label(v, &p.y))
        );
    }
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        LEFT + l.plot_w / 2,
        HEIGHT - 14,
        escape(&p.x.label)
    );
    let _ = writeln!(
        s,
        r#"<text x="18" y="{}" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>"#,
        TOP + l.plot_h / 2,
        TOP + l.plot_h / 2,
        escape(&p.y.label)
    );
    for series in &p.series {
        let dash = if series.dashed { r#" stroke-dasharray="7 5""# } else { "" };
        for run in l.runs(series) {
            let pts: Vec<String> = run.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = writeln!(
                s,
                r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="2"{dash}/>"#,
                pts.join(" "),
                hex(series.colour)
            );
            if series.markers {
                for (x, y) in run {
                    let _ = writeln!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="3" fill="{}"/>"#, hex(series.colour));
                }
            }
        }
    }
    for (k, series) in p.series.iter().enumerate() {
        let (x, y) = (l.legend_x(), TOP + 8 + 20 * k as i32);
        let dash = if series.dashed { r#" stroke-dasharray="7 5""# } else { "" };
        let _ = writeln!(
            s,
            r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="2"{dash}/>"#,
            x + 28,
            hex(series.colour)
        );
        let _ = writeln!(s, r#"<text x="{}" y="{}">{}</text>"#, x + 36, y + 4, escape(&series.label));
    }
    s.push_str("</svg>\n");
    s
}

/// The plot drawn on a canvas (for PNG).
pub fn to_canvas(p: &Plot) -> Canvas {
    let l = Layout::new(p);
    let mut c = Canvas::new(l.width as u32, HEIGHT as u32);
    let grid = [221, 221, 221];
    c.text(LEFT, 12, &p.title, Size::Title, BLACK, Anchor::TopLeft);
    for v in l.xr.ticks() {
        let x = l.px(v).round() as i32;
        c.fill(x, TOP, 1, l.plot_h, grid);
        c.text(x, TOP + l.plot_h + 6, &tick_label(v, &p.x), Size::Normal, BLACK, Anchor::TopCentre);
    }
    for v in l.yr.ticks() {
        let y = l.py(v).round() as i32;
        c.fill(LEFT, y, l.plot_w, 1, grid);
        c.text(LEFT - 6, y, &tick_label(v, &p.y), Size::Normal, BLACK, Anchor::MiddleRight);
    }
    c.frame(LEFT, TOP, l.plot_w + 1, l.plot_h + 1, BLACK);
    c.text(LEFT + l.plot_w / 2, HEIGHT - 24, &p.x.label, Size::Normal, BLACK, Anchor::TopCentre);
    c.text_vertical(16, TOP + l.plot_h / 2, &p.y.label, Size::Normal, BLACK);
    for series in &p.series {
        let dash = if series.dashed { 6.0 } else { 0.0 };
        for run in l.runs(series) {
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
    for (k, series) in p.series.iter().enumerate() {
        let (x, y) = (l.legend_x(), TOP + 8 + 20 * k as i32);
        c.line(
            (x as f64, y as f64),
            ((x + 28) as f64, y as f64),
            2.0,
            series.colour,
            if series.dashed { 6.0 } else { 0.0 },
        );
        c.text(x + 36, y, &series.label, Size::Normal, BLACK, Anchor::MiddleLeft);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot() -> Plot {
        Plot {
            title: "load-area curves".into(),
            x: Axis { label: "mean pressure (Pa)".into(), unit: Some("Pa".into()), log: true, range: None },
            y: Axis { label: "fraction".into(), unit: None, log: true, range: None },
            series: vec![
                Series {
                    label: "a <1>".into(),
                    points: vec![(1e7, 0.004), (1e8, 0.04), (1e9, 0.35)],
                    colour: palette(0),
                    dashed: false,
                    markers: true,
                },
                Series {
                    label: "plastic".into(),
                    points: vec![(1e7, 0.0), (1e8, 0.8), (1e9, 0.9)],
                    colour: palette(0),
                    dashed: true,
                    markers: false,
                },
            ],
        }
    }

    #[test]
    fn svg_has_axes_ticks_lines_and_escaped_labels() {
        let s = to_svg(&plot());
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        for t in ["10 MPa", "100 MPa", "1 GPa", "mean pressure (Pa)", "a &lt;1&gt;", "stroke-dasharray"] {
            assert!(s.contains(t), "{t} missing");
        }
        // The zero plastic fraction is off a log axis: its line has 2 points.
        assert_eq!(s.matches("<polyline").count(), 2);
    }

    #[test]
    fn png_canvas_draws_the_series_colour() {
        let c = to_canvas(&plot());
        assert_eq!(c.image.height(), HEIGHT as u32);
        assert!(c.image.width() as i32 >= LEFT + PLOT_WIDTH + Size::Normal.width("plastic"));
        let n = c.image.pixels().filter(|p| p.0 == palette(0)).count();
        assert!(n > 200, "{n}");
    }
}
