//! Times the heatmap of a large matrix given as a row source, drawn from its block means without
//! ever holding it (issue 14's budget: a 300² world's C, n ≈ 13 000, within a second).
//!
//! ```text
//! cargo run --release -p umwelt-figures --example large [-- N [REPEATS [OUT_DIR]]]   # 13000 3 /tmp
//! ```

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use umwelt_figures::{Colormap, Heatmap, HeatmapPanel, Matrix, heatmap};

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(13_000), |s| s.parse())?;
    let repeats: usize = args.next().map_or(Ok(3), |s| s.parse())?;
    let path = PathBuf::from(args.next().unwrap_or_else(|| "/tmp".into())).join("large.png");
    // Forty blocks of near 1 on the diagonal over a background near 0.2, as C looks.
    let block = |i: usize| i * 40 / n;
    let fill = |i: usize, row: &mut [f64]| {
        for (j, c) in row.iter_mut().enumerate() {
            let noise = ((i * 7 + j * 13) % 97) as f64 / 970.0;
            *c = if block(i) == block(j) {
                0.9 + noise
            } else {
                0.15 + noise
            };
        }
    };
    let boundaries: Vec<usize> = (1..40).map(|k| k * n / 40).collect();
    for _ in 0..repeats {
        let start = Instant::now();
        let png = heatmap(&Heatmap {
            panels: &[HeatmapPanel {
                boundaries: &boundaries,
                ..HeatmapPanel::new(Matrix::Rows {
                    rows: n,
                    cols: n,
                    fill: &fill,
                })
            }],
            title: "C of a large world",
            x_label: "entry j",
            y_label: "entry i",
            value_label: "P(stable transition)",
            range: Some((0.0, 1.0)),
            colormap: Colormap::Jet,
            ..Heatmap::default()
        })?;
        std::fs::write(&path, png)?;
        println!(
            "{n} x {n}: heatmap in {:.3} s",
            start.elapsed().as_secs_f64()
        );
    }
    println!("written to {}", path.display());
    Ok(())
}
