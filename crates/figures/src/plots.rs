//! Statistical plots: lines with interval bands ([`line_band`]) and histograms ([`histogram`]).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use crate::colormap::palette;
use crate::error::{self, FigureError};
use crate::figure::{self, BAND_ALPHA, Key, Swatch, TICK};

/// Size of the plot area of a chart.
const PLOT_SIZE: (i32, i32) = (640, 420);

/// One series of a [`LineBand`]: a mean curve with an interval (e.g. 95 %) around it.
#[derive(Clone, Debug)]
pub struct Series<'a> {
    /// Legend label (may be empty; a chart whose labels are all empty has no legend).
    pub label: &'a str,
    /// x values, strictly increasing.
    pub x: &'a [f64],
    /// Mean (or median) y at each x.
    pub mean: &'a [f64],
    /// Low end of the interval at each x.
    pub lower: &'a [f64],
    /// High end of the interval at each x.
    pub upper: &'a [f64],
}

/// Lines with shaded interval bands, for Monte Carlo studies.
#[derive(Clone, Debug)]
pub struct LineBand<'a> {
    /// The series, coloured in order with the seven Okabe–Ito hues (repeating); at least one.
    pub series: &'a [Series<'a>],
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the x axis, e.g. `"p_env"`.
    pub x_label: &'a str,
    /// Label of the y axis, e.g. `"adjusted Rand index"`.
    pub y_label: &'a str,
}

/// Draws `fig` as PNG: each series as a line with point markers over a translucent band from
/// `lower` to `upper`, the axes fitting them with a margin, with a legend on the right.
///
/// # Errors
/// [`FigureError::Empty`] without series or for a series without points,
/// [`FigureError::ShapeMismatch`] when a series' slices differ in length,
/// [`FigureError::NonFinite`] for NaN or infinite values, [`FigureError::Invalid`] for x values
/// not strictly increasing.
pub fn line_band(fig: &LineBand) -> Result<Vec<u8>, FigureError> {
    error::non_empty("series list", fig.series.len())?;
    for (k, s) in fig.series.iter().enumerate() {
        let name = |what: &str| format!("{what} of series {k} ({})", s.label);
        error::non_empty(&name("x"), s.x.len())?;
        let slices = [s.x, s.mean, s.lower, s.upper];
        for (what, v) in ["x", "mean", "lower", "upper"].into_iter().zip(slices) {
            error::same_shape(&name(what), &[s.x.len()], &[v.len()])?;
            error::finite(&name(what), v)?;
        }
        if s.x.windows(2).any(|w| w[0] >= w[1]) {
            let detail = "values must be strictly increasing";
            return Err(error::invalid(&name("x"), detail));
        }
    }
    let pad = |(lo, hi): (f64, f64), f: f64| (lo - f * (hi - lo), hi + f * (hi - lo));
    let x = error::range("x range", None, fig.series.iter().flat_map(|s| s.x))?;
    let ys = fig.series.iter().flat_map(|s| [s.lower, s.upper, s.mean]);
    let y = error::range("y range", None, ys.flatten())?;
    let labelled = fig.series.iter().any(|s| !s.label.is_empty());
    let entries = fig.series.iter().enumerate();
    let entries = entries.map(|(k, s)| (Swatch::LineBand(palette(k)), s.label.into()));
    let key = labelled.then(|| Key(None, entries.collect()));
    let plot = figure::chart(PLOT_SIZE, pad(x, 0.04), pad(y, 0.06));
    let text = (fig.title, fig.x_label, fig.y_label);
    figure::render(text, key, &[plot], 1, |_, chart, _| {
        let area = chart.plotting_area();
        for (k, s) in fig.series.iter().enumerate() {
            let band = s.x.iter().zip(s.upper).chain(s.x.iter().zip(s.lower).rev());
            let band: Vec<(f64, f64)> = band.map(|(&x, &y)| (x, y)).collect();
            area.draw(&Polygon::new(band, palette(k).mix(BAND_ALPHA).filled()))?;
        }
        for (k, s) in fig.series.iter().enumerate() {
            let line: Vec<(f64, f64)> = s.x.iter().copied().zip(s.mean.iter().copied()).collect();
            area.draw(&PathElement::new(line.clone(), palette(k).stroke_width(3)))?;
            for p in line {
                area.draw(&Circle::new(p, 4, palette(k).filled()))?;
            }
        }
        Ok(())
    })
}

/// A histogram of values. Bins follow Freedman–Diaconis, width `2 IQR / n^(1/3)` over the data
/// range, at most 100 bins; Sturges' `⌈log2 n⌉ + 1` bins when the interquartile range is zero.
/// Values all equal get one bin centred on them. Whole-number data get bins of whole width
/// centred on integers (e.g. `[26.5, 27.5)`), so that no bin holds more possible values than
/// another.
#[derive(Clone, Debug)]
pub struct Histogram<'a> {
    /// The values; at least one, all finite.
    pub values: &'a [f64],
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the x axis (what the values are).
    pub x_label: &'a str,
    /// Label of the y axis, e.g. `"agents"` or `"count"`.
    pub y_label: &'a str,
}

/// The bin edges of `values` (finite, at least one), as [`Histogram`] describes them.
fn edges(values: &[f64]) -> Vec<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi, n) = (sorted[0], sorted[sorted.len() - 1], sorted.len() as f64);
    // The value at quantile `q` (linear interpolation).
    let quantile = |q: f64| {
        let (i, frac) = ((q * (n - 1.0)) as usize, (q * (n - 1.0)).fract());
        sorted[i] + (sorted[(i + 1).min(sorted.len() - 1)] - sorted[i]) * frac
    };
    let iqr = quantile(0.75) - quantile(0.25);
    let count = match () {
        _ if lo == hi => 1,
        _ if iqr > 0.0 => ((hi - lo) / (2.0 * iqr / n.cbrt()) - 1e-9).ceil() as usize,
        _ => n.log2().ceil() as usize + 1,
    };
    let count = count.clamp(1, 100);
    if sorted.iter().all(|v| v.fract() == 0.0) && hi - lo < 1e6 {
        let width = ((hi - lo) / count as f64).round().max(1.0);
        let count = ((hi - lo + 1.0) / width).ceil() as usize;
        return (0..=count).map(|i| lo - 0.5 + width * i as f64).collect();
    }
    let (lo, hi) = error::widen(lo, hi);
    (0..=count)
        .map(|i| lo + (hi - lo) * i as f64 / count as f64)
        .collect()
}

/// Draws `fig` as PNG: one bar per bin, the number of values in the top right.
///
/// # Errors
/// [`FigureError::Empty`] without values, [`FigureError::NonFinite`] for NaN or infinite
/// values.
pub fn histogram(fig: &Histogram) -> Result<Vec<u8>, FigureError> {
    error::non_empty("value list", fig.values.len())?;
    error::finite("values", fig.values)?;
    let edges = edges(fig.values);
    let mut counts = vec![0usize; edges.len() - 1];
    for &v in fig.values {
        // The last bin holds its upper edge.
        let bin = edges.partition_point(|&e| e <= v).saturating_sub(1);
        counts[bin.min(edges.len() - 2)] += 1;
    }
    let top = (counts.iter().copied().max().unwrap_or(0) as f64 * 1.12).max(5.0);
    let (lo, hi) = (edges[0], edges[edges.len() - 1]);
    let pad = 0.02 * (hi - lo);
    let plot = figure::chart(PLOT_SIZE, (lo - pad, hi + pad), (0.0, top));
    let text = (fig.title, fig.x_label, fig.y_label);
    figure::render(text, None, &[plot], 1, |_, chart, root| {
        for (i, &c) in counts.iter().enumerate() {
            let corners = [(edges[i], c as f64), (edges[i + 1], 0.0)];
            let mut bar = Rectangle::new(corners, palette(0).filled());
            chart.plotting_area().draw(bar.set_margin(0, 0, 0, 2))?;
        }
        let note = format!("n = {}", fig.values.len());
        let style = figure::font(TICK, false, (HPos::Right, VPos::Top));
        let (right, top) = chart.backend_coord(&(hi + pad, top));
        Ok(root.draw_text(&note, &style, (right - 10, top + 10))?)
    })
}
