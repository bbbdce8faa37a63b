//! Statistical plots: lines with interval bands ([`line_band`]) and histograms
//! ([`histogram`]).

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use crate::colormap::palette;
use crate::error::{self, FigureError};
use crate::figure::{self, BAND_ALPHA, Key, Plot, Swatch};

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
    /// y axis range; `None` fits the bands with a margin. Parts outside are clipped.
    pub y_range: Option<(f64, f64)>,
}

/// Draws `fig` as PNG: each series as a line with point markers over a translucent band from
/// `lower` to `upper`, with a legend on the right.
///
/// # Errors
/// [`FigureError::Empty`] without series or for a series without points,
/// [`FigureError::ShapeMismatch`] when a series' slices differ in length,
/// [`FigureError::NonFinite`] for NaN or infinite values, [`FigureError::Invalid`] for x values
/// not strictly increasing or a bad y range.
pub fn line_band(fig: &LineBand) -> Result<Vec<u8>, FigureError> {
    error::non_empty("series list", fig.series.len())?;
    for (k, s) in fig.series.iter().enumerate() {
        let name = |what: &str| format!("{what} of series {k} ({})", s.label);
        error::non_empty(&name("x"), s.x.len())?;
        for (what, v) in [
            ("x", s.x),
            ("mean", s.mean),
            ("lower", s.lower),
            ("upper", s.upper),
        ] {
            error::same_shape(&name(what), &[s.x.len()], &[v.len()])?;
            error::finite(&name(what), v)?;
        }
        if s.x.windows(2).any(|w| w[0] >= w[1]) {
            return Err(error::invalid(
                &name("x"),
                "values must be strictly increasing",
            ));
        }
    }
    let (x_lo, x_hi) = error::range("x range", None, fig.series.iter().flat_map(|s| s.x))?;
    let x_range = (x_lo - 0.04 * (x_hi - x_lo), x_hi + 0.04 * (x_hi - x_lo));
    let ys = fig
        .series
        .iter()
        .flat_map(|s| s.lower.iter().chain(s.upper).chain(s.mean));
    let (y_lo, y_hi) = match fig.y_range {
        Some(range) => error::range("y range", Some(range), [])?,
        None => {
            let (lo, hi) = error::range("y range", None, ys)?;
            (lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo))
        }
    };
    let labelled = fig.series.iter().any(|s| !s.label.is_empty());
    let entries = fig.series.iter().enumerate();
    let entries = entries.map(|(k, s)| (Swatch::LineBand(palette(k)), s.label.into()));
    let key = labelled.then(|| Key(None, entries.collect()));
    let plot = Plot::chart(PLOT_SIZE, x_range, (y_lo, y_hi));
    let text = (fig.title, fig.x_label, fig.y_label);
    figure::render(text, key, &[plot], 1, |_, chart, area| {
        // Plotters presses points outside the plot onto its edge, so bands are filled a pixel
        // column at a time between their interpolated ends, clamped to the y range, and lines
        // are clipped to it.
        let ((left, _, width, _), plotting) = (figure::pixels(chart), chart.plotting_area());
        for (k, s) in fig.series.iter().enumerate() {
            for px in left..left + width {
                let t = (f64::from(px - left) + 0.5) / f64::from(width);
                let x = x_range.0 + t * (x_range.1 - x_range.0);
                let i = s.x.partition_point(|&v| v <= x);
                if i == 0 || i == s.x.len() {
                    continue;
                }
                let t = (x - s.x[i - 1]) / (s.x[i] - s.x[i - 1]);
                let y = |v: &[f64]| (v[i - 1] + t * (v[i] - v[i - 1])).clamp(y_lo, y_hi);
                let (top, bottom) = (
                    chart.backend_coord(&(x, y(s.upper))).1,
                    chart.backend_coord(&(x, y(s.lower))).1,
                );
                figure::rect(area, (px, top, 1, bottom - top), palette(k), BAND_ALPHA)?;
            }
        }
        for (k, s) in fig.series.iter().enumerate() {
            let points: Vec<(f64, f64)> = s.x.iter().copied().zip(s.mean.iter().copied()).collect();
            let style = palette(k);
            for segment in points
                .windows(2)
                .filter_map(|w| clip(w[0], w[1], (y_lo, y_hi)))
            {
                plotting.draw(&PathElement::new(segment, Color::stroke_width(&style, 3)))?;
            }
            for p in points.into_iter().filter(|p| (y_lo..=y_hi).contains(&p.1)) {
                plotting.draw(&Circle::new(p, 4, style.filled()))?;
            }
        }
        Ok(())
    })
}

/// The part of the segment `a`–`b` with `lo <= y <= hi`, if any.
fn clip(a: (f64, f64), b: (f64, f64), (lo, hi): (f64, f64)) -> Option<[(f64, f64); 2]> {
    let cross = |y: f64| (a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1), y);
    let inside = |p: (f64, f64)| match p.1 {
        y if y < lo => cross(lo),
        y if y > hi => cross(hi),
        _ => p,
    };
    let outside = (a.1 < lo && b.1 < lo) || (a.1 > hi && b.1 > hi);
    (!outside).then(|| [inside(a), inside(b)])
}

/// How a [`Histogram`] bins its values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Bins {
    /// Freedman–Diaconis width `2 IQR / n^(1/3)` over the data range, at most 100 bins;
    /// Sturges' `⌈log2 n⌉ + 1` bins when the interquartile range is zero. Values all equal get
    /// one bin centred on them. Whole-number data get bins of whole width centred on integers
    /// (e.g. `[26.5, 27.5)`), so that no bin holds more possible values than another.
    #[default]
    Auto,
    /// This many equal bins over the data range (at least one, at most 1000).
    Count(usize),
}

/// A histogram of values.
#[derive(Clone, Debug)]
pub struct Histogram<'a> {
    /// The values; at least one, all finite.
    pub values: &'a [f64],
    /// The binning rule.
    pub bins: Bins,
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the x axis (what the values are).
    pub x_label: &'a str,
    /// Label of the y axis, e.g. `"agents"` or `"count"`.
    pub y_label: &'a str,
}

/// The value at quantile `q` of sorted values (linear interpolation).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    sorted[i] + (sorted[(i + 1).min(sorted.len() - 1)] - sorted[i]) * frac
}

/// The bin edges for `values` (finite, at least one) under `bins`.
fn edges(values: &[f64], bins: Bins) -> Result<Vec<f64>, FigureError> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi, n) = (sorted[0], sorted[sorted.len() - 1], sorted.len() as f64);
    let count = match bins {
        Bins::Count(n) if n == 0 || n > 1000 => {
            return Err(error::invalid(
                "bin count",
                format!("{n} (need 1 to 1000 bins)"),
            ));
        }
        Bins::Count(n) => n,
        Bins::Auto if lo == hi => 1,
        Bins::Auto => {
            let iqr = quantile(&sorted, 0.75) - quantile(&sorted, 0.25);
            let count = match iqr > 0.0 {
                true => ((hi - lo) / (2.0 * iqr / n.cbrt()) - 1e-9).ceil() as usize,
                false => n.log2().ceil() as usize + 1,
            };
            count.clamp(1, 100)
        }
    };
    if bins == Bins::Auto && sorted.iter().all(|v| v.fract() == 0.0) && hi - lo < 1e6 {
        let width = ((hi - lo) / count as f64).round().max(1.0);
        let count = ((hi - lo + 1.0) / width).ceil() as usize;
        return Ok((0..=count).map(|i| lo - 0.5 + width * i as f64).collect());
    }
    let (lo, hi) = error::widen(lo, hi);
    Ok((0..=count)
        .map(|i| lo + (hi - lo) * i as f64 / count as f64)
        .collect())
}

/// Counts of `values` (all within the edges) per bin; the last bin holds its upper edge.
fn count(values: &[f64], edges: &[f64]) -> Vec<usize> {
    let bins = edges.len() - 1;
    let mut counts = vec![0; bins];
    for &v in values {
        counts[edges
            .partition_point(|&e| e <= v)
            .saturating_sub(1)
            .min(bins - 1)] += 1;
    }
    counts
}

/// Draws `fig` as PNG: one bar per bin, the number of values in the top right.
///
/// # Errors
/// [`FigureError::Empty`] without values, [`FigureError::NonFinite`] for NaN or infinite
/// values, [`FigureError::Invalid`] for a bad bin count.
pub fn histogram(fig: &Histogram) -> Result<Vec<u8>, FigureError> {
    error::non_empty("value list", fig.values.len())?;
    error::finite("values", fig.values)?;
    let edges = edges(fig.values, fig.bins)?;
    let counts = count(fig.values, &edges);
    let top = (counts.iter().copied().max().unwrap_or(0) as f64 * 1.12).max(5.0);
    let (lo, hi) = (edges[0], edges[edges.len() - 1]);
    let pad = 0.02 * (hi - lo);
    let plot = Plot::chart(PLOT_SIZE, (lo - pad, hi + pad), (0.0, top));
    let text = (fig.title, fig.x_label, fig.y_label);
    figure::render(text, None, &[plot], 1, |_, chart, root| {
        let area = chart.plotting_area();
        for (i, &c) in counts.iter().enumerate() {
            let corners = [(edges[i], c as f64), (edges[i + 1], 0.0)];
            let mut bar = Rectangle::new(corners, palette(0).filled());
            area.draw(bar.set_margin(0, 0, 0, 2))?;
        }
        let note = format!("n = {}", fig.values.len());
        let style = figure::font(figure::TICK, false, (HPos::Right, VPos::Top));
        let (right, top) = chart.backend_coord(&(hi + pad, top));
        Ok(root.draw_text(&note, &style, (right - 10, top + 10))?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_bins_follow_freedman_diaconis_or_sturges() {
        assert_eq!(
            [0.0, 0.25, 1.0].map(|q| quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], q)),
            [1.0, 2.0, 5.0]
        );
        let v: Vec<f64> = (0..1000).map(|i| f64::from(i) / 1000.0).collect();
        // IQR = 0.4995, width = 2 IQR / 10 ≈ 0.0999: 10 bins.
        let e = edges(&v, Bins::Auto).unwrap();
        assert_eq!((e.len(), e[0]), (11, 0.0));
        let mut v = vec![1.5; 15];
        v.push(2.5);
        assert_eq!(
            edges(&v, Bins::Auto).unwrap().len() - 1,
            5,
            "zero IQR: Sturges"
        );
    }

    #[test]
    fn equal_values_get_one_centred_bin_and_whole_numbers_whole_bins() {
        let e = edges(&[2.5; 10], Bins::Auto).unwrap();
        assert_eq!((count(&[2.5; 10], &e), e), (vec![10], vec![1.25, 3.75]));
        assert_eq!(edges(&[27.0; 10], Bins::Auto).unwrap(), vec![26.5, 27.5]);
        assert_eq!(
            edges(&[0.0; 3], Bins::Count(2)).unwrap(),
            vec![-0.5, 0.0, 0.5]
        );
        let v: Vec<f64> = (0..1000).map(|i| f64::from(15 + i % 24)).collect();
        let e = edges(&v, Bins::Auto).unwrap();
        assert!(e[0] == 14.5 && *e.last().unwrap() >= 38.5);
        assert!(
            e.windows(2)
                .all(|w| (w[1] - w[0]).fract() == 0.0 && w[1] > w[0])
        );
        assert_eq!(count(&[0.0, 0.5, 1.0, 2.0], &[0.0, 1.0, 2.0]), vec![2, 2]);
        assert!(matches!(
            edges(&[1.0], Bins::Count(0)),
            Err(FigureError::Invalid(..))
        ));
    }
}
