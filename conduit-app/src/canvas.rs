//! The bitmap every picture is drawn on: plotters' PNG backend with its text drawn by this module.
//!
//! plotters 0.3.7 places each glyph of a text at its pen position without the glyph's left side
//! bearing (`ab_glyph.rs`, `draw`), so narrow glyphs sit too far left and the text shows gaps
//! ("1e- 5", "ste pping"). [`Canvas`] wraps [`BitMapBackend`] and lays the glyphs out itself with
//! `ab_glyph` (pen position plus bearing, kerning, baseline at the font's ascent); every other
//! drawing call goes to the bitmap backend unchanged.

use std::path::Path;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters::backend::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};

/// DejaVu Sans Mono (Bitstream Vera licence, `assets/DejaVuSansMono.LICENSE`): a bundled font
/// needs nothing from the system.
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSansMono.ttf");

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT_BYTES).expect("the bundled font is a valid TrueType file")
}

/// Width, height and the ascent (pixels) of `text` at `size` pixels.
fn layout(font: &FontRef<'static>, size: f64, text: &str) -> (f32, f32, f32) {
    let scaled = font.as_scaled(PxScale::from(size as f32));
    let mut width = 0.0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            width += scaled.kern(p, id);
        }
        width += scaled.h_advance(id);
        prev = Some(id);
    }
    (width, scaled.ascent() - scaled.descent(), scaled.ascent())
}

/// A PNG bitmap (plotters' [`BitMapBackend`]) that draws text with correct glyph spacing.
pub struct Canvas<'a> {
    bitmap: BitMapBackend<'a>,
    font: FontRef<'static>,
}

impl<'a> Canvas<'a> {
    /// A `width` x `height` pixel PNG to be written to `path` on `present`.
    pub fn new(path: &'a Path, size: (u32, u32)) -> Self {
        Self {
            bitmap: BitMapBackend::new(path, size),
            font: font(),
        }
    }
}

type Failure = DrawingErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

impl DrawingBackend for Canvas<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.bitmap.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), Failure> {
        self.bitmap.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), Failure> {
        self.bitmap.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Result<(), Failure> {
        self.bitmap.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), Failure> {
        self.bitmap.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), Failure> {
        self.bitmap.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), Failure> {
        self.bitmap.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), Failure> {
        self.bitmap.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), Failure> {
        self.bitmap.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), Failure> {
        self.bitmap.blit_bitmap(pos, (iw, ih), src)
    }

    fn estimate_text_size<TStyle: BackendTextStyle>(
        &self,
        text: &str,
        style: &TStyle,
    ) -> Result<(u32, u32), Failure> {
        let (w, h, _) = layout(&self.font, style.size(), text);
        Ok((w.ceil() as u32, h.ceil() as u32))
    }

    fn draw_text<TStyle: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &TStyle,
        pos: BackendCoord,
    ) -> Result<(), Failure> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size();
        let (width, height, ascent) = layout(&self.font, size, text);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Right => -width,
            HPos::Center => -width / 2.0,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let transform = style.transform();
        let (w, h) = self.get_size();
        let scaled = self.font.as_scaled(PxScale::from(size as f32));
        let mut pen = 0.0f32;
        let mut prev = None;
        let mut pixels = Vec::new();
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = prev {
                pen += scaled.kern(p, id);
            }
            prev = Some(id);
            let glyph = id.with_scale_and_position(scaled.scale(), point(pen + dx, ascent + dy));
            if let Some(outline) = self.font.outline_glyph(glyph) {
                // The glyph's pixels are relative to its own box, which starts at the pen
                // position plus the left side bearing.
                let bounds = outline.px_bounds();
                outline.draw(|x, y, coverage| {
                    pixels.push((
                        bounds.min.x as i32 + x as i32,
                        bounds.min.y as i32 + y as i32,
                        coverage,
                    ));
                });
            }
            pen += scaled.h_advance(id);
        }
        for (x, y, coverage) in pixels {
            let (x, y) = transform.transform(x, y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h && coverage > 0.0 {
                self.bitmap.draw_pixel(
                    (x, y),
                    BackendColor {
                        alpha: color.alpha * f64::from(coverage.min(1.0)),
                        rgb: color.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }
}

/// Registers the bundled font under plotters' family name "sans-serif", so that plotters' own
/// layout code (legend boxes, label areas) finds a font.
pub fn register_font() {
    use std::sync::Once;
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bundled file is a valid TrueType font; were it not, text would be left out.
        let _ = plotters::style::register_font(
            "sans-serif",
            plotters::style::FontStyle::Normal,
            FONT_BYTES,
        );
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every glyph of a monospaced text advances by the same width, so "1e-5" is four advances
    /// wide, and the hyphen's ink lies inside its own cell (the defect drew it at the cell's left
    /// edge, leaving a gap after it).
    #[test]
    fn text_layout_uses_the_advance_and_the_bearing() {
        let f = font();
        let (w4, h, ascent) = layout(&f, 20.0, "1e-5");
        let (w1, _, _) = layout(&f, 20.0, "1");
        assert!((w4 - 4.0 * w1).abs() < 1e-3, "{w4} {w1}");
        assert!(h > 15.0 && h < 30.0 && ascent > 0.0 && ascent < h);
        let scaled = f.as_scaled(PxScale::from(20.0));
        let id = scaled.glyph_id('-');
        let outline = f
            .outline_glyph(id.with_scale_and_position(scaled.scale(), point(0.0, ascent)))
            .expect("a hyphen has an outline");
        let b = outline.px_bounds();
        assert!(b.min.x > 0.5, "the hyphen starts inside its cell: {b:?}");
        assert!(b.max.x <= w1 + 0.5, "{b:?}");
    }
}
