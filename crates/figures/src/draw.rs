//! What every figure shares: the bundled fonts and text, ticks, keys (colour bars and legends)
//! and the PNG encoding of a figure drawn with plotters into an RGB buffer.

use std::error::Error;
use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::colormap::{Colormap, MISSING, Rgb};
use crate::error::FigureError;

/// The whole figure, in pixels from its top-left corner.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// The outcome of drawing; plotters' errors are reported as [`FigureError::Draw`].
pub(crate) type Drawn = Result<(), Box<dyn Error>>;
/// A rectangle of pixels: left, top, width, height.
pub(crate) type Rect = (i32, i32, i32, i32);

/// Empty border around the whole figure.
pub(crate) const MARGIN: i32 = 18;
/// Gap between tick labels and an axis label, or between a plot and its key.
pub(crate) const GAP: i32 = 12;
/// Room for a horizontal axis label, or (rotated) a vertical one.
pub(crate) const LABEL_ROOM: i32 = 36;
/// Room for a row of tick marks and their labels under a plot.
pub(crate) const X_TICK_ROOM: i32 = 28;
/// Colour of frames, tick marks and text.
pub(crate) const AXIS: Rgb = Rgb(30, 30, 30);
/// Opacity of the interval band in line plots and their legend swatches.
pub(crate) const BAND_ALPHA: f64 = 0.22;

/// A text style of the bundled DejaVu Sans: size in pixels (ascent to descent), bold or not.
pub(crate) struct Style(f32, bool);
pub(crate) const TITLE: Style = Style(24.0, true);
pub(crate) const SUBTITLE: Style = Style(19.0, false);
pub(crate) const LABEL: Style = Style(19.0, false);
pub(crate) const TICK: Style = Style(16.0, false);

/// The bundled fonts, regular and bold.
fn faces() -> &'static [FontRef<'static>; 2] {
    static FACES: OnceLock<[FontRef<'static>; 2]> = OnceLock::new();
    FACES.get_or_init(|| {
        let face = |bytes| FontRef::try_from_slice(bytes).expect("the bundled fonts are valid");
        [
            face(include_bytes!("../fonts/DejaVuSans.ttf")),
            face(include_bytes!("../fonts/DejaVuSans-Bold.ttf")),
        ]
    })
}

/// Which point of a text's box is at its anchor, as shares of its width and height.
pub(crate) type Anchor = (f32, f32);
pub(crate) const TOP: Anchor = (0.5, 0.0);
pub(crate) const TOP_RIGHT: Anchor = (1.0, 0.0);
pub(crate) const LEFT: Anchor = (0.0, 0.5);
pub(crate) const RIGHT: Anchor = (1.0, 0.5);
pub(crate) const CENTER: Anchor = (0.5, 0.5);

/// The glyphs of `s` laid out on one line from pen position 0 (with kerning), and its width.
fn layout(s: &str, style: &Style) -> (Vec<Glyph>, f32) {
    let font = faces()[usize::from(style.1)].as_scaled(PxScale::from(style.0));
    let (mut x, mut previous, mut glyphs) = (0.0, None, Vec::new());
    for c in s.chars() {
        let id = font.glyph_id(c);
        x += previous.map_or(0.0, |p| font.kern(p, id));
        glyphs.push(id.with_scale_and_position(style.0, point(x, font.ascent())));
        x += font.h_advance(id);
        previous = Some(id);
    }
    (glyphs, x)
}

/// The width of `text` in `style`, in pixels.
pub(crate) fn text_width(text: &str, style: &Style) -> i32 {
    layout(text, style).1.ceil() as i32
}

/// Draws `s` with the point of its box given by `anchor` at `at`; `vertical` turns it to
/// read upwards. (Plotters 0.3.7's own `ab_glyph` text drops each glyph's side bearing, which
/// breaks words apart, "ob ject", "12 00", so text is rasterised here.)
pub(crate) fn text(
    area: &Area,
    s: &str,
    style: &Style,
    at: (i32, i32),
    anchor: Anchor,
    vertical: bool,
) -> Drawn {
    let (glyphs, width) = layout(s, style);
    let (dx, dy) = (-width * anchor.0, -style.0 * anchor.1);
    let face = &faces()[usize::from(style.1)];
    let mut drawn = Ok(());
    for outline in glyphs.into_iter().filter_map(|g| face.outline_glyph(g)) {
        let min = outline.px_bounds().min;
        outline.draw(|x, y, coverage| {
            let u = (min.x + x as f32 + dx).round() as i32;
            let w = (min.y + y as f32 + dy).round() as i32;
            let pixel = if vertical {
                (at.0 + w, at.1 - u)
            } else {
                (at.0 + u, at.1 + w)
            };
            if drawn.is_ok() {
                let color = AXIS.rgb().mix(f64::from(coverage.min(1.0)));
                drawn = area.draw_pixel(pixel, &color).map_err(|e| e.to_string());
            }
        });
    }
    Ok(drawn?)
}

/// Draws the title centred over the `width` of the figure, shrunk to fit it.
pub(crate) fn title(area: &Area, s: &str, width: i32) -> Drawn {
    let mut style = TITLE;
    while style.0 > 12.0 && text_width(s, &style) > width - 2 * MARGIN {
        style.0 -= 1.0;
    }
    text(area, s, &style, (width / 2, MARGIN), TOP, false)
}

/// Fills the pixels of `rect` with `color(column, row)` (offsets in the rectangle).
pub(crate) fn fill(area: &Area, (x, y, w, h): Rect, color: impl Fn(i32, i32) -> Rgb) -> Drawn {
    for row in 0..h {
        for col in 0..w {
            area.draw_pixel((x + col, y + row), &color(col, row).rgb())?;
        }
    }
    Ok(())
}

/// Fills the pixels of `rect` (plotters fills from the first corner up to, not including, the
/// second), in `color` at opacity `alpha`.
pub(crate) fn rect(area: &Area, (x, y, w, h): Rect, color: Rgb, alpha: f64) -> Drawn {
    let style = color.rgb().mix(alpha).filled();
    Ok(area.draw(&Rectangle::new([(x, y), (x + w, y + h)], style))?)
}

/// A one-pixel frame just outside the pixels of `rect`.
pub(crate) fn frame(area: &Area, (x, y, w, h): Rect, color: Rgb) -> Drawn {
    Ok(area.draw(&Rectangle::new(
        [(x - 1, y - 1), (x + w, y + h)],
        color.rgb(),
    ))?)
}

/// The point marker used for overlays: a white disc with a dark ring.
pub(crate) fn marker(area: &Area, at: (i32, i32), radius: i32) -> Drawn {
    area.draw(&Circle::new(at, radius + 1, RGBColor(20, 20, 20).filled()))?;
    Ok(area.draw(&Circle::new(at, radius, WHITE.filled()))?)
}

/// About `target` "nice" tick values (1, 2 or 5 times a power of ten apart) in `lo..=hi`,
/// labelled with as many decimals as their spacing needs. Requires finite `lo < hi`.
pub(crate) fn ticks(lo: f64, hi: f64, target: usize) -> Vec<(f64, String)> {
    let raw = (hi - lo) / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].map(|m| m * magnitude);
    let step = step
        .into_iter()
        .find(|&s| s >= raw * 0.999)
        .unwrap_or(step[3]);
    let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
    let label = |v: f64| match v.abs().max(step) {
        m if m >= 1e6 || (step < 1e-4 && m < 1e-3) => format!("{v:.1e}"),
        _ => format!("{v:.decimals$}"),
    };
    let (first, last) = (
        (lo / step - 1e-9).ceil() as i64,
        (hi / step + 1e-9).floor() as i64,
    );
    let value = |k: i64| if k == 0 { 0.0 } else { k as f64 * step };
    let tick = |v: f64| (v, label(v).replace('-', "\u{2212}"));
    (first..=last).map(|k| tick(value(k))).collect()
}

/// Integer ticks for an axis of `n` entries over `length` pixels, about 60 pixels apart.
pub(crate) fn index_ticks(n: usize, length: i32) -> Vec<usize> {
    let target = (length / 60).clamp(1, 10) as usize;
    let step = match ticks(0.0, n.max(2) as f64 - 1.0, target)[..] {
        [(a, _), (b, _), ..] => (b - a).round().max(1.0) as usize,
        _ => 1,
    };
    (0..n).step_by(step).collect()
}

/// What a legend entry's swatch shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Swatch {
    /// A filled box.
    Solid(Rgb),
    /// A box shading from the first colour (left) to the second (right).
    Ramp(Rgb, Rgb),
    /// A line with a point marker over a light band of the same colour.
    LineBand(Rgb),
    /// A point marker as drawn by [`marker`].
    Marker,
    /// Nothing: a text-only entry.
    Empty,
}

/// A colour bar (a colour map over a value range, with its label and, when some value is
/// missing, a "missing" entry) or a legend, drawn right of the plots or, for strips, below.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Key {
    ColorBar(Colormap, (f64, f64), String, bool),
    Legend(Vec<(Swatch, String)>),
}

/// Thickness of a colour bar; size of a legend swatch; height of a legend row; longest bar
/// below the plots.
const BAR: i32 = 22;
const SWATCH: (i32, i32) = (30, 16);
const ROW: i32 = 24;
const BAR_BELOW: i32 = 400;

fn entry_width((_, label): &(Swatch, String)) -> i32 {
    SWATCH.0 + 8 + text_width(label, &TICK)
}

fn missing_entry() -> (Swatch, String) {
    (Swatch::Solid(MISSING), "missing (NaN)".into())
}

impl Key {
    /// The width and height of the key along a plot side of `length` pixels, `below` the
    /// plots or right of them.
    pub fn size(&self, below: bool, length: i32) -> (i32, i32) {
        let entries = match self {
            Key::Legend(entries) => entries,
            Key::ColorBar(_, range, _, missing) => {
                let m = if *missing {
                    entry_width(&missing_entry())
                } else {
                    0
                };
                if below {
                    let m = if *missing { 2 * GAP + m } else { 0 };
                    return (length.min(BAR_BELOW) + m, BAR + X_TICK_ROOM + LABEL_ROOM);
                }
                let ticks = ticks(range.0, range.1, (length / 55).clamp(2, 8) as usize);
                let labels = ticks.iter().map(|t| text_width(&t.1, &TICK)).max();
                let width = BAR + 10 + labels.unwrap_or(0) + GAP + LABEL_ROOM;
                return (width.max(m), length + if *missing { GAP + ROW } else { 0 });
            }
        };
        let widths = entries.iter().map(entry_width);
        let n = entries.len() as i32;
        if below {
            (widths.map(|w| w + 24).sum::<i32>() - 24, ROW)
        } else {
            (widths.max().unwrap_or(0), ROW * n)
        }
    }

    /// Draws the key with its top-left corner at `(x, y)`, as measured by [`Key::size`].
    pub fn draw(&self, area: &Area, (x, y): (i32, i32), below: bool, length: i32) -> Drawn {
        let (colormap, range, label, missing) = match self {
            Key::ColorBar(colormap, range, label, missing) => (colormap, range, label, missing),
            Key::Legend(entries) => {
                let mut at = (x, y);
                for e in entries {
                    entry(area, e, at)?;
                    if below {
                        at.0 += entry_width(e) + 24;
                    } else {
                        at.1 += ROW;
                    }
                }
                return Ok(());
            }
        };
        let len = if below { length.min(BAR_BELOW) } else { length };
        let along = |v: f64| {
            let t = ((v - range.0) / (range.1 - range.0) * f64::from(len)).round() as i32;
            t.min(len - 1)
        };
        let t = |p: i32| (f64::from(p) + 0.5) / f64::from(len);
        let bar = if below {
            (x, y, len, BAR)
        } else {
            (x, y, BAR, len)
        };
        fill(area, bar, |c, r| {
            colormap.at(if below { t(c) } else { 1.0 - t(r) })
        })?;
        frame(area, bar, AXIS)?;
        let mut widest = 0;
        for (v, s) in ticks(range.0, range.1, (len / 55).clamp(2, 8) as usize) {
            let (tick, at, anchor) = if below {
                let tx = x + along(v);
                ([(tx, y + BAR), (tx, y + BAR + 6)], (tx, y + BAR + 9), TOP)
            } else {
                let ty = y + len - 1 - along(v);
                ([(x + BAR, ty), (x + BAR + 6, ty)], (x + BAR + 10, ty), LEFT)
            };
            area.draw(&PathElement::new(tick, AXIS.rgb()))?;
            text(area, &s, &TICK, at, anchor, false)?;
            widest = widest.max(text_width(&s, &TICK));
        }
        let (label_at, missing_at) = if below {
            let at = (x + len / 2, y + BAR + X_TICK_ROOM + 4);
            (at, (x + len + 2 * GAP, y + (BAR - ROW) / 2 + 3))
        } else {
            let at = (x + BAR + 10 + widest + GAP + LABEL_ROOM / 2, y + len / 2);
            (at, (x, y + len + GAP))
        };
        text(
            area,
            label,
            &LABEL,
            label_at,
            if below { TOP } else { CENTER },
            !below,
        )?;
        match missing {
            true => entry(area, &missing_entry(), missing_at),
            false => Ok(()),
        }
    }
}

fn entry(area: &Area, (swatch, label): &(Swatch, String), (x, y): (i32, i32)) -> Drawn {
    let (w, h) = SWATCH;
    let middle = (x + w / 2, y + h / 2);
    match *swatch {
        Swatch::Solid(c) => rect(area, (x, y, w, h), c, 1.0)?,
        Swatch::Ramp(a, b) => fill(area, (x, y, w, h), |c, _| {
            a.lerp(b, (f64::from(c) + 0.5) / f64::from(w))
        })?,
        Swatch::LineBand(c) => {
            rect(area, (x, y, w, h), c, BAND_ALPHA)?;
            area.draw(&PathElement::new(
                [(x, middle.1), (x + w, middle.1)],
                c.rgb().stroke_width(3),
            ))?;
            area.draw(&Circle::new(middle, 4, c.rgb().filled()))?;
        }
        Swatch::Marker => marker(area, middle, 4)?,
        Swatch::Empty => {}
    }
    if let Swatch::Solid(_) | Swatch::Ramp(..) = swatch {
        frame(area, (x + 1, y + 1, w - 2, h - 2), Rgb::grey(90))?;
    }
    text(area, label, &TICK, (x + w + 8, middle.1), LEFT, false)
}

/// Renders a `width × height` figure with `draw` and encodes it as PNG.
pub(crate) fn png(
    size: (i32, i32),
    draw: impl FnOnce(&Area) -> Drawn,
) -> Result<Vec<u8>, FigureError> {
    let (w, h) = (size.0.max(1) as u32, size.1.max(1) as u32);
    let mut pixels = vec![255; w as usize * h as usize * 3];
    let encoded = || -> Result<Vec<u8>, Box<dyn Error>> {
        let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw(&area)?;
        area.present()?;
        drop(area);
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        // fdeflate's PNG-tuned encoder: figures are flat colours, which it packs nearly as
        // well as the default in a fraction of the time.
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder.write_header()?;
        writer.write_image_data(&pixels)?;
        writer.finish()?;
        Ok(bytes)
    };
    encoded().map_err(|e| FigureError::Draw(e.to_string()))
}
