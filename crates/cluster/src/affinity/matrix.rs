//! The two forms in which the affinity `A` and then `L` are held: symmetric,
//! with an empty diagonal, as CSR ([`SymmetricCsr`]) or as one dense array
//! ([`SymmetricDense`]). Each gives its rows, its product with a block of
//! vectors, its restriction to a set of entries, its scaling
//! `A_ij ← s_i s_j A_ij`, and the other form.
//!
//! The two forms hold the same matrix bit for bit: the CSR form stores the
//! non-zero entries, the dense form every entry, zeros included. Both are
//! crate-private; [`NormalisedAffinity`](super::NormalisedAffinity) is built
//! on them.

use faer::dyn_stack::{MemStack, StackReq};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use multiversion::multiversion;
use rayon::prelude::*;

/// Width of the vector operations of [`SymmetricCsr::apply`] (an AVX-512
/// register of `f64`).
const LANES: usize = 8;

/// Multiply-adds below which a sparse product is not split further over
/// threads.
const PARALLEL_WORK: usize = 1 << 18;

/// A symmetric matrix with an empty diagonal in compressed sparse row form.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SymmetricCsr {
    /// Row start offsets into `indices` and `values` (`n + 1` of them).
    pub(super) indptr: Vec<usize>,
    /// Column of every stored value, sorted within a row.
    pub(super) indices: Vec<usize>,
    /// The stored values.
    pub(super) values: Vec<f64>,
}

impl SymmetricCsr {
    /// Order of the matrix.
    pub(super) fn n(&self) -> usize {
        self.indptr.len() - 1
    }

    /// The columns and values stored in row `i`.
    pub(super) fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let row = self.indptr[i]..self.indptr[i + 1];
        (&self.indices[row.clone()], &self.values[row])
    }

    /// The scratch memory of [`SymmetricCsr::apply`] for a block of `b`
    /// vectors: the row-major copies of the block and of its product.
    pub(super) fn apply_scratch(&self, b: usize) -> StackReq {
        let copy = StackReq::new::<f64>(self.n() * b.next_multiple_of(LANES));
        copy.and(copy)
    }

    /// `out = M X` for a block of column vectors `X`. The block is processed
    /// row by row (row-major copies of `X` and of the result, each row padded
    /// to a whole number of [`LANES`], in `stack`, which holds
    /// [`SymmetricCsr::apply_scratch`]: an eigensolver reuses one buffer
    /// rather than fresh pages per product), so the matrix is read once per
    /// block rather than once per vector and the inner loop is a fixed-width
    /// vector operation, compiled for the widest instruction set the CPU
    /// has ([`row_product`]). Large products split their rows over rayon's
    /// threads. Each entry of the result is summed by one thread over its
    /// row's stored values in order, `v · x` then `+` as written, so its bits
    /// depend neither on the padding nor on the number of threads.
    pub(super) fn apply(&self, mut out: MatMut<'_, f64>, x: MatRef<'_, f64>, stack: &mut MemStack) {
        let (n, b) = (x.nrows(), x.ncols());
        if b == 0 {
            return;
        }
        let width = b.next_multiple_of(LANES);
        let (mut rows, stack) = stack.make_with(n * width, |_| 0.0);
        for j in 0..b {
            for (i, &v) in x.col(j).iter().enumerate() {
                rows[i * width + j] = v;
            }
        }
        let (mut product, _) = stack.make_with(n * width, |_| 0.0);
        // At least `PARALLEL_WORK` multiply-adds per task.
        let work = (self.values.len() / n.max(1)).max(1) * width;
        let min_rows = (PARALLEL_WORK / work).max(1);
        product
            .par_chunks_mut(width)
            .with_min_len(min_rows)
            .enumerate()
            .for_each(|(i, acc)| {
                let (columns, values) = self.row(i);
                row_product(acc, columns, values, &rows);
            });
        for j in 0..b {
            for (i, o) in out.as_mut().col_mut(j).iter_mut().enumerate() {
                *o = product[i * width + j];
            }
        }
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    pub(super) fn restrict(&self, members: &[usize]) -> Self {
        let mut local = vec![usize::MAX; self.n()];
        for (l, &g) in members.iter().enumerate() {
            local[g] = l;
        }
        let mut indptr = Vec::with_capacity(members.len() + 1);
        indptr.push(0);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        for &g in members {
            let (columns, row) = self.row(g);
            // `local` is increasing on the members, so columns stay sorted.
            indices.extend(columns.iter().map(|&j| local[j]));
            values.extend_from_slice(row);
            indptr.push(indices.len());
        }
        Self {
            indptr,
            indices,
            values,
        }
    }

    /// `M_ij ← scale_i scale_j M_ij` for every stored value. The product
    /// `scale_i scale_j` is commutative, so the matrix stays exactly
    /// symmetric.
    pub(super) fn scale(&mut self, scale: &[f64]) {
        for (i, w) in self.indptr.windows(2).enumerate() {
            let row = w[0]..w[1];
            let si = scale[i];
            for (v, &j) in self.values[row.clone()].iter_mut().zip(&self.indices[row]) {
                *v *= si * scale[j];
            }
        }
    }

    /// The matrix as a dense one.
    pub(super) fn to_dense(&self) -> SymmetricDense {
        let n = self.n();
        let mut values = vec![0.0; n * n];
        for (i, row) in values.chunks_exact_mut(n).enumerate() {
            let (columns, stored) = self.row(i);
            for (&j, &v) in columns.iter().zip(stored) {
                row[j] = v;
            }
        }
        SymmetricDense { n, values }
    }
}

/// `acc += Σ v · x_j` over a row's stored `(j, v)` in order, where `x_j` is
/// row `j` of the row-major block `rows` (rows as long as `acc`, a whole
/// number of [`LANES`]): each lane is the literal sum, a multiply then an add
/// (never fused), so its bits do not depend on the instruction set
/// `multiversion` picks at run time (AVX-512, AVX2, SSE or NEON). Up to
/// [`GROUPS`] groups of lanes are summed over the whole row at a time, held
/// in registers rather than read and written back per stored value (a block
/// of up to 32 vectors in one pass over the row).
#[multiversion(targets = "simd")]
fn row_product(acc: &mut [f64], columns: &[usize], values: &[f64], rows: &[f64]) {
    let width = acc.len();
    let (acc, _) = acc.as_chunks_mut::<LANES>();
    for (part, offset) in acc.chunks_mut(GROUPS).zip((0..).step_by(GROUPS * LANES)) {
        let row = (columns, values, rows, width, offset);
        match part.len() {
            1 => group_product::<1>(part, row),
            2 => group_product::<2>(part, row),
            3 => group_product::<3>(part, row),
            _ => group_product::<GROUPS>(part, row),
        }
    }
}

/// Groups of lanes [`row_product`] holds at a time (eight AVX2 registers).
const GROUPS: usize = 4;

/// [`row_product`] on `G` groups of lanes, starting at lane `offset` of each
/// row of the block (`(columns, values, rows, width, offset)`).
#[inline(always)]
fn group_product<const G: usize>(
    part: &mut [[f64; LANES]],
    (columns, values, rows, width, offset): (&[usize], &[f64], &[f64], usize, usize),
) {
    let mut lanes: [[f64; LANES]; G] = std::array::from_fn(|g| part[g]);
    for (&v, &j) in values.iter().zip(columns) {
        let start = j * width + offset;
        let (x, _) = rows[start..start + G * LANES].as_chunks::<LANES>();
        for (a, x) in lanes.iter_mut().zip(x) {
            for (a, x) in a.iter_mut().zip(x) {
                *a += v * x;
            }
        }
    }
    part.copy_from_slice(&lanes);
}

/// A symmetric matrix with an empty diagonal as a dense `n × n` array,
/// column-major, which for a symmetric matrix is also row-major: row `i` is
/// column `i`, contiguous.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SymmetricDense {
    /// Order of the matrix.
    pub(super) n: usize,
    /// The `n²` entries.
    pub(super) values: Vec<f64>,
}

impl SymmetricDense {
    /// Row (and column) `i`.
    pub(super) fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.n..(i + 1) * self.n]
    }

    /// The matrix as a faer matrix.
    pub(crate) fn view(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.values, self.n, self.n)
    }

    /// `out = M X` for a block of column vectors `X`: one GEMM.
    pub(super) fn apply(&self, out: MatMut<'_, f64>, x: MatRef<'_, f64>, par: Par) {
        matmul(out, Accum::Replace, self.view(), x, 1.0, par);
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    pub(super) fn restrict(&self, members: &[usize]) -> Self {
        let mut values = Vec::with_capacity(members.len() * members.len());
        for &g in members {
            let row = self.row(g);
            values.extend(members.iter().map(|&h| row[h]));
        }
        Self {
            n: members.len(),
            values,
        }
    }

    /// `M_ij ← scale_i scale_j M_ij` for every positive entry; the others
    /// become 0 (the dense form of the CSR one's missing entries), even
    /// where `scale_i scale_j` overflows (and `0 · ∞` would be NaN).
    pub(super) fn scale(&mut self, scale: &[f64]) {
        for (row, &si) in self.values.chunks_exact_mut(self.n).zip(scale) {
            scale_row(row, si, scale);
        }
    }

    /// The non-zero entries as CSR. An entry of `L` whose value underflowed
    /// to 0 is left out: it adds `0 · x` to a product, which changes no sum
    /// of finite terms.
    pub(super) fn to_csr(&self) -> SymmetricCsr {
        let mut indptr = Vec::with_capacity(self.n + 1);
        indptr.push(0);
        let mut indices = Vec::new();
        let mut values = Vec::new();
        for row in self.values.chunks_exact(self.n) {
            for (j, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    indices.push(j);
                    values.push(v);
                }
            }
            indptr.push(indices.len());
        }
        SymmetricCsr {
            indptr,
            indices,
            values,
        }
    }
}

/// `row_j ← s_i s_j row_j` for the positive entries of a dense row, 0 for
/// the others ([`SymmetricDense::scale`]), compiled for the widest
/// instruction set the CPU has: a multiply is a multiply on each, so the
/// bits do not depend on which `multiversion` picks.
#[multiversion(targets = "simd")]
fn scale_row(row: &mut [f64], si: f64, scale: &[f64]) {
    for (v, &sj) in row.iter_mut().zip(scale) {
        let scaled = *v * (si * sj);
        *v = if *v > 0.0 { scaled } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use faer::dyn_stack::MemBuffer;

    /// A path 0 - 1 - 2 (weights 1, 2) and a pair 3 - 4 (weight 3), as CSR.
    fn two_components() -> SymmetricCsr {
        SymmetricCsr {
            indptr: vec![0, 1, 3, 4, 5, 6],
            indices: vec![1, 0, 2, 1, 4, 3],
            values: vec![1.0, 1.0, 2.0, 2.0, 3.0, 3.0],
        }
    }

    #[test]
    fn forms_convert_both_ways_and_apply_the_same_matrix() {
        let csr = two_components();
        let dense = csr.to_dense();
        assert_eq!(dense.row(1), &[1.0, 0.0, 2.0, 0.0, 0.0]);
        assert_eq!(dense.to_csr(), csr);
        let x = Mat::from_fn(5, 3, |i, j| (i + 5 * j) as f64 - 6.0);
        let expected = dense.view() * &x;
        let (mut from_csr, mut from_dense) = (Mat::zeros(5, 3), Mat::zeros(5, 3));
        let mut scratch = MemBuffer::new(csr.apply_scratch(3));
        csr.apply(from_csr.as_mut(), x.as_ref(), MemStack::new(&mut scratch));
        dense.apply(from_dense.as_mut(), x.as_ref(), Par::Seq);
        assert_eq!(from_csr, expected);
        assert_eq!(from_dense, expected);
    }

    #[test]
    fn sparse_products_are_the_literal_sums_for_any_thread_count() {
        // A banded matrix large enough to split over threads, with values that
        // round, and blocks of widths around the padding and the groups of
        // lanes summed at a time (one to four, and four then two).
        let n: usize = 3000;
        let mut indptr = vec![0];
        let (mut indices, mut values) = (Vec::new(), Vec::new());
        for i in 0..n {
            for j in (i.saturating_sub(40)..(i + 41).min(n)).filter(|&j| j != i) {
                indices.push(j);
                values.push(1.0 / (1.0 + (i * 7 + j * 3) as f64 % 13.0) + 1e-3 * (i + j) as f64);
            }
            indptr.push(indices.len());
        }
        let csr = SymmetricCsr {
            indptr,
            indices,
            values,
        };
        for b in [1, 7, 8, 9, 17, 29, 41] {
            let x = Mat::from_fn(n, b, |i, j| ((i * 31 + j * 17) % 101) as f64 / 7.0 - 6.0);
            // The literal sum of each entry, over the row's stored values in order.
            let literal = Mat::from_fn(n, b, |i, c| {
                let (columns, values) = csr.row(i);
                let mut sum = 0.0;
                for (&v, &j) in values.iter().zip(columns) {
                    sum += v * x[(j, c)];
                }
                sum
            });
            for threads in [1, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut out = Mat::zeros(n, b);
                let mut scratch = MemBuffer::new(csr.apply_scratch(b));
                let stack = MemStack::new(&mut scratch);
                pool.install(|| csr.apply(out.as_mut(), x.as_ref(), stack));
                assert!(out == literal, "b = {b}, {threads} threads");
            }
        }
    }

    #[test]
    fn restriction_and_scaling_agree_between_forms() {
        let matrix = two_components();
        for members in [&[0, 1, 2][..], &[3, 4]] {
            let mut csr = matrix.restrict(members);
            let mut dense = matrix.to_dense().restrict(members);
            assert_eq!(csr.to_dense(), dense);
            assert_eq!(dense.to_csr(), csr);
            let scale = [0.5, 0.25, 2.0];
            csr.scale(&scale[..members.len()]);
            dense.scale(&scale[..members.len()]);
            assert_eq!(csr.to_dense(), dense);
        }
        let mut path = matrix.restrict(&[0, 1, 2]);
        assert_eq!(path.row(1), (&[0, 2][..], &[1.0, 2.0][..]));
        path.scale(&[0.5, 0.25, 2.0]);
        assert_eq!(path.to_dense().row(1), &[0.125, 0.0, 1.0]);
        assert_eq!(matrix.restrict(&[3, 4]).row(0), (&[1][..], &[3.0][..]));
    }
}
