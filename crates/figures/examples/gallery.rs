//! Renders every figure kind with realistic fake data, to look at them.
//!
//! ```text
//! cargo run -p umwelt-figures --example gallery [-- OUT_DIR]   # default /tmp/gallery
//! ```

use std::error::Error;
use std::path::{Path, PathBuf};

use ndarray::{Array2, s};
use umwelt_figures::{
    BinaryMap, Colormap, FigureError, Heatmap, HeatmapPanel, Histogram, LineBand, Scene, Series,
    binary_map, heatmap, histogram, line_band, scene,
};

/// Writes a drawn figure to `path`.
fn save(path: &Path, png: Result<Vec<u8>, FigureError>) -> Result<(), Box<dyn Error>> {
    Ok(std::fs::write(path, png?)?)
}

/// A tiny deterministic generator (SplitMix64), so the example needs no dependency.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in `0..n`.
    fn below(&mut self, n: usize) -> usize {
        (self.unit() * n as f64) as usize
    }
    /// An element value `(x - 1) / 9` for `x` uniform in `1..=10`.
    fn element(&mut self) -> f64 {
        self.below(10) as f64 / 9.0
    }
    /// Approximately normal (sum of 12 uniforms).
    fn normal(&mut self, mean: f64, sd: f64) -> f64 {
        mean + sd * ((0..12).map(|_| self.unit()).sum::<f64>() - 6.0)
    }
}

/// A C-like matrix: blocks (of the given sizes, in order) near 1, the rest near `background`.
fn block_matrix(rng: &mut Rng, blocks: &[usize], background: f64, noise: f64) -> Array2<f64> {
    let n: usize = blocks.iter().sum();
    let block_of: Vec<usize> = blocks
        .iter()
        .enumerate()
        .flat_map(|(k, &size)| std::iter::repeat_n(k, size))
        .collect();
    Array2::from_shape_fn((n, n), |(i, j)| {
        if block_of[i] == block_of[j] {
            1.0
        } else {
            (background + noise * (rng.unit() - 0.5)).clamp(0.0, 1.0)
        }
    })
}

fn starts(blocks: &[usize]) -> Vec<usize> {
    blocks
        .iter()
        .scan(0, |acc, &b| {
            *acc += b;
            Some(*acc)
        })
        .take(blocks.len() - 1)
        .collect()
}

fn main() -> Result<(), Box<dyn Error>> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "/tmp/gallery".into()),
    );
    std::fs::create_dir_all(&out)?;
    let mut rng = Rng(2015);

    // Simulation 1: reordered C with one 7-entry object block.
    let c27 = block_matrix(
        &mut rng,
        &[
            7, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1,
        ],
        0.55,
        0.12,
    );
    for (name, colormap) in [
        ("C27_viridis.png", Colormap::Viridis),
        ("C27_jet.png", Colormap::Jet),
    ] {
        save(
            &out.join(name),
            heatmap(&Heatmap {
                title: "Simulation 1: reordered C",
                x_label: "entry j",
                y_label: "entry i",
                value_label: "P(stable transition)",
                range: Some((0.0, 1.0)),
                colormap,
                panels: &[HeatmapPanel {
                    boundaries: &[7],
                    ..HeatmapPanel::new(c27.view())
                }],
                ..Heatmap::default()
            }),
        )?;
    }

    // Simulation 2: 350 entries in 4 blocks.
    let blocks = [98, 91, 86, 75];
    let c350 = block_matrix(&mut rng, &blocks, 0.3, 0.3);
    save(
        &out.join("C350.png"),
        heatmap(&Heatmap {
            title: "Simulation 2: reordered C",
            x_label: "entry j",
            y_label: "entry i",
            value_label: "P(stable transition)",
            range: Some((0.0, 1.0)),
            panels: &[HeatmapPanel {
                boundaries: &starts(&blocks),
                ..HeatmapPanel::new(c350.view())
            }],
            ..Heatmap::default()
        }),
    )?;

    // Motor transitions T: signed Δm between the positions of 27 salient inputs.
    let positions: Vec<f64> = (0..27).map(|_| rng.below(148) as f64).collect();
    let t = Array2::from_shape_fn((27, 27), |(i, j)| positions[j] - positions[i]);
    save(
        &out.join("T.png"),
        heatmap(&Heatmap {
            title: "Motor transitions T",
            x_label: "entry j",
            y_label: "entry i",
            value_label: "Δm (elements)",
            range: Some((-147.0, 147.0)),
            colormap: Colormap::BlueWhiteRed,
            panels: &[HeatmapPanel {
                ..HeatmapPanel::new(t.view())
            }],
            ..Heatmap::default()
        }),
    )?;

    // Evolution of C over scenes.
    let evolution: Vec<Array2<f64>> = [(1.0, 0.0), (0.85, 0.2), (0.65, 0.2), (0.55, 0.12)]
        .into_iter()
        .map(|(bg, noise)| {
            let mut m = block_matrix(&mut rng, &[27], 1.0, 0.0);
            m.mapv_inplace(|_| (bg + noise * (rng.unit() - 0.5)).clamp(0.0, 1.0));
            m.slice_mut(s![..7, ..7]).fill(1.0);
            m
        })
        .collect();
    let subtitles = [
        "after scene 1",
        "after scene 5",
        "after scene 50",
        "after scene 351",
    ];
    let panels: Vec<HeatmapPanel> = evolution
        .iter()
        .zip(subtitles)
        .map(|(m, subtitle)| HeatmapPanel {
            subtitle,
            ..HeatmapPanel::new(m.view())
        })
        .collect();
    save(
        &out.join("C_evolution.png"),
        heatmap(&Heatmap {
            panels: &panels,
            columns: 0,
            title: "Simulation 1: evolution of C",
            x_label: "entry j",
            y_label: "entry i",
            value_label: "P(stable transition)",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Viridis,
        }),
    )?;

    // Edge cases: one cell; 2000 × 2000 with a band of missing values and auto range.
    save(
        &out.join("edge_1x1.png"),
        heatmap(&Heatmap {
            title: "1 × 1",
            x_label: "j",
            y_label: "i",
            panels: &[HeatmapPanel {
                ..HeatmapPanel::new(Array2::from_elem((1, 1), 0.3).view())
            }],
            ..Heatmap::default()
        }),
    )?;
    let big = Array2::from_shape_fn((2000, 2000), |(i, j)| {
        if (900..950).contains(&i) {
            f64::NAN
        } else {
            ((i as f64 / 150.0).sin() * (j as f64 / 90.0).cos()) * 3.0
        }
    });
    save(
        &out.join("edge_2000.png"),
        heatmap(&Heatmap {
            title: "2000 × 2000, NaN rows 900–949",
            x_label: "column",
            y_label: "row",
            value_label: "value",
            colormap: Colormap::BlueWhiteRed,
            panels: &[HeatmapPanel {
                ..HeatmapPanel::new(big.view())
            }],
            ..Heatmap::default()
        }),
    )?;

    // 1D scene: 150 elements, one object of 40 at 60..100, salient sensor positions.
    let mut values = Array2::from_shape_fn((1, 150), |_| rng.element());
    let mut labels = Array2::from_elem((1, 150), -1);
    labels.slice_mut(s![.., 60..100]).fill(0);
    values
        .slice_mut(s![.., 60..100])
        .mapv_inplace(|_| rng.element());
    let filter = [-0.5, 1.0, -0.5];
    let salient: Vec<bool> = (0..148)
        .map(|m| (0..3).map(|k| filter[k] * values[[0, m + k]]).sum::<f64>() > 0.4)
        .collect();
    let points: Vec<(f64, f64)> = (0..148)
        .filter(|&m| salient[m])
        .map(|m| (0.0, m as f64 + 1.0))
        .collect();
    save(
        &out.join("scene1d.png"),
        scene(&Scene {
            title: "Simulation 1: scene",
            x_label: "element",
            y_label: "value",
            points: &points,
            points_label: "salient sensor centres",
            ..Scene::new(values.view(), labels.view())
        }),
    )?;
    let salient1d = Array2::from_shape_vec((1, 148), salient)?;
    save(
        &out.join("saliency1d.png"),
        binary_map(&BinaryMap {
            data: salient1d.view(),
            title: "Simulation 1: salient sensor positions",
            x_label: "sensor position m",
            y_label: "",
            true_label: "salient",
            false_label: "not salient",
        }),
    )?;

    // 2D scene: 50 × 50, three 20 × 20 objects, two of them overlapping.
    let mut values = Array2::from_shape_fn((50, 50), |_| rng.element());
    let mut labels = Array2::from_elem((50, 50), -1);
    for (k, (r, c)) in [(3usize, 4usize), (25, 10), (18, 27)]
        .into_iter()
        .enumerate()
    {
        labels.slice_mut(s![r..r + 20, c..c + 20]).fill(k as i32);
        values
            .slice_mut(s![r..r + 20, c..c + 20])
            .mapv_inplace(|_| rng.element());
    }
    let salient2d = Array2::from_shape_fn((48, 48), |(i, j)| {
        let centre = values[[i + 1, j + 1]];
        let around: f64 = (0..3)
            .flat_map(|a| (0..3).map(move |b| (a, b)))
            .map(|(a, b)| values[[i + a, j + b]])
            .sum::<f64>()
            - centre;
        centre - around / 8.0 > 0.45
    });
    let points: Vec<(f64, f64)> = salient2d
        .indexed_iter()
        .filter(|(_, s)| **s)
        .map(|((i, j), _)| (i as f64 + 1.0, j as f64 + 1.0))
        .collect();
    save(
        &out.join("scene2d.png"),
        scene(&Scene {
            title: "Simulation 2: scene",
            x_label: "column",
            y_label: "row",
            points: &points,
            points_label: "salient sensor centres",
            ..Scene::new(values.view(), labels.view())
        }),
    )?;
    save(
        &out.join("saliency2d.png"),
        binary_map(&BinaryMap {
            data: salient2d.view(),
            title: "Simulation 2: salient sensor positions",
            x_label: "sensor column",
            y_label: "sensor row",
            true_label: "salient",
            false_label: "not salient",
        }),
    )?;

    // Monte Carlo study: ARI against p_env.
    let x = [0.0, 0.01, 0.05, 0.1, 0.2];
    let curves: Vec<(&str, Vec<f64>, Vec<f64>)> = [
        ("simulation 1", 0.98f64, 2.5f64),
        ("simulation 2", 0.93, 3.5),
    ]
    .into_iter()
    .map(|(label, top, decay)| {
        let mean: Vec<f64> = x.iter().map(|p| top * (-decay * p).exp()).collect();
        let half: Vec<f64> = x.iter().map(|p| 0.02 + 0.25 * p).collect();
        (label, mean, half)
    })
    .collect();
    let bounds: Vec<(Vec<f64>, Vec<f64>)> = curves
        .iter()
        .map(|(_, m, h)| {
            (
                m.iter().zip(h).map(|(a, b)| a - b).collect(),
                m.iter().zip(h).map(|(a, b)| (a + b).min(1.0)).collect(),
            )
        })
        .collect();
    let series: Vec<Series> = curves
        .iter()
        .zip(&bounds)
        .map(|((label, mean, _), (lower, upper))| Series {
            label,
            x: &x,
            mean,
            lower,
            upper,
        })
        .collect();
    save(
        &out.join("study_penv.png"),
        line_band(&LineBand {
            series: &series,
            title: "Object recovery vs. environment change",
            x_label: "p_env (probability the environment is redrawn)",
            y_label: "adjusted Rand index",
        }),
    )?;

    // Histogram: salient inputs in the first scene over 1000 agents.
    let counts: Vec<f64> = (0..1000).map(|_| rng.normal(27.0, 4.0).round()).collect();
    save(
        &out.join("histogram.png"),
        histogram(&Histogram {
            values: &counts,
            title: "Salient inputs in the first scene",
            x_label: "salient inputs",
            y_label: "agents",
        }),
    )?;
    save(
        &out.join("histogram_constant.png"),
        histogram(&Histogram {
            values: &[27.0; 50],
            title: "All values equal",
            x_label: "value",
            y_label: "count",
        }),
    )?;

    // Layout edge cases: a one-row heatmap (its colour bar longer than the strip) and a 2 × 2
    // panel grid.
    let profile = Array2::from_shape_fn((1, 150), |(_, j)| (j as f64 / 20.0).sin());
    save(
        &out.join("edge_strip.png"),
        heatmap(&Heatmap {
            title: "One-row heatmap",
            x_label: "element",
            value_label: "value",
            colormap: Colormap::BlueWhiteRed,
            range: Some((-1.0, 1.0)),
            panels: &[HeatmapPanel {
                ..HeatmapPanel::new(profile.view())
            }],
            ..Heatmap::default()
        }),
    )?;
    save(
        &out.join("edge_grid2x2.png"),
        heatmap(&Heatmap {
            panels: &panels,
            columns: 2,
            title: "Evolution of C, 2 × 2",
            x_label: "entry j",
            y_label: "entry i",
            value_label: "P(stable transition)",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Jet,
        }),
    )?;

    // A scene with more objects than the legend lists.
    let values = Array2::from_shape_fn((30, 30), |_| rng.element());
    let labels = Array2::from_shape_fn((30, 30), |(i, j)| {
        if i % 10 < 6 && j % 6 < 4 {
            (i / 10 * 5 + j / 6) as i32
        } else {
            -1
        }
    });
    save(
        &out.join("edge_many_objects.png"),
        scene(&Scene {
            title: "15 objects",
            x_label: "column",
            y_label: "row",
            ..Scene::new(values.view(), labels.view())
        }),
    )?;

    println!("figures written to {}", out.display());
    Ok(())
}
