//! What every figure shares: the canvas (plotters' bitmap backend, with its text set in the
//! bundled fonts), axes, keys (colour bars and legends) and the one layout: a title, plots in a
//! grid, the axis labels, and the key right of the plots or, under short plots, below them.

use std::error::Error;
use std::sync::LazyLock;

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont, point};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::{RangedCoordf64, RangedCoordi32};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontTransform,
};

use crate::colormap::{Colormap, MISSING, Rgb};
use crate::error::FigureError;

/// Empty border around a figure; gap between a plot and its labels or key.
const MARGIN: i32 = 18;
const GAP: i32 = 12;
/// Room for an axis label, a row of tick labels under a plot, a title, a subtitle (plotters'
/// caption: the text and 5 pixels above and below), and between plots.
const LABEL_ROOM: i32 = 36;
const X_TICK_ROOM: i32 = 28;
const TITLE_ROOM: i32 = 40;
const CAPTION_ROOM: i32 = SUBTITLE as i32 + 10;
const PLOT_GAP: i32 = 28;
/// Plots shorter than this get the key below rather than on the right.
const KEY_BELOW_UNDER: i32 = 160;
/// Text sizes in pixels (ascent to descent).
const TITLE: f64 = 24.0;
const SUBTITLE: f64 = 19.0;
const TICK: f64 = 16.0;
/// Colour of frames, ticks and text; of grid lines.
pub(crate) const AXIS: Rgb = Rgb(30, 30, 30);
const GRID: Rgb = Rgb(228, 228, 228);
/// Opacity of the interval bands of line plots and of their legend swatches.
pub(crate) const BAND_ALPHA: f64 = 0.22;

/// A figure's pixels, from its top-left corner; a plot in data coordinates.
pub(crate) type Area<'a> = DrawingArea<Canvas<'a>, Shift>;
pub(crate) type Chart<'a, 'b> = ChartContext<'a, Canvas<'b>, Cartesian2d<Axis, Axis>>;
/// The outcome of drawing; plotters' errors become [`FigureError::Draw`].
pub(crate) type Drawn = Result<(), Box<dyn Error>>;
/// A rectangle of pixels: left, top, width, height.
pub(crate) type Rect = (i32, i32, i32, i32);

/// The bundled DejaVu Sans, regular and bold.
static FACES: LazyLock<[FontRef<'static>; 2]> = LazyLock::new(|| {
    let face = |bytes| FontRef::try_from_slice(bytes).expect("the bundled fonts are valid");
    [
        face(include_bytes!("../fonts/DejaVuSans.ttf")),
        face(include_bytes!("../fonts/DejaVuSans-Bold.ttf")),
    ]
});

/// A text style: its size and weight pick the face; no system font is looked up.
pub(crate) fn font(size: f64, bold: bool) -> TextStyle<'static> {
    let style = if bold {
        FontStyle::Bold
    } else {
        FontStyle::Normal
    };
    FontDesc::new(FontFamily::SansSerif, size, style).color(&AXIS.rgb())
}

/// The glyphs of `text` on one line from pen position 0 (kerned), and its width.
fn glyphs(text: &str, size: f64, bold: bool) -> (Vec<Glyph>, f32) {
    let font = FACES[usize::from(bold)].as_scaled(PxScale::from(size as f32));
    let (mut x, mut previous, mut glyphs) = (0.0, None, Vec::new());
    for c in text.chars() {
        let id = font.glyph_id(c);
        x += previous.map_or(0.0, |p| font.kern(p, id));
        glyphs.push(id.with_scale_and_position(size as f32, point(x, font.ascent())));
        x += font.h_advance(id);
        previous = Some(id);
    }
    (glyphs, x)
}

pub(crate) fn text_width(text: &str, size: f64) -> i32 {
    glyphs(text, size, false).1.ceil() as i32
}

/// Plotters' bitmap backend with the text set here: plotters 0.3.7 places `ab_glyph` glyphs
/// without their side bearings, which breaks words apart ("ob ject").
pub(crate) struct Canvas<'a>(BitMapBackend<'a>);

type Drawing<'a> = Result<(), DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

impl<'a> DrawingBackend for Canvas<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;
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
    fn draw_line<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
    ) -> Drawing<'a> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Drawing<'a> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Drawing<'a> {
        self.0.draw_path(path, s)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        at: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> Drawing<'a> {
        self.0.draw_circle(at, r, s, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vertices: I,
        s: &S,
    ) -> Drawing<'a> {
        self.0.fill_polygon(vertices, s)
    }
    fn blit_bitmap(&mut self, at: BackendCoord, size: (u32, u32), src: &[u8]) -> Drawing<'a> {
        self.0.blit_bitmap(at, size, src)
    }
    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let bold = matches!(style.style(), FontStyle::Bold);
        let width = glyphs(text, style.size(), bold).1.ceil() as u32;
        Ok((width, style.size().round() as u32))
    }
    /// Rasterises `text` with `ab_glyph`, anchored and turned as plotters' own text is.
    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        at: BackendCoord,
    ) -> Drawing<'a> {
        let (size, bold) = (style.size(), matches!(style.style(), FontStyle::Bold));
        let (glyphs, width) = glyphs(text, size, bold);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -size as f32 / 2.0,
            VPos::Bottom => -size as f32,
        };
        let (color, turn) = (style.color(), style.transform());
        let mut drawn = Ok(());
        for outline in glyphs
            .into_iter()
            .filter_map(|g| FACES[usize::from(bold)].outline_glyph(g))
        {
            let min = outline.px_bounds().min;
            outline.draw(|x, y, coverage| {
                let u = (min.x + x as f32 + dx).round() as i32;
                let (u, v) = turn.transform(u, (min.y + y as f32 + dy).round() as i32);
                let alpha = color.alpha * f64::from(coverage.min(1.0));
                if drawn.is_ok() {
                    drawn = self
                        .0
                        .draw_pixel((at.0 + u, at.1 + v), BackendColor { alpha, ..color });
                }
            });
        }
        drawn
    }
}

/// A linear axis over `range` (backwards when `range.0 > range.1`) with at most `ticks`
/// labelled ticks at plotters' round values, or at whole entries when it counts `cells`
/// (entry `i` spanning `[i - 0.5, i + 0.5]`).
#[derive(Clone)]
pub(crate) struct Axis {
    pub range: (f64, f64),
    pub cells: bool,
    pub ticks: usize,
}

impl Axis {
    fn points(&self) -> Vec<f64> {
        let (lo, hi) = (
            self.range.0.min(self.range.1),
            self.range.0.max(self.range.1),
        );
        if self.cells {
            let entries = RangedCoordi32::from(0..(hi - 0.5) as i32).key_points(self.ticks);
            return entries.into_iter().map(f64::from).collect();
        }
        RangedCoordf64::from(lo..hi).key_points(self.ticks)
    }

    /// The label of tick `v`, with as many decimals as the tick spacing needs.
    fn label(&self, v: f64) -> String {
        let points = self.points();
        let step = points.get(1).map_or(1.0, |b| b - points[0]);
        let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
        let v = if v.abs() < step * 1e-6 { 0.0 } else { v };
        format!("{v:.decimals$}").replace('-', "\u{2212}")
    }
}

impl Ranged for Axis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range.0..self.range.1).map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        match hint.weight().allow_light_points() || self.ticks == 0 {
            true => Vec::new(),
            false => self.points(),
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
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

impl Plot<'_> {
    /// A chart with grid lines at ticks about 90 pixels apart across and 50 up.
    pub fn chart(size: (i32, i32), x: (f64, f64), y: (f64, f64)) -> Self {
        let axis = |range, length: i32| Axis {
            range,
            cells: false,
            ticks: length.clamp(2, 10) as usize,
        };
        let (x, y) = (axis(x, size.0 / 90), axis(y, size.1 / 50));
        Plot {
            size,
            x,
            y,
            grid: true,
            subtitle: "",
        }
    }
}

/// Draws the axes of `chart`, with `desc` along x and y, and grid lines if `grid`.
fn axes(chart: &mut Chart, grid: bool, desc: (&str, &str)) -> Drawn {
    let spec = chart.as_coord_spec();
    let (x, y) = (spec.x_spec().clone(), spec.y_spec().clone());
    let (x_label, y_label) = (|v: &f64| x.label(*v), |v: &f64| y.label(*v));
    let mut mesh = chart.configure_mesh();
    mesh.x_label_formatter(&x_label).y_label_formatter(&y_label);
    mesh.label_style(font(TICK, false))
        .axis_desc_style(font(SUBTITLE, false));
    mesh.axis_style(AXIS.rgb())
        .bold_line_style(GRID.rgb())
        .max_light_lines(0);
    mesh.set_all_tick_mark_size(6).x_desc(desc.0).y_desc(desc.1);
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
pub(crate) fn fill(area: &Area, (x, y, w, h): Rect, color: impl Fn(i32, i32) -> Rgb) -> Drawn {
    let pixels = (0..h).flat_map(|r| (0..w).map(move |c| (c, r)));
    let rgb: Vec<u8> = pixels
        .flat_map(|(c, r)| {
            let Rgb(a, b, d) = color(c, r);
            [a, b, d]
        })
        .collect();
    let bitmap = BitMapElement::with_owned_buffer((x, y), (w as u32, h as u32), rgb);
    Ok(area.draw(&bitmap.expect("w × h pixels"))?)
}

/// Fills `rect` in `color` at opacity `alpha`.
pub(crate) fn rect(area: &Area, (x, y, w, h): Rect, color: Rgb, alpha: f64) -> Drawn {
    let style = color.rgb().mix(alpha).filled();
    Ok(area.draw(&Rectangle::new([(x, y), (x + w, y + h)], style))?)
}

/// A one-pixel frame just outside `rect`.
pub(crate) fn frame(area: &Area, (x, y, w, h): Rect, color: Rgb) -> Drawn {
    Ok(area.draw(&Rectangle::new(
        [(x - 1, y - 1), (x + w, y + h)],
        color.rgb(),
    ))?)
}

/// The point marker of overlays: a white disc with a dark ring.
pub(crate) fn marker(area: &Area, at: (i32, i32), radius: i32) -> Drawn {
    area.draw(&Circle::new(at, radius + 1, RGBColor(20, 20, 20).filled()))?;
    Ok(area.draw(&Circle::new(at, radius, WHITE.filled()))?)
}

/// What a legend entry's swatch shows.
#[derive(Clone, Copy)]
pub(crate) enum Swatch {
    /// A filled box.
    Solid(Rgb),
    /// A box shading from the first colour (left) to the second (right).
    Ramp(Rgb, Rgb),
    /// A line with a point over a light band of its colour.
    LineBand(Rgb),
    /// A [`marker`].
    Marker,
    /// Nothing: a text-only entry.
    Empty,
}

/// A colour bar (a colour map over a value range, its label and, when some value is missing, a
/// "missing" entry) or a legend.
pub(crate) enum Key {
    ColorBar(Colormap, (f64, f64), String, bool),
    Legend(Vec<(Swatch, String)>),
}

/// Thickness of a colour bar, size of a swatch, height of a legend row, longest bar below.
const BAR: i32 = 22;
const SWATCH: (i32, i32) = (30, 16);
const ROW: i32 = 24;
const BAR_BELOW: i32 = 400;

fn entry_width((_, label): &(Swatch, String)) -> i32 {
    SWATCH.0 + 8 + text_width(label, TICK)
}

fn missing() -> (Swatch, String) {
    (Swatch::Solid(MISSING), "missing (NaN)".into())
}

impl Key {
    /// The colour bar's value axis along `length` pixels.
    fn value_axis(range: (f64, f64), length: i32) -> Axis {
        Axis {
            range,
            cells: false,
            ticks: (length / 55).clamp(2, 8) as usize,
        }
    }

    /// Width and height of the key along a plot side of `length` pixels, `below` the plots or
    /// right of them.
    fn size(&self, below: bool, length: i32) -> (i32, i32) {
        match self {
            Key::ColorBar(_, range, _, missing_entry) => {
                let m = if *missing_entry {
                    entry_width(&missing())
                } else {
                    0
                };
                if below {
                    let len = length.min(BAR_BELOW);
                    return (len + m + 2 * GAP, BAR + X_TICK_ROOM + LABEL_ROOM);
                }
                let axis = Key::value_axis(*range, length);
                let labels = axis
                    .points()
                    .into_iter()
                    .map(|v| text_width(&axis.label(v), TICK));
                let width = BAR + 12 + labels.max().unwrap_or(0) + 2 * GAP + SUBTITLE as i32;
                (
                    width.max(m),
                    length + if *missing_entry { GAP + ROW } else { 0 },
                )
            }
            Key::Legend(entries) if below => (
                entries.iter().map(|e| entry_width(e) + 24).sum::<i32>() - 24,
                ROW,
            ),
            Key::Legend(entries) => (
                entries.iter().map(entry_width).max().unwrap_or(0),
                ROW * entries.len() as i32,
            ),
        }
    }

    /// Draws the key with its top-left corner at `(x, y)`, as measured by [`Key::size`].
    fn draw(&self, root: &Area, (x, y): (i32, i32), below: bool, length: i32) -> Drawn {
        let (colormap, range, label, missing_entry) = match self {
            Key::ColorBar(colormap, range, label, missing) => (colormap, range, label, missing),
            Key::Legend(entries) => {
                let mut at = (x, y);
                for e in entries {
                    entry(root, e, at)?;
                    match below {
                        true => at.0 += entry_width(e) + 24,
                        false => at.1 += ROW,
                    }
                }
                return Ok(());
            }
        };
        let (size, len) = (
            self.size(below, length),
            if below { length.min(BAR_BELOW) } else { length },
        );
        let value = Key::value_axis(*range, len);
        let none = Axis {
            range: (0.0, 1.0),
            cells: false,
            ticks: 0,
        };
        let area = root.clone().shrink((x, y), (size.0 as u32, size.1 as u32));
        let mut builder = ChartBuilder::on(&area);
        let mut chart = match below {
            true => builder
                .x_label_area_size(X_TICK_ROOM + LABEL_ROOM)
                .margin_right(size.0 - len)
                .build_cartesian_2d(value, none)?,
            false => builder
                .right_y_label_area_size(size.0 - BAR)
                .margin_bottom(size.1 - len)
                .build_cartesian_2d(none, value)?,
        };
        axes(
            &mut chart,
            false,
            if below { (label, "") } else { ("", label) },
        )?;
        let bar = pixels(&chart);
        let t = |p: i32| (f64::from(p) + 0.5) / f64::from(len);
        fill(root, bar, |c, r| {
            colormap.at(if below { t(c) } else { 1.0 - t(r) })
        })?;
        frame(root, bar, AXIS)?;
        match (missing_entry, below) {
            (false, _) => Ok(()),
            (true, true) => entry(
                root,
                &missing(),
                (x + len + 2 * GAP, y + (BAR - SWATCH.1) / 2),
            ),
            (true, false) => entry(root, &missing(), (x, y + len + GAP)),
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
            let line = PathElement::new(
                [(x, middle.1), (x + w, middle.1)],
                Color::stroke_width(&c.rgb(), 3),
            );
            area.draw(&line)?;
            area.draw(&Circle::new(middle, 4, c.rgb().filled()))?;
        }
        Swatch::Marker => marker(area, middle, 4)?,
        Swatch::Empty => {}
    }
    if let Swatch::Solid(_) | Swatch::Ramp(..) = swatch {
        frame(area, (x + 1, y + 1, w - 2, h - 2), Rgb::grey(90))?;
    }
    let style = font(TICK, false).pos(Pos::new(HPos::Left, VPos::Center));
    Ok(area.draw_text(label, &style, (x + w + 8, middle.1))?)
}

/// What a figure shows around its plots.
pub(crate) struct Labels<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub key: Option<Key>,
}

impl<'a> Labels<'a> {
    pub fn new((title, x_label, y_label): (&'a str, &'a str, &'a str), key: Option<Key>) -> Self {
        Labels {
            title,
            x_label,
            y_label,
            key,
        }
    }
}

/// Where consecutive spans of `sizes` start after `from`, and where the last ends.
fn starts(from: i32, sizes: impl Iterator<Item = i32>) -> Vec<i32> {
    std::iter::once(from)
        .chain(sizes.scan(from, |at, s| {
            *at += s;
            Some(*at)
        }))
        .collect()
}

/// Lays out `plots`, `columns` to a row, with `fig`'s labels and key, and draws them: each
/// plot's axes, then its data (`data` gets the plot's index, its chart and the figure), then
/// its frame. The canvas fits the plots and key; a title too wide for it is set smaller.
pub(crate) fn render(
    fig: &Labels,
    plots: &[Plot],
    columns: usize,
    data: impl Fn(usize, &Chart, &Area) -> Drawn,
) -> Result<Vec<u8>, FigureError> {
    let columns = columns.clamp(1, plots.len());
    let rows = plots.len().div_ceil(columns);
    let caption = if plots.iter().any(|p| !p.subtitle.is_empty()) {
        CAPTION_ROOM
    } else {
        0
    };
    let (mut tick_w, mut cell_w, mut cell_h) = (vec![0; columns], vec![0; columns], vec![0; rows]);
    for (i, p) in plots.iter().enumerate() {
        let widest =
            p.y.points()
                .into_iter()
                .map(|v| text_width(&p.y.label(v), TICK) + 14);
        tick_w[i % columns] = tick_w[i % columns].max(widest.max().unwrap_or(1));
        cell_w[i % columns] = cell_w[i % columns].max(p.size.0);
        cell_h[i / columns] = cell_h[i / columns].max(p.size.1);
    }
    let room = |s: &str, r: i32| if s.is_empty() { 0 } else { r };
    let col_x = starts(
        MARGIN + room(fig.y_label, LABEL_ROOM),
        (0..columns).map(|c| tick_w[c] + cell_w[c] + PLOT_GAP),
    );
    let row_y = starts(
        MARGIN + room(fig.title, TITLE_ROOM),
        cell_h.iter().map(|h| caption + h + X_TICK_ROOM + 2 * GAP),
    );
    let (left, right) = (col_x[0] + tick_w[0], col_x[columns] - PLOT_GAP);
    let bottom = row_y[rows] - 2 * GAP + room(fig.x_label, LABEL_ROOM);
    let below = cell_h[0] < KEY_BELOW_UNDER;
    let length = if below { right - left } else { cell_h[0] };
    let key_size = fig.key.as_ref().map_or((0, 0), |k| k.size(below, length));
    let key_at = match below {
        true => (left, bottom + GAP),
        false => (right + 2 * GAP, row_y[0] + caption),
    };
    let width = match &fig.key {
        Some(_) if !below => key_at.0 + key_size.0,
        _ => right.max(key_at.0 + key_size.0),
    } + MARGIN;
    let height = bottom.max(key_at.1 + key_size.1) + MARGIN;
    png((width, height), |root| {
        for (i, p) in plots.iter().enumerate() {
            let (c, r) = (i % columns, i / columns);
            let at = (col_x[c] + (cell_w[c] - p.size.0) / 2, row_y[r]);
            let size = (tick_w[c] + p.size.0, caption + p.size.1 + X_TICK_ROOM);
            let area = root.clone().shrink(at, (size.0 as u32, size.1 as u32));
            let mut builder = ChartBuilder::on(&area);
            builder
                .y_label_area_size(tick_w[c])
                .x_label_area_size(X_TICK_ROOM);
            if caption > 0 {
                builder.caption(p.subtitle, font(SUBTITLE, false));
            }
            let mut chart = builder.build_cartesian_2d(p.x.clone(), p.y.clone())?;
            axes(&mut chart, p.grid, ("", ""))?;
            data(i, &chart, root)?;
            frame(root, pixels(&chart), AXIS)?;
        }
        let mut size = TITLE;
        while size > 12.0 && text_width(fig.title, size) > width - 2 * MARGIN {
            size -= 1.0;
        }
        let centre = |h, v| Pos::new(h, v);
        root.draw_text(
            fig.title,
            &font(size, true).pos(centre(HPos::Center, VPos::Top)),
            (width / 2, MARGIN),
        )?;
        let label = font(SUBTITLE, false);
        let x_at = ((left + right) / 2, row_y[rows] - 2 * GAP + 4);
        root.draw_text(
            fig.x_label,
            &label.pos(centre(HPos::Center, VPos::Top)),
            x_at,
        )?;
        let y_at = (
            MARGIN + LABEL_ROOM / 2,
            (row_y[0] + caption + row_y[rows] - 2 * GAP - X_TICK_ROOM) / 2,
        );
        let y_style = label
            .transform(FontTransform::Rotate270)
            .pos(centre(HPos::Center, VPos::Center));
        root.draw_text(fig.y_label, &y_style, y_at)?;
        fig.key
            .as_ref()
            .map_or(Ok(()), |key| key.draw(root, key_at, below, length))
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
