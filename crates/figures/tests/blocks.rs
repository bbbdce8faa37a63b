//! Matrices larger than the pixel budget are drawn from their block means, computed in one
//! pass over the rows of a view or of a row source, with the same result from either.

use ndarray::{Array2, ArrayView2, s};
use proptest::prelude::*;
use umwelt_figures::{
    Colormap, Heatmap, HeatmapPanel, MAX_BLOCKS, Matrix, Rgb, block_means, heatmap,
};

mod common;

use common::{Image, one};

/// The rows of `m` as a row source.
fn rows_of(m: &Array2<f64>) -> impl Fn(usize, &mut [f64]) + Sync + '_ {
    |i, row| row.copy_from_slice(m.row(i).as_slice().unwrap())
}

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
        let naive = naive_block_means(m.view(), max_blocks);
        let fill = rows_of(&m);
        let source = Matrix::Rows { rows, cols, fill: &fill };
        // A view, a row source, and a view whose rows are not contiguous (every other column
        // of a wider matrix).
        let (view, from_rows) = (
            block_means(m.view().into(), max_blocks),
            block_means(source, max_blocks),
        );
        prop_assert!(same(&view, &naive), "{view:?} != {naive:?}");
        prop_assert!(same(&from_rows, &naive), "{from_rows:?} != {naive:?}");
        let wide = Array2::from_shape_fn((rows, 2 * cols), |(i, j)| {
            if j % 2 == 0 { m[[i, j / 2]] } else { 99.0 }
        });
        let strided = block_means(wide.slice(s![.., ..;2]).into(), max_blocks);
        prop_assert!(same(&strided, &naive), "{strided:?} != {naive:?}");
    }
}

proptest! {
    /// Integers over a divisor: each block's mean is its exact integer sum over its size times
    /// the divisor, rounded once; within the budget, each entry is `value / divisor` bit for
    /// bit, as the float source of the same quotients gives.
    #[test]
    fn integer_block_means_are_exact(
        (rows, cols, values) in (1usize..40, 1usize..40).prop_flat_map(|(r, c)| (Just(r), Just(c), prop::collection::vec(-1000i64..1000, r * c))),
        max_blocks in 0usize..45,
        divisor in 1u32..400,
    ) {
        let m = Array2::from_shape_vec((rows, cols), values).unwrap();
        let divisor = f64::from(divisor);
        let fill = |i: usize, row: &mut [i64]| row.copy_from_slice(m.row(i).as_slice().unwrap());
        let integers = block_means(Matrix::Integers { rows, cols, divisor, fill: &fill }, max_blocks);
        let (br, bc) = (rows.min(max_blocks.max(1)), cols.min(max_blocks.max(1)));
        let exact = Array2::from_shape_fn((br, bc), |(i, j)| {
            let block = m.slice(s![i * rows / br..(i + 1) * rows / br, j * cols / bc..(j + 1) * cols / bc]);
            block.sum() as f64 / (block.len() as f64 * divisor)
        });
        prop_assert!(same(&integers, &exact), "{integers:?} != {exact:?}");
        let quotients = m.mapv(|v| v as f64 / divisor);
        let floats = naive_block_means(quotients.view(), max_blocks);
        if br == rows && bc == cols {
            prop_assert!(same(&integers, &quotients));
        }
        for (a, b) in integers.iter().zip(&floats) {
            prop_assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} against {b}");
        }
    }
}

#[test]
fn a_divisor_that_is_not_positive_is_an_error() {
    let fill = |_: usize, row: &mut [i64]| row.fill(1);
    for divisor in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let panels = [HeatmapPanel::new(Matrix::Integers {
            rows: 2,
            cols: 2,
            divisor,
            fill: &fill,
        })];
        let error = heatmap(&Heatmap {
            panels: &panels,
            ..Heatmap::default()
        })
        .unwrap_err();
        assert!(error.to_string().contains("divisor"), "{error}");
    }
}

#[test]
fn a_matrix_within_the_budget_keeps_its_values_and_infinities_are_missing() {
    let m = ndarray::array![[1.0, f64::INFINITY], [f64::NAN, -2.5]];
    let b = block_means(m.view().into(), 2);
    assert_eq!((b[[0, 0]], b[[1, 1]]), (1.0, -2.5));
    assert!(b[[0, 1]].is_nan() && b[[1, 0]].is_nan());
}

#[test]
fn a_downsampled_panel_shows_the_block_means_and_boundaries_at_their_blocks() {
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
    let fig = Heatmap {
        range: Some((0.0, 1.0)),
        ..Heatmap::default()
    };
    let png = one(&m, &[boundary], fig).unwrap();
    // The row source draws the same image.
    let fill = rows_of(&m);
    let rows = HeatmapPanel {
        boundaries: &[boundary],
        ..HeatmapPanel::new(Matrix::Rows {
            rows: n,
            cols: n,
            fill: &fill,
        })
    };
    assert!(
        heatmap(&Heatmap {
            panels: &[rows],
            ..fig
        })
        .unwrap()
            == png,
        "same PNG"
    );
    let img = Image::decode(Ok(png));
    let (width, pixels, at) = (img.width, &img.pixels, |x, y| img.at(x, y));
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
            Rgb(255, 255, 255)
        } else {
            Colormap::Viridis.map(mean, (0.0, 1.0))
        };
        assert_eq!(at(x0 + j, y0 + i), expected, "block ({i}, {j})");
    }
}

#[test]
fn the_image_is_the_same_for_any_thread_count() {
    let n = 1500;
    let m = Array2::from_shape_fn((n, n), |(i, j)| ((i * 31 + j * 17) % 1000) as f64 / 999.0);
    let fill = rows_of(&m);
    let draw = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let panels = [HeatmapPanel::new(Matrix::Rows {
            rows: n,
            cols: n,
            fill: &fill,
        })];
        pool.install(|| {
            heatmap(&Heatmap {
                panels: &panels,
                ..Heatmap::default()
            })
            .unwrap()
        })
    };
    let one_thread = draw(1);
    assert!(draw(2) == one_thread && draw(5) == one_thread);
}
