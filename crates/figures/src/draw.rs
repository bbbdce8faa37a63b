//! What every figure shares: the bundled fonts, text styles, tick choice, keys (colour bars and
//! legends) and the atomic PNG writer. Figures are drawn with plotters into an RGB buffer.

use std::error::Error;
use std::io::Write;
use std::path::Path;
use std::sync::{Once, OnceLock};

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};
use plotters::style::{FontStyle, register_font};

use crate::colormap::{Colormap, MISSING, Rgb};
use crate::error::FigureError;

/// The whole figure, in pixels from its top-left corner.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
/// The outcome of drawing; plotters' errors are reported as [`FigureError::Draw`].
pub(crate) type Drawn = Result<(), Box<dyn Error>>;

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
/// Colour of grid lines.
pub(crate) const GRID: Rgb = Rgb(228, 228, 228);
/// Opacity of the interval band in line plots and their legend swatches.
pub(crate) const BAND_ALPHA: f64 = 0.22;

/// A text style of the bundled DejaVu Sans: size in pixels (ascent to descent), bold or not.
pub(crate) struct Style(f32, bool);
pub(crate) const TITLE: Style = Style(24.0, true);
pub(crate) const SUBTITLE: Style = Style(19.0, false);
pub(crate) const LABEL: Style = Style(19.0, false);
pub(crate) const TICK: Style = Style(16.0, false);

const REGULAR: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
const BOLD: &[u8] = include_bytes!("../fonts/DejaVuSans-Bold.ttf");

/// The bundled fonts, regular and bold.
fn faces() -> &'static [FontRef<'static>; 2] {
    static FACES: OnceLock<[FontRef<'static>; 2]> = OnceLock::new();
    FACES.get_or_init(|| {
        let face = |bytes| FontRef::try_from_slice(bytes).expect("the bundled fonts are valid");
        [face(REGULAR), face(BOLD)]
    })
}

/// The style of plotters' tick labels: [`TICK`] in the bundled font, registered with plotters'
/// `ab_glyph` text. Plotters lays its labels out (empty here, see [`axes`]) with a registered
/// font, or fails with "font unavailable"; no system font is looked up.
fn tick_font() -> TextStyle<'static> {
    static REGISTERED: Once = Once::new();
    // Valid fonts (see `faces`), so registering cannot fail.
    REGISTERED.call_once(|| drop(register_font("sans-serif", FontStyle::Normal, REGULAR)));
    FontDesc::new(FontFamily::SansSerif, f64::from(TICK.0), FontStyle::Normal).color(&AXIS.rgb())
}

/// Which point of a text's box is at its anchor.
pub(crate) type Anchor = (HPos, VPos);
pub(crate) const TOP: Anchor = (HPos::Center, VPos::Top);
pub(crate) const TOP_RIGHT: Anchor = (HPos::Right, VPos::Top);
pub(crate) const LEFT: Anchor = (HPos::Left, VPos::Center);
pub(crate) const RIGHT: Anchor = (HPos::Right, VPos::Center);
pub(crate) const CENTER: Anchor = (HPos::Center, VPos::Center);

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

/// Draws `s` with the point of its box given by `h` and `v` at `at`; `vertical` turns it to
/// read upwards. (Plotters 0.3.7's own `ab_glyph` text drops each glyph's side bearing, which
/// breaks words apart, "ob ject", "12 00", so all text is rasterised here.)
pub(crate) fn text(
    area: &Area,
    s: &str,
    style: &Style,
    at: (i32, i32),
    (h, v): Anchor,
    vertical: bool,
) -> Drawn {
    let (glyphs, width) = layout(s, style);
    let dx = match h {
        HPos::Left => 0.0,
        HPos::Center => -width / 2.0,
        HPos::Right => -width,
    };
    let dy = match v {
        VPos::Top => 0.0,
        VPos::Center => -style.0 / 2.0,
        VPos::Bottom => -style.0,
    };
    let face = &faces()[usize::from(style.1)];
    let mut drawn = Ok(());
    for outline in glyphs.into_iter().filter_map(|g| face.outline_glyph(g)) {
        let min = outline.px_bounds().min;
        outline.draw(|x, y, coverage| {
            let (u, w) = (
                (min.x + x as f32 + dx).round() as i32,
                (min.y + y as f32 + dy).round() as i32,
            );
            let pixel = if vertical {
                (at.0 + w, at.1 - u)
            } else {
                (at.0 + u, at.1 + w)
            };
            let color = AXIS.rgb().mix(f64::from(coverage.min(1.0)));
            if drawn.is_ok() {
                drawn = area.draw_pixel(pixel, &color).map_err(|e| e.to_string());
            }
        });
    }
    Ok(drawn?)
}

/// Room above the plots for a title.
pub(crate) const TITLE_ROOM: i32 = 40;

/// Draws the title centred over the `width` of the figure, shrunk to fit it.
pub(crate) fn title(area: &Area, s: &str, width: i32) -> Drawn {
    let mut style = TITLE;
    while style.0 > 12.0 && text_width(s, &style) > width - 2 * MARGIN {
        style.0 -= 1.0;
    }
    text(area, s, &style, (width / 2, MARGIN), TOP, false)
}

/// Fills the `w × h` pixels at `(x, y)` with `color(column, row)` (offsets in the block).
pub(crate) fn fill(
    area: &Area,
    (x, y, w, h): (i32, i32, i32, i32),
    color: impl Fn(i32, i32) -> Rgb,
) -> Drawn {
    for row in 0..h {
        for col in 0..w {
            area.draw_pixel((x + col, y + row), &color(col, row).rgb())?;
        }
    }
    Ok(())
}

/// Fills the `w × h` pixels at `(x, y)` with `color`.
pub(crate) fn fill_rect(area: &Area, (x, y, w, h): (i32, i32, i32, i32), color: Rgb) -> Drawn {
    // Plotters fills a rectangle's pixels from its first corner up to, not including, the second.
    area.draw(&Rectangle::new(
        [(x, y), (x + w, y + h)],
        color.rgb().filled(),
    ))?;
    Ok(())
}

/// A one-pixel frame just outside the `w × h` pixels at `(x, y)`.
pub(crate) fn frame(area: &Area, (x, y, w, h): (i32, i32, i32, i32), color: Rgb) -> Drawn {
    area.draw(&Rectangle::new(
        [(x - 1, y - 1), (x + w, y + h)],
        color.rgb().stroke_width(1),
    ))?;
    Ok(())
}

/// The point marker used for overlays: a white disc with a dark ring.
pub(crate) fn marker(area: &Area, at: (i32, i32), radius: i32) -> Drawn {
    area.draw(&Circle::new(at, radius + 1, RGBColor(20, 20, 20).filled()))?;
    area.draw(&Circle::new(at, radius, WHITE.filled()))?;
    Ok(())
}

/// About `target` "nice" tick values (1, 2 or 5 times a power of ten apart) within `lo..=hi`,
/// with their labels. Requires finite `lo < hi`.
pub(crate) fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<(f64, String)> {
    let raw = (hi - lo) / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * magnitude)
        .find(|&s| s >= raw * 0.999)
        .unwrap_or(10.0 * magnitude);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = if k == 0 { 0.0 } else { k as f64 * step };
            (v, format_tick(v, step))
        })
        .collect()
}

/// `value` with as many decimals as the tick spacing `step` needs, minus as a true minus sign.
fn format_tick(value: f64, step: f64) -> String {
    let magnitude = value.abs().max(step);
    let text = if magnitude >= 1e6 || (step < 1e-4 && magnitude < 1e-3) {
        format!("{value:.1e}")
    } else {
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        format!("{value:.decimals$}")
    };
    text.replace('-', "\u{2212}")
}

/// Integer ticks for an axis of `n` entries over `length` pixels, about 60 pixels apart.
pub(crate) fn index_ticks(n: usize, length: i32) -> Vec<usize> {
    if n <= 1 {
        return vec![0];
    }
    let target = (length / 60).clamp(1, 10) as usize;
    let step = nice_ticks(0.0, (n - 1) as f64, target);
    let step = step
        .get(1)
        .map_or(1.0, |t| t.0 - step[0].0)
        .round()
        .max(1.0) as usize;
    (0..n).step_by(step).collect()
}

/// `(lo, hi)` itself when `lo < hi`; otherwise a range centred on `lo`, half as wide as `|lo|`
/// on each side (or ±0.5 around zero), so a constant still gets an axis.
pub(crate) fn widen_degenerate(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        return (lo, hi);
    }
    let half = if lo == 0.0 { 0.5 } else { lo.abs() * 0.5 };
    (lo - half, lo + half)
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

/// A colour bar or a legend, drawn right of the plots or, for strips, below them.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Key {
    ColorBar {
        colormap: Colormap,
        range: (f64, f64),
        label: String,
        missing: bool,
    },
    Legend(Vec<(Swatch, String)>),
}

/// Thickness of a colour bar; size of a legend swatch; height of a legend row.
const BAR: i32 = 22;
const SWATCH: (i32, i32) = (30, 16);
const ROW: i32 = 24;

fn entry_width((_, label): &(Swatch, String)) -> i32 {
    SWATCH.0 + 8 + text_width(label, &TICK)
}

fn missing_entry() -> (Swatch, String) {
    (Swatch::Solid(MISSING), "missing (NaN)".into())
}

impl Key {
    fn ticks(range: (f64, f64), length: i32) -> Vec<(f64, String)> {
        nice_ticks(range.0, range.1, (length / 55).clamp(2, 8) as usize)
    }

    /// The width and height of the key along a plot side of `length` pixels, `below` the
    /// plots or right of them.
    pub fn size(&self, below: bool, length: i32) -> (i32, i32) {
        match (self, below) {
            (Key::ColorBar { range, missing, .. }, false) => {
                let labels = Self::ticks(*range, length)
                    .iter()
                    .map(|t| text_width(&t.1, &TICK))
                    .max()
                    .unwrap_or(0);
                let width = BAR + 10 + labels + GAP + LABEL_ROOM;
                let missing = if *missing {
                    (entry_width(&missing_entry()), GAP + ROW)
                } else {
                    (0, 0)
                };
                (width.max(missing.0), length + missing.1)
            }
            (Key::ColorBar { missing, .. }, true) => {
                let missing = if *missing {
                    2 * GAP + entry_width(&missing_entry())
                } else {
                    0
                };
                (length.min(400) + missing, BAR + X_TICK_ROOM + LABEL_ROOM)
            }
            (Key::Legend(entries), false) => (
                entries.iter().map(entry_width).max().unwrap_or(0),
                ROW * entries.len() as i32,
            ),
            (Key::Legend(entries), true) => (
                entries.iter().map(|e| entry_width(e) + 3 * 8).sum::<i32>() - 24,
                ROW,
            ),
        }
    }

    /// Draws the key with its top-left corner at `(x, y)`, as measured by [`Key::size`].
    pub fn draw(&self, area: &Area, (x, y): (i32, i32), below: bool, length: i32) -> Drawn {
        let (colormap, range, label, missing) = match self {
            Key::ColorBar {
                colormap,
                range,
                label,
                missing,
            } => (colormap, range, label, missing),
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
        let len = if below { length.min(400) } else { length };
        let ticks = Self::ticks(*range, len);
        let t = |v: f64| ((v - range.0) / (range.1 - range.0) * f64::from(len)).round() as i32;
        if below {
            fill(area, (x, y, len, BAR), |c, _| {
                colormap.at((f64::from(c) + 0.5) / f64::from(len))
            })?;
            frame(area, (x, y, len, BAR), AXIS)?;
            for (v, s) in &ticks {
                let tx = x + t(*v).min(len - 1);
                area.draw(&PathElement::new(
                    [(tx, y + BAR), (tx, y + BAR + 6)],
                    AXIS.rgb(),
                ))?;
                text(area, s, &TICK, (tx, y + BAR + 9), TOP, false)?;
            }
            text(
                area,
                label,
                &LABEL,
                (x + len / 2, y + BAR + X_TICK_ROOM + 4),
                TOP,
                false,
            )?;
            if *missing {
                entry(
                    area,
                    &missing_entry(),
                    (x + len + 2 * GAP, y + (BAR - ROW) / 2 + 3),
                )?;
            }
        } else {
            fill(area, (x, y, BAR, len), |_, r| {
                colormap.at(1.0 - (f64::from(r) + 0.5) / f64::from(len))
            })?;
            frame(area, (x, y, BAR, len), AXIS)?;
            let mut right = 0;
            for (v, s) in &ticks {
                let ty = y + len - 1 - t(*v).min(len - 1);
                area.draw(&PathElement::new(
                    [(x + BAR, ty), (x + BAR + 6, ty)],
                    AXIS.rgb(),
                ))?;
                text(area, s, &TICK, (x + BAR + 10, ty), LEFT, false)?;
                right = right.max(text_width(s, &TICK));
            }
            let label_x = x + BAR + 10 + right + GAP + LABEL_ROOM / 2;
            text(area, label, &LABEL, (label_x, y + len / 2), CENTER, true)?;
            if *missing {
                entry(area, &missing_entry(), (x, y + len + GAP))?;
            }
        }
        Ok(())
    }
}

fn entry(area: &Area, (swatch, label): &(Swatch, String), (x, y): (i32, i32)) -> Drawn {
    let (w, h) = SWATCH;
    let outline = |area: &Area| frame(area, (x + 1, y + 1, w - 2, h - 2), Rgb::grey(90));
    let middle = (x + w / 2, y + h / 2);
    match *swatch {
        Swatch::Solid(c) => fill_rect(area, (x, y, w, h), c).and_then(|()| outline(area))?,
        Swatch::Ramp(a, b) => fill(area, (x, y, w, h), |c, _| {
            a.lerp(b, (f64::from(c) + 0.5) / f64::from(w))
        })
        .and_then(|()| outline(area))?,
        Swatch::LineBand(c) => {
            area.draw(&Rectangle::new(
                [(x, y), (x + w, y + h)],
                c.rgb().mix(BAND_ALPHA).filled(),
            ))?;
            area.draw(&PathElement::new(
                [(x, middle.1), (x + w, middle.1)],
                c.rgb().stroke_width(3),
            ))?;
            area.draw(&Circle::new(middle, 4, c.rgb().filled()))?;
        }
        Swatch::Marker => marker(area, middle, 4)?,
        Swatch::Empty => {}
    }
    text(area, label, &TICK, (x + w + 8, middle.1), LEFT, false)
}

/// A linear axis over `range` (backwards when `range.0 > range.1`) ticked at `ticks`, for
/// plotters' charts.
#[derive(Clone)]
pub(crate) struct Axis {
    pub range: (f64, f64),
    pub ticks: Vec<(f64, String)>,
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range.0..self.range.1).map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.iter().map(|t| t.0).collect()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// A plot area in data coordinates.
pub(crate) type Plot<'a> = DrawingArea<BitMapBackend<'a>, Cartesian2d<Axis, Axis>>;

/// Draws plotters axes for the `w × h` plot at `(x, y)` (tick marks, grid lines across the plot
/// when `grid`) with the tick labels `y_room` pixels left of it and below it, and returns the
/// plot in data coordinates. Frame and data are the caller's.
pub(crate) fn axes<'a>(
    area: &Area<'a>,
    (x, y, w, h): (i32, i32, i32, i32),
    y_room: i32,
    (x_axis, y_axis): (Axis, Axis),
    grid: bool,
) -> Result<Plot<'a>, Box<dyn Error>> {
    let room = area.clone().shrink(
        (x - y_room, y),
        ((w + y_room) as u32, (h + X_TICK_ROOM) as u32),
    );
    let mut chart = ChartBuilder::on(&room)
        .y_label_area_size(y_room)
        .x_label_area_size(X_TICK_ROOM)
        .build_cartesian_2d(x_axis.clone(), y_axis.clone())?;
    let mut mesh = chart.configure_mesh();
    // Labels are drawn below (plotters' text drops glyph bearings); plotters draws the rest.
    let none = |_: &f64| String::new();
    mesh.bold_line_style(GRID.rgb())
        .max_light_lines(0)
        .axis_style(AXIS.rgb())
        .set_all_tick_mark_size(6);
    mesh.label_style(tick_font())
        .x_label_formatter(&none)
        .y_label_formatter(&none);
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw()?;
    let plot = chart.plotting_area().clone();
    for (v, s) in &x_axis.ticks {
        let px = plot.map_coordinate(&(*v, y_axis.range.0)).0;
        text(area, s, &TICK, (px, y + h + 9), TOP, false)?;
    }
    for (v, s) in &y_axis.ticks {
        let py = plot.map_coordinate(&(x_axis.range.0, *v)).1;
        text(area, s, &TICK, (x - 10, py), RIGHT, false)?;
    }
    Ok(plot)
}

/// Draws the axis labels: `x_label` centred on `x_at`, `y_label` reading upwards centred on
/// `y_at`, at the figure's left margin.
pub(crate) fn axis_labels(
    area: &Area,
    (x_label, x_at): (&str, (i32, i32)),
    (y_label, y_at): (&str, i32),
) -> Drawn {
    text(area, x_label, &LABEL, x_at, TOP, false)?;
    text(
        area,
        y_label,
        &LABEL,
        (MARGIN + LABEL_ROOM / 2, y_at),
        CENTER,
        true,
    )
}

/// Renders a `width × height` figure with `draw` and writes it to `path` as PNG: into a
/// temporary file in the same directory, flushed, then renamed over `path`, so a PNG at `path`
/// is always complete. The directory must exist.
pub(crate) fn write_figure(
    path: &Path,
    (width, height): (i32, i32),
    draw: impl FnOnce(&Area) -> Drawn,
) -> Result<(), FigureError> {
    let (w, h) = (width.max(1) as u32, height.max(1) as u32);
    let mut pixels = vec![255; w as usize * h as usize * 3];
    let drawn = {
        let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
        draw(&area).and_then(|()| Ok(area.present()?))
    };
    drawn.map_err(|e| FigureError::Draw {
        path: path.to_owned(),
        detail: e.to_string(),
    })?;
    let encode_error = |source| FigureError::Encode {
        path: path.to_owned(),
        source,
    };
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    // fdeflate's PNG-tuned encoder: figures are flat colours, which it packs nearly as well as
    // the default in a fraction of the time.
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().map_err(encode_error)?;
    writer.write_image_data(&pixels).map_err(encode_error)?;
    writer.finish().map_err(encode_error)?;
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let written = tempfile::Builder::new()
        .prefix(".figure")
        .suffix(".tmp")
        .tempfile_in(dir)
        .and_then(|mut file| {
            file.write_all(&bytes)?;
            file.as_file().sync_all()?;
            file.persist(path).map(drop).map_err(|e| e.error)
        });
    written.map_err(|source| FigureError::Io {
        path: path.to_owned(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_cover_the_range_with_round_steps_and_labels() {
        let t = nice_ticks(0.0, 1.0, 5);
        let values: Vec<f64> = t.iter().map(|t| t.0).collect();
        assert_eq!(values.len(), 6);
        assert_eq!((values[0], values[1]), (0.0, 0.2));
        assert!((values[5] - 1.0).abs() < 1e-12);
        assert_eq!(t[1].1, "0.2");
        let t = nice_ticks(-0.013, 0.213, 5);
        assert!((t[1].0 - t[0].0 - 0.05).abs() < 1e-12);
        assert!(t[0].0 >= -0.013 && t[t.len() - 1].0 <= 0.213);
        assert!(
            nice_ticks(3.0, 1234.0, 6)
                .iter()
                .all(|t| t.0.fract() == 0.0)
        );
    }

    #[test]
    fn index_ticks_are_integers_inside_the_axis() {
        assert_eq!(index_ticks(1, 600), vec![0]);
        let t = index_ticks(27, 600);
        assert_eq!(t[0], 0);
        assert!(t.len() >= 3 && t.len() <= 11 && t.iter().all(|&i| i < 27));
        let t = index_ticks(2000, 600);
        assert!(t.len() <= 11 && t.iter().all(|&i| i < 2000));
    }

    #[test]
    fn tick_labels_use_the_needed_decimals() {
        assert_eq!(format_tick(0.5, 0.1), "0.5");
        assert_eq!(format_tick(0.05, 0.05), "0.05");
        assert_eq!(format_tick(20.0, 5.0), "20");
        assert_eq!(format_tick(0.0, 0.2), "0.0");
        assert_eq!(format_tick(2.5e7, 5e6), "2.5e7");
        assert_eq!(format_tick(-50.0, 50.0), "\u{2212}50");
        assert_eq!(format_tick(3e-6, 1e-6), "3.0e\u{2212}6");
    }

    #[test]
    fn degenerate_ranges_are_widened() {
        assert_eq!(widen_degenerate(0.0, 1.0), (0.0, 1.0));
        assert_eq!(widen_degenerate(0.0, 0.0), (-0.5, 0.5));
        assert_eq!(widen_degenerate(2.0, 2.0), (1.0, 3.0));
        assert_eq!(widen_degenerate(-4.0, -4.0), (-6.0, -2.0));
    }

    #[test]
    fn text_is_measured_with_its_bearings_and_kerning() {
        // "AV" kerns tighter than its letters' advances; a wider string measures wider.
        let (a, v) = (text_width("A", &TICK), text_width("V", &TICK));
        assert!(text_width("AV", &TICK) < a + v);
        assert!(text_width("object 10", &TICK) > text_width("object 1", &TICK));
        assert_eq!(text_width("", &TICK), 0);
    }
}
