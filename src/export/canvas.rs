//! An RGB raster to draw pictures on: rectangles, lines, text. Text uses
//! the bitmap fonts compiled into the binary (embedded-graphics, ISO 8859-1,
//! so `µ` prints), so nothing is read from the system at run time.

use embedded_graphics::mono_font::iso_8859_1::{FONT_6X13, FONT_7X14, FONT_9X15, FONT_9X15_BOLD};
use embedded_graphics::mono_font::{MonoFont, MonoTextStyle};
use embedded_graphics::pixelcolor::Rgb888;
use embedded_graphics::prelude::*;
use embedded_graphics::text::{Baseline, Text};
use image::{Rgb, RgbImage};

/// A colour.
pub type Colour = [u8; 3];

/// White.
pub const WHITE: Colour = [255, 255, 255];
/// Black.
pub const BLACK: Colour = [0, 0, 0];
/// Grey for undefined values.
pub const GREY: Colour = [150, 150, 150];

/// Text sizes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// 6 x 13 px.
    Small,
    /// 7 x 14 px.
    Normal,
    /// 9 x 15 px.
    Large,
    /// 9 x 15 px, bold.
    Title,
}

impl Size {
    fn font(self) -> &'static MonoFont<'static> {
        match self {
            Size::Small => &FONT_6X13,
            Size::Normal => &FONT_7X14,
            Size::Large => &FONT_9X15,
            Size::Title => &FONT_9X15_BOLD,
        }
    }

    /// Height of a line (px).
    pub fn height(self) -> i32 {
        self.font().character_size.height as i32
    }

    /// Width of `text` (px).
    pub fn width(self, text: &str) -> i32 {
        let f = self.font();
        let advance = (f.character_size.width + f.character_spacing) as usize;
        i32::try_from(text.chars().count().saturating_mul(advance)).unwrap_or(i32::MAX)
    }
}

/// Where `(x, y)` is on the text.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// Top left corner.
    TopLeft,
    /// Middle of the top edge.
    TopCentre,
    /// Top right corner.
    TopRight,
    /// Middle of the left edge.
    MiddleLeft,
    /// Middle of the right edge.
    MiddleRight,
}

/// An RGB picture.
pub struct Canvas {
    /// The pixels.
    pub image: RgbImage,
}

impl Canvas {
    /// A `width x height` canvas filled with white.
    pub fn new(width: u32, height: u32) -> Self {
        Canvas { image: RgbImage::from_pixel(width.max(1), height.max(1), Rgb(WHITE)) }
    }

    /// Sets one pixel (clipped to the canvas).
    pub fn set(&mut self, x: i32, y: i32, c: Colour) {
        if x >= 0 && y >= 0 && (x as u32) < self.image.width() && (y as u32) < self.image.height() {
            self.image.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    /// Fills the rectangle `[x, x + w) x [y, y + h)`.
    pub fn fill(&mut self, x: i32, y: i32, w: i32, h: i32, c: Colour) {
        for j in y.max(0)..(y + h).min(self.image.height() as i32) {
            for i in x.max(0)..(x + w).min(self.image.width() as i32) {
                self.image.put_pixel(i as u32, j as u32, Rgb(c));
            }
        }
    }

    /// Outlines the rectangle `[x, x + w) x [y, y + h)`, one pixel wide.
    pub fn frame(&mut self, x: i32, y: i32, w: i32, h: i32, c: Colour) {
        self.fill(x, y, w, 1, c);
        self.fill(x, y + h - 1, w, 1, c);
        self.fill(x, y, 1, h, c);
        self.fill(x + w - 1, y, 1, h, c);
    }

    /// A line from `(x0, y0)` to `(x1, y1)`, `width` px wide; dashed when
    /// `dash > 0` (dash and gap of `dash` px).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), width: f64, c: Colour, dash: f64) {
        let length = (x1 - x0).hypot(y1 - y0);
        let steps = (length * 2.0).ceil().max(1.0) as usize;
        let r = (width / 2.0).max(0.5);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            if dash > 0.0 && ((t * length / dash) as usize) % 2 == 1 {
                continue;
            }
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            let (lo_x, hi_x) = ((x - r).round() as i32, (x + r).round() as i32);
            let (lo_y, hi_y) = ((y - r).round() as i32, (y + r).round() as i32);
            for j in lo_y..=hi_y {
                for i in lo_x..=hi_x {
                    if (i as f64 - x).hypot(j as f64 - y) <= r {
                        self.set(i, j, c);
                    }
                }
            }
        }
    }

    /// Draws `text` with its `anchor` at `(x, y)`.
    pub fn text(&mut self, x: i32, y: i32, text: &str, size: Size, c: Colour, anchor: Anchor) {
        let (w, h) = (size.width(text), size.height());
        let (x, y) = match anchor {
            Anchor::TopLeft => (x, y),
            Anchor::TopCentre => (x - w / 2, y),
            Anchor::TopRight => (x - w, y),
            Anchor::MiddleLeft => (x, y - h / 2),
            Anchor::MiddleRight => (x - w, y - h / 2),
        };
        let style = MonoTextStyle::new(size.font(), Rgb888::new(c[0], c[1], c[2]));
        let _ = Text::with_baseline(text, Point::new(x, y), style, Baseline::Top).draw(self);
    }

    /// Draws `text` turned 90 degrees counter-clockwise, centred on `(x, y)`.
    pub fn text_vertical(&mut self, x: i32, y: i32, text: &str, size: Size, c: Colour) {
        let (w, h) = (size.width(text), size.height());
        let mut scratch = Canvas::new(w as u32, h as u32);
        scratch.text(0, 0, text, size, BLACK, Anchor::TopLeft);
        for (i, j, p) in scratch.image.enumerate_pixels() {
            if p.0 != WHITE {
                // (i, j) -> (j, w - 1 - i): counter-clockwise.
                self.set(x - h / 2 + j as i32, y + w / 2 - 1 - i as i32, c);
            }
        }
    }

    /// Encodes the canvas as PNG.
    pub fn png(&self) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        self.image.write_to(&mut out, image::ImageFormat::Png).expect("PNG encoding into memory");
        out.into_inner()
    }
}

impl OriginDimensions for Canvas {
    fn size(&self) -> embedded_graphics::geometry::Size {
        embedded_graphics::geometry::Size::new(self.image.width(), self.image.height())
    }
}

impl DrawTarget for Canvas {
    type Color = Rgb888;
    type Error = std::convert::Infallible;

    fn draw_iter<I: IntoIterator<Item = Pixel<Rgb888>>>(&mut self, pixels: I) -> Result<(), Self::Error> {
        for Pixel(p, c) in pixels {
            self.set(p.x, p.y, [c.r(), c.g(), c.b()]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_with_the_embedded_font() {
        let mut c = Canvas::new(80, 20);
        c.text(2, 2, "10 µm", Size::Normal, BLACK, Anchor::TopLeft);
        let dark = c.image.pixels().filter(|p| p.0 == BLACK).count();
        assert!(dark > 20, "{dark} dark pixels");
        assert_eq!(Size::Normal.width("10 µm"), 5 * 7);
    }

    #[test]
    fn vertical_text_fits_in_its_rotated_box() {
        let mut c = Canvas::new(40, 100);
        c.text_vertical(20, 50, "area", Size::Normal, BLACK);
        let ys: Vec<u32> = c.image.enumerate_pixels().filter(|p| p.2.0 == BLACK).map(|p| p.1).collect();
        assert!(!ys.is_empty());
        let span = ys.iter().max().unwrap() - ys.iter().min().unwrap();
        assert!(span > 20 && span <= 28, "{span}");
    }

    #[test]
    fn png_encodes_and_decodes() {
        let mut c = Canvas::new(10, 7);
        c.fill(2, 2, 3, 3, [10, 20, 30]);
        let img = image::load_from_memory(&c.png()).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (10, 7));
        assert_eq!(img.get_pixel(3, 3).0, [10, 20, 30]);
    }
}
