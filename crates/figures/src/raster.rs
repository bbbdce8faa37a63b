//! The shared renderer of matrix-like figures (heatmaps, panel grids, 2D scenes, saliency
//! maps): one or more panels of cells, each with integer index ticks, row 0 at the top, plus
//! a key (colour bar or legend) for the whole figure.
//!
//! Sizing: a panel's cells are squares scaled to fit `max_side` pixels. When a cell gets at
//! least two pixels and rounding its size down loses under 15 % of the panel, cells are
//! pixel-exact (all the same integer size); otherwise each pixel shows the cell under its
//! centre (nearest-neighbour sampling), which is how matrices larger than the panel are drawn.
//! A single row or column is drawn as a strip at least [`MIN_STRIP`] pixels thick.

use ndarray::ArrayView2;

use crate::axes::{self, AXIS, LABEL_GAP, MARGIN, Side};
use crate::canvas::{Canvas, Rect, Rgb};
use crate::font::TextStyle;
use crate::key::{Key, Placement, draw_marker, expand};

/// Minimum thickness of a one-row or one-column panel.
pub(crate) const MIN_STRIP: f64 = 56.0;
/// Panels shorter than this get their key below rather than on the right.
const KEY_BELOW_UNDER: f64 = 160.0;
/// Horizontal gap between panels (on top of the next panel's tick labels).
const PANEL_GAP: f64 = 28.0;
/// Gap between the plots and a key on their right.
const KEY_GAP: f64 = 24.0;
/// Thickness of cluster boundary and outline lines.
const LINE: f64 = 2.0;

/// One panel of cells.
pub(crate) struct Panel<'a> {
    pub rows: usize,
    pub cols: usize,
    /// Drawn above the panel when not empty.
    pub subtitle: &'a str,
    /// The colour of cell `(row, col)`.
    pub color: &'a dyn Fn(usize, usize) -> Rgb,
    /// Indices where a new block starts: lines before that row and before that column.
    pub boundaries: &'a [usize],
    pub boundary_color: Rgb,
    /// Region ids of the same shape: a line is drawn between neighbouring cells whose ids
    /// differ when one of them is a region (id ≥ 0).
    pub outlines: Option<ArrayView2<'a, i32>>,
    /// Markers at `(row, col)` in cell units, integers at cell centres.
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
    /// Largest width or height of a panel's cells, in pixels.
    pub max_side: f64,
    pub key: Option<Key>,
}

/// Pixel size of a panel of `rows × cols` cells, see the module docs.
pub(crate) fn panel_size(rows: usize, cols: usize, max_side: f64) -> (u32, u32) {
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
            .max(1.0) as u32
    };
    (side(cols), side(rows))
}

/// Which cell the pixel at offset `p` (of `len` pixels) shows, for `n` cells.
fn cell_at(p: u32, len: u32, n: usize) -> usize {
    (((f64::from(p) + 0.5) * n as f64 / f64::from(len)) as usize).min(n - 1)
}

struct Placed<'a> {
    panel: &'a Panel<'a>,
    rect: Rect,
    y_ticks: Vec<(f64, String)>,
    x_ticks: Vec<(f64, String)>,
}

fn ticks(n: usize, start: f64, len: f64) -> Vec<(f64, String)> {
    axes::index_ticks(n, len)
        .into_iter()
        .map(|i| (start + (i as f64 + 0.5) * len / n as f64, i.to_string()))
        .collect()
}

/// Whether to label rows (not for a one-row strip) and columns (not for a one-column strip).
fn tick_axes(panel: &Panel) -> (bool, bool) {
    (
        !(panel.rows == 1 && panel.cols > 1),
        !(panel.cols == 1 && panel.rows > 1),
    )
}

/// Renders `grid`. Every panel must have at least one row and one column.
pub(crate) fn render(grid: &Grid) -> Canvas {
    let columns = grid.columns.clamp(1, grid.panels.len().max(1));
    let rows_of_panels = grid.panels.len().div_ceil(columns);
    let sizes: Vec<(u32, u32)> = grid
        .panels
        .iter()
        .map(|p| panel_size(p.rows, p.cols, grid.max_side))
        .collect();

    // Widths of columns of the grid (tick labels + cells) and heights of its rows.
    let mut tick_w = vec![0.0f64; columns];
    let mut cell_w = vec![0.0f64; columns];
    let mut cell_h = vec![0.0f64; rows_of_panels];
    for (i, (p, &(w, h))) in grid.panels.iter().zip(&sizes).enumerate() {
        let (c, r) = (i % columns, i / columns);
        if tick_axes(p).0 {
            let labels = ticks(p.rows, 0.0, f64::from(h));
            let width = axes::max_label_width(labels.iter().map(|t| &t.1));
            tick_w[c] = tick_w[c].max(axes::left_ticks_width(width));
        }
        cell_w[c] = cell_w[c].max(f64::from(w));
        cell_h[r] = cell_h[r].max(f64::from(h));
    }
    let subtitle_h = if grid.panels.iter().any(|p| !p.subtitle.is_empty()) {
        axes::title_height("x", &TextStyle::SUBTITLE)
    } else {
        0.0
    };
    let row_gap = LABEL_GAP * 2.0;
    let below_panel = axes::bottom_ticks_height();

    let left = MARGIN + axes::axis_label_height(grid.y_label);
    let top = MARGIN + axes::title_height(grid.title, &TextStyle::TITLE);
    let mut col_x = Vec::with_capacity(columns);
    let mut x = left;
    for c in 0..columns {
        x += tick_w[c];
        col_x.push(x);
        x += cell_w[c] + PANEL_GAP;
    }
    let grid_right = x - PANEL_GAP;
    let mut row_y = Vec::with_capacity(rows_of_panels);
    let mut y = top;
    for h in &cell_h {
        y += subtitle_h;
        row_y.push(y);
        y += h + below_panel + row_gap;
    }
    let grid_bottom = y - row_gap;

    let placed: Vec<Placed> = grid
        .panels
        .iter()
        .zip(&sizes)
        .enumerate()
        .map(|(i, (panel, &(w, h)))| {
            let (c, r) = (i % columns, i / columns);
            let x = (col_x[c] + (cell_w[c] - f64::from(w)) / 2.0).round();
            let rect = Rect {
                x,
                y: row_y[r].round(),
                w: f64::from(w),
                h: f64::from(h),
            };
            let (rows_ticked, cols_ticked) = tick_axes(panel);
            Placed {
                panel,
                rect,
                y_ticks: if rows_ticked {
                    ticks(panel.rows, rect.y, rect.h)
                } else {
                    Vec::new()
                },
                x_ticks: if cols_ticked {
                    ticks(panel.cols, rect.x, rect.w)
                } else {
                    Vec::new()
                },
            }
        })
        .collect();

    // The key: right of the grid, along the first row, unless the panels are short strips.
    let x_label_top = grid_bottom + LABEL_GAP;
    let content_bottom = grid_bottom + axes::axis_label_height(grid.x_label);
    let placement = if cell_h[0] < KEY_BELOW_UNDER {
        Placement::Below
    } else {
        Placement::Right
    };
    let (key_len, key_size) = match (&grid.key, placement) {
        (None, _) => (0.0, (0.0, 0.0)),
        (Some(key), Placement::Right) => (cell_h[0], key.size(placement, cell_h[0])),
        (Some(key), Placement::Below) => {
            let len = grid_right - col_x[0];
            (len, key.size(placement, len))
        }
    };
    let (width, height) = match placement {
        Placement::Right => (
            grid_right + KEY_GAP + key_size.0 + MARGIN,
            content_bottom.max(top + subtitle_h + key_size.1) + MARGIN,
        ),
        Placement::Below => (
            grid_right.max(col_x[0] + key_size.0) + MARGIN,
            content_bottom
                + if grid.key.is_some() {
                    LABEL_GAP * 1.5 + key_size.1
                } else {
                    0.0
                }
                + MARGIN,
        ),
    };
    let width = width.max(TextStyle::TITLE.width(grid.title) + 2.0 * MARGIN);
    let mut canvas = Canvas::new(width.ceil() as u32, height.ceil() as u32, Rgb::WHITE);

    for p in &placed {
        draw_panel(&mut canvas, p);
    }
    let grid_center = (col_x[0] + grid_right) / 2.0;
    let title_x = grid_center.max(TextStyle::TITLE.width(grid.title) / 2.0 + MARGIN);
    axes::draw_centered(&mut canvas, grid.title, &TextStyle::TITLE, title_x, MARGIN);
    axes::draw_centered(
        &mut canvas,
        grid.x_label,
        &TextStyle::LABEL,
        grid_center,
        x_label_top,
    );
    let first_row_center = row_y[0] + cell_h[0] / 2.0;
    let y_label_center = if rows_of_panels == 1 {
        first_row_center
    } else {
        (top + grid_bottom) / 2.0
    };
    axes::draw_vertical_label(&mut canvas, grid.y_label, MARGIN, y_label_center);
    if let Some(key) = &grid.key {
        let origin = match placement {
            Placement::Right => (grid_right + KEY_GAP, row_y[0]),
            Placement::Below => (col_x[0], content_bottom + LABEL_GAP * 1.5),
        };
        key.draw(&mut canvas, origin, placement, key_len);
    }
    canvas
}

fn draw_panel(canvas: &mut Canvas, placed: &Placed) {
    let Placed { panel, rect, .. } = placed;
    let (w, h) = (rect.w as u32, rect.h as u32);
    let (rows, cols) = (panel.rows, panel.cols);
    canvas.paint_block(rect.x as i64, rect.y as i64, w, h, |px, py| {
        (panel.color)(cell_at(py, h, rows), cell_at(px, w, cols))
    });
    let x_edge = |col: usize| (rect.x + col as f64 * rect.w / cols as f64).round();
    let y_edge = |row: usize| (rect.y + row as f64 * rect.h / rows as f64).round();
    if let Some(ids) = panel.outlines {
        let outlined = |a: i32, b: i32| a != b && (a >= 0 || b >= 0);
        for r in 0..rows {
            for c in 0..cols {
                if c + 1 < cols && outlined(ids[[r, c]], ids[[r, c + 1]]) {
                    let x = x_edge(c + 1) - LINE / 2.0;
                    let (y0, y1) = (y_edge(r), y_edge(r + 1));
                    canvas.fill_rect(
                        Rect {
                            x,
                            y: y0 - LINE / 2.0,
                            w: LINE,
                            h: y1 - y0 + LINE,
                        },
                        AXIS,
                        1.0,
                    );
                }
                if r + 1 < rows && outlined(ids[[r, c]], ids[[r + 1, c]]) {
                    let y = y_edge(r + 1) - LINE / 2.0;
                    let (x0, x1) = (x_edge(c), x_edge(c + 1));
                    canvas.fill_rect(
                        Rect {
                            x: x0 - LINE / 2.0,
                            y,
                            w: x1 - x0 + LINE,
                            h: LINE,
                        },
                        AXIS,
                        1.0,
                    );
                }
            }
        }
    }
    for &b in panel.boundaries {
        if b > 0 && b < cols {
            let line = Rect {
                x: x_edge(b) - LINE / 2.0,
                y: rect.y,
                w: LINE,
                h: rect.h,
            };
            canvas.fill_rect(line, panel.boundary_color, 1.0);
        }
        if b > 0 && b < rows {
            let line = Rect {
                x: rect.x,
                y: y_edge(b) - LINE / 2.0,
                w: rect.w,
                h: LINE,
            };
            canvas.fill_rect(line, panel.boundary_color, 1.0);
        }
    }
    let cell = (rect.w / cols as f64).min(rect.h / rows as f64);
    let radius = (cell * 0.3).clamp(2.5, 6.0);
    for &(r, c) in panel.points {
        let center = (
            rect.x + (c + 0.5) * rect.w / cols as f64,
            rect.y + (r + 0.5) * rect.h / rows as f64,
        );
        draw_marker(canvas, center, radius);
    }
    canvas.stroke_rect(expand(*rect), AXIS, 1.0);
    axes::draw_ticks(canvas, expand(*rect), Side::Left, &placed.y_ticks);
    axes::draw_ticks(canvas, expand(*rect), Side::Bottom, &placed.x_ticks);
    if !panel.subtitle.is_empty() {
        let top = rect.y - axes::title_height("x", &TextStyle::SUBTITLE);
        axes::draw_centered(
            canvas,
            panel.subtitle,
            &TextStyle::SUBTITLE,
            rect.center_x(),
            top,
        );
    }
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
    fn large_matrices_fill_the_panel() {
        assert_eq!(panel_size(350, 350, 640.0), (640, 640));
        assert_eq!(panel_size(2000, 2000, 640.0), (640, 640));
    }

    #[test]
    fn one_row_is_a_strip() {
        let (w, h) = panel_size(1, 148, 640.0);
        assert_eq!(w, 592);
        assert_eq!(f64::from(h), MIN_STRIP);
    }

    #[test]
    fn pixels_show_the_cell_under_their_centre() {
        let cells: Vec<usize> = (0..6).map(|p| cell_at(p, 6, 3)).collect();
        assert_eq!(cells, [0, 0, 1, 1, 2, 2]);
        // Downsampled: each pixel shows the cell under its centre.
        assert_eq!(cell_at(0, 640, 2000), 1);
        assert_eq!(cell_at(639, 640, 2000), 1998);
    }
}
