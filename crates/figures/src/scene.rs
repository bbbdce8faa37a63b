//! Scenes of a 1D or 2D world ([`scene`]) and yes/no maps over a grid ([`binary_map`]), such
//! as the saliency map.
//!
//! A 2D scene is a grid of cells, row 0 on top, each cell's lightness following its value;
//! background cells are grey and object `k`'s take the `k`-th of the seven Okabe–Ito hues
//! (repeating), so objects stand out while their values stay readable, each object outlined.
//! A 1D scene (one row) is a bar chart: bar heights are the values, grey for background and
//! the object's hue for its elements. Markers (e.g. salient sensor positions) are drawn over
//! the cells in 2D, in a row above the bars in 1D.

use ndarray::ArrayView2;
use plotters::prelude::*;

use crate::colormap::{Rgb, lerp, palette};
use crate::error::{self, FigureError};
use crate::figure::{self, AXIS, Axis, Key, Swatch};
use crate::matrix;

/// Base colour of background cells in 2D, of background bars in 1D.
const BACKGROUND: Rgb = Rgb(128, 128, 128);
const BACKGROUND_BAR: Rgb = Rgb(165, 165, 165);
/// Objects listed in a legend; more are summed up in one line.
const MAX_LEGEND_OBJECTS: usize = 12;
/// Largest side of a 2D scene or a binary map, in pixels; the width of a 1D scene's plot.
const SIDE: f64 = 640.0;

/// A scene: element values in `[0, 1]` and which object, if any, each element belongs to.
#[derive(Clone, Debug)]
pub struct Scene<'a> {
    /// Element values, shape `(1, W)` for a 1D world, `(H, W)` for a 2D world; 0 is drawn
    /// darkest (or as an empty bar), 1 lightest (a full bar), values outside are clamped.
    pub values: ArrayView2<'a, f64>,
    /// Object of each element, same shape as `values`: -1 for background, `k ≥ 0` for object
    /// `k` (the object on top where objects overlap), named "object k" in the legend.
    pub labels: ArrayView2<'a, i32>,
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the columns, e.g. `"element"`.
    pub x_label: &'a str,
    /// Label left of the rows in 2D, of the value axis in 1D.
    pub y_label: &'a str,
    /// Markers at `(row, column)` in element units (integers at element centres); in 1D the
    /// row is ignored.
    pub points: &'a [(f64, f64)],
    /// Legend label of the markers, e.g. `"salient sensor positions"`.
    pub points_label: &'a str,
}

impl<'a> Scene<'a> {
    /// A scene with no titles or markers; set the other fields with struct update syntax.
    pub fn new(values: ArrayView2<'a, f64>, labels: ArrayView2<'a, i32>) -> Scene<'a> {
        let (title, x_label, y_label, points, points_label) = ("", "", "", &[][..], "");
        Scene {
            values,
            labels,
            title,
            x_label,
            y_label,
            points,
            points_label,
        }
    }
}

/// The colour of an element of hue `base` at position `t` in `[0, 1]` of the value range: from
/// a dark shade of `base` through `base` itself (at 0.5) to a light tint.
pub fn shade(base: Rgb, t: f64) -> Rgb {
    let (dark, light) = (lerp(BLACK, base, 0.35), lerp(base, WHITE, 0.75));
    if t < 0.5 {
        lerp(dark, base, 2.0 * t)
    } else {
        lerp(base, light, 2.0 * t - 1.0)
    }
}

/// Draws `fig` as PNG.
///
/// # Errors
/// [`FigureError::Empty`] for a scene without elements, [`FigureError::ShapeMismatch`] when
/// `labels` and `values` differ in shape, [`FigureError::NonFinite`] for NaN or infinite values
/// or marker coordinates, [`FigureError::Invalid`] for a label below -1.
pub fn scene(fig: &Scene) -> Result<Vec<u8>, FigureError> {
    let shape = fig.values.shape();
    error::non_empty(&format!("scene (shape {shape:?})"), fig.values.len())?;
    error::same_shape("object labels", shape, fig.labels.shape())?;
    error::finite("scene values", fig.values.iter())?;
    let coordinates = fig.points.iter().flat_map(|(r, c)| [r, c]);
    error::finite("marker coordinates", coordinates)?;
    if let Some(&bad) = fig.labels.iter().find(|&&l| l < -1) {
        let detail = format!("{bad} (labels are -1 or an object index)");
        return Err(error::invalid("object label", detail));
    }
    let objects = fig
        .labels
        .iter()
        .max()
        .map_or(0, |&m| (m + 1).max(0) as usize);
    let hue = |label: i32, background| usize::try_from(label).map_or(background, palette);
    let text = (fig.title, fig.x_label, fig.y_label);
    if fig.values.nrows() > 1 {
        let value = |i, j| fig.values[[i, j]].clamp(0.0, 1.0);
        let color = |i, j| shade(hue(fig.labels[[i, j]], BACKGROUND), value(i, j));
        let mut cells = matrix::cells(fig.values.dim(), color, fig.points);
        // Outlines between neighbours of different objects, or an object and the background.
        let outlined = |a: i32, b: i32| a != b && (a >= 0 || b >= 0);
        for ((r, c), &id) in fig.labels.indexed_iter() {
            if c + 1 < fig.labels.ncols() && outlined(id, fig.labels[[r, c + 1]]) {
                cells.lines.push((AXIS, (c + 1, c + 1), (r, r + 1)));
            }
            if r + 1 < fig.labels.nrows() && outlined(id, fig.labels[[r + 1, c]]) {
                cells.lines.push((AXIS, (c, c + 1), (r + 1, r + 1)));
            }
        }
        let ramp = |base| Swatch::Fill(shade(base, 0.0), shade(base, 1.0));
        let key = legend(fig, objects, BACKGROUND, ramp);
        return matrix::panels(text, key, &[(cells, "")], 1, SIDE);
    }
    let n = fig.values.ncols();
    // Room above the bars for the markers; a little below 0, so that elements at 0 show as
    // stubs in their colour. Element j spans [j - 0.5, j + 0.5], ticks sit at element centres.
    let (floor, top) = (-0.03, if fig.points.is_empty() { 1.04 } else { 1.15 });
    let size = (matrix::panel_size(1, n, SIDE).0, 300);
    let mut plot = figure::chart(size, (-0.5, n as f64 - 0.5), (floor, top));
    plot.x = Axis::cells(n, false, SIDE as usize / 60);
    let key = legend(fig, objects, BACKGROUND_BAR, |base| {
        Swatch::Fill(base, base)
    });
    figure::render(text, Some(key), &[plot], 1, |_, chart, area| {
        for (j, (&value, &label)) in fig.values.row(0).iter().zip(fig.labels.row(0)).enumerate() {
            let (x, top) = (j as f64, value.clamp(0.0, 1.0));
            let bar = Rectangle::new(
                [(x - 0.5, floor), (x + 0.5, top)],
                hue(label, BACKGROUND_BAR).filled(),
            );
            chart.plotting_area().draw(&bar)?;
        }
        for &(_, c) in fig.points {
            figure::marker(area, chart.backend_coord(&(c, (1.0 + top) / 2.0)), 4)?;
        }
        Ok(())
    })
}

/// The legend: the background and the objects (up to [`MAX_LEGEND_OBJECTS`]), each with the
/// `swatch` of its hue, and the markers if any.
fn legend(fig: &Scene, objects: usize, background: Rgb, swatch: impl Fn(Rgb) -> Swatch) -> Key {
    let listed = if objects > MAX_LEGEND_OBJECTS {
        MAX_LEGEND_OBJECTS - 1
    } else {
        objects
    };
    let mut entries = vec![(swatch(background), "background".to_owned())];
    entries.extend((0..listed).map(|k| (swatch(palette(k)), format!("object {k}"))));
    if listed < objects {
        let more = format!("{} more objects (hues repeat)", objects - listed);
        entries.push((Swatch::Empty, more));
    }
    if !fig.points.is_empty() {
        entries.push((Swatch::Marker, fig.points_label.into()));
    }
    Key(None, entries)
}

/// Colour of `true` cells in a [`BinaryMap`].
pub const TRUE_COLOR: Rgb = Rgb(213, 94, 0);
/// Colour of `false` cells in a [`BinaryMap`].
pub const FALSE_COLOR: Rgb = Rgb(232, 232, 232);

/// A boolean grid drawn in two colours with a legend that counts each; a one-row grid (a 1D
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

/// Draws `fig` as PNG: `true` cells in [`TRUE_COLOR`], `false` cells in [`FALSE_COLOR`], with
/// a legend such as "salient: 27 of 148".
///
/// # Errors
/// [`FigureError::Empty`] for a grid without cells.
pub fn binary_map(fig: &BinaryMap) -> Result<Vec<u8>, FigureError> {
    let (total, set) = (fig.data.len(), fig.data.iter().filter(|&&b| b).count());
    error::non_empty(&format!("map (shape {:?})", fig.data.shape()), total)?;
    let entry = |c, label, n| (Swatch::Fill(c, c), format!("{label}: {n} of {total}"));
    let yes = entry(TRUE_COLOR, fig.true_label, set);
    let no = entry(FALSE_COLOR, fig.false_label, total - set);
    let on = |i, j| fig.data[[i, j]];
    let cells = matrix::cells(
        fig.data.dim(),
        |i, j| if on(i, j) { TRUE_COLOR } else { FALSE_COLOR },
        &[],
    );
    let text = (fig.title, fig.x_label, fig.y_label);
    matrix::panels(text, Key(None, vec![yes, no]), &[(cells, "")], 1, SIDE)
}
