//! The shared layout of matrix-like figures (heatmaps, panel grids, 2D scenes, saliency maps):
//! panels of cells in a grid, row 0 on top, each with integer index ticks, one key for the
//! whole figure.
//!
//! Sizing: a panel's cells are squares scaled to fit `max_side` pixels. When a cell gets at
//! least two pixels and rounding its size down loses under 15 % of the panel, cells are
//! pixel-exact (all the same integer size); otherwise each pixel shows the cell under its
//! centre. A single row or column is drawn as a strip at least [`MIN_STRIP`] pixels thick,
//! with the key below it.

use ndarray::ArrayView2;

use crate::colormap::Rgb;
use crate::draw::{
    self, AXIS, Area, Axis, Drawn, GAP, Key, LABEL_ROOM, MARGIN, SUBTITLE, TICK, TITLE_ROOM,
    X_TICK_ROOM, text_width,
};
use crate::error::FigureError;

/// Minimum thickness of a one-row or one-column panel.
pub(crate) const MIN_STRIP: f64 = 56.0;
/// Panels shorter than this get their key below rather than on the right.
const KEY_BELOW_UNDER: i32 = 160;
/// Horizontal gap between panels (on top of the next panel's tick labels).
const PANEL_GAP: i32 = 28;
/// Thickness of cluster boundary and outline lines.
const LINE: i32 = 2;

/// One panel: `rows × cols` entries on its axes, painted as a `drawn` grid of cells (fewer
/// when the matrix was reduced to block means).
pub(crate) struct Panel<'a> {
    pub rows: usize,
    pub cols: usize,
    pub drawn: (usize, usize),
    /// Drawn above the panel when not empty.
    pub subtitle: &'a str,
    /// The colour of drawn cell `(row, col)`.
    pub color: &'a dyn Fn(usize, usize) -> Rgb,
    /// Drawn cells before which a line runs: across the rows (first) and the columns.
    pub boundaries: (Vec<usize>, Vec<usize>),
    pub boundary_color: Rgb,
    /// Region ids of the drawn shape: a line is drawn between neighbouring cells whose ids
    /// differ when one of them is a region (id ≥ 0).
    pub outlines: Option<ArrayView2<'a, i32>>,
    /// Markers at `(row, col)` in drawn cells, integers at cell centres.
    pub points: &'a [(f64, f64)],
}

/// A figure made of panels laid out in a grid, with one key.
pub(crate) struct Grid<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub panels: &'a [Panel<'a>],
    /// Panels per grid row.
    pub columns: usize,
    /// Largest width or height of a panel, in pixels.
    pub max_side: f64,
    pub key: Option<Key>,
}

/// Pixel size of a panel of `rows × cols` cells, see the module docs.
pub(crate) fn panel_size(rows: usize, cols: usize, max_side: f64) -> (i32, i32) {
    let fit = (max_side / cols as f64).min(max_side / rows as f64);
    let cell = if fit >= 2.0 && fit.floor() / fit >= 0.85 {
        fit.floor()
    } else {
        fit
    };
    let side = |n: usize| {
        (n as f64 * cell)
            .round()
            .max(MIN_STRIP.min(max_side))
            .max(1.0) as i32
    };
    (side(cols), side(rows))
}

/// Which of `n` cells the pixel at offset `p` of `len` pixels shows (the one under its centre).
pub(crate) fn cell_at(p: i32, len: i32, n: usize) -> usize {
    (((f64::from(p) + 0.5) * n as f64 / f64::from(len)) as usize).min(n - 1)
}

/// Index ticks of a panel: none along a strip's length-one side.
fn ticks(panel: &Panel, (w, h): (i32, i32)) -> (Vec<f64>, Vec<f64>) {
    let axis = |n: usize, len: i32, shown: bool| {
        if shown {
            draw::index_ticks(n, len)
                .into_iter()
                .map(|i| i as f64)
                .collect()
        } else {
            Vec::new()
        }
    };
    let (rows, cols) = (panel.rows, panel.cols);
    (
        axis(rows, h, !(rows == 1 && cols > 1)),
        axis(cols, w, !(cols == 1 && rows > 1)),
    )
}

/// Renders `grid` to `path`. Every panel must have at least one row and one column.
pub(crate) fn render(path: &std::path::Path, grid: &Grid) -> Result<(), FigureError> {
    let columns = grid.columns.clamp(1, grid.panels.len().max(1));
    let sizes: Vec<(i32, i32)> = grid
        .panels
        .iter()
        .map(|p| panel_size(p.drawn.0, p.drawn.1, grid.max_side))
        .collect();
    let mut tick_w = vec![0; columns];
    let mut cell_w = vec![0; columns];
    let mut cell_h = vec![0; grid.panels.len().div_ceil(columns)];
    for (i, (p, &size)) in grid.panels.iter().zip(&sizes).enumerate() {
        let widest = ticks(p, size)
            .0
            .iter()
            .map(|t| text_width(&t.to_string(), &TICK))
            .max();
        tick_w[i % columns] = tick_w[i % columns].max(widest.map_or(0, |w| w + 12));
        cell_w[i % columns] = cell_w[i % columns].max(size.0);
        cell_h[i / columns] = cell_h[i / columns].max(size.1);
    }
    let subtitle_h = if grid.panels.iter().any(|p| !p.subtitle.is_empty()) {
        30
    } else {
        0
    };
    let left = MARGIN
        + if grid.y_label.is_empty() {
            0
        } else {
            LABEL_ROOM
        };
    let top = if grid.title.is_empty() {
        MARGIN
    } else {
        MARGIN + TITLE_ROOM
    };
    // Where each column of panels starts (after its tick labels) and each row (under its
    // subtitles).
    let (mut col_x, mut row_y) = (
        Vec::with_capacity(columns),
        Vec::with_capacity(cell_h.len()),
    );
    let mut at = left;
    for (&ticks, &cells) in tick_w.iter().zip(&cell_w) {
        col_x.push(at + ticks);
        at += ticks + cells + PANEL_GAP;
    }
    at = top;
    for &cells in &cell_h {
        row_y.push(at + subtitle_h);
        at += subtitle_h + cells + X_TICK_ROOM + 2 * GAP;
    }
    let grid_right = col_x[columns - 1] + cell_w[columns - 1];
    let grid_bottom = row_y[row_y.len() - 1] + cell_h[cell_h.len() - 1] + X_TICK_ROOM;
    let content_bottom = grid_bottom
        + if grid.x_label.is_empty() {
            0
        } else {
            LABEL_ROOM
        };
    let below = cell_h[0] < KEY_BELOW_UNDER;
    let key_len = if below {
        grid_right - col_x[0]
    } else {
        cell_h[0]
    };
    let key_size = grid.key.as_ref().map_or((0, 0), |k| k.size(below, key_len));
    let key_at = if below {
        (col_x[0], content_bottom + GAP)
    } else {
        (grid_right + 2 * GAP, row_y[0])
    };
    let width = if below {
        grid_right.max(col_x[0] + key_size.0)
    } else {
        key_at.0 + key_size.0
    } + MARGIN;
    let height = if below {
        key_at.1 + key_size.1
    } else {
        content_bottom.max(key_at.1 + key_size.1)
    } + MARGIN;
    draw::write_figure(path, (width, height), |area| {
        for (i, (panel, &(w, h))) in grid.panels.iter().zip(&sizes).enumerate() {
            let x = col_x[i % columns] + (cell_w[i % columns] - w) / 2;
            draw_panel(
                area,
                panel,
                (x, row_y[i / columns], w, h),
                tick_w[i % columns],
            )?;
        }
        draw::title(area, grid.title, width)?;
        let center = (col_x[0] + grid_right) / 2;
        let y_center = if cell_h.len() == 1 {
            row_y[0] + cell_h[0] / 2
        } else {
            (top + grid_bottom) / 2
        };
        draw::axis_labels(
            area,
            (grid.x_label, (center, grid_bottom + 4)),
            (grid.y_label, y_center),
        )?;
        grid.key
            .as_ref()
            .map_or(Ok(()), |key| key.draw(area, key_at, below, key_len))
    })
}

fn draw_panel(
    area: &Area,
    panel: &Panel,
    (x, y, w, h): (i32, i32, i32, i32),
    tick_w: i32,
) -> Drawn {
    let (rows, cols) = panel.drawn;
    draw::fill(area, (x, y, w, h), |c, r| {
        (panel.color)(cell_at(r, h, rows), cell_at(c, w, cols))
    })?;
    let x_edge = |c: usize| x + (c as f64 * f64::from(w) / cols as f64).round() as i32;
    let y_edge = |r: usize| y + (r as f64 * f64::from(h) / rows as f64).round() as i32;
    // Lines LINE pixels thick centred on the cell edges: across at row edge `r`, down at
    // column edge `c`, spanning cells `from..to`.
    let across = |r: usize, (from, to): (usize, usize)| {
        (
            x_edge(from),
            y_edge(r) - LINE / 2,
            x_edge(to) - x_edge(from),
            LINE,
        )
    };
    let down = |c: usize, (from, to): (usize, usize)| {
        (
            x_edge(c) - LINE / 2,
            y_edge(from),
            LINE,
            y_edge(to) - y_edge(from),
        )
    };
    if let Some(ids) = panel.outlines {
        let outlined = |a: i32, b: i32| a != b && (a >= 0 || b >= 0);
        for ((r, c), &id) in ids.indexed_iter() {
            if c + 1 < cols && outlined(id, ids[[r, c + 1]]) {
                draw::fill_rect(area, down(c + 1, (r, r + 1)), AXIS)?;
            }
            if r + 1 < rows && outlined(id, ids[[r + 1, c]]) {
                draw::fill_rect(area, across(r + 1, (c, c + 1)), AXIS)?;
            }
        }
    }
    for &r in panel.boundaries.0.iter().filter(|&&r| r > 0 && r < rows) {
        draw::fill_rect(area, across(r, (0, cols)), panel.boundary_color)?;
    }
    for &c in panel.boundaries.1.iter().filter(|&&c| c > 0 && c < cols) {
        draw::fill_rect(area, down(c, (0, rows)), panel.boundary_color)?;
    }
    let cell = (f64::from(w) / cols as f64).min(f64::from(h) / rows as f64);
    let radius = (cell * 0.3).clamp(2.5, 6.0).round() as i32;
    for &(r, c) in panel.points {
        let at = (
            x + ((c + 0.5) * f64::from(w) / cols as f64) as i32,
            y + ((r + 0.5) * f64::from(h) / rows as f64) as i32,
        );
        draw::marker(area, at, radius)?;
    }
    // Axes in entry units: entry i spans [i - 0.5, i + 0.5], row 0 on top.
    let (y_ticks, x_ticks) = ticks(panel, (w, h));
    let axis = |ticks: Vec<f64>, range| Axis {
        range,
        ticks: ticks.into_iter().map(|t| (t, t.to_string())).collect(),
    };
    let (n_rows, n_cols) = (panel.rows as f64, panel.cols as f64);
    let axes = (
        axis(x_ticks, (-0.5, n_cols - 0.5)),
        axis(y_ticks, (n_rows - 0.5, -0.5)),
    );
    draw::axes(area, (x, y, w, h), tick_w + 1, axes, false)?;
    draw::frame(area, (x, y, w, h), AXIS)?;
    draw::text(
        area,
        panel.subtitle,
        &SUBTITLE,
        (x + w / 2, y - 26),
        draw::TOP,
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_matrices_get_exact_integer_cells() {
        assert_eq!(panel_size(27, 27, 640.0), (621, 621));
        assert_eq!(panel_size(1, 1, 640.0), (640, 640));
        assert_eq!(panel_size(10, 20, 640.0), (640, 320));
    }

    #[test]
    fn large_matrices_fill_the_panel_and_one_row_is_a_strip() {
        assert_eq!(panel_size(350, 350, 640.0), (640, 640));
        assert_eq!(panel_size(640, 640, 640.0), (640, 640));
        assert_eq!(panel_size(1, 148, 640.0), (592, MIN_STRIP as i32));
    }

    #[test]
    fn pixels_show_the_cell_under_their_centre() {
        let cells: Vec<usize> = (0..6).map(|p| cell_at(p, 6, 3)).collect();
        assert_eq!(cells, [0, 0, 1, 1, 2, 2]);
        assert_eq!((cell_at(0, 250, 640), cell_at(249, 250, 640)), (1, 638));
    }
}
