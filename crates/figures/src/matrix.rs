//! Heatmaps of matrices, one or several side by side sharing a colour bar ([`heatmap`]), and
//! the panels of cells that heatmaps, 2D scenes and binary maps are drawn as.
//!
//! Cell `(i, j)` of a matrix is drawn at row `i` from the top and column `j` from the left,
//! as a matrix is printed. Values are mapped through the colour map over the value range and
//! clamped to its ends; NaN and infinite cells are drawn in [`MISSING`](crate::MISSING) grey and
//! the colour bar then shows a "missing" swatch.
//!
//! A matrix is a [`Matrix`]: a view, or `rows × cols` entries filled a row at a time, so that
//! a large matrix need never be held, as floats or as integers over a common divisor (counts
//! over scenes, differences of positions). Each is first reduced to its [`block_means`] (at
//! most [`MAX_BLOCKS`] blocks a side) in one pass over its rows: drawing costs O(pixels +
//! entries) time and O(pixels + one row per thread) memory, and a matrix within the budget
//! keeps its entries. Integer blocks are summed exactly (a vectorised integer sum, several
//! times faster than a float one in reading order), so their means are correctly rounded.
//! Each pixel then shows the block under its centre; a cluster boundary, given in entries, is
//! drawn at the start of the block that holds it.
//!
//! Sizing: cells are squares scaled to fit the panel. When a cell gets at least two pixels and
//! rounding its size down loses under 15 % of the panel, cells are pixel-exact (all the same
//! integer size). A single row or column is drawn as a strip at least [`MIN_STRIP`] pixels
//! thick, with the key below it.
//!
//! ```
//! use ndarray::array;
//! use umwelt_figures::{Matrix, block_means};
//!
//! // 3 × 3 entries into 2 × 2 blocks: rows and columns split at 3 / 2 = 1 (0..1 and 1..3).
//! let m = array![[1.0, 2.0, 4.0], [3.0, f64::NAN, 5.0], [0.0, 1.0, 2.0]];
//! let fill = |i: usize, row: &mut [f64]| row.copy_from_slice(m.row(i).as_slice().unwrap());
//! let rows = Matrix::Rows { rows: 3, cols: 3, fill: &fill };
//! let b = array![[1.0, 3.0], [1.5, 2.6666666666666665]];
//! assert_eq!((block_means(m.view().into(), 2), block_means(rows, 2)), (b.clone(), b));
//! // Counts over 4 scenes: entry (i, j) is counts[i][j] / 4, each block's mean its exact sum
//! // over its size times 4.
//! let counts = array![[4i64, 2, 1], [0, 3, 3], [1, 1, 4]];
//! let fill = |i: usize, row: &mut [i64]| row.copy_from_slice(counts.row(i).as_slice().unwrap());
//! let integers = Matrix::Integers { rows: 3, cols: 3, divisor: 4.0, fill: &fill };
//! assert_eq!(block_means(integers, 2), array![[1.0, 0.375], [0.125, 0.6875]]);
//! ```

use ndarray::{Array2, ArrayView2};
use rayon::prelude::*;

use crate::colormap::{Colormap, Rgb};
use crate::draw::{self, AXIS, Area, Drawn, Key, Rect};
use crate::error::{self, FigureError};
use crate::layout::{self, Axis, Labels, Plot};

/// Most blocks along each side of a drawn matrix (the side of a lone heatmap, in pixels).
pub const MAX_BLOCKS: usize = 640;
/// Minimum thickness of a one-row or one-column panel.
pub(crate) const MIN_STRIP: f64 = 56.0;
/// Thickness of cluster boundary and outline lines.
const LINE: i32 = 2;

/// The entries of a matrix to draw.
#[derive(Clone, Copy)]
pub enum Matrix<'a> {
    /// A matrix in memory.
    View(ArrayView2<'a, f64>),
    /// A `rows × cols` matrix whose row `i` is written by `fill(i, row)` into `row` (of length
    /// `cols`, its content unspecified before); rows are asked for once each, from several
    /// threads.
    Rows {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// Writes a row.
        fill: &'a (dyn Fn(usize, &mut [f64]) + Sync),
    },
    /// A `rows × cols` matrix of integers over a common divisor: entry `(i, j)` is
    /// `row[j] / divisor`, where `fill(i, row)` writes row `i` of the integers (as for
    /// [`Matrix::Rows`]). Every entry is finite; each block's mean is its integer sum (exact)
    /// divided by its size times `divisor`, rounded once, so a block of one entry is
    /// `row[j] as f64 / divisor`, bit for bit.
    Integers {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// What every integer is divided by; finite and positive.
        divisor: f64,
        /// Writes a row of integers.
        fill: &'a (dyn Fn(usize, &mut [i64]) + Sync),
    },
}

impl<'a> From<ArrayView2<'a, f64>> for Matrix<'a> {
    fn from(view: ArrayView2<'a, f64>) -> Self {
        Matrix::View(view)
    }
}

impl Matrix<'_> {
    /// Rows and columns.
    pub fn dim(&self) -> (usize, usize) {
        match self {
            Matrix::View(v) => v.dim(),
            Matrix::Rows { rows, cols, .. } | Matrix::Integers { rows, cols, .. } => (*rows, *cols),
        }
    }
}

/// The entries of a matrix as they are summed into blocks: floats summed in reading order
/// (the missing ones left out), or integers summed exactly.
trait Entry: Copy + Send + Sync {
    /// A block's running sum.
    type Sum: Copy + Default + Send;
    /// Adds `values` (part of one row of a block) to the block's sum and count of entries.
    fn accumulate(sum: &mut Self::Sum, count: &mut u64, values: &[Self]);
}

impl Entry for f64 {
    type Sum = f64;
    fn accumulate(sum: &mut f64, count: &mut u64, values: &[f64]) {
        for &v in values {
            // Branch-free: a missing entry adds +0.0, which leaves any sum begun at +0.0 as
            // it is, and 0 to the count.
            let finite = v.is_finite();
            (*sum, *count) = (
                *sum + if finite { v } else { 0.0 },
                *count + u64::from(finite),
            );
        }
    }
}

impl Entry for i64 {
    type Sum = i64;
    fn accumulate(sum: &mut i64, count: &mut u64, values: &[i64]) {
        // Integer addition is associative: the compiler vectorises it, and any order is exact.
        *sum += values.iter().sum::<i64>();
        *count += values.len() as u64;
    }
}

/// The block sums and entry counts of the `rows × cols` matrix whose row `i`
/// `row(i, buffer, add)` hands to `add` (written into `buffer` if it needs to be), in
/// `br × bc` blocks (row-major).
///
/// Rows of blocks run in parallel, each block summed by one thread in reading order: the same
/// sums for any thread count.
fn block_sums<T: Entry>(
    (rows, cols): (usize, usize),
    (br, bc): (usize, usize),
    row: impl Fn(usize, &mut Vec<T>, &mut dyn FnMut(&[T])) + Sync,
) -> (Vec<T::Sum>, Vec<u64>) {
    let (row_starts, col_starts) = (block_starts(rows, br), block_starts(cols, bc));
    let (mut sums, mut counts) = (vec![T::Sum::default(); br * bc], vec![0u64; br * bc]);
    let block_row = |r: usize, sums: &mut [T::Sum], counts: &mut [u64]| {
        let mut buffer = Vec::new();
        for i in row_starts[r]..row_starts[r + 1] {
            row(i, &mut buffer, &mut |row| {
                for ((sum, count), block) in sums
                    .iter_mut()
                    .zip(counts.iter_mut())
                    .zip(col_starts.windows(2))
                {
                    T::accumulate(sum, count, &row[block[0]..block[1]]);
                }
            });
        }
    };
    let rows_of_blocks = sums.par_chunks_mut(bc).zip(counts.par_chunks_mut(bc));
    rows_of_blocks
        .enumerate()
        .for_each(|(r, (s, c))| block_row(r, s, c));
    (sums, counts)
}

/// `data` reduced to at most `max_blocks × max_blocks` blocks, and whether any entry is
/// missing, in one pass over its rows; see [`block_means`].
fn reduce(data: &Matrix, max_blocks: usize) -> (Array2<f64>, bool) {
    let (rows, cols) = data.dim();
    let blocks = (rows.min(max_blocks.max(1)), cols.min(max_blocks.max(1)));
    // Each block's mean of its counted entries, NaN when it has none.
    fn means<S: Copy>(sums: &[S], counts: &[u64], mean: impl Fn(S, u64) -> f64) -> Vec<f64> {
        let mean = |(&s, &n): (&S, &u64)| if n == 0 { f64::NAN } else { mean(s, n) };
        sums.iter().zip(counts).map(mean).collect()
    }
    let float = |s: f64, n: u64| s / n as f64;
    let (means, counted) = match *data {
        Matrix::View(v) => {
            let (sums, counts) = block_sums((rows, cols), blocks, |i, buffer, add| {
                match v.row(i).to_slice() {
                    Some(row) => add(row),
                    None => {
                        buffer.clear();
                        buffer.extend(v.row(i));
                        add(buffer);
                    }
                }
            });
            (means(&sums, &counts, float), counts.iter().sum::<u64>())
        }
        Matrix::Rows { fill, .. } => {
            let (sums, counts) = block_sums((rows, cols), blocks, |i, buffer, add| {
                buffer.resize(cols, 0.0);
                fill(i, buffer);
                add(buffer);
            });
            (means(&sums, &counts, float), counts.iter().sum::<u64>())
        }
        Matrix::Integers { divisor, fill, .. } => {
            let (sums, counts) = block_sums((rows, cols), blocks, |i, buffer, add| {
                buffer.resize(cols, 0);
                fill(i, buffer);
                add(buffer);
            });
            let exact = |s: i64, n: u64| s as f64 / (n as f64 * divisor);
            (means(&sums, &counts, exact), counts.iter().sum::<u64>())
        }
    };
    (
        Array2::from_shape_vec(blocks, means).expect("br * bc means"),
        counted < (rows * cols) as u64,
    )
}

/// Where the `blocks` blocks of `n` entries start, and `n`: block `k` holds entries
/// `k * n / blocks .. (k + 1) * n / blocks` (integer division).
fn block_starts(n: usize, blocks: usize) -> Vec<usize> {
    (0..=blocks).map(|k| k * n / blocks).collect()
}

/// `data` reduced to at most `max_blocks × max_blocks` blocks: an axis of `n` entries is split
/// into `b = min(n, max_blocks)` blocks (at least one), block `k` holding entries
/// `k * n / b .. (k + 1) * n / b` (integer division, so blocks differ in size by at most one
/// entry). Each block is the mean of its finite entries, summed in reading order, NaN (missing)
/// when it has none; a matrix within the budget keeps its values, NaN for infinite ones. The
/// blocks of [`Matrix::Integers`] are summed exactly and their means rounded once. One pass
/// over the rows of `data`.
pub fn block_means(data: Matrix, max_blocks: usize) -> Array2<f64> {
    reduce(&data, max_blocks).0
}

/// Pixel size of a panel of `rows × cols` cells at most `max_side` pixels a side (see the
/// module docs).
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
fn cell_at(p: i32, len: i32, n: usize) -> usize {
    (((f64::from(p) + 0.5) * n as f64 / f64::from(len)) as usize).min(n - 1)
}

/// A panel of cells: `entries` (rows, columns) on its axes, painted as a `drawn` grid of cells
/// (fewer when a matrix was reduced to block means).
pub(crate) struct Cells<'a> {
    pub entries: (usize, usize),
    pub drawn: (usize, usize),
    /// The colour of drawn cell `(row, col)`.
    pub color: &'a dyn Fn(usize, usize) -> Rgb,
    /// Drawn cells before which a line runs: across the rows (first) and the columns.
    pub boundaries: (Vec<usize>, Vec<usize>),
    pub boundary_color: Rgb,
    /// Region ids of the drawn cells: a line is drawn between neighbouring cells whose ids
    /// differ when one of them is a region (id ≥ 0).
    pub outlines: Option<ArrayView2<'a, i32>>,
    /// Markers at `(row, col)` in drawn cells, integers at cell centres.
    pub points: &'a [(f64, f64)],
}

impl<'a> Cells<'a> {
    /// A panel of `dim` cells, one per entry, coloured by `color`, with no lines or markers.
    pub fn new(dim: (usize, usize), color: &'a dyn Fn(usize, usize) -> Rgb) -> Self {
        let (boundaries, boundary_color) = ((Vec::new(), Vec::new()), Rgb::BLACK);
        Cells {
            entries: dim,
            drawn: dim,
            color,
            boundaries,
            boundary_color,
            outlines: None,
            points: &[],
        }
    }

    /// The panel as a plot at most `max_side` pixels a side, ticked in entries (entry `i`
    /// spans `[i - 0.5, i + 0.5]`, row 0 on top), with no ticks along a strip's length.
    fn plot<'s>(&self, max_side: f64, subtitle: &'s str) -> Plot<'s> {
        let size = panel_size(self.drawn.0, self.drawn.1, max_side);
        let (rows, cols) = self.entries;
        let axis = |n: usize, len: i32, shown: bool, range| Axis {
            range,
            ticks: match shown {
                true => draw::index_ticks(n, len)
                    .into_iter()
                    .map(|i| (i as f64, i.to_string()))
                    .collect(),
                false => Vec::new(),
            },
        };
        Plot {
            size,
            x: axis(
                cols,
                size.0,
                !(cols == 1 && rows > 1),
                (-0.5, cols as f64 - 0.5),
            ),
            y: axis(
                rows,
                size.1,
                !(rows == 1 && cols > 1),
                (rows as f64 - 0.5, -0.5),
            ),
            grid: false,
            subtitle,
        }
    }

    fn draw(&self, area: &Area, (x, y, w, h): Rect) -> Drawn {
        let (rows, cols) = self.drawn;
        draw::fill(area, (x, y, w, h), |c, r| {
            (self.color)(cell_at(r, h, rows), cell_at(c, w, cols))
        })?;
        let x_edge = |c: usize| x + (c as f64 * f64::from(w) / cols as f64).round() as i32;
        let y_edge = |r: usize| y + (r as f64 * f64::from(h) / rows as f64).round() as i32;
        // Lines LINE pixels thick centred on the cell edges: across at row edge `r`, down at
        // column edge `c`, spanning cells `from..to`.
        let across = |r, (from, to)| {
            (
                x_edge(from),
                y_edge(r) - LINE / 2,
                x_edge(to) - x_edge(from),
                LINE,
            )
        };
        let down = |c, (from, to)| {
            (
                x_edge(c) - LINE / 2,
                y_edge(from),
                LINE,
                y_edge(to) - y_edge(from),
            )
        };
        if let Some(ids) = self.outlines {
            let outlined = |a: i32, b: i32| a != b && (a >= 0 || b >= 0);
            for ((r, c), &id) in ids.indexed_iter() {
                if c + 1 < cols && outlined(id, ids[[r, c + 1]]) {
                    draw::rect(area, down(c + 1, (r, r + 1)), AXIS, 1.0)?;
                }
                if r + 1 < rows && outlined(id, ids[[r + 1, c]]) {
                    draw::rect(area, across(r + 1, (c, c + 1)), AXIS, 1.0)?;
                }
            }
        }
        for &r in self.boundaries.0.iter().filter(|&&r| r > 0 && r < rows) {
            draw::rect(area, across(r, (0, cols)), self.boundary_color, 1.0)?;
        }
        for &c in self.boundaries.1.iter().filter(|&&c| c > 0 && c < cols) {
            draw::rect(area, down(c, (0, rows)), self.boundary_color, 1.0)?;
        }
        let cell = (f64::from(w) / cols as f64).min(f64::from(h) / rows as f64);
        let radius = (cell * 0.3).clamp(2.5, 6.0).round() as i32;
        for &(r, c) in self.points {
            let at = |v: f64, len: i32, n: usize| ((v + 0.5) * f64::from(len) / n as f64) as i32;
            draw::marker(area, (x + at(c, w, cols), y + at(r, h, rows)), radius)?;
        }
        Ok(())
    }
}

/// Draws `panels` (with their subtitles), `columns` to a row, each at most `max_side` pixels.
pub(crate) fn panels(
    labels: &Labels,
    panels: &[(Cells, &str)],
    columns: usize,
    max_side: f64,
) -> Result<Vec<u8>, FigureError> {
    let plots: Vec<Plot> = panels
        .iter()
        .map(|(cells, subtitle)| cells.plot(max_side, subtitle))
        .collect();
    layout::render(labels, &plots, columns, |i, _, area, rect| {
        panels[i].0.draw(area, rect)
    })
}

/// One matrix of a [`Heatmap`].
#[derive(Clone, Copy)]
pub struct HeatmapPanel<'a> {
    /// The matrix; at least one row and one column. Panels may differ in size.
    pub data: Matrix<'a>,
    /// Drawn above the panel, e.g. `"after scene 5"` (may be empty).
    pub subtitle: &'a str,
    /// Indices where a new block (cluster) starts: a line is drawn before that row and before
    /// that column. Each must be at most the number of rows or columns; 0 and the size itself
    /// are the matrix edges and draw nothing.
    pub boundaries: &'a [usize],
}

impl<'a> HeatmapPanel<'a> {
    /// A panel of `data` with no subtitle and no boundaries.
    pub fn new(data: impl Into<Matrix<'a>>) -> Self {
        HeatmapPanel {
            data: data.into(),
            subtitle: "",
            boundaries: &[],
        }
    }
}

/// Matrices drawn as coloured cells in a grid, sharing one value range and one colour bar,
/// e.g. the matrix C, or C after scenes 1, 5, 50 and 351.
#[derive(Clone, Copy, Default)]
pub struct Heatmap<'a> {
    /// The panels, laid out left to right and top to bottom; at least one.
    pub panels: &'a [HeatmapPanel<'a>],
    /// Panels per row; 0 puts them all in one row.
    pub columns: usize,
    /// Title above the figure (may be empty).
    pub title: &'a str,
    /// Label under the columns, e.g. `"entry j"`.
    pub x_label: &'a str,
    /// Label left of the rows, e.g. `"entry i"`.
    pub y_label: &'a str,
    /// Label along the colour bar, e.g. `"P(transition)"` (may be empty).
    pub value_label: &'a str,
    /// Values mapped to the ends of the colour map, finite with low < high; `None` takes the
    /// least and greatest finite cell drawn (after reduction to block means).
    pub range: Option<(f64, f64)>,
    /// The colour map.
    pub colormap: Colormap,
}

/// Draws `fig` as PNG: a lone panel about 640 pixels a side (about 800 × 720 pixels in all for
/// a square matrix), several sharing about 1000 pixels of width per row (at most 480 and at
/// least 220 pixels per panel).
///
/// # Errors
/// [`FigureError::Empty`] for no panels or a matrix without cells, [`FigureError::Invalid`] for
/// a bad range or a boundary past the matrix.
pub fn heatmap(fig: &Heatmap) -> Result<Vec<u8>, FigureError> {
    error::non_empty("panel list", fig.panels.len())?;
    for (k, p) in fig.panels.iter().enumerate() {
        let (rows, cols) = p.data.dim();
        error::non_empty(
            &format!("matrix of panel {k} (shape [{rows}, {cols}])"),
            rows * cols,
        )?;
        if let Matrix::Integers { divisor, .. } = p.data
            && !(divisor.is_finite() && divisor > 0.0)
        {
            return Err(error::invalid(
                "divisor",
                format!("{divisor} for panel {k} (finite and positive)"),
            ));
        }
        if let Some(&b) = p.boundaries.iter().find(|&&b| b > rows.max(cols)) {
            return Err(error::invalid(
                "boundary",
                format!("{b} is past the {rows}x{cols} matrix of panel {k}"),
            ));
        }
    }
    let reduced: Vec<_> = fig
        .panels
        .iter()
        .map(|p| reduce(&p.data, MAX_BLOCKS))
        .collect();
    let range = error::range("value range", fig.range, reduced.iter().flat_map(|r| &r.0))?;
    let colormap = fig.colormap;
    let colors: Vec<_> = reduced
        .iter()
        .map(|(m, _)| move |i, j| colormap.map(m[[i, j]], range))
        .collect();
    let cells: Vec<_> = fig
        .panels
        .iter()
        .zip(&reduced)
        .zip(&colors)
        .map(|((p, (m, _)), color)| {
            let (rows, cols) = p.data.dim();
            // The block holding each boundary entry (at most `n`, which is past the last block).
            let at = |n: usize, blocks: usize| {
                let starts = block_starts(n, blocks);
                let within = p.boundaries.iter().filter(|&&b| b <= n);
                within
                    .map(|&b| starts.partition_point(|&s| s <= b) - 1)
                    .collect()
            };
            let cells = Cells {
                entries: (rows, cols),
                boundaries: (at(rows, m.nrows()), at(cols, m.ncols())),
                boundary_color: colormap.overlay(),
                ..Cells::new(m.dim(), color)
            };
            (cells, p.subtitle)
        })
        .collect();
    let columns = if fig.columns == 0 {
        fig.panels.len()
    } else {
        fig.columns
    };
    let side = match fig.panels.len() {
        1 => 640.0,
        n => (1000.0 / columns.min(n) as f64).clamp(220.0, 480.0),
    };
    let missing = reduced.iter().any(|r| r.1);
    let key = Key::ColorBar(colormap, range, fig.value_label.to_owned(), missing);
    let labels = Labels::new((fig.title, fig.x_label, fig.y_label), Some(key));
    panels(&labels, &cells, columns, side)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_matrices_get_exact_integer_cells_large_ones_fill_the_panel() {
        assert_eq!(panel_size(27, 27, 640.0), (621, 621));
        assert_eq!(panel_size(10, 20, 640.0), (640, 320));
        assert_eq!(panel_size(350, 350, 640.0), (640, 640));
        assert_eq!(panel_size(1, 148, 640.0), (592, MIN_STRIP as i32));
    }

    #[test]
    fn pixels_show_the_cell_under_their_centre() {
        let cells: Vec<usize> = (0..6).map(|p| cell_at(p, 6, 3)).collect();
        assert_eq!(cells, [0, 0, 1, 1, 2, 2]);
        assert_eq!((cell_at(0, 250, 640), cell_at(249, 250, 640)), (1, 638));
    }
}
