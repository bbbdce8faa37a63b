//! Times the heatmap of a large matrix, drawn from its block means (issue 14's budget: a 300²
//! world's C, n ≈ 13 000, within a second).
//!
//! ```text
//! cargo run --release -p umwelt-figures --example large [-- N [REPEATS [OUT_DIR]]]   # 13000 3 /tmp
//! ```

use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

use ndarray::Array2;
use umwelt_figures::{Colormap, Heatmap, heatmap};

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(Ok(13_000), |s| s.parse())?;
    let repeats: usize = args.next().map_or(Ok(3), |s| s.parse())?;
    let path = PathBuf::from(args.next().unwrap_or_else(|| "/tmp".into())).join("large.png");
    // Forty blocks of near 1 on the diagonal over a background near 0.2, as C looks.
    let block = |i: usize| i * 40 / n;
    let c = Array2::from_shape_fn((n, n), |(i, j)| {
        let noise = ((i * 7 + j * 13) % 97) as f64 / 970.0;
        if block(i) == block(j) {
            0.9 + noise
        } else {
            0.15 + noise
        }
    });
    let boundaries: Vec<usize> = (1..40).map(|k| k * n / 40).collect();
    for _ in 0..repeats {
        let start = Instant::now();
        heatmap(
            &path,
            &Heatmap {
                title: "C of a large world",
                x_label: "entry j",
                y_label: "entry i",
                value_label: "P(stable transition)",
                range: Some((0.0, 1.0)),
                colormap: Colormap::Jet,
                boundaries: &boundaries,
                ..Heatmap::new(c.view())
            },
        )?;
        println!(
            "{n} x {n}: heatmap in {:.3} s",
            start.elapsed().as_secs_f64()
        );
    }
    println!("written to {}", path.display());
    Ok(())
}
