//! Statistics per sweep point and metric: mean, sample standard deviation and
//! the Student-t 95 % interval of the mean, and `summary.csv`.
//!
//! ```
//! let s = umwelt::study::stats::stat(&[1.0, 2.0, 3.0]).unwrap();
//! assert_eq!((s.n, s.mean, s.std), (3, 2.0, 1.0));
//! assert!(s.low < 2.0 && s.high > 2.0);
//! ```

use std::fmt::Write as _;

use statrs::distribution::{ContinuousCDF, StudentsT};

use super::rows::{METRICS, Row, csv_field};
use super::sweep::Manifest;

/// Mean, standard deviation and 95 % interval of one metric at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stat {
    /// Agents with a value.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    /// Student-t 95 % interval of the mean.
    pub low: f64,
    /// Its upper end.
    pub high: f64,
}

/// Statistics of `values` (in order; the sums are sequential, hence reproducible).
pub fn stat(values: &[f64]) -> Option<Stat> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let half = if n > 1 {
        let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
            .expect("n > 1")
            .inverse_cdf(0.975);
        t * std / (n as f64).sqrt()
    } else {
        0.0
    };
    Some(Stat {
        n,
        mean,
        std,
        low: mean - half,
        high: mean + half,
    })
}

/// `stats[point][metric]`.
pub fn statistics(manifest: &Manifest, rows: &[Row]) -> Vec<Vec<Option<Stat>>> {
    (0..manifest.points().len())
        .map(|p| {
            METRICS
                .iter()
                .map(|m| {
                    let values: Vec<f64> = rows
                        .iter()
                        .filter(|r| r.point == p)
                        .filter_map(|r| r.metric(m))
                        .collect();
                    stat(&values)
                })
                .collect()
        })
        .collect()
}

/// `summary.csv`: per sweep point and metric, `n`, `mean`, `std` and the 95 % interval.
pub fn summary_csv(
    manifest: &Manifest,
    points: &[Vec<usize>],
    stats: &[Vec<Option<Stat>>],
) -> String {
    let mut text: Vec<String> = manifest.sweeps.iter().map(|s| s.key.clone()).collect();
    text.extend(["metric", "n", "mean", "std", "ci95_low", "ci95_high"].map(String::from));
    let mut out = text.join(",");
    for (p, point) in points.iter().enumerate() {
        for (m, name) in METRICS.iter().enumerate() {
            let mut fields: Vec<String> = manifest
                .sweeps
                .iter()
                .zip(point)
                .map(|(s, &v)| csv_field(&s.values[v]))
                .collect();
            fields.push(name.to_string());
            match stats[p][m] {
                Some(s) => {
                    fields.push(s.n.to_string());
                    fields.extend([s.mean, s.std, s.low, s.high].map(|x| x.to_string()));
                }
                None => fields.extend(["0", "", "", "", ""].map(String::from)),
            }
            write!(out, "\n{}", fields.join(",")).expect("writing to a String");
        }
    }
    out.push('\n');
    out
}
