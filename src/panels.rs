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
        Self::sums(counts, None)
    }

    /// The block sums of `counts` with rows and columns in the order
    /// `order` (a permutation: entry `(r, s)` is count `(order[r],
    /// order[s])`), read as [`Snapshot::of`] reads them, each row once and
    /// each block's columns gathered from it: no reordered copy.
    pub fn reordered(counts: &Counts, order: &[usize]) -> Self {
        assert_eq!(order.len(), counts.len(), "an order of every entry");
        Self::sums(counts, Some(order))
    }

    /// The block sums of `counts`, in `order` if given.
    fn sums(counts: &Counts, order: Option<&[usize]>) -> Self {
        /// Adds rows `rows` of `counts` to the sums of their row of blocks,
        /// a row's columns read as `pieces`.
        fn add<T: Copy + Into<i64>>(
            counts: &Array2<T>,
            rows: std::ops::Range<usize>,
            (single, pieces, order): (bool, &[Piece], Option<&[usize]>),
            sums: &mut [i64],
        ) {
            for r in rows {
                let row = counts.row(order.map_or(r, |order| order[r]));
                let row = row
                    .to_slice()
                    .expect("count matrices are in standard layout");
                match (single, order) {
                    // One column per block (a memory of at most MAX_BLOCKS
                    // entries): the sums are the row itself, added in one pass.
                    (true, None) => sums.iter_mut().zip(row).for_each(|(s, &c)| *s += c.into()),
                    (true, Some(order)) => {
                        sums.iter_mut()
                            .zip(order)
                            .for_each(|(s, &j)| *s += row[j].into());
                    }
                    (false, _) => {
                        for (columns, block) in pieces {
                            sums[*block] +=
                                row[columns.clone()].iter().map(|&c| c.into()).sum::<i64>();
                        }
                    }
                }
            }
        }
        let n = counts.len();
        let blocks = n.clamp(1, MAX_BLOCKS);
        let starts = block_starts(n, blocks);
        let single = starts.len() == n + 1;
        let pieces = if single {
            Vec::new()
        } else {
            pieces(&starts, order)
        };
        let mut sums = vec![0; blocks * blocks];
        sums.par_chunks_mut(blocks)
            .enumerate()
            .for_each(|(r, sums)| {
                let rows = starts[r]..starts[r + 1];
                let read = (single, &pieces[..], order);
                match counts.valid() {
                    CountMatrix::U8(a) => add(a, rows, read, sums),
                    CountMatrix::U16(a) => add(a, rows, read, sums),
                    CountMatrix::U32(a) => add(a, rows, read, sums),
                }
            });
        Self {
            scenes: counts.scenes(),
            starts,
            sums,
        }
    }

    /// C as the panel draws it: the block sums over the scenes counted, whose
    /// means are the counts' own block means, bit for bit.
    fn matrix(&self) -> Matrix<'_> {
        let (n, blocks) = (*self.starts.last().expect("n"), self.starts.len() - 1);
        Matrix::BlockSums {
            rows: n,
            cols: n,
            blocks: (blocks, blocks),
            divisor: f64::from(self.scenes.max(1)),
            sums: &self.sums,
        }
    }
}

/// A run of consecutive columns of a row, all in one block of columns (its
/// index): a row's columns are summed a run at a time, each run one
/// contiguous slice.
type Piece = (std::ops::Range<usize>, usize);

/// The runs of columns `0..n` (`n` the last of `starts`) that fall in one
/// block of columns, the blocks running from each of `starts` to the next
/// over the columns in `order` (column `order[s]` at position `s`), or as
/// they are: the blocks themselves, or about one run per cluster and block
/// for a cluster order, rather than one gathered column at a time.
fn pieces(starts: &[usize], order: Option<&[usize]>) -> Vec<Piece> {
    let Some(order) = order else {
        return starts
            .windows(2)
            .enumerate()
            .map(|(b, w)| (w[0]..w[1], b))
            .collect();
    };
    let mut block_of = vec![0; order.len()];
    for (block, w) in starts.windows(2).enumerate() {
        for &j in &order[w[0]..w[1]] {
            block_of[j] = block;
        }
    }
    let mut pieces: Vec<Piece> = Vec::new();
    for (j, &block) in block_of.iter().enumerate() {
        match pieces.last_mut() {
            Some((columns, last)) if *last == block => columns.end = j + 1,
            _ => pieces.push((j..j + 1, block)),
        }
    }
    pieces
}

/// The exact block sums of `T[i][j] = p_j − p_i` along one axis, for the
/// positions `p` of the entries, over the blocks that [`block_starts`] gives
/// (at most [`MAX_BLOCKS`] a side), row by row of blocks: blocks `I` and `J`
/// sum to `|I| Σ_J p − |J| Σ_I p`, so no `n × n` matrix is read.
fn transition_block_sums(positions: &[i64]) -> (usize, Vec<i64>) {
    let blocks = positions.len().clamp(1, MAX_BLOCKS);
    let starts = block_starts(positions.len(), blocks);
    let (size, sum): (Vec<i64>, Vec<i64>) = starts
        .windows(2)
        .map(|b| {
            (
                (b[1] - b[0]) as i64,
                positions[b[0]..b[1]].iter().sum::<i64>(),
            )
        })
        .unzip();
    let mut sums = Vec::with_capacity(blocks * blocks);
    for (&size_r, &sum_r) in size.iter().zip(&sum) {
        sums.extend(
            size.iter()
                .zip(&sum)
                .map(|(&size_c, &sum_c)| size_r * sum_c - size_c * sum_r),
        );
    }
    (blocks, sums)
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

/// Writes every panel into `dir` (which must exist): the first scene's two,
/// C's history, T and the reordered C, each drawn and written on its own
/// rayon task (they share nothing but their inputs); the first error, in
/// that order, is returned once all are done.
pub fn draw<'a, const D: usize>(dir: &Path, agent: &Agent<D>, panels: &Panels<'a>) -> Result<()> {
    let ((first, history), (transitions, reordered)) = rayon::join(
        || {
            rayon::join(
                || first_scene_panels(dir, agent, panels.scale),
                || history_panel(dir, panels),
            )
        },
        || {
            rayon::join(
                || transitions_panel(dir, agent),
                || reordered_panel(dir, panels),
            )
        },
    );
    first.and(history).and(transitions).and(reordered)
}

/// `scene.png` (the first scene, its objects and its entries' positions) and
/// `saliency.png` (its salient sensor positions), for 1D and 2D worlds.
fn first_scene_panels<const D: usize>(dir: &Path, agent: &Agent<D>, scale: Scale) -> Result<()> {
    let world = &agent.world;
    let spec = world.spec();
    let sensor = world.sensor();
    let first = agent.first_scene();
    let shape = first.shape();
    let intensities: Vec<f64> = first
        .values()
        .iter()
        .map(|&x| scale.intensity(x, spec.values))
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
    Ok(())
}

// Every matrix panel is reduced to exact block sums of integers (C = counts /
// scenes, T = m_j − m_i) and drawn from their means: no n × n matrix is
// built, and only the last counts are read (twice: as they are, and in the
// cluster order).

/// `C_history.png`: C after each snapshot's end and after the last.
fn history_panel(dir: &Path, panels: &Panels<'_>) -> Result<()> {
    let (last_end, last) = panels.counts;
    let last_sums = Snapshot::of(last);
    let snapshots = panels.snapshots.iter().map(|(end, s)| (*end, s));
    let subtitles: Vec<String> = snapshots
        .clone()
        .chain([(last_end, &last_sums)])
        .map(|(end, _)| format!("after scene {end}"))
        .collect();
    let c_panels: Vec<HeatmapPanel> = snapshots
        .chain([(last_end, &last_sums)])
        .zip(&subtitles)
        .map(|((_, snapshot), subtitle)| HeatmapPanel {
            subtitle,
            ..HeatmapPanel::new(snapshot.matrix())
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
    )
}

/// `T.png`: `T[i][j] = m_j − m_i` along each axis.
fn transitions_panel<const D: usize>(dir: &Path, agent: &Agent<D>) -> Result<()> {
    let n = agent.memory.len();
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
    let axes: Vec<(String, (usize, Vec<i64>))> = (0..D)
        .map(|k| {
            let positions: Vec<i64> = motor.iter().map(|m| i64::from(m[k])).collect();
            let subtitle = format!("Δm along axis {}", k + 1);
            (subtitle, transition_block_sums(&positions))
        })
        .collect();
    let t_panels: Vec<HeatmapPanel> = axes
        .iter()
        .map(|(subtitle, (blocks, sums))| HeatmapPanel {
            subtitle: if D == 1 { "" } else { subtitle },
            ..HeatmapPanel::new(Matrix::BlockSums {
                rows: n,
                cols: n,
                blocks: (*blocks, *blocks),
                divisor: 1.0,
                sums,
            })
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
    )
}

/// `C_reordered.png`: the last C with its entries in cluster order.
fn reordered_panel(dir: &Path, panels: &Panels<'_>) -> Result<()> {
    let reordered = Snapshot::reordered(panels.counts.1, panels.order);
    save(
        &dir.join("C_reordered.png"),
        heatmap(&Heatmap {
            panels: &[HeatmapPanel {
                boundaries: panels.boundaries,
                ..HeatmapPanel::new(reordered.matrix())
            }],
            title: &format!("C reordered by spectral clustering (k = {})", panels.k),
            x_label: "memory entry j (by cluster)",
            y_label: "memory entry i (by cluster)",
            value_label: "C[i][j]",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Jet,
            ..Heatmap::default()
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use umwelt_figures::block_means;

    /// Row `i` of `counts` into `out`, its columns in the order `columns`.
    fn count_row(counts: &CountMatrix, i: usize, columns: &[usize], out: &mut [i64]) {
        fn copy<T: Copy + Into<i64>>(row: &[T], columns: &[usize], out: &mut [i64]) {
            out.iter_mut()
                .zip(columns)
                .for_each(|(o, &j)| *o = row[j].into());
        }
        let standard = "count matrices are in standard layout";
        match counts {
            CountMatrix::U8(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
            CountMatrix::U16(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
            CountMatrix::U32(a) => copy(a.row(i).to_slice().expect(standard), columns, out),
        }
    }

    /// `n × n` integers whose row `i` `fill` writes, over `divisor`.
    fn integers<'a>(
        n: usize,
        divisor: f64,
        fill: &'a (dyn Fn(usize, &mut [i64]) + Sync),
    ) -> Matrix<'a> {
        let (rows, cols) = (n, n);
        Matrix::Integers {
            rows,
            cols,
            divisor,
            fill,
        }
    }

    fn same_bits(a: &Array2<f64>, b: &Array2<f64>) -> bool {
        a.dim() == b.dim() && a.iter().zip(b).all(|(a, b)| a.to_bits() == b.to_bits())
    }

    /// `n × n` counts of 51 scenes, pseudo-random in `0..52`.
    fn hashed_counts(n: usize) -> Counts {
        let valid = Array2::from_shape_fn((n, n), |(i, j)| {
            (umwelt_world::mix((i * n + j) as u64) % 52) as u32
        });
        Counts::from_parts(51, valid)
    }

    #[test]
    fn a_snapshot_has_the_block_means_of_its_counts_bit_for_bit() {
        // One entry per block up to MAX_BLOCKS, uneven blocks beyond.
        for n in [1, 5, 640, 700, 1_337] {
            let counts = hashed_counts(n);
            let snapshot = Snapshot::of(&counts);
            let every: Vec<usize> = (0..n).collect();
            let full = |i: usize, row: &mut [i64]| count_row(counts.valid(), i, &every, row);
            let drawn = block_means(integers(n, 51.0, &full), MAX_BLOCKS);
            let kept = block_means(snapshot.matrix(), MAX_BLOCKS);
            let blocks = n.min(MAX_BLOCKS);
            assert_eq!(drawn.dim(), (blocks, blocks));
            assert!(same_bits(&drawn, &kept), "n = {n}");
            assert_eq!(snapshot.sums.len(), blocks * blocks);
            assert_eq!(snapshot.scenes, 51);
        }
    }

    #[test]
    fn reordered_block_sums_have_the_block_means_of_the_reordered_counts_bit_for_bit() {
        for n in [1, 5, 640, 700, 1_337] {
            let counts = hashed_counts(n);
            // A permutation far from the identity (entries by a hash of their
            // index), and a cluster order (runs of 37 entries, five clusters
            // interleaved: runs of columns within a block).
            let mut hashed: Vec<usize> = (0..n).collect();
            hashed.sort_by_key(|&i| umwelt_world::mix(i as u64 ^ 0x5eed));
            let mut clustered: Vec<usize> = (0..n).collect();
            clustered.sort_by_key(|&i| (i / 37) % 5);
            for order in [hashed, clustered] {
                let reordered =
                    |i: usize, row: &mut [i64]| count_row(counts.valid(), order[i], &order, row);
                let drawn = block_means(integers(n, 51.0, &reordered), MAX_BLOCKS);
                let kept = block_means(Snapshot::reordered(&counts, &order).matrix(), MAX_BLOCKS);
                assert!(same_bits(&drawn, &kept), "n = {n}");
            }
            // The identity order is the snapshot.
            let every: Vec<usize> = (0..n).collect();
            assert_eq!(Snapshot::reordered(&counts, &every), Snapshot::of(&counts));
        }
    }

    #[test]
    fn transitions_block_sums_have_the_block_means_of_t_bit_for_bit() {
        for n in [1, 2, 7, 640, 641, 1_500] {
            let positions: Vec<i64> = (0..n as u64)
                .map(|i| (umwelt_world::mix(i) % 301) as i64 - 150)
                .collect();
            let t = |i: usize, row: &mut [i64]| {
                for (x, &p_j) in row.iter_mut().zip(&positions) {
                    *x = p_j - positions[i];
                }
            };
            let (blocks, sums) = transition_block_sums(&positions);
            let given = Matrix::BlockSums {
                rows: n,
                cols: n,
                blocks: (blocks, blocks),
                divisor: 1.0,
                sums: &sums,
            };
            let drawn = block_means(integers(n, 1.0, &t), MAX_BLOCKS);
            assert_eq!(blocks, n.min(MAX_BLOCKS));
            assert!(
                same_bits(&drawn, &block_means(given, MAX_BLOCKS)),
                "n = {n}"
            );
        }
    }
}
