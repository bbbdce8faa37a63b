//! The sparse solver's dense products with its `n`-row Krylov basis: the
//! projection `Qᵀ X` (a `d × m` matrix, a reduction over the `n` rows) and
//! the row-wise `Y ← Y ± Q S` (no reduction over rows), in Rayleigh–Ritz and
//! in block Gram–Schmidt.
//!
//! Below [`PARALLEL_ROWS`] rows each is one sequential faer `matmul`, as
//! before these helpers existed (the paper's presets, n = 327, keep their
//! bits). From [`PARALLEL_ROWS`] on, the rows are cut into chunks of
//! [`ROW_CHUNK`] rows, a constant, and the chunks go to rayon's threads, each
//! one sequential faer `matmul`: what each chunk computes, and the order in
//! which the chunks' projections are added, depend only on the chunk size, so
//! the results are bit-identical whatever the number of threads (though not
//! bit-equal to one unsplit `matmul`, whose blocking differs).

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rayon::prelude::*;

/// Rows from which the basis products are split over rayon's threads (two
/// chunks of [`ROW_CHUNK`]); below it each is exactly one sequential faer
/// `matmul`.
///
/// Chosen by measurement (2-core machine shared with other work, release
/// build, best of 5; `Qᵀ X` with Q of 129 columns and X of 43, `Qᵀ Q`, and
/// `X −= Q H`, the 500² world's solve's largest shapes): one `matmul` /
/// split on 2 threads
///
/// | rows   | `Qᵀ X`          | `Qᵀ Q`          | `X −= Q H`      |
/// |--------|-----------------|-----------------|-----------------|
/// | 4 096  | 1.23 / 0.68 ms  | 3.39 / 1.80 ms  | 1.18 / 0.62 ms  |
/// | 8 192  | 2.54 / 1.55 ms  | 6.88 / 3.95 ms  | 2.73 / 1.48 ms  |
/// | 12 857 | 4.01 / 2.09 ms  | 10.8 / 5.68 ms  | 4.82 / 2.39 ms  |
/// | 36 222 | 12.4 / 6.68 ms  | 30.9 / 16.6 ms  | 16.5 / 7.75 ms  |
///
/// so two chunks already pay; on one thread the split costs about the same
/// as one `matmul` (36 222 rows: 14.0 / 14.0, 36.8 / 37.2, 19.2 / 16.4 ms).
/// Chunks of 1 024 rows were no faster (36 222 rows: 7.92, 20.2, 9.08 ms),
/// chunks of 4 096 balance 12 857 rows worse (2.57, 6.93, 2.95 ms). The presets' C (n = 327) and every
/// world's kNN graph below the threshold keep their bits.
pub(super) const PARALLEL_ROWS: usize = 2 * ROW_CHUNK;

/// Rows of each chunk of a split product: a constant, never derived from
/// the number of threads, so that a chunk's bits are the same on any pool.
/// A multiple of 8 (a chunk starts on the same SIMD alignment as row 0).
pub(super) const ROW_CHUNK: usize = 2048;

/// `out ← out + alpha · lhs · rhs` ([`Accum::Add`]) or
/// `out ← alpha · lhs · rhs` ([`Accum::Replace`]), `lhs` and `out` with the
/// same rows.
///
/// Each output row is computed from the same row of `lhs` and all of `rhs`,
/// with no sum over rows: from [`PARALLEL_ROWS`] rows on, each chunk of
/// [`ROW_CHUNK`] output rows is one sequential faer `matmul` on the same
/// chunk of `lhs`, the chunks in parallel. A chunk's bits depend only on its
/// rows' values (and the fixed chunk size), not on which thread runs it or
/// how many there are.
pub(super) fn row_product(
    out: MatMut<'_, f64>,
    accum: Accum,
    lhs: MatRef<'_, f64>,
    rhs: MatRef<'_, f64>,
    alpha: f64,
) {
    if lhs.nrows() < PARALLEL_ROWS {
        matmul(out, accum, lhs, rhs, alpha, Par::Seq);
        return;
    }
    out.par_row_chunks_mut(ROW_CHUNK)
        .zip(lhs.par_row_chunks(ROW_CHUNK))
        .for_each(|(out, lhs)| matmul(out, accum, lhs, rhs, alpha, Par::Seq));
}

/// `lhsᵀ · rhs` (`lhs` and `rhs` with the same rows), a sum over the rows.
///
/// From [`PARALLEL_ROWS`] rows on, each chunk of [`ROW_CHUNK`] rows gives
/// its partial product (one sequential faer `matmul`), the chunks in
/// parallel; the partials are then added entry by entry in chunk order, one
/// fixed sequential sum. So the bits depend only on the chunk size, not on
/// the number of threads.
pub(super) fn transposed_product(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>) -> Mat<f64> {
    let product = |lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>| {
        let mut product = Mat::<f64>::zeros(lhs.ncols(), rhs.ncols());
        matmul(
            product.as_mut(),
            Accum::Replace,
            lhs.transpose(),
            rhs,
            1.0,
            Par::Seq,
        );
        product
    };
    if lhs.nrows() < PARALLEL_ROWS {
        return product(lhs, rhs);
    }
    let partials: Vec<Mat<f64>> = lhs
        .par_row_chunks(ROW_CHUNK)
        .zip(rhs.par_row_chunks(ROW_CHUNK))
        .map(|(lhs, rhs)| product(lhs, rhs))
        .collect();
    let mut sum = Mat::<f64>::zeros(lhs.ncols(), rhs.ncols());
    for partial in &partials {
        for j in 0..sum.ncols() {
            for (p, &q) in sum
                .col_as_slice_mut(j)
                .iter_mut()
                .zip(partial.col_as_slice(j))
            {
                *p += q;
            }
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random `rows × cols` matrix of entries in
    /// `[-1, 1)`.
    fn matrix(rows: usize, cols: usize, seed: u64) -> Mat<f64> {
        Mat::from_fn(rows, cols, |i, j| {
            let mut x = (i as u64)
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add((j as u64 + 1).wrapping_mul(0xBF58_476D_1CE4_E5B9))
                ^ seed;
            x ^= x >> 31;
            x = x.wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^= x >> 29;
            (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    /// The bits of every entry.
    fn bits(m: &Mat<f64>) -> Vec<u64> {
        (0..m.ncols())
            .flat_map(|j| m.col_as_slice(j).iter().map(|x| x.to_bits()))
            .collect()
    }

    /// The products as the solver runs them: `Qᵀ X`, `Q S` and `X − Q H`.
    fn products(q: &Mat<f64>, x: &Mat<f64>, s: &Mat<f64>) -> [Mat<f64>; 3] {
        let h = transposed_product(q.as_ref(), x.as_ref());
        let mut y = Mat::<f64>::zeros(q.nrows(), s.ncols());
        row_product(y.as_mut(), Accum::Replace, q.as_ref(), s.as_ref(), 1.0);
        let mut rest = x.clone();
        row_product(rest.as_mut(), Accum::Add, q.as_ref(), h.as_ref(), -1.0);
        [h, y, rest]
    }

    /// Rows above the threshold, not a whole number of chunks.
    const ROWS: usize = PARALLEL_ROWS + ROW_CHUNK + 123;

    #[test]
    fn split_products_do_not_depend_on_the_number_of_threads() {
        assert!(ROWS.div_ceil(ROW_CHUNK) >= 4);
        let (q, x, s) = (matrix(ROWS, 37, 1), matrix(ROWS, 11, 2), matrix(37, 9, 3));
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| products(&q, &x, &s))
        };
        let one = run(1);
        for threads in [2, 3, 5] {
            let many = run(threads);
            for (a, b) in one.iter().zip(&many) {
                assert_eq!(bits(a), bits(b), "{threads} threads");
            }
        }
    }

    #[test]
    fn split_products_agree_with_one_matmul() {
        for rows in [PARALLEL_ROWS - 1, PARALLEL_ROWS, ROWS] {
            let (q, x, s) = (matrix(rows, 37, 4), matrix(rows, 11, 5), matrix(37, 9, 6));
            let [h, y, rest] = products(&q, &x, &s);
            let plain_h = q.transpose() * &x;
            let plain_y = &q * &s;
            let plain_rest = &x - &q * &plain_h;
            // Off by a few rounding errors of the largest entry (a summed
            // chunk dropped or counted twice would be off by about √2048).
            let close = |a: &Mat<f64>, b: &Mat<f64>| {
                assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
                let entries = || (0..a.ncols()).flat_map(|j| (0..a.nrows()).map(move |i| (i, j)));
                let largest = entries().map(|(i, j)| b[(i, j)].abs()).fold(0.0, f64::max);
                let worst = entries()
                    .map(|(i, j)| (a[(i, j)] - b[(i, j)]).abs())
                    .fold(0.0, f64::max);
                assert!(
                    worst <= 64.0 * f64::EPSILON * largest,
                    "{rows} rows: off by {worst}"
                );
            };
            close(&h, &plain_h);
            close(&y, &plain_y);
            close(&rest, &plain_rest);
            if rows < PARALLEL_ROWS {
                // Below the threshold: exactly one sequential matmul.
                let mut exact = Mat::<f64>::zeros(37, 11);
                matmul(
                    exact.as_mut(),
                    Accum::Replace,
                    q.transpose(),
                    x.as_ref(),
                    1.0,
                    Par::Seq,
                );
                assert_eq!(bits(&h), bits(&exact));
            }
        }
    }
}
