//! Matrices larger than the pixel budget are drawn from their block means.

use std::fs;
use std::io::BufReader;
use std::path::Path;

use ndarray::{Array2, ArrayView2, s};
use proptest::prelude::*;
use umwelt_figures::{Colormap, Heatmap, MAX_BLOCKS, Rgb, block_means, heatmap};

/// The literal rule: `b = min(n, max_blocks)` blocks a side, block `k` holding entries
/// `k * n / b .. (k + 1) * n / b`, each the mean of its finite entries (NaN when none), summed
/// in reading order.
fn naive_block_means(data: ArrayView2<f64>, max_blocks: usize) -> Array2<f64> {
    let (rows, cols) = data.dim();
    let (br, bc) = (rows.min(max_blocks.max(1)), cols.min(max_blocks.max(1)));
    Array2::from_shape_fn((br, bc), |(i, j)| {
        let block = data.slice(s![
            i * rows / br..(i + 1) * rows / br,
            j * cols / bc..(j + 1) * cols / bc
        ]);
        let finite: Vec<f64> = block.iter().copied().filter(|v| v.is_finite()).collect();
        if finite.is_empty() {
            f64::NAN
        } else {
            finite.iter().fold(0.0, |a, &v| a + v) / finite.len() as f64
        }
    })
}

fn same(a: &Array2<f64>, b: &Array2<f64>) -> bool {
    a.dim() == b.dim()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()))
}

fn cell() -> impl Strategy<Value = f64> {
    prop_oneof![8 => -10.0..10.0f64, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)]
}

proptest! {
    #[test]
    fn block_means_equal_the_literal_rule(
        (rows, cols, values) in (1usize..40, 1usize..40).prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(cell(), r * c))),
        max_blocks in 0usize..45,
    ) {
        let m = Array2::from_shape_vec((rows, cols), values).unwrap();
        let fast = block_means(m.view(), max_blocks);
        let naive = naive_block_means(m.view(), max_blocks);
        prop_assert!(same(&fast, &naive), "{fast:?} != {naive:?}");
    }
}

#[test]
fn a_matrix_within_the_budget_keeps_its_values_and_infinities_are_missing() {
    let m = ndarray::array![[1.0, f64::INFINITY], [f64::NAN, -2.5]];
    let b = block_means(m.view(), 2);
    assert_eq!((b[[0, 0]], b[[1, 1]]), (1.0, -2.5));
    assert!(b[[0, 1]].is_nan() && b[[1, 0]].is_nan());
}

fn read(path: &Path) -> (usize, Vec<u8>) {
    let decoder = png::Decoder::new(BufReader::new(fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    (info.width as usize, pixels)
}

#[test]
fn a_downsampled_panel_shows_the_block_means_and_boundaries_at_their_blocks() {
    let dir = std::env::temp_dir().join(format!("umwelt-figures-blocks-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let path = dir.join("big.png");
    // 1301 entries into 640 blocks of 2 or 3; block (0, 0) (entries 0..2) is the only one at 0,
    // which marks the panel's top-left pixel; a whole block of NaN is missing.
    let n = 1301;
    let mut m = Array2::from_shape_fn((n, n), |(i, j)| {
        0.01 + ((i * 7 + j * 13) % 97) as f64 / 100.0
    });
    m.slice_mut(s![0..2, 0..2]).fill(0.0);
    m.slice_mut(s![100..120, 40..60]).fill(f64::NAN);
    m[[700, 700]] = f64::NAN;
    let boundary = 651; // in block 320, which starts at entry 320 * 1301 / 640 = 650
    heatmap(
        &path,
        &Heatmap {
            range: Some((0.0, 1.0)),
            boundaries: &[boundary],
            ..Heatmap::new(m.view())
        },
    )
    .unwrap();
    let (width, pixels) = read(&path);
    let at = |x: usize, y: usize| {
        Rgb(
            pixels[(y * width + x) * 3],
            pixels[(y * width + x) * 3 + 1],
            pixels[(y * width + x) * 3 + 2],
        )
    };
    let first = (0..pixels.len() / 3)
        .find(|&i| at(i % width, i / width) == Colormap::Viridis.at(0.0))
        .unwrap();
    let (x0, y0) = (first % width, first / width);
    let means = naive_block_means(m.view(), MAX_BLOCKS);
    assert_eq!(means.dim(), (MAX_BLOCKS, MAX_BLOCKS));
    // One pixel per block (the panel is MAX_BLOCKS pixels a side), except under the boundary
    // lines, two pixels wide at the start of block 320.
    let line = |k: usize| k == 319 || k == 320;
    for ((i, j), &mean) in means.indexed_iter() {
        let expected = if line(i) || line(j) {
            Rgb::WHITE
        } else {
            Colormap::Viridis.map(mean, (0.0, 1.0))
        };
        assert_eq!(at(x0 + j, y0 + i), expected, "block ({i}, {j})");
    }
    fs::remove_dir_all(&dir).unwrap();
}
