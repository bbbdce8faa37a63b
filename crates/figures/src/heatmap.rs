//! Heatmaps of matrices, alone ([`heatmap`]) or side by side sharing one colour bar
//! ([`panel_grid`]).
//!
//! Cell `(i, j)` of the matrix is drawn at row `i` from the top and column `j` from the left,
//! as a matrix is printed. Values are mapped through the colour map over the value range and
//! clamped to its ends; NaN and infinite cells are drawn in [`MISSING`](crate::MISSING) grey and
//! the colour bar then shows a "missing" swatch. Small matrices get pixel-exact square cells,
//! matrices larger than the panel are sampled at each pixel's centre (nearest neighbour).

use std::path::Path;

use ndarray::ArrayView2;

use crate::canvas::Canvas;
use crate::colormap::Colormap;
use crate::error::FigureError;
use crate::key::Key;
use crate::output::write_png;
use crate::raster::{self, Grid, Panel};
use crate::validate;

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
    write_png(&render(path, &grid, HEATMAP_SIDE)?, path)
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
    write_png(&render(path, fig, side)?, path)
}

/// Draws the panels of `fig`, each at most `max_side` pixels wide and high.
fn render(path: &Path, fig: &PanelGrid, max_side: f64) -> Result<Canvas, FigureError> {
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
    let range = validate::value_range(
        path,
        "value range",
        fig.range,
        panels.iter().flat_map(|p| p.data.iter()),
    )?;
    let missing = panels.iter().any(|p| p.data.iter().any(|v| !v.is_finite()));
    let colormap = fig.colormap;
    let colors: Vec<_> = panels
        .iter()
        .map(|p| move |i: usize, j: usize| colormap.map(p.data[[i, j]], range))
        .collect();
    let raster_panels: Vec<Panel> = panels
        .iter()
        .zip(&colors)
        .map(|(p, color)| Panel {
            rows: p.data.nrows(),
            cols: p.data.ncols(),
            subtitle: p.subtitle,
            color,
            boundaries: p.boundaries,
            boundary_color: colormap.overlay(),
            outlines: None,
            points: &[],
        })
        .collect();
    Ok(raster::render(&Grid {
        title: fig.title,
        x_label: fig.x_label,
        y_label: fig.y_label,
        panels: &raster_panels,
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
    }))
}
