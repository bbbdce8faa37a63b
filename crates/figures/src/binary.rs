//! Maps of yes/no values over a grid, such as the saliency map over sensor positions.

use std::path::Path;

use ndarray::ArrayView2;

use crate::colormap::Rgb;
use crate::draw::{Key, Swatch};
use crate::error::FigureError;
use crate::grid::{self, Grid, Panel};
use crate::validate;

/// Colour of `true` cells.
pub const TRUE_COLOR: Rgb = Rgb(213, 94, 0);
/// Colour of `false` cells.
pub const FALSE_COLOR: Rgb = Rgb(232, 232, 232);

/// A boolean grid drawn as two colours with a legend that counts each; a one-row grid (a 1D
/// world) is drawn as a strip.
#[derive(Clone, Debug)]
pub struct BinaryMap<'a> {
    /// The grid, e.g. saliency per sensor position; at least one cell.
    pub data: ArrayView2<'a, bool>,
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the columns, e.g. `"sensor position"`.
    pub x_label: &'a str,
    /// Label left of the rows (usually empty for a strip).
    pub y_label: &'a str,
    /// Legend label of `true` cells, e.g. `"salient"`.
    pub true_label: &'a str,
    /// Legend label of `false` cells, e.g. `"not salient"`.
    pub false_label: &'a str,
}

/// Writes `fig` to `path` as PNG: `true` cells in [`TRUE_COLOR`], `false` cells in
/// [`FALSE_COLOR`], with a legend such as "salient: 27 of 148".
///
/// # Errors
/// [`FigureError::Empty`] for a grid without cells, [`FigureError::Io`] when the file cannot
/// be written.
pub fn binary_map(path: &Path, fig: &BinaryMap) -> Result<(), FigureError> {
    validate::non_empty(path, "map", &fig.data)?;
    let total = fig.data.len();
    let set = fig.data.iter().filter(|&&b| b).count();
    let color = |i: usize, j: usize| {
        if fig.data[[i, j]] {
            TRUE_COLOR
        } else {
            FALSE_COLOR
        }
    };
    let key = Key::Legend(vec![
        (
            Swatch::Solid(TRUE_COLOR),
            format!("{}: {set} of {total}", fig.true_label),
        ),
        (
            Swatch::Solid(FALSE_COLOR),
            format!("{}: {} of {total}", fig.false_label, total - set),
        ),
    ]);
    let panel = Panel {
        rows: fig.data.nrows(),
        cols: fig.data.ncols(),
        drawn: fig.data.dim(),
        subtitle: "",
        color: &color,
        boundaries: (Vec::new(), Vec::new()),
        boundary_color: Rgb::BLACK,
        outlines: None,
        points: &[],
    };
    grid::render(
        path,
        &Grid {
            title: fig.title,
            x_label: fig.x_label,
            y_label: fig.y_label,
            panels: std::slice::from_ref(&panel),
            columns: 1,
            max_side: 640.0,
            key: Some(key),
        },
    )
}
