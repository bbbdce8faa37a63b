//! Heatmaps of matrices, alone ([`heatmap`]) or side by side sharing one colour bar
//! ([`panel_grid`]).
//!
//! Cell `(i, j)` of the matrix is drawn at row `i` from the top and column `j` from the left,
//! as a matrix is printed. Values are mapped through the colour map over the value range and
//! clamped to its ends; NaN and infinite cells are drawn in [`MISSING`](crate::MISSING) grey and
//! the colour bar then shows a "missing" swatch. Small matrices get pixel-exact square cells.
//!
//! A matrix with more than [`MAX_BLOCKS`] rows or columns is first reduced to its
//! [`block_means`] (at most `MAX_BLOCKS × MAX_BLOCKS` blocks, one pass over the matrix), so
//! drawing costs O(pixels + entries) once; each pixel then shows the block under its centre,
//! and a cluster boundary is drawn at the start of the block that holds its first entry.
//!
//! ```
//! use ndarray::array;
//! use umwelt_figures::block_means;
//!
//! // 3 × 3 entries into 2 × 2 blocks: rows and columns split at 3 / 2 = 1 (0..1 and 1..3).
//! let m = array![[1.0, 2.0, 4.0], [3.0, f64::NAN, 5.0], [0.0, 1.0, 2.0]];
//! let b = block_means(m.view(), 2);
//! assert_eq!(b, array![[1.0, 3.0], [1.5, 2.6666666666666665]]);
//! ```

use std::borrow::Cow;
use std::path::Path;

use ndarray::{Array2, ArrayView2};
use rayon::prelude::*;

use crate::colormap::Colormap;
use crate::draw::Key;
use crate::error::FigureError;
use crate::grid::{self, Grid, Panel};
use crate::validate;

/// Most blocks along each side of a drawn matrix (the side of a lone heatmap, in pixels).
pub const MAX_BLOCKS: usize = 640;

/// Where the `blocks` blocks of `n` entries start: block `k` holds entries
/// `k * n / blocks .. (k + 1) * n / blocks` (integer division), so `blocks + 1` starts.
fn block_starts(n: usize, blocks: usize) -> Vec<usize> {
    (0..=blocks).map(|k| k * n / blocks).collect()
}

/// A matrix in one pass: its block means, whether any entry is missing (NaN or infinite) and,
/// when `RANGE`, the range of its finite entries (if any).
struct Reduced {
    means: Array2<f64>,
    finite: Option<(f64, f64)>,
    missing: bool,
}

fn reduce<const RANGE: bool>(data: ArrayView2<f64>, max_blocks: usize) -> Reduced {
    let (rows, cols) = data.dim();
    let (br, bc) = (rows.min(max_blocks.max(1)), cols.min(max_blocks.max(1)));
    let (row_starts, col_starts) = (block_starts(rows, br), block_starts(cols, bc));
    let (mut sums, mut counts) = (vec![0.0; br * bc], vec![0u64; br * bc]);
    // Rows of blocks in parallel, each block by one thread in reading order: the same sums
    // for any thread count.
    let block_row = |r: usize, sums: &mut [f64], counts: &mut [u64]| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for row in data
            .slice(ndarray::s![row_starts[r]..row_starts[r + 1], ..])
            .rows()
        {
            let row = row
                .as_slice()
                .map_or_else(|| row.to_vec().into(), Cow::Borrowed);
            for ((sum, count), block) in sums
                .iter_mut()
                .zip(counts.iter_mut())
                .zip(col_starts.windows(2))
            {
                for &v in &row[block[0]..block[1]] {
                    // Branch-free: a missing entry adds +0.0, which leaves any sum begun at
                    // +0.0 as it is, and 0 to the count.
                    let finite = v.is_finite();
                    (*sum, *count) = (
                        *sum + if finite { v } else { 0.0 },
                        *count + u64::from(finite),
                    );
                    if RANGE && finite {
                        // (Plain comparisons: `f64::min` pays for NaN handling `v` needs not.)
                        lo = if v < lo { v } else { lo };
                        hi = if v > hi { v } else { hi };
                    }
                }
            }
        }
        (lo, hi)
    };
    let (lo, hi) = sums
        .par_chunks_mut(bc)
        .zip(counts.par_chunks_mut(bc))
        .enumerate()
        .map(|(r, (sums, counts))| block_row(r, sums, counts))
        .reduce(
            || (f64::INFINITY, f64::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let missing = counts.iter().sum::<u64>() < (rows * cols) as u64;
    let means = sums
        .iter()
        .zip(&counts)
        .map(|(&s, &n)| if n == 0 { f64::NAN } else { s / n as f64 });
    Reduced {
        means: Array2::from_shape_vec((br, bc), means.collect()).expect("br * bc means"),
        finite: (lo <= hi).then_some((lo, hi)),
        missing,
    }
}

/// `data` reduced to at most `max_blocks × max_blocks` blocks: an axis of `n` entries is split
/// into `b = min(n, max_blocks)` blocks (at least one), block `k` holding entries
/// `k * n / b .. (k + 1) * n / b` (integer division, so blocks differ in size by at most one
/// entry). Each block is the mean of its finite entries, NaN (missing) when it has none; a
/// matrix within the budget keeps its values, NaN for infinite ones. One pass over `data`.
pub fn block_means(data: ArrayView2<f64>, max_blocks: usize) -> Array2<f64> {
    reduce::<false>(data, max_blocks).means
}

/// Where the block boundaries `starts` (entry indices, at most `n`) fall among `blocks`
/// blocks: at the start of the block holding the entry (`blocks` for `n`).
fn block_boundaries(starts: &[usize], n: usize, blocks: usize) -> Vec<usize> {
    let block_starts = block_starts(n, blocks);
    starts
        .iter()
        .map(|&b| block_starts.partition_point(|&s| s <= b) - 1)
        .collect()
}

/// Largest side of a lone heatmap, in pixels.
const HEATMAP_SIDE: f64 = 640.0;
/// Total width the panels of a grid row share, in pixels.
const GRID_WIDTH: f64 = 1000.0;
/// Largest side of a panel in a grid, in pixels.
const GRID_SIDE: f64 = 480.0;

/// A matrix drawn as coloured cells with a colour bar.
#[derive(Clone, Debug)]
pub struct Heatmap<'a> {
    /// The matrix; at least one row and one column.
    pub data: ArrayView2<'a, f64>,
    /// Title above the figure (may be empty).
    pub title: &'a str,
    /// Label under the columns, e.g. `"entry j"`.
    pub x_label: &'a str,
    /// Label left of the rows, e.g. `"entry i"`.
    pub y_label: &'a str,
    /// Label along the colour bar, e.g. `"P(transition)"` (may be empty).
    pub value_label: &'a str,
    /// Values mapped to the ends of the colour map; `None` takes the finite minimum and
    /// maximum. A given range must be finite with low < high.
    pub range: Option<(f64, f64)>,
    /// The colour map.
    pub colormap: Colormap,
    /// Indices where a new block (cluster) starts: a line is drawn before that row and before
    /// that column. Each must be at most the number of rows or columns; 0 and the size itself
    /// are the matrix edges and draw nothing.
    pub boundaries: &'a [usize],
}

impl<'a> Heatmap<'a> {
    /// A heatmap of `data` with no labels, automatic range, [`Colormap::Viridis`] and no
    /// boundaries; set the other fields with struct update syntax.
    pub fn new(data: ArrayView2<'a, f64>) -> Heatmap<'a> {
        Heatmap {
            data,
            title: "",
            x_label: "",
            y_label: "",
            value_label: "",
            range: None,
            colormap: Colormap::Viridis,
            boundaries: &[],
        }
    }
}

/// Writes `fig` to `path` as PNG (about 800 × 720 pixels for a square matrix).
///
/// # Errors
/// [`FigureError::Empty`] for a matrix without cells, [`FigureError::Invalid`] for a bad range
/// or a boundary past the matrix, [`FigureError::Io`] when the file cannot be written.
pub fn heatmap(path: &Path, fig: &Heatmap) -> Result<(), FigureError> {
    let panel = HeatmapPanel {
        data: fig.data.view(),
        subtitle: "",
        boundaries: fig.boundaries,
    };
    let grid = PanelGrid {
        panels: std::slice::from_ref(&panel),
        columns: 1,
        title: fig.title,
        x_label: fig.x_label,
        y_label: fig.y_label,
        value_label: fig.value_label,
        range: fig.range,
        colormap: fig.colormap,
    };
    render(path, &grid, HEATMAP_SIDE)
}

/// One matrix of a [`PanelGrid`].
#[derive(Clone, Debug)]
pub struct HeatmapPanel<'a> {
    /// The matrix; at least one row and one column. Panels may differ in size.
    pub data: ArrayView2<'a, f64>,
    /// Drawn above the panel, e.g. `"after scene 5"` (may be empty).
    pub subtitle: &'a str,
    /// Block starts, as in [`Heatmap::boundaries`].
    pub boundaries: &'a [usize],
}

/// Several heatmaps in a grid, sharing one value range and one colour bar, e.g. the matrix C
/// after scenes 1, 5, 50 and 351.
#[derive(Clone, Debug)]
pub struct PanelGrid<'a> {
    /// The panels, laid out left to right and top to bottom; at least one.
    pub panels: &'a [HeatmapPanel<'a>],
    /// Panels per row; 0 puts them all in one row.
    pub columns: usize,
    /// Title above the whole grid.
    pub title: &'a str,
    /// Label under the grid.
    pub x_label: &'a str,
    /// Label left of the grid.
    pub y_label: &'a str,
    /// Label along the colour bar.
    pub value_label: &'a str,
    /// Shared value range; `None` takes the finite minimum and maximum over all panels.
    pub range: Option<(f64, f64)>,
    /// The colour map.
    pub colormap: Colormap,
}

/// Writes `fig` to `path` as PNG; the panels of a grid row share about 1000 pixels of width
/// (at most 480 and at least 220 pixels per panel).
///
/// # Errors
/// As [`heatmap`], and [`FigureError::Empty`] for a grid without panels.
pub fn panel_grid(path: &Path, fig: &PanelGrid) -> Result<(), FigureError> {
    if fig.panels.is_empty() {
        return Err(FigureError::Empty {
            path: path.to_owned(),
            what: "panel list".into(),
        });
    }
    let columns = if fig.columns == 0 {
        fig.panels.len()
    } else {
        fig.columns
    };
    let side = (GRID_WIDTH / columns.min(fig.panels.len()) as f64).clamp(220.0, GRID_SIDE);
    render(path, fig, side)
}

/// Draws the panels of `fig`, each at most `max_side` pixels wide and high.
fn render(path: &Path, fig: &PanelGrid, max_side: f64) -> Result<(), FigureError> {
    let panels = fig.panels;
    for (k, p) in panels.iter().enumerate() {
        validate::non_empty(path, &format!("matrix of panel {k}"), &p.data)?;
        let (rows, cols) = p.data.dim();
        if let Some(&b) = p.boundaries.iter().find(|&&b| b > rows.max(cols)) {
            return Err(validate::invalid(
                path,
                "boundary",
                format!("{b} is past the {rows}x{cols} matrix of panel {k}"),
            ));
        }
    }
    let reduced: Vec<Reduced> = panels
        .iter()
        .map(|p| match fig.range {
            Some(_) => reduce::<false>(p.data.view(), MAX_BLOCKS),
            None => reduce::<true>(p.data.view(), MAX_BLOCKS),
        })
        .collect();
    let finite = reduced
        .iter()
        .flat_map(|r| r.finite.iter().flat_map(|(lo, hi)| [lo, hi]));
    let range = validate::value_range(path, "value range", fig.range, finite)?;
    let missing = reduced.iter().any(|r| r.missing);
    let colormap = fig.colormap;
    let colors: Vec<_> = reduced
        .iter()
        .map(|r| move |i: usize, j: usize| colormap.map(r.means[[i, j]], range))
        .collect();
    let grid_panels: Vec<Panel> = panels
        .iter()
        .zip(&reduced)
        .zip(&colors)
        .map(|((p, Reduced { means: m, .. }), color)| {
            let (rows, cols) = p.data.dim();
            let bounded = |n: usize| {
                p.boundaries
                    .iter()
                    .copied()
                    .filter(|&b| b <= n)
                    .collect::<Vec<_>>()
            };
            Panel {
                rows,
                cols,
                drawn: m.dim(),
                subtitle: p.subtitle,
                color,
                boundaries: (
                    block_boundaries(&bounded(rows), rows, m.nrows()),
                    block_boundaries(&bounded(cols), cols, m.ncols()),
                ),
                boundary_color: colormap.overlay(),
                outlines: None,
                points: &[],
            }
        })
        .collect();
    grid::render(
        path,
        &Grid {
            title: fig.title,
            x_label: fig.x_label,
            y_label: fig.y_label,
            panels: &grid_panels,
            columns: if fig.columns == 0 {
                panels.len()
            } else {
                fig.columns
            },
            max_side,
            key: Some(Key::ColorBar {
                colormap,
                range,
                label: fig.value_label.to_owned(),
                missing,
            }),
        },
    )
}
