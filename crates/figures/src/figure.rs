//! What every figure shares: text set in the bundled fonts on plotters' bitmap backend, axes,
//! the key (a colour bar and legend entries), and the one layout: a title, plots in a grid, the
//! axis labels, and the key right of the plots.

use std::error::Error;
use std::sync::LazyLock;

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::{RangedCoordf64, RangedCoordi32};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendTextStyle, DrawingErrorKind};

use crate::colormap::{Colormap, Rgb, lerp};
use crate::error::FigureError;

/// Border of a figure; gap between a plot and its labels or key; gap between plots.
const MARGIN: i32 = 18;
const GAP: i32 = 12;
const PLOT_GAP: i32 = 28;
/// Room for an axis label, the tick labels under a plot, a title, a subtitle.
const LABEL_ROOM: i32 = 36;
const X_TICK_ROOM: i32 = 28;
const TITLE_ROOM: i32 = 40;
const CAPTION_ROOM: i32 = LABEL as i32 + 10;
/// Text sizes in pixels: titles; axis labels and subtitles; ticks and legends.
const TITLE: f64 = 24.0;
const LABEL: f64 = 19.0;
pub(crate) const TICK: f64 = 16.0;
/// Colour of frames, ticks and text; of grid lines.
pub(crate) const AXIS: Rgb = Rgb(30, 30, 30);
const GRID: Rgb = Rgb(228, 228, 228);
/// Opacity of the interval bands of line plots and of their legend swatches.
pub(crate) const BAND_ALPHA: f64 = 0.22;
/// Thickness and least length of a colour bar, size of a swatch, height of a legend row.
const BAR: (i32, i32) = (22, 160);
const SWATCH: (i32, i32) = (30, 16);
const ROW: i32 = 24;

/// A figure's pixels from its top-left corner; a plot in data coordinates; what drawing gives.
pub(crate) type Area<'a> = DrawingArea<Canvas<'a>, Shift>;
pub(crate) type Chart<'a, 'b> = ChartContext<'a, Canvas<'b>, Cartesian2d<Axis, Axis>>;
pub(crate) type Drawn = Result<(), Box<dyn Error>>;
/// A rectangle of pixels: left, top, width, height.
pub(crate) type Rect = (i32, i32, i32, i32);
type Face = FontRef<'static>;

/// The bundled DejaVu Sans, regular and bold.
static FACES: LazyLock<[Face; 2]> = LazyLock::new(|| {
    let face = |bytes| FontRef::try_from_slice(bytes).expect("the bundled fonts are valid");
    let bold = face(include_bytes!("../fonts/DejaVuSans-Bold.ttf"));
    [face(include_bytes!("../fonts/DejaVuSans.ttf")), bold]
});

/// A text style of `size` pixels, bold or not, anchored at `(h, v)` of its box.
pub(crate) fn font(size: f64, bold: bool, (h, v): (HPos, VPos)) -> TextStyle<'static> {
    let style = [FontStyle::Normal, FontStyle::Bold][usize::from(bold)];
    let desc = FontDesc::new(FontFamily::SansSerif, size, style);
    desc.color(&AXIS).pos(Pos::new(h, v))
}

/// The face of `style`, the glyphs of `text` on one line from pen position 0 (kerned), and
/// their width.
fn glyphs(text: &str, style: &impl BackendTextStyle) -> (&'static Face, Vec<Glyph>, f32) {
    let face = &FACES[usize::from(matches!(style.style(), FontStyle::Bold))];
    let size = style.size() as f32;
    let font = face.as_scaled(PxScale::from(size));
    let (mut x, mut previous, mut glyphs) = (0.0, None, Vec::new());
    for id in text.chars().map(|c| font.glyph_id(c)) {
        x += previous.map_or(0.0, |p| font.kern(p, id));
        glyphs.push(id.with_scale_and_position(size, point(x, font.ascent())));
        x += font.h_advance(id);
        previous = Some(id);
    }
    (face, glyphs, x)
}

/// The width of `text` in type of `size` pixels, bold or not.
pub(crate) fn text_width(text: &str, size: f64, bold: bool) -> i32 {
    let style = font(size, bold, (HPos::Left, VPos::Top));
    glyphs(text, &style).2.ceil() as i32
}

/// Plotters' bitmap backend with the text set here: plotters 0.3.7 places `ab_glyph` glyphs
/// without their side bearings, which breaks words apart ("ob ject"). Lines and bitmaps go to
/// the bitmap backend's own fast paths (a wrapper that left them out would get plotters'
/// pixel-by-pixel defaults); rectangles keep the default, whose filled rectangles include their
/// far corner (the bitmap backend's own leaves out its last row and column).
pub(crate) struct Canvas<'a>(BitMapBackend<'a>);

type Backend<'a> = BitMapBackend<'a>;
type Drawing<'a, T = ()> = Result<T, DrawingErrorKind<<Backend<'a> as DrawingBackend>::ErrorType>>;

impl<'a> DrawingBackend for Canvas<'a> {
    type ErrorType = <Backend<'a> as DrawingBackend>::ErrorType;
    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Drawing<'a> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Drawing<'a> {
        self.0.present()
    }
    fn draw_pixel(&mut self, at: BackendCoord, color: BackendColor) -> Drawing<'a> {
        self.0.draw_pixel(at, color)
    }
    fn draw_line<S: plotters_backend::BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Drawing<'a> {
        self.0.draw_line(from, to, style)
    }
    fn blit_bitmap(&mut self, at: BackendCoord, size: (u32, u32), rgb: &[u8]) -> Drawing<'a> {
        self.0.blit_bitmap(at, size, rgb)
    }
    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        s: &S,
    ) -> Drawing<'a, (u32, u32)> {
        Ok((glyphs(text, s).2.ceil() as u32, s.size().round() as u32))
    }
    /// Rasterises `text` with `ab_glyph`, anchored and turned as plotters' own text is.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        s: &S,
        at: BackendCoord,
    ) -> Drawing<'a> {
        let (face, glyphs, width) = glyphs(text, s);
        let size = s.size() as f32;
        let dx = match s.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match s.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -size / 2.0,
            VPos::Bottom => -size,
        };
        let mut drawn = Ok(());
        for outline in glyphs.into_iter().filter_map(|g| face.outline_glyph(g)) {
            let min = outline.px_bounds().min;
            outline.draw(|x, y, coverage| {
                let (u, v) = (min.x + x as f32 + dx, min.y + y as f32 + dy);
                let (u, v) = s.transform().transform(u.round() as i32, v.round() as i32);
                let alpha = f64::from(coverage.min(1.0));
                if drawn.is_ok() {
                    let color = BackendColor { alpha, ..s.color() };
                    drawn = self.0.draw_pixel((at.0 + u, at.1 + v), color);
                }
            });
        }
        drawn
    }
}

/// A linear axis over a range (backwards when `.0 > .1`), ticked and labelled at `.1`.
#[derive(Clone)]
pub(crate) struct Axis(pub (f64, f64), Vec<f64>);

impl Axis {
    /// At most `n` ticks at round values, as plotters picks them.
    pub fn values(range: (f64, f64), n: usize) -> Self {
        let (lo, hi) = (range.0.min(range.1), range.0.max(range.1));
        Axis(range, RangedCoordf64::from(lo..hi).key_points(n))
    }

    /// `n` entries, entry `i` spanning `i ± 0.5`, downwards if `down`, at most `ticks` ticked.
    pub fn cells(n: usize, down: bool, ticks: usize) -> Self {
        let (lo, hi) = (-0.5, n as f64 - 0.5);
        let entries = match ticks {
            0 => Vec::new(),
            _ => RangedCoordi32::from(0..n as i32 - 1).key_points(ticks),
        };
        let entries = entries.into_iter().map(f64::from).collect();
        Axis(if down { (hi, lo) } else { (lo, hi) }, entries)
    }

    /// The label of tick `v`, with as many decimals as the tick spacing needs.
    fn label(&self, v: f64) -> String {
        let step = self.1.get(1).map_or(1.0, |b| b - self.1[0]);
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
        format!("{v:.decimals$}").replace('-', "\u{2212}")
    }

    /// The width of the widest tick label.
    fn widest_label(&self) -> i32 {
        let widths = self
            .1
            .iter()
            .map(|&v| text_width(&self.label(v), TICK, false));
        widths.max().unwrap_or(0)
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range()).map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        let light = hint.weight().allow_light_points();
        if light { Vec::new() } else { self.1.clone() }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.0.0..self.0.1
    }
}

/// One plot of a figure: its size in pixels, its axes, grid lines at the ticks or not, and a
/// subtitle (drawn when not empty).
pub(crate) struct Plot<'a> {
    pub size: (i32, i32),
    pub x: Axis,
    pub y: Axis,
    pub grid: bool,
    pub subtitle: &'a str,
}

/// A chart with grid lines at its ticks, at most one per 90 pixels across and 50 up.
pub(crate) fn chart(size: (i32, i32), x: (f64, f64), y: (f64, f64)) -> Plot<'static> {
    let axis = |range, n: i32| Axis::values(range, n.clamp(2, 10) as usize);
    let (x, y) = (axis(x, size.0 / 90), axis(y, size.1 / 50));
    let (grid, subtitle) = (true, "");
    Plot {
        size,
        x,
        y,
        grid,
        subtitle,
    }
}

/// Draws the axes of `chart`: ticks, their labels, `y_label` along y, and grid lines if `grid`.
fn axes(chart: &mut Chart, grid: bool, y_label: &str) -> Drawn {
    let spec = chart.as_coord_spec();
    let (x, y) = (spec.x_spec().clone(), spec.y_spec().clone());
    let (x_tick, y_tick) = (|v: &f64| x.label(*v), |v: &f64| y.label(*v));
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(&x_tick).y_label_formatter(&y_tick);
    mesh.label_style(font(TICK, false, (HPos::Left, VPos::Top)));
    mesh.axis_desc_style(font(LABEL, false, (HPos::Left, VPos::Top)));
    mesh.y_desc(y_label).set_all_tick_mark_size(6);
    mesh.axis_style(AXIS)
        .bold_line_style(GRID)
        .max_light_lines(0);
    if !grid {
        mesh.disable_mesh();
    }
    Ok(mesh.draw()?)
}

/// The pixels of a chart's plotting area.
pub(crate) fn pixels(chart: &Chart) -> Rect {
    let (x, y) = chart.plotting_area().get_pixel_range();
    (x.start, y.start, x.end - x.start, y.end - y.start)
}

/// Fills `rect` with `color(column, row)` (offsets in the rectangle), as one bitmap.
pub(crate) fn fill(area: &Area, rect: Rect, color: impl Fn(i32, i32) -> Rgb) -> Drawn {
    let (w, h) = (rect.2, rect.3);
    let mut rgb = Vec::with_capacity(3 * (w * h) as usize);
    for (r, c) in (0..h).flat_map(|r| (0..w).map(move |c| (r, c))) {
        let RGBColor(red, green, blue) = color(c, r);
        rgb.extend([red, green, blue]);
    }
    bitmap(area, rect, rgb)
}

/// Draws `rgb`, the `w × h` pixels of `rect` row by row (three bytes each), as one bitmap.
pub(crate) fn bitmap(area: &Area, (x, y, w, h): Rect, rgb: Vec<u8>) -> Drawn {
    let bitmap = BitMapElement::with_owned_buffer((x, y), (w as u32, h as u32), rgb);
    Ok(area.draw(&bitmap.expect("w × h pixels"))?)
}

/// A one-pixel frame just outside `rect`.
fn frame(area: &Area, (x, y, w, h): Rect, color: Rgb) -> Drawn {
    Ok(area.draw(&Rectangle::new([(x - 1, y - 1), (x + w, y + h)], color))?)
}

/// The point marker of overlays: a white disc with a dark ring.
pub(crate) fn marker(area: &Area, at: (i32, i32), radius: i32) -> Drawn {
    area.draw(&Circle::new(at, radius + 1, RGBColor(20, 20, 20).filled()))?;
    Ok(area.draw(&Circle::new(at, radius, WHITE.filled()))?)
}

/// What a legend entry shows: a framed box shading from one colour (left) to another, a line
/// with a point over a light band of its colour, a [`marker`], or nothing.
#[derive(Clone, Copy)]
pub(crate) enum Swatch {
    Fill(Rgb, Rgb),
    LineBand(Rgb),
    Marker,
    Empty,
}

/// What is drawn right of the plots: a colour bar (a colour map over a value range, and its
/// label), if any, then legend entries.
pub(crate) struct Key(
    pub Option<(Colormap, (f64, f64), String)>,
    pub Vec<(Swatch, String)>,
);

impl Key {
    /// The colour bar's length beside plots `height` pixels tall, its value axis and its width.
    fn bar(&self, height: i32) -> Option<(i32, Axis, i32)> {
        let (_, range, _) = self.0.as_ref()?;
        let length = height.max(BAR.1);
        let axis = Axis::values(*range, (length / 55).clamp(2, 8) as usize);
        let width = BAR.0 + axis.widest_label() + 3 * GAP + LABEL as i32;
        Some((length, axis, width))
    }

    /// Width and height of the key beside plots `height` pixels tall.
    fn size(&self, height: i32) -> (i32, i32) {
        let (width, top) = self.bar(height).map_or((0, 0), |(l, _, w)| (w, l + GAP));
        let widths = self
            .1
            .iter()
            .map(|(_, label)| text_width(label, TICK, false));
        let width = widths.map(|w| SWATCH.0 + 8 + w).fold(width, i32::max);
        (width, top + ROW * self.1.len() as i32)
    }

    /// Draws the key with its top-left corner at `(x, y)` beside plots `height` pixels tall.
    fn draw(&self, root: &Area, (x, mut y): (i32, i32), height: i32) -> Drawn {
        if let (Some((colormap, _, label)), Some((length, axis, width))) =
            (&self.0, self.bar(height))
        {
            let area = root.clone().shrink((x, y), (width as u32, length as u32));
            let mut chart = ChartBuilder::on(&area);
            chart.right_y_label_area_size(width - BAR.0);
            let mut chart = chart.build_cartesian_2d(Axis::values((0.0, 1.0), 0), axis)?;
            axes(&mut chart, false, label)?;
            let t = |r: i32| 1.0 - (f64::from(r) + 0.5) / f64::from(length);
            fill(root, pixels(&chart), |_, r| colormap.at(t(r)))?;
            frame(root, pixels(&chart), AXIS)?;
            y += length + GAP;
        }
        let (w, h) = SWATCH;
        for (k, (swatch, label)) in self.1.iter().enumerate() {
            let (y, middle) = (y + ROW * k as i32, (x + w / 2, y + ROW * k as i32 + h / 2));
            match *swatch {
                Swatch::Fill(a, b) => {
                    let t = |c: i32| (f64::from(c) + 0.5) / f64::from(w);
                    fill(root, (x, y, w, h), |c, _| lerp(a, b, t(c)))?;
                    frame(root, (x + 1, y + 1, w - 2, h - 2), RGBColor(90, 90, 90))?;
                }
                Swatch::LineBand(c) => {
                    let band = [(x, y), (x + w - 1, y + h - 1)];
                    root.draw(&Rectangle::new(band, c.mix(BAND_ALPHA).filled()))?;
                    let line = [(x, middle.1), (x + w, middle.1)];
                    root.draw(&PathElement::new(line, c.stroke_width(3)))?;
                    root.draw(&Circle::new(middle, 4, c.filled()))?;
                }
                Swatch::Marker => marker(root, middle, 4)?,
                Swatch::Empty => {}
            }
            let style = font(TICK, false, (HPos::Left, VPos::Center));
            root.draw_text(label, &style, (x + w + 8, middle.1))?;
        }
        Ok(())
    }
}

/// Lays out `plots` in a grid of `columns` with a title, x and y labels, and `key` (the canvas
/// fits them; a title too wide for it is set smaller), and draws each plot's axes, its data
/// (`data` gets the plot's index, its chart and the figure), then its frame.
pub(crate) fn render(
    (title, x_label, y_label): (&str, &str, &str),
    key: Option<Key>,
    plots: &[Plot],
    columns: usize,
    data: impl Fn(usize, &Chart, &Area) -> Drawn,
) -> Result<Vec<u8>, FigureError> {
    let max = |f: &dyn Fn(&Plot) -> i32| plots.iter().map(f).max().unwrap_or(1);
    let tick_w = max(&|p| p.y.widest_label() + 14);
    let (cell_w, cell_h) = (max(&|p| p.size.0), max(&|p| p.size.1));
    let room = |s: &str, r: i32| if s.is_empty() { 0 } else { r };
    let caption = max(&|p| room(p.subtitle, CAPTION_ROOM));
    let step_x = tick_w + cell_w + PLOT_GAP;
    let step_y = caption + cell_h + X_TICK_ROOM + 2 * GAP;
    let x0 = MARGIN + room(y_label, LABEL_ROOM);
    let y0 = MARGIN + room(title, TITLE_ROOM);
    let columns = columns.clamp(1, plots.len());
    let right = x0 + columns as i32 * step_x - PLOT_GAP;
    let bottom = y0 + plots.len().div_ceil(columns) as i32 * step_y - 2 * GAP;
    let key_at = (right + 2 * GAP, y0 + caption);
    let key_size = key.as_ref().map(|key| key.size(cell_h));
    let width = key_size.map_or(right, |(w, _)| key_at.0 + w);
    let height = key_size.map_or(0, |(_, h)| key_at.1 + h);
    let height = height.max(bottom + room(x_label, LABEL_ROOM));
    png((width + MARGIN, height + MARGIN), |root| {
        for (i, p) in plots.iter().enumerate() {
            let (c, r) = ((i % columns) as i32, (i / columns) as i32);
            let at = (x0 + c * step_x + (cell_w - p.size.0) / 2, y0 + r * step_y);
            let size = (tick_w + p.size.0, caption + p.size.1 + X_TICK_ROOM);
            let area = root.clone().shrink(at, (size.0 as u32, size.1 as u32));
            let mut builder = ChartBuilder::on(&area);
            builder
                .y_label_area_size(tick_w)
                .x_label_area_size(X_TICK_ROOM);
            if caption > 0 {
                builder.caption(p.subtitle, font(LABEL, false, (HPos::Center, VPos::Top)));
            }
            let mut chart = builder.build_cartesian_2d(p.x.clone(), p.y.clone())?;
            axes(&mut chart, p.grid, "")?;
            data(i, &chart, root)?;
            frame(root, pixels(&chart), AXIS)?;
        }
        let mut size = TITLE;
        while size > 12.0 && text_width(title, size, true) > width - MARGIN {
            size -= 1.0;
        }
        let title_style = font(size, true, (HPos::Center, VPos::Top));
        root.draw_text(title, &title_style, ((width + MARGIN) / 2, MARGIN))?;
        let x_style = font(LABEL, false, (HPos::Center, VPos::Top));
        root.draw_text(x_label, &x_style, ((x0 + tick_w + right) / 2, bottom + 4))?;
        let y_style = font(LABEL, false, (HPos::Center, VPos::Center));
        let y_style = y_style.transform(FontTransform::Rotate270);
        let middle = (y0 + caption + bottom - X_TICK_ROOM) / 2;
        root.draw_text(y_label, &y_style, (MARGIN + LABEL_ROOM / 2, middle))?;
        key.map_or(Ok(()), |key| key.draw(root, key_at, cell_h))
    })
}

/// Renders a `width × height` figure with `draw` and encodes it as PNG.
fn png((w, h): (i32, i32), draw: impl FnOnce(&Area) -> Drawn) -> Result<Vec<u8>, FigureError> {
    let (w, h) = (w.max(1) as u32, h.max(1) as u32);
    let mut pixels = vec![255; w as usize * h as usize * 3];
    let encoded = || -> Result<Vec<u8>, Box<dyn Error>> {
        let area = Canvas(BitMapBackend::with_buffer(&mut pixels, (w, h))).into_drawing_area();
        draw(&area)?;
        area.present()?;
        drop(area);
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, w, h);
        encoder.set_color(png::ColorType::Rgb);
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
