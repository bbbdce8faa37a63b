//! Scenes of a 1D or 2D world: element values with the objects coloured.
//!
//! A 2D scene (more than one row) is drawn as a grid of cells, row 0 on top. Every cell's
//! lightness follows its value (dark = low, light = high); background cells are grey and the
//! cells of object `k` take the `k`-th of seven Okabe–Ito hues (repeating after seven), so
//! objects stand out while their values stay readable, and each object is outlined. A 1D
//! scene (one row) is drawn as a bar chart: the bar height is the value (a value at the low
//! end of the range is a short stub), grey for background and the object's hue for object
//! elements. Optional markers (e.g. salient sensor positions) are drawn over the cells in 2D,
//! or in a row above the bars in 1D.

use std::path::Path;

use ndarray::ArrayView2;

use crate::chart::{self, Chart, PLOT_SIZE};
use crate::colormap::{Rgb, palette};
use crate::draw::{self, Key, Swatch};
use crate::error::FigureError;
use crate::grid::{self, Grid, Panel};
use crate::validate;

/// Base colour of background elements.
const BACKGROUND: Rgb = Rgb::grey(128);
/// Base colour of background bars in 1D.
const BACKGROUND_BAR: Rgb = Rgb::grey(165);
/// Height of the plot of a 1D scene.
const BAR_PLOT_HEIGHT: i32 = 300;

/// A scene: element values and which object, if any, each element belongs to.
#[derive(Clone, Debug)]
pub struct Scene<'a> {
    /// Element values, one row for a 1D world (shape `(1, W)`), `(H, W)` for a 2D world.
    pub values: ArrayView2<'a, f64>,
    /// Object of each element, same shape as `values`: -1 for background, `k ≥ 0` for object
    /// `k` (the object on top where objects overlap).
    pub labels: ArrayView2<'a, i32>,
    /// The range of element values: its low end is drawn darkest (or as an empty bar), its
    /// high end lightest (or a full bar); values outside are clamped. Usually `(0, 1)`.
    pub value_range: (f64, f64),
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the columns, e.g. `"element"`.
    pub x_label: &'a str,
    /// Label left of the rows in 2D, of the value axis in 1D.
    pub y_label: &'a str,
    /// Legend names of objects `0, 1, …`; empty gives "object 0", "object 1", …. When given,
    /// there must be a name for every object label present.
    pub object_names: &'a [&'a str],
    /// Markers at `(row, column)` in element units (integers at element centres); in 1D the
    /// row is ignored.
    pub points: &'a [(f64, f64)],
    /// Legend label of the markers, e.g. `"salient sensor positions"`.
    pub points_label: &'a str,
}

impl<'a> Scene<'a> {
    /// A scene with values in `(0, 1)` and no labels, names or markers; set the other fields
    /// with struct update syntax.
    pub fn new(values: ArrayView2<'a, f64>, labels: ArrayView2<'a, i32>) -> Scene<'a> {
        Scene {
            values,
            labels,
            value_range: (0.0, 1.0),
            title: "",
            x_label: "",
            y_label: "",
            object_names: &[],
            points: &[],
            points_label: "",
        }
    }
}

/// The colour of an element of hue `base` at position `t` in `[0, 1]` of the value range:
/// from a dark shade of `base` through `base` itself (at 0.5) to a light tint.
pub fn shade(base: Rgb, t: f64) -> Rgb {
    let dark = Rgb::BLACK.lerp(base, 0.35);
    let light = base.lerp(Rgb::WHITE, 0.75);
    if t < 0.5 {
        dark.lerp(base, 2.0 * t)
    } else {
        base.lerp(light, 2.0 * t - 1.0)
    }
}

/// Writes `fig` to `path` as PNG.
///
/// # Errors
/// [`FigureError::Empty`] for a scene without elements, [`FigureError::ShapeMismatch`] when
/// `labels` and `values` differ in shape, [`FigureError::NonFinite`] for NaN or infinite values
/// or marker coordinates, [`FigureError::Invalid`] for a label below -1, an object without a
/// name or a bad value range, [`FigureError::Io`] when the file cannot be written.
pub fn scene(path: &Path, fig: &Scene) -> Result<(), FigureError> {
    validate::non_empty(path, "scene", &fig.values)?;
    validate::same_shape(
        path,
        "object labels",
        fig.values.shape(),
        fig.labels.shape(),
    )?;
    validate::finite(path, "scene values", fig.values.iter())?;
    validate::finite(
        path,
        "marker coordinates",
        fig.points.iter().flat_map(|(r, c)| [r, c]),
    )?;
    let range = validate::given_range(path, "value range", fig.value_range)?;
    if let Some(&bad) = fig.labels.iter().find(|&&l| l < -1) {
        return Err(validate::invalid(
            path,
            "object label",
            format!("{bad} (labels are -1 or an object index)"),
        ));
    }
    let objects = fig
        .labels
        .iter()
        .max()
        .map_or(0, |&m| (m + 1).max(0) as usize);
    if !fig.object_names.is_empty() && objects > fig.object_names.len() {
        return Err(validate::invalid(
            path,
            "object names",
            format!("{} names for objects 0..{objects}", fig.object_names.len()),
        ));
    }
    if fig.values.nrows() == 1 {
        render_1d(path, fig, range, objects)
    } else {
        render_2d(path, fig, range, objects)
    }
}

fn object_name(fig: &Scene, k: usize) -> String {
    fig.object_names
        .get(k)
        .map_or_else(|| format!("object {k}"), |n| (*n).to_owned())
}

fn position(value: f64, (lo, hi): (f64, f64)) -> f64 {
    ((value - lo) / (hi - lo)).clamp(0.0, 1.0)
}

/// Objects listed in a legend; more are summed up in one line.
const MAX_LEGEND_OBJECTS: usize = 12;

/// The legend: background, the objects (up to [`MAX_LEGEND_OBJECTS`]), and the markers if any.
fn legend(fig: &Scene, objects: usize, background: Swatch, swatch: impl Fn(Rgb) -> Swatch) -> Key {
    let listed = if objects > MAX_LEGEND_OBJECTS {
        MAX_LEGEND_OBJECTS - 1
    } else {
        objects
    };
    let mut entries = vec![(background, "background".to_owned())];
    entries.extend((0..listed).map(|k| (swatch(palette(k)), object_name(fig, k))));
    if listed < objects {
        entries.push((
            Swatch::Empty,
            format!("{} more objects (hues repeat)", objects - listed),
        ));
    }
    if !fig.points.is_empty() {
        let label = if fig.points_label.is_empty() {
            "markers"
        } else {
            fig.points_label
        };
        entries.push((Swatch::Marker, label.into()));
    }
    Key::Legend(entries)
}

/// A swatch shading from the darkest to the lightest element of hue `base`.
fn ramp(base: Rgb) -> Swatch {
    Swatch::Ramp(shade(base, 0.0), shade(base, 1.0))
}

fn render_2d(
    path: &Path,
    fig: &Scene,
    range: (f64, f64),
    objects: usize,
) -> Result<(), FigureError> {
    let color = |i: usize, j: usize| {
        let label = fig.labels[[i, j]];
        let base = if label < 0 {
            BACKGROUND
        } else {
            palette(label as usize)
        };
        shade(base, position(fig.values[[i, j]], range))
    };
    let panel = Panel {
        rows: fig.values.nrows(),
        cols: fig.values.ncols(),
        drawn: fig.values.dim(),
        subtitle: "",
        color: &color,
        boundaries: (Vec::new(), Vec::new()),
        boundary_color: Rgb::BLACK,
        outlines: Some(fig.labels.view()),
        points: fig.points,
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
            key: Some(legend(fig, objects, ramp(BACKGROUND), ramp)),
        },
    )
}

fn render_1d(
    path: &Path,
    fig: &Scene,
    (lo, hi): (f64, f64),
    objects: usize,
) -> Result<(), FigureError> {
    let n = fig.values.ncols();
    let headroom = if fig.points.is_empty() { 0.04 } else { 0.15 } * (hi - lo);
    let chart = Chart {
        title: fig.title,
        x_label: fig.x_label,
        y_label: fig.y_label,
        plot_size: (
            grid::panel_size(1, n, f64::from(PLOT_SIZE.0)).0,
            BAR_PLOT_HEIGHT,
        ),
        // Element j spans [j - 0.5, j + 0.5], so integer ticks sit at element centres.
        x_range: (-0.5, n as f64 - 0.5),
        // A little room below the lowest value, so that value-`lo` elements show as stubs in
        // their colour.
        y_range: (lo - 0.03 * (hi - lo), hi + headroom),
        x_ticks: Some(
            draw::index_ticks(n, PLOT_SIZE.0)
                .into_iter()
                .map(|i| (i as f64, i.to_string()))
                .collect(),
        ),
        key: Some(legend(
            fig,
            objects,
            Swatch::Solid(BACKGROUND_BAR),
            Swatch::Solid,
        )),
    };
    chart::render(path, &chart, |plot, area| {
        let bottom = plot.map_coordinate(&(0.0, lo - 0.03 * (hi - lo))).1;
        for (j, (&value, &label)) in fig.values.row(0).iter().zip(fig.labels.row(0)).enumerate() {
            let color = if label < 0 {
                BACKGROUND_BAR
            } else {
                palette(label as usize)
            };
            let (x0, top) =
                plot.map_coordinate(&(j as f64 - 0.5, lo + position(value, (lo, hi)) * (hi - lo)));
            let x1 = plot.map_coordinate(&(j as f64 + 0.5, lo)).0;
            let top = top.min(bottom - 3);
            draw::fill_rect(area, (x0, top, x1 - x0, bottom - top), color)?;
        }
        for &(_, c) in fig.points {
            draw::marker(area, plot.map_coordinate(&(c, hi + headroom / 2.0)), 4)?;
        }
        Ok(())
    })
}
