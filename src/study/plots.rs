//! The study's figures: each metric against the first swept value, with its
//! 95 % interval band (one line per combination of the other sweeps), or a
//! histogram when nothing is swept.

use std::path::Path;

use anyhow::Result;
use rayon::prelude::*;
use umwelt_figures::{Histogram, LineBand, Series, histogram, line_band};

use crate::panels::save;

use super::rows::{METRICS, Row};
use super::stats::Stat;
use super::sweep::Manifest;

/// Draws `figures/<metric>.png` for every metric into `dir`.
pub fn plots(
    dir: &Path,
    manifest: &Manifest,
    points: &[Vec<usize>],
    rows: &[Row],
    stats: &[Vec<Option<Stat>>],
) -> Result<()> {
    // One figure per metric, drawn in parallel: they share nothing.
    METRICS
        .par_iter()
        .enumerate()
        .try_for_each(|(m, name)| -> Result<()> {
            let path = dir.join(format!("{name}.png"));
            let Some(first) = manifest.sweeps.first() else {
                let values: Vec<f64> = rows.iter().filter_map(|r| r.metric(name)).collect();
                if !values.is_empty() {
                    save(
                        &path,
                        histogram(&Histogram {
                            values: &values,
                            title: &format!("{name} over {} agents", values.len()),
                            x_label: name,
                            y_label: "agents",
                        }),
                    )?;
                }
                return Ok(());
            };
            let Ok(xs) = first
                .values
                .iter()
                .map(|v| v.parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
            else {
                return Ok(()); // a non-numeric first sweep has no x axis to plot against
            };
            // One series per combination of the other sweeps' values.
            let mut series: Vec<(String, Vec<(f64, Stat)>)> = Vec::new();
            for (p, point) in points.iter().enumerate() {
                let label: Vec<String> = manifest.sweeps[1..]
                    .iter()
                    .zip(&point[1..])
                    .map(|(s, &v)| format!("{}={}", s.key, s.values[v]))
                    .collect();
                let label = label.join(", ");
                let slot = match series.iter().position(|(l, _)| *l == label) {
                    Some(i) => i,
                    None => {
                        series.push((label, Vec::new()));
                        series.len() - 1
                    }
                };
                if let Some(s) = stats[p][m] {
                    series[slot].1.push((xs[point[0]], s));
                }
            }
            let columns: Vec<(String, [Vec<f64>; 4])> = series
                .into_iter()
                .filter(|(_, v)| !v.is_empty())
                .map(|(label, mut v)| {
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                    let col = |f: fn(&(f64, Stat)) -> f64| v.iter().map(f).collect::<Vec<f64>>();
                    (
                        label,
                        [
                            col(|p| p.0),
                            col(|p| p.1.mean),
                            col(|p| p.1.low),
                            col(|p| p.1.high),
                        ],
                    )
                })
                .collect();
            if columns.is_empty()
                || columns
                    .iter()
                    .any(|(_, c)| c[0].windows(2).any(|w| w[0] >= w[1]))
            {
                return Ok(());
            }
            let series: Vec<Series> = columns
                .iter()
                .map(|(label, [x, mean, lower, upper])| Series {
                    label,
                    x,
                    mean,
                    lower,
                    upper,
                })
                .collect();
            save(
                &path,
                line_band(&LineBand {
                    series: &series,
                    title: &format!(
                        "{name} against {} (mean, 95 % interval, {} agents per point)",
                        first.key, manifest.agents
                    ),
                    x_label: &first.key,
                    y_label: name,
                }),
            )?;
            Ok(())
        })
}
