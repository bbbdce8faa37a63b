//! Heatmaps of matrices, one or several sharing a colour bar ([`heatmap`]), and the panels of
//! cells that heatmaps, 2D scenes and binary maps are drawn as: row 0 on top, each pixel the
//! cell under its centre, cells square and of one integer size when a cell gets at least two
//! pixels and rounding down loses under 15 % of the panel; a single row or column is a strip.
//!
//! A [`Matrix`] larger than [`MAX_BLOCKS`] a side is drawn from its [`block_means`], computed
//! in one pass over its rows in O(one row per thread) memory; a cluster boundary is drawn at
//! the start of the block that holds it.

use ndarray::{Array2, ArrayView2};
use rayon::prelude::*;

use crate::colormap::{Colormap, MISSING, Rgb};
use crate::error::{self, FigureError};
use crate::figure::{self, Area, Axis, Drawn, Key, Plot, Rect, Swatch};

/// Most blocks along each side of a drawn matrix (the side of a lone heatmap, in pixels).
pub const MAX_BLOCKS: usize = 640;
/// Thickness of a one-row or one-column panel; of cluster boundaries and outlines.
const MIN_STRIP: f64 = 56.0;
const LINE: i32 = 2;

/// The entries of a matrix to draw.
#[derive(Clone, Copy)]
pub enum Matrix<'a> {
    /// A matrix in memory.
    View(ArrayView2<'a, f64>),
    /// A `rows × cols` matrix whose row `i` `fill(i, row)` writes into `row` (of length `cols`,
    /// its content unspecified before); each row is asked for once, from several threads.
    Rows {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// Writes a row.
        fill: &'a (dyn Fn(usize, &mut [f64]) + Sync),
    },
    /// Integers over a divisor, entry `(i, j)` being `row[j] / divisor` for the row `fill(i,
    /// row)` writes: each block's mean is its exact sum over its size times `divisor`.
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
    /// Integers over a divisor given already reduced: the exact sum of each of the `blocks`
    /// blocks that [`block_starts`] splits the axes into. Each block's mean is its sum over its
    /// size times `divisor`, bit for bit what [`Matrix::Integers`] gives for the same integers
    /// reduced to the same blocks; the panel draws these blocks as they are (at most
    /// [`MAX_BLOCKS`] a side, and at least one entry each).
    BlockSums {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// Blocks along the rows and along the columns.
        blocks: (usize, usize),
        /// What every integer is divided by; finite and positive.
        divisor: f64,
        /// The blocks' sums, row by row of blocks (`blocks.0 × blocks.1` of them).
        sums: &'a [i64],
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
            Matrix::Rows { rows, cols, .. }
            | Matrix::Integers { rows, cols, .. }
            | Matrix::BlockSums { rows, cols, .. } => (*rows, *cols),
        }
    }
}

/// Entries as they are summed into blocks: floats in reading order (missing ones left out), or
/// integers, exactly.
trait Entry: Copy + Default + Send + Sync {
    /// Adds `values` (part of a row of a block) to the block's sum and count of entries.
    fn accumulate(sum: &mut Self, count: &mut u64, values: &[Self]);
    /// The mean of `count` entries summing to `sum`, over `divisor`.
    fn mean(sum: Self, count: u64, divisor: f64) -> f64;
}

impl Entry for f64 {
    fn accumulate(sum: &mut f64, count: &mut u64, values: &[f64]) {
        for &v in values {
            // Branch-free: a missing entry adds +0.0, which leaves a sum begun at +0.0 as it is.
            let finite = v.is_finite();
            *sum += if finite { v } else { 0.0 };
            *count += u64::from(finite);
        }
    }
    fn mean(sum: f64, count: u64, _: f64) -> f64 {
        sum / count as f64
    }
}

impl Entry for i64 {
    fn accumulate(sum: &mut i64, count: &mut u64, values: &[i64]) {
        // Integer addition is associative: the compiler vectorises it, exact in any order.
        *sum += values.iter().sum::<i64>();
        *count += values.len() as u64;
    }
    fn mean(sum: i64, count: u64, divisor: f64) -> f64 {
        sum as f64 / (count as f64 * divisor)
    }
}

/// The `dim` matrix whose row `i` `fill(i, row)` writes, reduced to `blocks` means (NaN for a
/// block without entries), and whether any entry was left out. Rows of blocks run in parallel,
/// each block summed by one thread in reading order: the same for any thread count.
fn block_sums<T: Entry>(
    dim: (usize, usize),
    blocks: (usize, usize),
    divisor: f64,
    fill: &(dyn Fn(usize, &mut [T]) + Sync),
) -> (Array2<f64>, bool) {
    let (row_starts, col_starts) = (block_starts(dim.0, blocks.0), block_starts(dim.1, blocks.1));
    let mut sums = vec![(T::default(), 0u64); blocks.0 * blocks.1];
    let sum_rows = |(r, sums): (usize, &mut [(T, u64)])| {
        let mut row = vec![T::default(); dim.1];
        for i in row_starts[r]..row_starts[r + 1] {
            fill(i, &mut row);
            for ((sum, count), block) in sums.iter_mut().zip(col_starts.windows(2)) {
                T::accumulate(sum, count, &row[block[0]..block[1]]);
            }
        }
    };
    sums.par_chunks_mut(blocks.1).enumerate().for_each(sum_rows);
    let counted: u64 = sums.iter().map(|s| s.1).sum();
    let mean = |&(s, n): &(T, u64)| {
        if n > 0 {
            T::mean(s, n, divisor)
        } else {
            f64::NAN
        }
    };
    let means = Array2::from_shape_vec(blocks, sums.iter().map(mean).collect());
    let missing = counted < (dim.0 * dim.1) as u64;
    (means.expect("a mean per block"), missing)
}

/// `data` reduced to its [`block_means`], and whether any entry is missing.
fn reduce(data: &Matrix, max_blocks: usize) -> (Array2<f64>, bool) {
    let dim = data.dim();
    let blocks = (dim.0.min(max_blocks.max(1)), dim.1.min(max_blocks.max(1)));
    match *data {
        Matrix::View(v) => {
            let fill = |i, row: &mut [f64]| row.iter_mut().zip(v.row(i)).for_each(|(o, x)| *o = *x);
            block_sums(dim, blocks, 1.0, &fill)
        }
        Matrix::Rows { fill, .. } => block_sums(dim, blocks, 1.0, fill),
        Matrix::Integers { divisor, fill, .. } => block_sums(dim, blocks, divisor, fill),
        Matrix::BlockSums {
            blocks,
            divisor,
            sums,
            ..
        } => {
            let sizes = |n, b| -> Vec<u64> {
                let starts = block_starts(n, b);
                starts.windows(2).map(|s| (s[1] - s[0]) as u64).collect()
            };
            let (row_sizes, col_sizes) = (sizes(dim.0, blocks.0), sizes(dim.1, blocks.1));
            let mut means = Vec::with_capacity(sums.len());
            for (sums, &rows) in sums.chunks_exact(blocks.1).zip(&row_sizes) {
                let row = sums.iter().zip(&col_sizes);
                means.extend(row.map(|(&sum, &cols)| i64::mean(sum, rows * cols, divisor)));
            }
            let means = Array2::from_shape_vec(blocks, means).expect("a mean per block");
            (means, false)
        }
    }
}

/// `data` reduced to at most `max_blocks × max_blocks` blocks in one pass over its rows: an
/// axis of `n` entries is split into `b = min(n, max_blocks)` blocks (at least one), block `k`
/// holding entries `k * n / b .. (k + 1) * n / b`. Each block is the mean of its finite
/// entries, summed in reading order, NaN when it has none (so a matrix within the budget keeps
/// its values, NaN for infinities); [`Matrix::Integers`] blocks are summed exactly.
/// [`Matrix::BlockSums`] are already reduced: their own blocks' means.
pub fn block_means(data: Matrix, max_blocks: usize) -> Array2<f64> {
    reduce(&data, max_blocks).0
}

/// Where the `blocks` blocks of an axis of `n` entries start, then `n`: block `k` holds entries
/// `k * n / blocks .. (k + 1) * n / blocks` ([`block_means`]' split, for a caller that sums
/// blocks of its own and must match it).
pub fn block_starts(n: usize, blocks: usize) -> Vec<usize> {
    (0..=blocks).map(|k| k * n / blocks).collect()
}

/// Pixel size of a panel of `rows × cols` cells at most `max_side` pixels a side.
pub(crate) fn panel_size(rows: usize, cols: usize, max_side: f64) -> (i32, i32) {
    let fit = (max_side / cols as f64).min(max_side / rows as f64);
    let exact = fit >= 2.0 && fit.floor() / fit >= 0.85;
    let cell = if exact { fit.floor() } else { fit };
    let side = |n: usize| (n as f64 * cell).round().max(MIN_STRIP.min(max_side)) as i32;
    (side(cols), side(rows))
}

/// A line [`LINE`] pixels thick over a panel of cells: its colour and its spans of columns and
/// rows, from cell edge `a` to `b`, or centred on edge `a` when `a == b`.
pub(crate) type Line = (Rgb, (usize, usize), (usize, usize));

/// A panel of cells: `entries` (rows, columns) on its axes, painted as a `drawn` grid of cells
/// coloured `color(row, col)` (fewer when a matrix was reduced to block means), with lines
/// along cell edges and markers at `(row, col)` in drawn cells (integers at cell centres).
pub(crate) struct Cells<'a> {
    pub entries: (usize, usize),
    pub drawn: (usize, usize),
    pub color: Box<dyn Fn(usize, usize) -> Rgb + 'a>,
    pub lines: Vec<Line>,
    pub points: &'a [(f64, f64)],
}

impl<'a> Cells<'a> {
    /// The panel as a plot at most `max_side` pixels a side, ticked at entries (at most one
    /// tick per 60 pixels, row 0 on top), with no ticks along a strip's length.
    fn plot<'s>(&self, max_side: f64, subtitle: &'s str) -> Plot<'s> {
        let size = panel_size(self.drawn.0, self.drawn.1, max_side);
        let (rows, cols) = self.entries;
        let ticks = |len: i32, strip: bool| usize::from(!strip) * (len / 60).clamp(1, 10) as usize;
        let x = Axis::cells(cols, false, ticks(size.0, cols == 1 && rows > 1));
        let y = Axis::cells(rows, true, ticks(size.1, rows == 1 && cols > 1));
        let grid = false;
        Plot {
            size,
            x,
            y,
            grid,
            subtitle,
        }
    }

    /// Paints the cells over `rect`, then the lines and the markers.
    fn draw(&self, area: &Area, (x, y, w, h): Rect) -> Drawn {
        let (rows, cols) = self.drawn;
        // The cell under each pixel's centre, per column and per row of pixels.
        let cells = |len: i32, n: usize| -> Vec<usize> {
            let cell = |p: i32| ((f64::from(p) + 0.5) * n as f64 / f64::from(len)) as usize;
            (0..len).map(|p| cell(p).min(n - 1)).collect()
        };
        let (row_cells, column_cells) = (cells(h, rows), cells(w, cols));
        // Each cell's colour is computed once per row of pixels over it, and a row of pixels
        // over the same cells as the row above is a copy of it.
        let mut rgb: Vec<u8> = Vec::with_capacity(3 * (w * h) as usize);
        for (r, &row) in row_cells.iter().enumerate() {
            if r > 0 && row_cells[r - 1] == row {
                rgb.extend_from_within(rgb.len() - 3 * w as usize..);
                continue;
            }
            for run in column_cells.chunk_by(|a, b| a == b) {
                let Rgb(red, green, blue) = (self.color)(row, run[0]);
                for _ in run {
                    rgb.extend([red, green, blue]);
                }
            }
        }
        figure::bitmap(area, (x, y, w, h), rgb)?;
        let span = |at: i32, len: i32, n: usize, (a, b): (usize, usize)| {
            let edge = |k: usize| at + (k as f64 * f64::from(len) / n as f64).round() as i32;
            let (start, end) = (edge(a), edge(b));
            let line = (start - LINE / 2, LINE);
            if a == b { line } else { (start, end - start) }
        };
        for &(color, columns, rows_span) in &self.lines {
            let ((x, w), (y, h)) = (span(x, w, cols, columns), span(y, h, rows, rows_span));
            figure::fill(area, (x, y, w, h), |_, _| color)?;
        }
        let cell = (f64::from(w) / cols as f64).min(f64::from(h) / rows as f64);
        let radius = (cell * 0.3).clamp(2.5, 6.0).round() as i32;
        let at = |v: f64, len: i32, n: usize| ((v + 0.5) * f64::from(len) / n as f64) as i32;
        for &(r, c) in self.points {
            figure::marker(area, (x + at(c, w, cols), y + at(r, h, rows)), radius)?;
        }
        Ok(())
    }
}

/// A panel of `dim` cells, one per entry, coloured `color(row, col)`, with markers `points`
/// and no lines.
pub(crate) fn cells<'a>(
    dim: (usize, usize),
    color: impl Fn(usize, usize) -> Rgb + 'a,
    points: &'a [(f64, f64)],
) -> Cells<'a> {
    let (entries, drawn, color, lines) = (dim, dim, Box::new(color), Vec::new());
    Cells {
        entries,
        drawn,
        color,
        lines,
        points,
    }
}

/// Draws `panels` (with their subtitles), `columns` to a row, each at most `max_side` pixels,
/// with a title, x and y labels, and `key`.
pub(crate) fn panels(
    text: (&str, &str, &str),
    key: Key,
    panels: &[(Cells, &str)],
    columns: usize,
    max_side: f64,
) -> Result<Vec<u8>, FigureError> {
    let plots: Vec<_> = panels
        .iter()
        .map(|(c, subtitle)| c.plot(max_side, subtitle))
        .collect();
    figure::render(text, Some(key), &plots, columns, |i, chart, area| {
        panels[i].0.draw(area, figure::pixels(chart))
    })
}

/// One matrix of a [`Heatmap`].
#[derive(Clone, Copy)]
pub struct HeatmapPanel<'a> {
    /// The matrix; at least one row and one column. Panels may differ in size.
    pub data: Matrix<'a>,
    /// Drawn above the panel, e.g. `"after scene 5"` (may be empty).
    pub subtitle: &'a str,
    /// Indices where a new block (cluster) starts: a line is drawn before that row and column.
    /// Each is at most the matrix's size; 0 and the size itself are edges and draw nothing.
    pub boundaries: &'a [usize],
}

impl<'a> HeatmapPanel<'a> {
    /// A panel of `data` with no subtitle and no boundaries.
    pub fn new(data: impl Into<Matrix<'a>>) -> Self {
        let (data, subtitle, boundaries) = (data.into(), "", &[][..]);
        HeatmapPanel {
            data,
            subtitle,
            boundaries,
        }
    }
}

/// Matrices drawn as coloured cells in a grid, sharing one value range and one colour bar,
/// e.g. C, or C after scenes 1, 5, 50 and 351. NaN and infinite cells are [`MISSING`] grey,
/// and the colour bar then shows a "missing" entry.
#[derive(Clone, Copy, Default)]
pub struct Heatmap<'a> {
    /// The panels, left to right and top to bottom; at least one.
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
    /// Values at the ends of the colour map (values beyond are clamped), finite with low <
    /// high; `None` takes the least and greatest finite block mean drawn.
    pub range: Option<(f64, f64)>,
    /// The colour map.
    pub colormap: Colormap,
}

/// Draws `fig` as PNG: a lone panel about 640 pixels a side, several sharing about 1000 pixels
/// of width per row (220 to 480 pixels each).
///
/// # Errors
/// [`FigureError::Empty`] for no panels or a matrix without cells, [`FigureError::Invalid`] for
/// a bad range, divisor or boundary.
pub fn heatmap(fig: &Heatmap) -> Result<Vec<u8>, FigureError> {
    error::non_empty("panel list", fig.panels.len())?;
    for (k, p) in fig.panels.iter().enumerate() {
        let (rows, cols) = p.data.dim();
        error::non_empty(
            &format!("matrix of panel {k} (shape [{rows}, {cols}])"),
            rows * cols,
        )?;
        if let Matrix::Integers { divisor, .. } | Matrix::BlockSums { divisor, .. } = p.data
            && !(divisor.is_finite() && divisor > 0.0)
        {
            let detail = format!("{divisor} for panel {k} (finite and positive)");
            return Err(error::invalid("divisor", detail));
        }
        if let Matrix::BlockSums { blocks, sums, .. } = p.data {
            let fits = |b: usize, n: usize| (1..=n.min(MAX_BLOCKS)).contains(&b);
            if !fits(blocks.0, rows) || !fits(blocks.1, cols) || sums.len() != blocks.0 * blocks.1 {
                let detail = format!(
                    "{} sums of {blocks:?} blocks for panel {k} (shape [{rows}, {cols}]; at most \
                     {MAX_BLOCKS} blocks a side, one sum per block)",
                    sums.len()
                );
                return Err(error::invalid("block sums", detail));
            }
        }
        if let Some(&b) = p.boundaries.iter().find(|&&b| b > rows.max(cols)) {
            let detail = format!("{b} is past the {rows}x{cols} matrix of panel {k}");
            return Err(error::invalid("boundary", detail));
        }
    }
    let reduced: Vec<_> = fig
        .panels
        .iter()
        .map(|p| reduce(&p.data, MAX_BLOCKS))
        .collect();
    let range = error::range("value range", fig.range, reduced.iter().flat_map(|r| &r.0))?;
    let mut panels_cells = Vec::new();
    for (p, (m, _)) in fig.panels.iter().zip(&reduced) {
        let (rows, cols) = p.data.dim();
        let color = move |i, j| fig.colormap.map(m[[i, j]], range);
        let mut cells = Cells {
            entries: (rows, cols),
            ..cells(m.dim(), color, &[])
        };
        // A boundary is drawn at the start of the block holding its entry: the last block `k`
        // with `k * n / blocks <= b`.
        let (overlay, (br, bc)) = (fig.colormap.overlay(), m.dim());
        for &b in p.boundaries {
            let block = |n: usize, blocks: usize| ((b + 1) * blocks - 1) / n;
            let (r, c) = (block(rows, br), block(cols, bc));
            if b <= rows && r > 0 && r < br {
                cells.lines.push((overlay, (0, bc), (r, r)));
            }
            if b <= cols && c > 0 && c < bc {
                cells.lines.push((overlay, (c, c), (0, br)));
            }
        }
        panels_cells.push((cells, p.subtitle));
    }
    let columns = if fig.columns > 0 {
        fig.columns
    } else {
        fig.panels.len()
    };
    let side = match fig.panels.len() {
        1 => 640.0,
        n => (1000.0 / columns.min(n) as f64).clamp(220.0, 480.0),
    };
    let missing = (Swatch::Fill(MISSING, MISSING), "missing (NaN)".into());
    let missing = reduced.iter().any(|r| r.1).then_some(missing);
    let bar = Some((fig.colormap, range, fig.value_label.into()));
    let key = Key(bar, missing.into_iter().collect());
    panels(
        (fig.title, fig.x_label, fig.y_label),
        key,
        &panels_cells,
        columns,
        side,
    )
}
