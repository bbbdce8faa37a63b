//! The one layout of every figure: a title, plots in a grid (each with its subtitle, plotters
//! axes with tick marks and, for charts, grid lines), the axis labels, and one key right of the
//! plots or, when they are shorter than [`KEY_BELOW_UNDER`] pixels, below them.

use std::sync::Once;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::colormap::Rgb;
use crate::draw::{
    self, AXIS, Area, Drawn, GAP, Key, LABEL, LABEL_ROOM, MARGIN, Rect, SUBTITLE, TICK, X_TICK_ROOM,
};
use crate::error::FigureError;

/// Plots shorter than this get the key below rather than on the right.
const KEY_BELOW_UNDER: i32 = 160;
/// Horizontal gap between plots (on top of the next plot's tick labels).
const PLOT_GAP: i32 = 28;
/// Room above the plots for a title, and above a plot for its subtitle.
const TITLE_ROOM: i32 = 40;
const SUBTITLE_ROOM: i32 = 30;
/// Colour of grid lines.
const GRID: Rgb = Rgb(228, 228, 228);

/// A linear axis over `range` (backwards when `range.0 > range.1`) ticked at `ticks`.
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
        let bold = !hint.weight().allow_light_points();
        self.ticks.iter().filter(|_| bold).map(|t| t.0).collect()
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.range.0..self.range.1
    }
}

/// A plot in data coordinates.
pub(crate) type Coords<'a> = DrawingArea<BitMapBackend<'a>, Cartesian2d<Axis, Axis>>;

/// One plot of a figure.
pub(crate) struct Plot<'a> {
    /// Width and height in pixels.
    pub size: (i32, i32),
    pub x: Axis,
    pub y: Axis,
    /// Grid lines across the plot at the ticks.
    pub grid: bool,
    /// Drawn above the plot when not empty.
    pub subtitle: &'a str,
}

impl Plot<'_> {
    /// A chart of `size` pixels over `x` and `y` with grid lines at nice ticks about 90 pixels
    /// apart across and 50 up.
    pub fn chart(size: (i32, i32), x: (f64, f64), y: (f64, f64)) -> Self {
        let axis = |range: (f64, f64), target: i32| Axis {
            range,
            ticks: draw::ticks(range.0, range.1, target.clamp(2, 10) as usize),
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

/// What a figure shows around its plots.
pub(crate) struct Labels<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub key: Option<Key>,
}

/// The style of plotters' tick labels, which are empty (text is drawn by [`draw::text`]):
/// plotters lays them out with a registered font, or fails with "font unavailable", so the
/// bundled regular face is registered; no system font is looked up.
fn tick_font() -> TextStyle<'static> {
    static REGISTERED: Once = Once::new();
    // A valid font (see `draw::faces`), so registering cannot fail.
    let regular = include_bytes!("../fonts/DejaVuSans.ttf");
    REGISTERED.call_once(|| drop(register_font("sans-serif", FontStyle::Normal, regular)));
    FontDesc::new(FontFamily::SansSerif, 16.0, FontStyle::Normal).color(&AXIS.rgb())
}

/// Draws a plot's axes at `rect` with `y_room` pixels for its y tick labels, and returns the
/// plot in data coordinates.
fn axes<'a>(
    area: &Area<'a>,
    plot: &Plot,
    (x, y, w, h): Rect,
    y_room: i32,
) -> Result<Coords<'a>, Box<dyn std::error::Error>> {
    let room = area.clone().shrink(
        (x - y_room, y),
        ((w + y_room) as u32, (h + X_TICK_ROOM) as u32),
    );
    let mut chart = ChartBuilder::on(&room)
        .y_label_area_size(y_room)
        .x_label_area_size(X_TICK_ROOM)
        .build_cartesian_2d(plot.x.clone(), plot.y.clone())?;
    let none = |_: &f64| String::new();
    let mut mesh = chart.configure_mesh();
    mesh.bold_line_style(GRID.rgb())
        .max_light_lines(0)
        .axis_style(AXIS.rgb());
    mesh.set_all_tick_mark_size(6).label_style(tick_font());
    mesh.x_label_formatter(&none).y_label_formatter(&none);
    if !plot.grid {
        mesh.disable_mesh();
    }
    mesh.draw()?;
    let coords = chart.plotting_area().clone();
    for (v, s) in &plot.x.ticks {
        let px = coords.map_coordinate(&(*v, plot.y.range.0)).0;
        draw::text(area, s, &TICK, (px, y + h + 9), draw::TOP, false)?;
    }
    for (v, s) in &plot.y.ticks {
        let py = coords.map_coordinate(&(plot.x.range.0, *v)).1;
        draw::text(area, s, &TICK, (x - 10, py), draw::RIGHT, false)?;
    }
    Ok(coords)
}

impl<'a> Labels<'a> {
    /// The title and the x and y labels, with `key`.
    pub fn new((title, x_label, y_label): (&'a str, &'a str, &'a str), key: Option<Key>) -> Self {
        Labels {
            title,
            x_label,
            y_label,
            key,
        }
    }
}

/// Lays out `plots`, `columns` to a row, with `fig`'s labels and key, and draws them: for each
/// plot its axes, then its data (`data` gets the plot's index, its data coordinates, the figure
/// and the plot's pixels), its frame and subtitle.
pub(crate) fn render(
    fig: &Labels,
    plots: &[Plot],
    columns: usize,
    data: impl Fn(usize, &Coords, &Area, Rect) -> Drawn,
) -> Result<Vec<u8>, FigureError> {
    let columns = columns.clamp(1, plots.len().max(1));
    let rows = plots.len().div_ceil(columns);
    let (mut tick_w, mut cell_w, mut cell_h) = (vec![0; columns], vec![0; columns], vec![0; rows]);
    for (i, p) in plots.iter().enumerate() {
        let widest =
            p.y.ticks
                .iter()
                .map(|t| draw::text_width(&t.1, &TICK) + 12)
                .max();
        tick_w[i % columns] = tick_w[i % columns].max(widest.unwrap_or(0));
        cell_w[i % columns] = cell_w[i % columns].max(p.size.0);
        cell_h[i / columns] = cell_h[i / columns].max(p.size.1);
    }
    let subtitle_h = if plots.iter().any(|p| !p.subtitle.is_empty()) {
        SUBTITLE_ROOM
    } else {
        0
    };
    let room = |s: &str, r: i32| if s.is_empty() { 0 } else { r };
    // Where each column of plots starts (after its tick labels) and each row (under its
    // subtitles).
    let mut at = MARGIN + room(fig.y_label, LABEL_ROOM);
    let col_x: Vec<i32> = (0..columns)
        .map(|c| {
            at += tick_w[c] + cell_w[c] + PLOT_GAP;
            at - cell_w[c] - PLOT_GAP
        })
        .collect();
    at = MARGIN + room(fig.title, TITLE_ROOM);
    let top = at;
    let row_y: Vec<i32> = (0..rows)
        .map(|r| {
            at += subtitle_h + cell_h[r] + X_TICK_ROOM + 2 * GAP;
            at - cell_h[r] - X_TICK_ROOM - 2 * GAP
        })
        .collect();
    let grid_right = col_x[columns - 1] + cell_w[columns - 1];
    let grid_bottom = row_y[rows - 1] + cell_h[rows - 1] + X_TICK_ROOM;
    let content_bottom = grid_bottom + room(fig.x_label, LABEL_ROOM);
    let below = cell_h[0] < KEY_BELOW_UNDER;
    let key_len = if below {
        grid_right - col_x[0]
    } else {
        cell_h[0]
    };
    let key_size = fig.key.as_ref().map_or((0, 0), |k| k.size(below, key_len));
    let key_at = if below {
        (col_x[0], content_bottom + GAP)
    } else {
        (grid_right + 2 * GAP, row_y[0])
    };
    let (width, height) = if below {
        (grid_right.max(col_x[0] + key_size.0), key_at.1 + key_size.1)
    } else {
        let right = if fig.key.is_some() {
            key_at.0 + key_size.0
        } else {
            grid_right
        };
        (right, content_bottom.max(key_at.1 + key_size.1))
    };
    let width = width + MARGIN;
    draw::png((width, height + MARGIN), |area| {
        for (i, p) in plots.iter().enumerate() {
            let (c, (w, h)) = (i % columns, p.size);
            let rect = (col_x[c] + (cell_w[c] - w) / 2, row_y[i / columns], w, h);
            let coords = axes(area, p, rect, tick_w[c] + 1)?;
            data(i, &coords, area, rect)?;
            draw::frame(area, rect, AXIS)?;
            draw::text(
                area,
                p.subtitle,
                &SUBTITLE,
                (rect.0 + w / 2, rect.1 - 26),
                draw::TOP,
                false,
            )?;
        }
        draw::title(area, fig.title, width)?;
        let y_center = if rows == 1 {
            row_y[0] + cell_h[0] / 2
        } else {
            (top + grid_bottom) / 2
        };
        let x_at = ((col_x[0] + grid_right) / 2, grid_bottom + 4);
        draw::text(area, fig.x_label, &LABEL, x_at, draw::TOP, false)?;
        draw::text(
            area,
            fig.y_label,
            &LABEL,
            (MARGIN + LABEL_ROOM / 2, y_center),
            draw::CENTER,
            true,
        )?;
        fig.key
            .as_ref()
            .map_or(Ok(()), |key| key.draw(area, key_at, below, key_len))
    })
}
