//! A chart with continuous axes, shared by the line, histogram and 1D scene figures: a plotters
//! cartesian chart with grid lines and ticks, the axis labels, a title and a key on the right.

use std::path::Path;

use crate::draw::{
    self, AXIS, Area, Axis, Drawn, GAP, Key, LABEL_ROOM, MARGIN, Plot, TICK, TITLE_ROOM,
    X_TICK_ROOM, text_width,
};
use crate::error::FigureError;

/// Size of the plot area of a chart.
pub(crate) const PLOT_SIZE: (i32, i32) = (640, 420);

/// What a chart shows apart from its data.
pub(crate) struct Chart<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub plot_size: (i32, i32),
    /// Data range of each axis; must be finite with `lo < hi`.
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    /// The x ticks; `None` takes nice values of the range.
    pub x_ticks: Option<Vec<(f64, String)>>,
    pub key: Option<Key>,
}

/// Draws `chart` with its data (drawn by `data` over the grid lines, in the plot's coordinates
/// or, through the second argument, in pixels) and writes it to `path`.
pub(crate) fn render(
    path: &Path,
    chart: &Chart,
    data: impl FnOnce(&Plot, &Area) -> Drawn,
) -> Result<(), FigureError> {
    let (w, h) = chart.plot_size;
    let ((x_lo, x_hi), (y_lo, y_hi)) = (chart.x_range, chart.y_range);
    let x_ticks = chart
        .x_ticks
        .clone()
        .unwrap_or_else(|| draw::nice_ticks(x_lo, x_hi, (w / 90).clamp(2, 10) as usize));
    let y_ticks = draw::nice_ticks(y_lo, y_hi, (h / 50).clamp(2, 10) as usize);
    let y_tick_w = y_ticks
        .iter()
        .map(|t| text_width(&t.1, &TICK))
        .max()
        .unwrap_or(0)
        + 12;
    let (x_axis, y_axis) = (
        Axis {
            range: chart.x_range,
            ticks: x_ticks,
        },
        Axis {
            range: chart.y_range,
            ticks: y_ticks,
        },
    );
    let left = MARGIN
        + if chart.y_label.is_empty() {
            0
        } else {
            LABEL_ROOM
        }
        + y_tick_w;
    let top = if chart.title.is_empty() {
        MARGIN
    } else {
        MARGIN + TITLE_ROOM
    };
    let key_size = chart.key.as_ref().map_or((0, 0), |k| k.size(false, h));
    let width = left
        + w
        + if chart.key.is_some() {
            2 * GAP + key_size.0
        } else {
            0
        }
        + MARGIN;
    let bottom = top
        + h
        + X_TICK_ROOM
        + if chart.x_label.is_empty() {
            0
        } else {
            LABEL_ROOM
        };
    let height = bottom.max(top + key_size.1) + MARGIN;
    draw::write_figure(path, (width, height), |area| {
        let plot = draw::axes(area, (left, top, w, h), y_tick_w, (x_axis, y_axis), true)?;
        data(&plot, area)?;
        draw::frame(area, (left, top, w, h), AXIS)?;
        draw::title(area, chart.title, width)?;
        let x_label_at = (left + w / 2, top + h + X_TICK_ROOM + 4);
        draw::axis_labels(
            area,
            (chart.x_label, x_label_at),
            (chart.y_label, top + h / 2),
        )?;
        chart.key.as_ref().map_or(Ok(()), |key| {
            key.draw(area, (left + w + 2 * GAP, top), false, h)
        })
    })
}
