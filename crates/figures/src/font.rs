//! Text rendering with the bundled DejaVu Sans fonts (no system font lookup).
//!
//! The fonts are compiled into the crate with `include_bytes!` from `fonts/` (DejaVu Sans 2.37
//! and DejaVu Sans Bold, Bitstream Vera licence, see `fonts/LICENSE-DejaVu.txt`) and rasterised
//! with the pure-Rust `ab_glyph` crate, so rendering needs no fontconfig or system library.
//! Sizes are `ab_glyph` pixel scales: the height of a line from descender to ascender.

use std::sync::LazyLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};

use crate::canvas::{Canvas, Rgb};

static REGULAR: LazyLock<FontRef<'static>> = LazyLock::new(|| {
    FontRef::try_from_slice(include_bytes!("../fonts/DejaVuSans.ttf"))
        .expect("the bundled DejaVuSans.ttf is a valid font")
});
static BOLD: LazyLock<FontRef<'static>> = LazyLock::new(|| {
    FontRef::try_from_slice(include_bytes!("../fonts/DejaVuSans-Bold.ttf"))
        .expect("the bundled DejaVuSans-Bold.ttf is a valid font")
});

/// Size, weight and colour of a piece of text.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TextStyle {
    pub size: f32,
    pub bold: bool,
    pub color: Rgb,
}

impl TextStyle {
    /// Figure titles.
    pub const TITLE: TextStyle = TextStyle {
        size: 24.0,
        bold: true,
        color: Rgb::BLACK,
    };
    /// Panel subtitles.
    pub const SUBTITLE: TextStyle = TextStyle {
        size: 19.0,
        bold: false,
        color: Rgb::BLACK,
    };
    /// Axis labels.
    pub const LABEL: TextStyle = TextStyle {
        size: 19.0,
        bold: false,
        color: Rgb::BLACK,
    };
    /// Tick labels, legend entries, annotations.
    pub const TICK: TextStyle = TextStyle {
        size: 16.0,
        bold: false,
        color: Rgb(40, 40, 40),
    };

    fn font(&self) -> &'static FontRef<'static> {
        if self.bold { &BOLD } else { &REGULAR }
    }

    /// The width of `text` in pixels.
    pub fn width(&self, text: &str) -> f64 {
        let font = self.font().as_scaled(PxScale::from(self.size));
        let mut width = 0.0;
        let mut previous = None;
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = previous {
                width += font.kern(p, id);
            }
            width += font.h_advance(id);
            previous = Some(id);
        }
        f64::from(width)
    }

    /// The height of a line box (ascender to descender) in pixels.
    pub fn height(&self) -> f64 {
        let font = self.font().as_scaled(PxScale::from(self.size));
        f64::from(font.ascent() - font.descent())
    }

    /// The height of capital letters in pixels, used to centre text vertically.
    fn cap_height(&self) -> f64 {
        let font = self.font();
        let glyph = font.glyph_id('H').with_scale(PxScale::from(self.size));
        font.outline_glyph(glyph)
            .map_or(self.height() * 0.6, |g| f64::from(g.px_bounds().height()))
    }
}

/// Where the anchor point lies on the text, along one direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Align {
    /// Left edge (horizontally) or top of the line box (vertically).
    Start,
    /// Centre of the advance (horizontally) or of the capital letters (vertically).
    Middle,
    /// Right edge (horizontally) or bottom of the line box (vertically).
    End,
}

/// Text orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Orientation {
    Horizontal,
    /// Rotated 90° counter-clockwise: reads from bottom to top, letter tops facing left.
    Vertical,
}

/// Coverage bitmap of one line of text, with its baseline position.
struct Coverage {
    width: usize,
    height: usize,
    baseline: f64,
    alpha: Vec<f32>,
}

const PAD: f32 = 2.0;

fn rasterise(text: &str, style: &TextStyle) -> Coverage {
    let scale = PxScale::from(style.size);
    let font = style.font();
    let scaled = font.as_scaled(scale);
    let baseline = scaled.ascent() + PAD;
    let width = (style.width(text) as f32 + 2.0 * PAD).ceil() as usize;
    let height = (scaled.ascent() - scaled.descent() + 2.0 * PAD).ceil() as usize;
    let mut alpha = vec![0f32; width * height];
    let mut cursor = PAD;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            cursor += scaled.kern(p, id);
        }
        previous = Some(id);
        let glyph = id.with_scale_and_position(scale, point(cursor, baseline));
        cursor += scaled.h_advance(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue;
        };
        let bounds = outline.px_bounds();
        outline.draw(|gx, gy, c| {
            let x = bounds.min.x as i64 + i64::from(gx);
            let y = bounds.min.y as i64 + i64::from(gy);
            if x >= 0 && y >= 0 && (x as usize) < width && (y as usize) < height {
                let a = &mut alpha[y as usize * width + x as usize];
                *a = (*a + c).min(1.0);
            }
        });
    }
    Coverage {
        width,
        height,
        baseline: f64::from(baseline),
        alpha,
    }
}

/// Draws one line of `text` so that the point `at` is at the given alignment of the text
/// (in the text's own frame, before rotation).
pub(crate) fn draw_text(
    canvas: &mut Canvas,
    text: &str,
    style: &TextStyle,
    at: (f64, f64),
    (h_align, v_align): (Align, Align),
    orientation: Orientation,
) {
    if text.is_empty() {
        return;
    }
    let cov = rasterise(text, style);
    let pad = f64::from(PAD);
    // The anchor in bitmap coordinates.
    let ax = match h_align {
        Align::Start => pad,
        Align::Middle => pad + style.width(text) / 2.0,
        Align::End => pad + style.width(text),
    };
    let ay = match v_align {
        Align::Start => pad,
        Align::Middle => cov.baseline - style.cap_height() / 2.0,
        Align::End => pad + style.height(),
    };
    for by in 0..cov.height {
        for bx in 0..cov.width {
            let a = cov.alpha[by * cov.width + bx];
            if a <= 0.0 {
                continue;
            }
            let (dx, dy) = (bx as f64 - ax, by as f64 - ay);
            let (x, y) = match orientation {
                Orientation::Horizontal => (at.0 + dx, at.1 + dy),
                Orientation::Vertical => (at.0 + dy, at.1 - dx - 1.0),
            };
            canvas.blend(
                x.round() as i64,
                y.round() as i64,
                style.color,
                f64::from(a),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ink_bounds(c: &Canvas) -> Option<(i64, i64, i64, i64)> {
        let mut b: Option<(i64, i64, i64, i64)> = None;
        for y in 0..i64::from(c.height()) {
            for x in 0..i64::from(c.width()) {
                if c.get(x, y) != Some(Rgb::WHITE) {
                    b = Some(b.map_or((x, y, x, y), |(x0, y0, x1, y1)| {
                        (x0.min(x), y0.min(y), x1.max(x), y1.max(y))
                    }));
                }
            }
        }
        b
    }

    #[test]
    fn fonts_load_and_measure() {
        let s = TextStyle::LABEL;
        assert!(s.width("entry j") > 40.0);
        assert!(s.width("WW") > s.width("ii"));
        assert!(s.height() > 15.0);
        assert!(TextStyle { bold: true, ..s }.width("entry") > s.width("entry"));
    }

    #[test]
    fn text_is_placed_at_its_anchor() {
        let style = TextStyle::LABEL;
        let mut c = Canvas::new(300, 100, Rgb::WHITE);
        draw_text(
            &mut c,
            "Hello",
            &style,
            (150.0, 50.0),
            (Align::Middle, Align::Middle),
            Orientation::Horizontal,
        );
        let (x0, y0, x1, y1) = ink_bounds(&c).expect("text drawn");
        assert!(((x0 + x1) as f64 / 2.0 - 150.0).abs() < 3.0);
        assert!(((y0 + y1) as f64 / 2.0 - 50.0).abs() < 3.0);
    }

    #[test]
    fn vertical_text_is_taller_than_wide() {
        let style = TextStyle::LABEL;
        let mut c = Canvas::new(100, 300, Rgb::WHITE);
        draw_text(
            &mut c,
            "entry i",
            &style,
            (50.0, 150.0),
            (Align::Middle, Align::Start),
            Orientation::Vertical,
        );
        let (x0, y0, x1, y1) = ink_bounds(&c).expect("text drawn");
        assert!(y1 - y0 > 2 * (x1 - x0));
        assert!(((y0 + y1) as f64 / 2.0 - 150.0).abs() < 3.0);
        assert!(
            x0 >= 50,
            "letter tops start at the anchor and extend to the right"
        );
    }
}
