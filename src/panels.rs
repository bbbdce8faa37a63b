//! The paper's panels for one run, drawn with [`umwelt_figures`]: the first
//! scene with its objects coloured and salient positions marked, the saliency
//! map, C after scenes 1, 5, 50 and the last, the motor transitions T, and C
//! reordered by cluster with the cluster boundaries.
//!
//! Scenes and saliency maps are drawn for 1D and 2D worlds; a 3D world gets the
//! matrix panels only.
//! `umwelt run` calls [`draw`] after clustering; the files are `scene.png`,
//! `saliency.png`, `C_history.png`, `T.png` and `C_reordered.png`.

use std::path::Path;

use anyhow::{Context, Result};
use ndarray::Array2;
use rayon::prelude::*;
use umwelt_explore::{Agent, CountMatrix, Counts};
use umwelt_figures::{
    BinaryMap, Colormap, FigureError, Heatmap, HeatmapPanel, MAX_BLOCKS, Matrix, Scene, binary_map,
    block_starts, heatmap, scene,
};
use umwelt_world::Scale;

use crate::output::write_bytes;

/// Writes a drawn figure to `path` (atomically); an error names the file.
pub(crate) fn save(path: &Path, png: Result<Vec<u8>, FigureError>) -> Result<()> {
    let png = png.with_context(|| format!("cannot draw {}", path.display()))?;
    write_bytes(path, &png)
}

/// A function that writes row `i` of a matrix of integers.
type Fill<'a> = Box<dyn Fn(usize, &mut [i64]) + Sync + 'a>;

/// An `n × n` matrix of integers over `divisor` whose row `i` `fill` writes.
fn integers<'a>(
    n: usize,
    divisor: f64,
    fill: &'a (dyn Fn(usize, &mut [i64]) + Sync),
) -> Matrix<'a> {
    Matrix::Integers {
        rows: n,
        cols: n,
        divisor,
        fill,
    }
}

/// Row `i` of `counts` into `out`, its columns in the order `columns` (every column in
/// order when `None`).
fn count_row(counts: &CountMatrix, i: usize, columns: Option<&[usize]>, out: &mut [i64]) {
    fn copy<T: Copy + Into<i64>>(row: &[T], columns: Option<&[usize]>, out: &mut [i64]) {
        match columns {
            None => out.iter_mut().zip(row).for_each(|(o, &c)| *o = c.into()),
            Some(columns) => out
                .iter_mut()
                .zip(columns)
                .for_each(|(o, &j)| *o = row[j].into()),
        }
    }
    let standard = "count matrices are in standard layout";
    match counts {
        CountMatrix::U8(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
        CountMatrix::U16(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
        CountMatrix::U32(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
    }
}

/// A D-dimensional array of extent `shape` as a 2D view for drawing: 1D as one
/// row, 2D as is; `None` beyond.
fn as_image<T: Clone>(shape: &[usize], values: Vec<T>) -> Option<Array2<T>> {
    match *shape {
        [w] => Array2::from_shape_vec((1, w), values).ok(),
        [h, w] => Array2::from_shape_vec((h, w), values).ok(),
        _ => None,
    }
}

/// The counts after an early snapshot end as `C_history.png` draws them: their
/// sums over the blocks that the panel reduces C to (those of
/// [`umwelt_figures::block_means`], at most [`MAX_BLOCKS`] a side), so that a
/// large memory's snapshot takes a few megabytes rather than a copy of its
/// `n²` counts. A memory of at most [`MAX_BLOCKS`] entries has one entry per
/// block: its snapshot is its counts.
#[derive(Clone, Debug, PartialEq)]
pub struct Snapshot {
    /// Scenes counted.
    scenes: u32,
    /// Where each block starts along either axis, and `n`.
    starts: Vec<usize>,
    /// The exact sum of the counts in each block, row by row of blocks.
    sums: Vec<i64>,
}

impl Snapshot {
    /// The block sums of `counts` (one read of every count, rows of blocks in parallel).
    pub fn of(counts: &Counts) -> Self {
        let n = counts.len();
        let blocks = n.clamp(1, MAX_BLOCKS);
        let starts = block_starts(n, blocks);
        let mut sums = vec![0; blocks * blocks];
        sums.par_chunks_mut(blocks)
            .enumerate()
            .for_each(|(r, sums)| {
                let mut row = vec![0; n];
                for i in starts[r]..starts[r + 1] {
                    count_row(counts.valid(), i, None, &mut row);
                    for (sum, block) in sums.iter_mut().zip(starts.windows(2)) {
                        *sum += row[block[0]..block[1]].iter().sum::<i64>();
                    }
                }
            });
        Self {
            scenes: counts.scenes(),
            starts,
            sums,
        }
    }

    /// Row `i` of an `n × n` matrix of integers with the snapshot's block
    /// sums: each block's sum on its first entry, zero elsewhere. The panel
    /// sums each block exactly, so it draws the counts' own block means, bit
    /// for bit.
    fn fill(&self, i: usize, row: &mut [i64]) {
        row.fill(0);
        let r = self.starts.partition_point(|&s| s <= i) - 1;
        if self.starts[r] == i {
            let blocks = self.starts.len() - 1;
            let sums = &self.sums[r * blocks..(r + 1) * blocks];
            for (&start, &sum) in self.starts.iter().zip(sums) {
                row[start] = sum;
            }
        }
    }
}

/// What the figures show beyond the agent itself.
pub struct Panels<'a> {
    /// The snapshots after each early end.
    pub snapshots: &'a [(usize, Snapshot)],
    /// The last end and the counts after it.
    pub counts: (usize, &'a Counts),
    /// The permutation grouping clusters.
    pub order: &'a [usize],
    /// Where each new cluster starts in `order`.
    pub boundaries: &'a [usize],
    /// Number of clusters.
    pub k: usize,
    /// How element values are seen as intensities.
    pub scale: Scale,
}

/// Writes every panel into `dir` (which must exist).
pub fn draw<'a, const D: usize>(dir: &Path, agent: &Agent<D>, panels: &Panels<'a>) -> Result<()> {
    let world = &agent.world;
    let spec = world.spec();
    let sensor = world.sensor();
    let first = agent.first_scene();
    let shape = first.shape();
    let intensities: Vec<f64> = first
        .values()
        .iter()
        .map(|&x| panels.scale.intensity(x, spec.values))
        .collect();
    let owners: Vec<i32> = world
        .owners(&agent.plan[0])
        .values()
        .iter()
        .map(|&o| i32::from(o) - 1)
        .collect();
    if let (Some(values), Some(labels)) = (as_image(&shape, intensities), as_image(&shape, owners))
    {
        let centre: [f64; D] = std::array::from_fn(|k| (sensor.shape()[k] / 2) as f64);
        let points: Vec<(f64, f64)> = agent
            .memory
            .entries()
            .iter()
            .map(|e| {
                let at = |k: usize| f64::from(e.motor[k]) + centre[k];
                if D == 1 { (0.0, at(0)) } else { (at(0), at(1)) }
            })
            .collect();
        save(
            &dir.join("scene.png"),
            scene(&Scene {
                title: "First scene: environment and objects",
                x_label: "element",
                y_label: if D == 1 { "intensity" } else { "element" },
                points: &points,
                points_label: "salient sensor positions (centre)",
                ..Scene::new(values.view(), labels.view())
            }),
        )?;
        let motor = sensor.motor_shape();
        if let Some(map) = as_image(&motor, sensor.salient_map(&first, world.saliency())) {
            save(
                &dir.join("saliency.png"),
                binary_map(&BinaryMap {
                    data: map.view(),
                    title: "Salient sensor positions in the first scene",
                    x_label: if D == 1 {
                        "motor position m"
                    } else {
                        "motor m₂"
                    },
                    y_label: if D == 1 { "" } else { "motor m₁" },
                    true_label: "salient",
                    false_label: "not salient",
                }),
            )?;
        }
    }

    // Every matrix panel is read row by row from the counts and the memory as
    // integers (C = counts / scenes, T = m_j − m_i), reduced to exact block
    // means on the way: no n × n matrix is built.
    let n = agent.memory.len();
    let (last_end, last) = panels.counts;
    let snapshot = |(end, snapshot): &'a (usize, Snapshot)| {
        let fill = move |i: usize, row: &mut [i64]| snapshot.fill(i, row);
        (*end, snapshot.scenes, Box::new(fill) as Fill)
    };
    let fill = move |i: usize, row: &mut [i64]| count_row(last.valid(), i, None, row);
    let fills: Vec<(String, f64, Fill)> = panels
        .snapshots
        .iter()
        .map(snapshot)
        .chain([(last_end, last.scenes(), Box::new(fill) as Fill)])
        .map(|(end, scenes, fill)| {
            let scenes = f64::from(scenes.max(1));
            (format!("after scene {end}"), scenes, fill)
        })
        .collect();
    let c_panels: Vec<HeatmapPanel> = fills
        .iter()
        .map(|(subtitle, scenes, fill)| HeatmapPanel {
            subtitle,
            ..HeatmapPanel::new(integers(n, *scenes, fill.as_ref()))
        })
        .collect();
    save(
        &dir.join("C_history.png"),
        heatmap(&Heatmap {
            panels: &c_panels,
            columns: 0,
            title: "Transition probabilities C during exploration",
            x_label: "memory entry j",
            y_label: "memory entry i",
            value_label: "C[i][j] (share of scenes)",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Jet,
        }),
    )?;

    let motor: Vec<[i32; D]> = agent.memory.entries().iter().map(|e| e.motor).collect();
    // The largest |m_j − m_i| is the widest spread of the positions along an axis.
    let reach = (0..D)
        .map(|k| {
            let (lo, hi) = motor.iter().fold((i32::MAX, i32::MIN), |(lo, hi), m| {
                (lo.min(m[k]), hi.max(m[k]))
            });
            f64::from(hi.saturating_sub(lo))
        })
        .fold(1.0f64, f64::max);
    // Each axis's positions in a column of their own, so that a row of T,
    // `m_j − m_i` for every `j`, is one subtraction over contiguous values.
    let positions: Vec<Vec<i64>> = (0..D)
        .map(|k| motor.iter().map(|m| i64::from(m[k])).collect())
        .collect();
    let axes: Vec<(String, Fill)> = positions
        .iter()
        .enumerate()
        .map(|(k, axis)| {
            let fill = move |i: usize, row: &mut [i64]| {
                let m_i = axis[i];
                for (x, &m_j) in row.iter_mut().zip(axis) {
                    *x = m_j - m_i;
                }
            };
            (format!("Δm along axis {}", k + 1), Box::new(fill) as Box<_>)
        })
        .collect();
    let t_panels: Vec<HeatmapPanel> = axes
        .iter()
        .map(|(subtitle, fill)| HeatmapPanel {
            subtitle: if D == 1 { "" } else { subtitle },
            ..HeatmapPanel::new(integers(n, 1.0, fill.as_ref()))
        })
        .collect();
    save(
        &dir.join("T.png"),
        heatmap(&Heatmap {
            panels: &t_panels,
            columns: 0,
            title: "Motor transitions T[i][j] = m_j − m_i",
            x_label: "memory entry j",
            y_label: "memory entry i",
            value_label: "Δm (elements)",
            range: Some((-reach, reach)),
            colormap: Colormap::BlueWhiteRed,
        }),
    )?;

    let order = panels.order;
    let reordered = |i: usize, row: &mut [i64]| count_row(last.valid(), order[i], Some(order), row);
    let scenes = f64::from(last.scenes().max(1));
    save(
        &dir.join("C_reordered.png"),
        heatmap(&Heatmap {
            panels: &[HeatmapPanel {
                boundaries: panels.boundaries,
                ..HeatmapPanel::new(integers(n, scenes, &reordered))
            }],
            title: &format!("C reordered by spectral clustering (k = {})", panels.k),
            x_label: "memory entry j (by cluster)",
            y_label: "memory entry i (by cluster)",
            value_label: "C[i][j]",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Jet,
            ..Heatmap::default()
        }),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use umwelt_figures::block_means;

    #[test]
    fn a_snapshot_has_the_block_means_of_its_counts_bit_for_bit() {
        // One entry per block up to MAX_BLOCKS, uneven blocks beyond.
        for n in [1, 5, 640, 700, 1_337] {
            let valid = Array2::from_shape_fn((n, n), |(i, j)| {
                (umwelt_world::mix((i * n + j) as u64) % 52) as u32
            });
            let counts = Counts::from_parts(51, valid);
            let snapshot = Snapshot::of(&counts);
            let full = |i: usize, row: &mut [i64]| count_row(counts.valid(), i, None, row);
            let kept = |i: usize, row: &mut [i64]| snapshot.fill(i, row);
            let means = |fill: &(dyn Fn(usize, &mut [i64]) + Sync)| {
                block_means(integers(n, 51.0, fill), MAX_BLOCKS)
            };
            let (drawn, kept) = (means(&full), means(&kept));
            let blocks = n.min(MAX_BLOCKS);
            assert_eq!(drawn.dim(), (blocks, blocks));
            let same = drawn
                .iter()
                .zip(&kept)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "n = {n}");
            assert_eq!(snapshot.sums.len(), blocks * blocks);
            assert_eq!(snapshot.scenes, 51);
        }
    }
}
