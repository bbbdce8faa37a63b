//! Statistical plots: lines with interval bands ([`line_band`]) and histograms
//! ([`histogram`]).

use std::path::Path;

use plotters::prelude::*;

use crate::chart::{self, Chart, PLOT_SIZE};
use crate::colormap::palette;
use crate::draw::{self, BAND_ALPHA, Key, Swatch, TICK};
use crate::error::FigureError;
use crate::validate;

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
    /// The series, coloured in order with the seven Okabe–Ito hues (repeating after seven);
    /// at least one.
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

/// Writes `fig` to `path` as PNG: each series as a line with point markers over a
/// translucent band from `lower` to `upper`, with a legend on the right.
///
/// # Errors
/// [`FigureError::Empty`] without series or for a series without points,
/// [`FigureError::ShapeMismatch`] when a series' slices differ in length,
/// [`FigureError::NonFinite`] for NaN or infinite values, [`FigureError::Invalid`] for x values
/// not strictly increasing or a bad y range, [`FigureError::Io`] when the file cannot be written.
pub fn line_band(path: &Path, fig: &LineBand) -> Result<(), FigureError> {
    if fig.series.is_empty() {
        return Err(FigureError::Empty {
            path: path.to_owned(),
            what: "series list".into(),
        });
    }
    for (k, s) in fig.series.iter().enumerate() {
        let name = format!("series {k} ({})", s.label);
        if s.x.is_empty() {
            return Err(FigureError::Empty {
                path: path.to_owned(),
                what: format!("x of {name}"),
            });
        }
        for (what, v) in [("mean", s.mean), ("lower", s.lower), ("upper", s.upper)] {
            validate::same_shape(path, &format!("{what} of {name}"), &[s.x.len()], &[v.len()])?;
            validate::finite(path, &format!("{what} of {name}"), v)?;
        }
        validate::finite(path, &format!("x of {name}"), s.x)?;
        if s.x.windows(2).any(|w| w[0] >= w[1]) {
            return Err(validate::invalid(
                path,
                &format!("x of {name}"),
                "values must be strictly increasing",
            ));
        }
    }
    let xs = fig.series.iter().flat_map(|s| s.x);
    let (x_lo, x_hi) = validate::value_range(path, "x range", None, xs)?;
    let x_pad = 0.04 * (x_hi - x_lo);
    let y_range = match fig.y_range {
        Some(range) => validate::given_range(path, "y range", range)?,
        None => {
            let ys = fig
                .series
                .iter()
                .flat_map(|s| s.lower.iter().chain(s.upper).chain(s.mean));
            let (lo, hi) = validate::value_range(path, "y range", None, ys)?;
            let pad = 0.06 * (hi - lo);
            (lo - pad, hi + pad)
        }
    };
    let labelled = fig.series.iter().any(|s| !s.label.is_empty());
    let key = labelled.then(|| {
        Key::Legend(
            fig.series
                .iter()
                .enumerate()
                .map(|(k, s)| (Swatch::LineBand(palette(k)), s.label.to_owned()))
                .collect(),
        )
    });
    let chart = Chart {
        title: fig.title,
        x_label: fig.x_label,
        y_label: fig.y_label,
        plot_size: PLOT_SIZE,
        x_range: (x_lo - x_pad, x_hi + x_pad),
        y_range,
        x_ticks: None,
        key,
    };
    let (x_range, (y_lo, y_hi)) = (chart.x_range, y_range);
    chart::render(path, &chart, |plot, area| {
        // Plotters presses points outside the plot onto its edge, so lines are clipped to the
        // y range first and bands filled a pixel column at a time, between their interpolated
        // ends clamped to the range.
        let (columns, _) = plot.get_pixel_range();
        let width = f64::from(columns.end - columns.start);
        for (k, s) in fig.series.iter().enumerate() {
            let color = palette(k).rgb().mix(BAND_ALPHA).filled();
            for px in columns.clone() {
                let x = x_range.0
                    + (f64::from(px - columns.start) + 0.5) / width * (x_range.1 - x_range.0);
                let i = s.x.partition_point(|&v| v <= x);
                if i == 0 || i == s.x.len() {
                    continue;
                }
                let t = (x - s.x[i - 1]) / (s.x[i] - s.x[i - 1]);
                let at = |v: &[f64]| (v[i - 1] + t * (v[i] - v[i - 1])).clamp(y_lo, y_hi);
                let (top, bottom) = (
                    plot.map_coordinate(&(x, at(s.upper))).1,
                    plot.map_coordinate(&(x, at(s.lower))).1,
                );
                area.draw(&Rectangle::new([(px, top), (px + 1, bottom)], color))?;
            }
        }
        for (k, s) in fig.series.iter().enumerate() {
            let points: Vec<(f64, f64)> = s.x.iter().copied().zip(s.mean.iter().copied()).collect();
            for segment in points.windows(2).filter_map(|w| clip(w[0], w[1], y_range)) {
                plot.draw(&PathElement::new(segment, palette(k).rgb().stroke_width(3)))?;
            }
            for p in points
                .into_iter()
                .filter(|p| (y_range.0..=y_range.1).contains(&p.1))
            {
                plot.draw(&Circle::new(p, 4, palette(k).rgb().filled()))?;
            }
        }
        Ok(())
    })
}

/// The part of the segment `a`–`b` with `lo <= y <= hi`, if any.
fn clip(a: (f64, f64), b: (f64, f64), (lo, hi): (f64, f64)) -> Option<[(f64, f64); 2]> {
    let cross = |y: f64| (a.0 + (y - a.1) * (b.0 - a.0) / (b.1 - a.1), y);
    let inside = |p: (f64, f64)| {
        if p.1 < lo {
            cross(lo)
        } else if p.1 > hi {
            cross(hi)
        } else {
            p
        }
    };
    let outside = (a.1 < lo && b.1 < lo) || (a.1 > hi && b.1 > hi);
    (!outside).then(|| [inside(a), inside(b)])
}

/// How a [`Histogram`] bins its values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Bins<'a> {
    /// Freedman–Diaconis width `2 IQR / n^(1/3)` over the data range, at most 100 bins; Sturges'
    /// `⌈log2 n⌉ + 1` bins when the interquartile range is zero. Values that are all equal get
    /// one bin centred on them. Whole-number data get bins of whole width centred on integers
    /// (e.g. `[26.5, 27.5)`), so that no bin holds more possible values than another.
    #[default]
    Auto,
    /// This many equal bins over the data range (at least one, at most 1000).
    Count(usize),
    /// These bin edges, strictly increasing, at least two; bin `i` is `[e_i, e_{i+1})`, the last
    /// bin also holds its upper edge. Values outside are not counted but reported in the plot.
    Edges(&'a [f64]),
}

/// A histogram of values.
#[derive(Clone, Debug)]
pub struct Histogram<'a> {
    /// The values; at least one, all finite.
    pub values: &'a [f64],
    /// The binning rule.
    pub bins: Bins<'a>,
    /// Title above the figure.
    pub title: &'a str,
    /// Label under the x axis (what the values are).
    pub x_label: &'a str,
    /// Label of the y axis, e.g. `"agents"` or `"count"`.
    pub y_label: &'a str,
}

/// Upper limit on automatic bins.
const MAX_AUTO_BINS: usize = 100;
/// Upper limit on a given bin count: more bins than pixels cannot be drawn.
const MAX_BINS: usize = 1000;

/// The value at quantile `q` of sorted values (linear interpolation).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let pos = q * (sorted.len() - 1) as f64;
    let (i, frac) = (pos.floor() as usize, pos.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + (next - sorted[i]) * frac
}

/// The number of bins for sorted finite values: Freedman–Diaconis, Sturges when the
/// interquartile range is zero, one for equal values.
fn auto_count(sorted: &[f64]) -> usize {
    let (lo, hi) = (sorted[0], sorted[sorted.len() - 1]);
    if lo == hi {
        return 1;
    }
    let iqr = quantile(sorted, 0.75) - quantile(sorted, 0.25);
    let n = sorted.len() as f64;
    if iqr > 0.0 {
        let width = 2.0 * iqr / n.cbrt();
        (((hi - lo) / width - 1e-9).ceil() as usize).clamp(1, MAX_AUTO_BINS)
    } else {
        (n.log2().ceil() as usize + 1).min(MAX_AUTO_BINS)
    }
}

/// The bin edges for `values` (finite, at least one) under `bins`.
fn edges(path: &Path, values: &[f64], bins: Bins) -> Result<Vec<f64>, FigureError> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = (sorted[0], sorted[sorted.len() - 1]);
    let count = match bins {
        Bins::Edges(e) => {
            validate::finite(path, "bin edges", e)?;
            if e.len() < 2 || e.windows(2).any(|w| w[0] >= w[1]) {
                return Err(validate::invalid(
                    path,
                    "bin edges",
                    "need at least two, strictly increasing",
                ));
            }
            return Ok(e.to_vec());
        }
        Bins::Count(0) => {
            return Err(validate::invalid(
                path,
                "bin count",
                "0 (need at least one bin)",
            ));
        }
        Bins::Count(n) if n > MAX_BINS => {
            return Err(validate::invalid(
                path,
                "bin count",
                format!("{n} (at most {MAX_BINS})"),
            ));
        }
        Bins::Count(n) => n,
        Bins::Auto => {
            let count = auto_count(&sorted);
            if sorted.iter().all(|v| v.fract() == 0.0) && hi - lo < 1e6 {
                // Whole-number data: bins of whole width centred on integers, so that every bin
                // spans the same number of possible values.
                let width = ((hi - lo) / count as f64).round().max(1.0);
                let count = ((hi - lo + 1.0) / width).ceil() as usize;
                return Ok((0..=count).map(|i| lo - 0.5 + width * i as f64).collect());
            }
            count
        }
    };
    let (lo, hi) = draw::widen_degenerate(lo, hi);
    Ok((0..=count)
        .map(|i| lo + (hi - lo) * i as f64 / count as f64)
        .collect())
}

/// Counts of `values` per bin of `edges`, and how many fell outside.
fn count(values: &[f64], edges: &[f64]) -> (Vec<usize>, usize) {
    let bins = edges.len() - 1;
    let mut counts = vec![0; bins];
    let mut outside = 0;
    for &v in values {
        if v < edges[0] || v > edges[bins] {
            outside += 1;
        } else {
            let i = edges
                .partition_point(|&e| e <= v)
                .saturating_sub(1)
                .min(bins - 1);
            counts[i] += 1;
        }
    }
    (counts, outside)
}

/// Writes `fig` to `path` as PNG: one bar per bin, the number of values in the top right.
///
/// # Errors
/// [`FigureError::Empty`] without values, [`FigureError::NonFinite`] for NaN or infinite
/// values, [`FigureError::Invalid`] for zero bins or bad edges, [`FigureError::Io`] when the
/// file cannot be written.
pub fn histogram(path: &Path, fig: &Histogram) -> Result<(), FigureError> {
    if fig.values.is_empty() {
        return Err(FigureError::Empty {
            path: path.to_owned(),
            what: "value list".into(),
        });
    }
    validate::finite(path, "values", fig.values)?;
    let edges = edges(path, fig.values, fig.bins)?;
    let (counts, outside) = count(fig.values, &edges);
    let top = counts.iter().copied().max().unwrap_or(0) as f64;
    let (lo, hi) = (edges[0], edges[edges.len() - 1]);
    let pad = 0.02 * (hi - lo);
    let chart = Chart {
        title: fig.title,
        x_label: fig.x_label,
        y_label: fig.y_label,
        plot_size: PLOT_SIZE,
        x_range: (lo - pad, hi + pad),
        y_range: (0.0, (top * 1.12).max(5.0)),
        x_ticks: None,
        key: None,
    };
    let note = match outside {
        0 => format!("n = {}", fig.values.len()),
        k => format!("n = {} ({k} outside the bins)", fig.values.len()),
    };
    chart::render(path, &chart, |plot, area| {
        for (i, &c) in counts.iter().enumerate() {
            let (x0, y0) = plot.map_coordinate(&(edges[i], c as f64));
            let (x1, y1) = plot.map_coordinate(&(edges[i + 1], 0.0));
            let gap = i32::from(x1 - x0 >= 4);
            draw::fill_rect(area, (x0, y0, x1 - x0 - gap, y1 - y0), palette(0))?;
        }
        let (right, top) = plot.map_coordinate(&(hi + pad, (top * 1.12).max(5.0)));
        draw::text(
            area,
            &note,
            &TICK,
            (right - 10, top + 10),
            draw::TOP_RIGHT,
            false,
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("test.png")
    }

    #[test]
    fn quantiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert_eq!(quantile(&v, 0.25), 2.0);
        assert_eq!(quantile(&v, 1.0), 5.0);
    }

    #[test]
    fn auto_bins_follow_freedman_diaconis() {
        let v: Vec<f64> = (0..1000).map(|i| f64::from(i) / 1000.0).collect();
        let e = edges(p(), &v, Bins::Auto).unwrap();
        // IQR = 0.4995, width = 2 IQR / 10 ≈ 0.0999 -> 10 bins.
        assert_eq!(e.len(), 11);
        assert_eq!(e[0], 0.0);
        assert!((e[10] - 0.999).abs() < 1e-12);
    }

    #[test]
    fn equal_values_get_one_centred_bin() {
        let e = edges(p(), &[2.5; 10], Bins::Auto).unwrap();
        assert_eq!(e, vec![1.25, 3.75]);
        let (counts, outside) = count(&[2.5; 10], &e);
        assert_eq!((counts, outside), (vec![10], 0));
        assert_eq!(
            edges(p(), &[27.0; 10], Bins::Auto).unwrap(),
            vec![26.5, 27.5]
        );
        assert_eq!(
            edges(p(), &[0.0; 3], Bins::Count(2)).unwrap(),
            vec![-0.5, 0.0, 0.5]
        );
    }

    #[test]
    fn whole_numbers_get_whole_width_bins_centred_on_integers() {
        let v: Vec<f64> = (0..1000).map(|i| f64::from(15 + i % 24)).collect();
        let e = edges(p(), &v, Bins::Auto).unwrap();
        assert_eq!(e[0], 14.5);
        assert!(
            e.windows(2)
                .all(|w| (w[1] - w[0]).fract() == 0.0 && w[1] > w[0])
        );
        assert!(*e.last().unwrap() >= 38.5);
    }

    #[test]
    fn zero_iqr_falls_back_to_sturges() {
        let mut v = vec![1.5; 15];
        v.push(2.5);
        let e = edges(p(), &v, Bins::Auto).unwrap();
        assert_eq!(e.len() - 1, 5);
    }

    #[test]
    fn counting_puts_the_top_edge_in_the_last_bin_and_reports_outsiders() {
        let (counts, outside) = count(&[0.0, 0.5, 1.0, 2.0, -1.0, 3.0], &[0.0, 1.0, 2.0]);
        assert_eq!(counts, vec![2, 2]);
        assert_eq!(outside, 2);
    }

    #[test]
    fn bad_bins_are_errors() {
        for n in [0, 1001, usize::MAX] {
            assert!(matches!(
                edges(p(), &[1.0], Bins::Count(n)),
                Err(FigureError::Invalid { .. })
            ));
        }
        assert!(matches!(
            edges(p(), &[1.0], Bins::Edges(&[1.0])),
            Err(FigureError::Invalid { .. })
        ));
        assert!(matches!(
            edges(p(), &[1.0], Bins::Edges(&[2.0, 1.0])),
            Err(FigureError::Invalid { .. })
        ));
        assert!(matches!(
            edges(p(), &[1.0], Bins::Edges(&[0.0, f64::NAN])),
            Err(FigureError::NonFinite { .. })
        ));
    }
}
