//! The normalised affinity `L = D^-1/2 A D^-1/2` of Ng, Jordan & Weiss (2002),
//! built from a validated similarity matrix, and its connected components.
//!
//! The affinity `A` is the similarity with its diagonal set to 0; `D` holds
//! the degrees `d_i = Σ_{j≠i} A_ij`. An *isolated* entry (`d_i = 0`) has a zero
//! row and column in `L` (the convention `0^-1/2 = 0`), so it is a connected
//! component of its own whose only eigenvalue is 0.
//!
//! `L` is held as the input was given. From a sparse matrix
//! ([`NormalisedAffinity::new`]) it is CSR: when the stored pattern is
//! symmetric, validation and symmetrisation are one pass over the CSR arrays,
//! with no transpose; otherwise the transpose is built and merged row by row.
//! From a dense matrix ([`NormalisedAffinity::from_dense`], as for C, which
//! stores every pair) it is one dense `n × n` array, built in place, that the
//! eigensolvers apply as it is. All give the same affinity, bit for bit, and
//! the same errors.
//!
//! ```
//! use sprs::TriMat;
//! use umwelt_cluster::affinity::NormalisedAffinity;
//! // Two entries linked with similarity 0.5, and an isolated third one.
//! let mut t = TriMat::new((3, 3));
//! t.add_triplet(0, 1, 0.5);
//! t.add_triplet(1, 0, 0.5);
//! t.add_triplet(2, 2, 1.0); // the diagonal is ignored
//! let affinity = NormalisedAffinity::new(&t.to_csr()).unwrap();
//! assert_eq!(affinity.degrees(), &[0.5, 0.5, 0.0]);
//! assert_eq!(affinity.components(), &[vec![0, 1], vec![2]]);
//! ```

use crate::ClusterError;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use ndarray::ArrayView2;
use sprs::{CsMat, CsMatView};
use std::borrow::Cow;

/// Largest accepted relative difference between an entry and its transpose:
/// `|s_ij - s_ji| <= SYMMETRY_TOLERANCE * max(|s_ij|, |s_ji|)`. The caller is
/// expected to pass an exactly symmetrised matrix such as `(C + Cᵀ)/2`; pairs
/// within the tolerance are averaged, so the affinity is exactly symmetric.
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// A connected component is handed to the eigensolvers as a dense matrix when
/// it stores at least one pair in this many, as CSR otherwise.
const DENSE_OPERATOR_SHARE: usize = 4;

/// A symmetric matrix with an empty diagonal in compressed sparse row form.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SymmetricCsr {
    /// Row start offsets into `indices` and `values` (`n + 1` of them).
    indptr: Vec<usize>,
    /// Column of every stored value, sorted within a row.
    indices: Vec<usize>,
    /// The stored values.
    values: Vec<f64>,
}

impl SymmetricCsr {
    /// Order of the matrix.
    fn n(&self) -> usize {
        self.indptr.len() - 1
    }

    /// The columns and values stored in row `i`.
    fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let row = self.indptr[i]..self.indptr[i + 1];
        (&self.indices[row.clone()], &self.values[row])
    }

    /// `M X` for a block of column vectors `X`. The block is processed row by
    /// row (row-major copies of `X` and of the result), so the matrix is read
    /// once per block rather than once per vector.
    fn apply_block(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let (n, b) = (x.nrows(), x.ncols());
        let mut rows = vec![0.0; n * b];
        for j in 0..b {
            for i in 0..n {
                rows[i * b + j] = x[(i, j)];
            }
        }
        let mut out = vec![0.0; n * b];
        for (i, acc) in out.chunks_exact_mut(b.max(1)).enumerate().take(n) {
            let (columns, values) = self.row(i);
            for (&v, &j) in values.iter().zip(columns) {
                for (a, x) in acc.iter_mut().zip(&rows[j * b..(j + 1) * b]) {
                    *a += v * x;
                }
            }
        }
        Mat::from_fn(n, b, |i, j| out[i * b + j])
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    fn restrict(&self, members: &[usize]) -> Self {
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

    /// The matrix as a dense one.
    fn to_dense(&self) -> SymmetricDense {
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

/// A symmetric matrix with an empty diagonal as a dense `n × n` array,
/// column-major, which for a symmetric matrix is also row-major: row `i` is
/// column `i`, contiguous.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SymmetricDense {
    /// Order of the matrix.
    n: usize,
    /// The `n²` entries.
    values: Vec<f64>,
}

impl SymmetricDense {
    /// Row (and column) `i`.
    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.n..(i + 1) * self.n]
    }

    /// The matrix as a faer matrix.
    pub(crate) fn view(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.values, self.n, self.n)
    }

    /// `M X` for a block of column vectors `X`: one GEMM.
    fn apply_block(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let mut out = Mat::<f64>::zeros(self.n, x.ncols());
        matmul(out.as_mut(), Accum::Replace, self.view(), x, 1.0, Par::Seq);
        out
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    fn restrict(&self, members: &[usize]) -> Self {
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

    /// The non-zero entries as CSR. An entry of `L` whose value underflowed
    /// to 0 is left out: it adds `0 · x` to a product, which changes no sum
    /// of finite terms.
    fn to_csr(&self) -> SymmetricCsr {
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

/// `L`, or its restriction to a connected component, as the eigensolvers
/// apply it: symmetric, with an empty diagonal.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Operator {
    /// Applied row by row (see [`SymmetricCsr::apply_block`]).
    Sparse(SymmetricCsr),
    /// Applied as one GEMM per block.
    Dense(SymmetricDense),
}

impl Operator {
    /// Order of the matrix.
    pub(crate) fn n(&self) -> usize {
        match self {
            Operator::Sparse(a) => a.n(),
            Operator::Dense(a) => a.n,
        }
    }

    /// `M X` for a block of column vectors `X`.
    pub(crate) fn apply_block(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        match self {
            Operator::Sparse(a) => a.apply_block(x),
            Operator::Dense(a) => a.apply_block(x),
        }
    }

    /// The matrix as a dense one (no copy if it is one).
    pub(crate) fn to_dense(&self) -> Cow<'_, SymmetricDense> {
        match self {
            Operator::Sparse(a) => Cow::Owned(a.to_dense()),
            Operator::Dense(a) => Cow::Borrowed(a),
        }
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    fn restrict(&self, members: &[usize]) -> Self {
        match self {
            Operator::Sparse(a) => Operator::Sparse(a.restrict(members)),
            Operator::Dense(a) => Operator::Dense(a.restrict(members)),
        }
    }
}

/// The normalised affinity of a similarity matrix, with its degrees and
/// connected components.
#[derive(Clone, Debug)]
pub struct NormalisedAffinity {
    /// `L`: sparse from a sparse similarity (only positive off-diagonal
    /// entries stored), dense from a dense one.
    operator: Operator,
    /// `d_i = Σ_{j≠i} A_ij`.
    degrees: Vec<f64>,
    /// Connected components of the graph of positive off-diagonal entries.
    components: Vec<Vec<usize>>,
    /// Number of positive off-diagonal entries of `A` in each component.
    stored: Vec<usize>,
}

impl NormalisedAffinity {
    /// Validates `similarity` and builds its normalised affinity.
    ///
    /// The matrix may be stored as CSR or CSC. It must be square, non-empty,
    /// finite, non-negative and symmetric within [`SYMMETRY_TOLERANCE`]; the
    /// first offending entry (in row-major order) is reported otherwise.
    pub fn new(similarity: &CsMat<f64>) -> Result<Self, ClusterError> {
        let (rows, cols) = similarity.shape();
        if rows != cols {
            return Err(ClusterError::NotSquare { rows, cols });
        }
        if rows == 0 {
            return Err(ClusterError::Empty);
        }
        let csr: Cow<'_, CsMat<f64>> = if similarity.is_csr() {
            Cow::Borrowed(similarity)
        } else {
            Cow::Owned(similarity.to_csr())
        };
        let symmetric = match symmetrised_fast(csr.view()) {
            Some(symmetric) => symmetric,
            None => {
                check_entries(csr.view())?;
                symmetrised(csr.view())?
            }
        };
        Ok(Self::from_symmetric(Operator::Sparse(symmetric)))
    }

    /// [`NormalisedAffinity::new`] for a dense similarity matrix, without
    /// a sparse copy: `L` is one dense array, which the eigensolvers apply
    /// directly. The same affinity, bit for bit, and the same errors.
    ///
    /// ```
    /// use ndarray::arr2;
    /// use umwelt_cluster::affinity::NormalisedAffinity;
    /// let c = arr2(&[[1.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    /// let affinity = NormalisedAffinity::from_dense(c.view()).unwrap();
    /// assert_eq!(affinity.degrees(), &[0.5, 0.5, 0.0]);
    /// assert_eq!(affinity.components(), &[vec![0, 1], vec![2]]);
    /// ```
    pub fn from_dense(similarity: ArrayView2<'_, f64>) -> Result<Self, ClusterError> {
        match symmetrised_dense(similarity) {
            Some(symmetric) => Ok(Self::from_symmetric(Operator::Dense(symmetric))),
            None => Self::new(&sparse_from_dense(similarity)),
        }
    }

    /// Builds `L` from the symmetrised affinity `A` (no diagonal; positive
    /// values only, zeros elsewhere in the dense form): one pass over its rows
    /// gives the components and the degrees (the positive values of each row
    /// summed in column order, as the sparse form stores them), then `A` is
    /// scaled in place.
    fn from_symmetric(mut operator: Operator) -> Self {
        let n = operator.n();
        let (components, stored, degrees) = match &operator {
            Operator::Sparse(a) => walk(n, |i| {
                let (columns, values) = a.row(i);
                columns.iter().copied().zip(values.iter().copied())
            }),
            Operator::Dense(a) => walk(n, |i| {
                a.row(i)
                    .iter()
                    .copied()
                    .enumerate()
                    .filter(|&(_, v)| v > 0.0)
            }),
        };
        let scale: Vec<f64> = degrees
            .iter()
            .map(|&d| if d > 0.0 { d.sqrt().recip() } else { 0.0 })
            .collect();
        // `scale[i] * scale[j]` is commutative, so L stays exactly symmetric.
        match &mut operator {
            Operator::Sparse(a) => {
                for (i, w) in a.indptr.windows(2).enumerate() {
                    let row = w[0]..w[1];
                    let si = scale[i];
                    for (v, &j) in a.values[row.clone()].iter_mut().zip(&a.indices[row]) {
                        *v *= si * scale[j];
                    }
                }
            }
            Operator::Dense(a) => {
                for (row, &si) in a.values.chunks_exact_mut(n).zip(&scale) {
                    for (v, &sj) in row.iter_mut().zip(&scale) {
                        // The zeros stay zeros, even where `si * sj`
                        // overflows (and `0 · ∞` would be NaN).
                        let scaled = *v * (si * sj);
                        *v = if *v > 0.0 { scaled } else { 0.0 };
                    }
                }
            }
        }
        Self {
            operator,
            degrees,
            components,
            stored,
        }
    }

    /// Number of entries (the order of the matrix).
    pub fn n(&self) -> usize {
        self.operator.n()
    }

    /// Number of stored (positive, off-diagonal) values of `L`; for a dense
    /// `L`, of the off-diagonal entries whose (symmetrised) similarity is
    /// positive.
    pub fn nnz(&self) -> usize {
        self.stored.iter().sum()
    }

    /// The degrees `d_i = Σ_{j≠i} A_ij` of the (symmetrised) affinity.
    pub fn degrees(&self) -> &[f64] {
        &self.degrees
    }

    /// The connected components of the graph whose edges are the positive
    /// off-diagonal similarities: each sorted ascending, ordered by their
    /// smallest entry. An isolated entry is a component of its own.
    pub fn components(&self) -> &[Vec<usize>] {
        &self.components
    }

    /// Size of the largest connected component.
    pub fn largest_component(&self) -> usize {
        self.components.iter().map(Vec::len).max().unwrap_or(0)
    }

    /// `L` restricted to component `c`, in the component's local indices
    /// (its members in ascending order): dense when it stores at least one
    /// pair in [`DENSE_OPERATOR_SHARE`], CSR otherwise. `L` itself when it is
    /// connected and already in that form.
    pub(crate) fn component_operator(&self, c: usize) -> Cow<'_, Operator> {
        let members = &self.components[c];
        let operator = if members.len() == self.n() {
            Cow::Borrowed(&self.operator)
        } else {
            Cow::Owned(self.operator.restrict(members))
        };
        let dense = self.stored[c] * DENSE_OPERATOR_SHARE >= members.len() * members.len();
        let converted = match (&*operator, dense) {
            (Operator::Sparse(a), true) => Some(Operator::Dense(a.to_dense())),
            (Operator::Dense(a), false) => Some(Operator::Sparse(a.to_csr())),
            _ => None,
        };
        converted.map_or(operator, Cow::Owned)
    }
}

/// Whether every value is finite and non-negative (NaN fails both
/// comparisons); no early exit, so that the loop vectorises.
fn all_valid(data: &[f64]) -> bool {
    data.iter()
        .fold(true, |ok, &v| ok & (0.0..=f64::MAX).contains(&v))
}

/// Whether the valid entries `v = s_ij` and `w = s_ji` differ by more than
/// [`SYMMETRY_TOLERANCE`] allows.
fn asymmetric(v: f64, w: f64) -> bool {
    (v - w).abs() > SYMMETRY_TOLERANCE * if v > w { v } else { w }
}

/// Rejects non-finite and negative entries.
fn check_entries(csr: CsMatView<'_, f64>) -> Result<(), ClusterError> {
    for (row, vec) in csr.outer_iterator().enumerate() {
        for (col, &value) in vec.iter() {
            if !value.is_finite() {
                return Err(ClusterError::NonFinite { row, col, value });
            }
            if value < 0.0 {
                return Err(ClusterError::Negative { row, col, value });
            }
        }
    }
    Ok(())
}

/// [`symmetrised`] in one pass over the CSR arrays, for a valid matrix whose
/// stored pattern is symmetric (a dense C stores every pair). Rows are scanned
/// in order and columns are sorted, so the transpose of an entry `(i, j)`
/// with `j > i` is the first not yet matched entry of row `j`: a cursor per
/// row finds it, and every entry below the diagonal must have been matched
/// by the time its row is reached. `None` when anything is amiss (an invalid
/// entry, a pair out of tolerance, an unmatched entry): the general path then
/// finds and reports the first offending entry.
fn symmetrised_fast(csr: CsMatView<'_, f64>) -> Option<SymmetricCsr> {
    let n = csr.rows();
    let indptr = csr.indptr();
    let indptr = indptr.to_proper();
    let (indices, data) = (csr.indices(), csr.data());
    if !all_valid(data) {
        return None;
    }
    // The mean of every stored pair, aligned with `data`.
    let mut mean = vec![0.0; data.len()];
    let mut cursor = indptr[..n].to_vec();
    let mut out_indptr = Vec::with_capacity(n + 1);
    let mut out_indices = Vec::with_capacity(data.len());
    let mut out_values = Vec::with_capacity(data.len());
    out_indptr.push(0);
    for i in 0..n {
        let row = indptr[i]..indptr[i + 1];
        let cols = &indices[row.clone()];
        let below = cols.partition_point(|&j| j < i);
        if cursor[i] != row.start + below {
            return None;
        }
        let above = below + usize::from(cols.get(below) == Some(&i));
        for (p, &j) in (row.start + above..row.end).zip(&cols[above..]) {
            let q = cursor[j];
            if q >= indptr[j + 1] || indices[q] != i {
                return None;
            }
            cursor[j] = q + 1;
            let (v, w) = (data[p], data[q]);
            // The value `symmetrised` computes for either entry; a zero pair
            // (not kept) is left to it too.
            let m = (v + w) / 2.0;
            if asymmetric(v, w) || m <= 0.0 {
                return None;
            }
            mean[p] = m;
            mean[q] = m;
        }
        // Row `i` of the result: the row without its diagonal.
        let means = &mean[row];
        out_indices.extend_from_slice(&cols[..below]);
        out_indices.extend_from_slice(&cols[above..]);
        out_values.extend_from_slice(&means[..below]);
        out_values.extend_from_slice(&means[above..]);
        out_indptr.push(out_indices.len());
    }
    Some(SymmetricCsr {
        indptr: out_indptr,
        indices: out_indices,
        values: out_values,
    })
}

/// The non-zero entries of a dense matrix, row by row, as CSR. Unlike
/// `CsMat::csr_from_dense`, NaN entries are kept (and rejected later).
pub fn sparse_from_dense(dense: ArrayView2<'_, f64>) -> CsMat<f64> {
    let (rows, cols) = dense.dim();
    let mut indptr = Vec::with_capacity(rows + 1);
    let mut indices = Vec::with_capacity(dense.len());
    let mut data = Vec::with_capacity(dense.len());
    indptr.push(0);
    for row in dense.rows() {
        for (j, &v) in row.iter().enumerate() {
            if v != 0.0 {
                indices.push(j);
                data.push(v);
            }
        }
        indptr.push(indices.len());
    }
    CsMat::new((rows, cols), indptr, indices, data)
}

/// [`symmetrised`] of a dense, square, non-empty matrix whose entries are all
/// valid and whose pairs are within tolerance, as a dense matrix; `None`
/// otherwise (the sparse path then reports the first offending entry). Entry
/// `(i, j)`, `j ≠ i`, is the mean `(s_ij + s_ji)/2` when positive, 0 otherwise:
/// the values the sparse paths keep, computed once per pair (the sum is
/// commutative).
fn symmetrised_dense(s: ArrayView2<'_, f64>) -> Option<SymmetricDense> {
    let n = s.nrows();
    if n == 0 || s.ncols() != n {
        return None;
    }
    let s = s.as_standard_layout();
    let data = s.as_slice()?;
    if !all_valid(data) {
        return None;
    }
    let mut values = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let (v, w) = (data[i * n + j], data[j * n + i]);
            if asymmetric(v, w) {
                return None;
            }
            let m = (v + w) / 2.0;
            if m > 0.0 {
                values[i * n + j] = m;
                values[j * n + i] = m;
            }
        }
    }
    Some(SymmetricDense { n, values })
}

/// Checks symmetry and returns `(S + Sᵀ)/2` without its diagonal, keeping
/// only positive values.
fn symmetrised(csr: CsMatView<'_, f64>) -> Result<SymmetricCsr, ClusterError> {
    let transposed = csr.transpose_view().to_csr();
    let n = csr.rows();
    let mut indptr = Vec::with_capacity(n + 1);
    indptr.push(0);
    let mut indices = Vec::with_capacity(csr.nnz());
    let mut values = Vec::with_capacity(csr.nnz());
    for (row, (a, b)) in csr
        .outer_iterator()
        .zip(transposed.outer_iterator())
        .enumerate()
    {
        let (mut a, mut b) = (a.iter().peekable(), b.iter().peekable());
        loop {
            // Merge the row of S with the row of Sᵀ; a missing value is 0.
            let (col, value, transposed) = match (a.peek(), b.peek()) {
                (None, None) => break,
                (Some(&(i, &x)), Some(&(j, &y))) if i == j => {
                    a.next();
                    b.next();
                    (i, x, y)
                }
                (Some(&(i, &x)), Some(&(j, _))) if i < j => {
                    a.next();
                    (i, x, 0.0)
                }
                (Some(&(i, &x)), None) => {
                    a.next();
                    (i, x, 0.0)
                }
                (_, Some(&(j, &y))) => {
                    b.next();
                    (j, 0.0, y)
                }
            };
            if asymmetric(value, transposed) {
                return Err(ClusterError::NotSymmetric {
                    row,
                    col,
                    value,
                    transposed,
                });
            }
            let mean = (value + transposed) / 2.0;
            if col != row && mean > 0.0 {
                indices.push(col);
                values.push(mean);
            }
        }
        indptr.push(indices.len());
    }
    Ok(SymmetricCsr {
        indptr,
        indices,
        values,
    })
}

/// One pass over the rows of a symmetric matrix, each given as its stored
/// `(column, value)` pairs in column order: the connected components, by
/// breadth-first search from each unvisited entry in index order; the number
/// of stored values in each; and the sum of each row.
fn walk<I: Iterator<Item = (usize, f64)>>(
    n: usize,
    row: impl Fn(usize) -> I,
) -> (Vec<Vec<usize>>, Vec<usize>, Vec<f64>) {
    let mut seen = vec![false; n];
    let mut sums = vec![0.0; n];
    let mut components = Vec::new();
    let mut stored = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut members = vec![start];
        let mut values = 0;
        let mut next = 0;
        while next < members.len() {
            let i = members[next];
            next += 1;
            sums[i] = row(i)
                .map(|(j, v)| {
                    values += 1;
                    if !seen[j] {
                        seen[j] = true;
                        members.push(j);
                    }
                    v
                })
                .sum();
        }
        members.sort_unstable();
        components.push(members);
        stored.push(values);
    }
    (components, stored, sums)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sprs::TriMat;

    /// The bits of every value: `-0.0` and `0.0` differ.
    fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    /// The operator's form and the bits of its dense entries.
    fn entries(op: &Operator) -> (bool, Vec<u64>) {
        (
            matches!(op, Operator::Dense(_)),
            bits(&op.to_dense().values),
        )
    }

    fn matrix(n: usize, entries: &[(usize, usize, f64)]) -> CsMat<f64> {
        let mut t = TriMat::new((n, n));
        for &(i, j, v) in entries {
            t.add_triplet(i, j, v);
        }
        t.to_csr()
    }

    #[test]
    fn rejects_bad_matrices() {
        let rect: CsMat<f64> = CsMat::zero((2, 3));
        assert_eq!(
            NormalisedAffinity::new(&rect).unwrap_err(),
            ClusterError::NotSquare { rows: 2, cols: 3 }
        );
        let empty: CsMat<f64> = CsMat::zero((0, 0));
        assert_eq!(
            NormalisedAffinity::new(&empty).unwrap_err(),
            ClusterError::Empty
        );
        let nan = matrix(2, &[(0, 1, f64::NAN), (1, 0, f64::NAN)]);
        assert!(matches!(
            NormalisedAffinity::new(&nan).unwrap_err(),
            ClusterError::NonFinite { row: 0, col: 1, .. }
        ));
        let inf = matrix(2, &[(1, 1, f64::INFINITY)]);
        assert!(matches!(
            NormalisedAffinity::new(&inf).unwrap_err(),
            ClusterError::NonFinite { row: 1, col: 1, .. }
        ));
        let negative = matrix(2, &[(0, 1, -0.5), (1, 0, -0.5)]);
        assert_eq!(
            NormalisedAffinity::new(&negative).unwrap_err(),
            ClusterError::Negative {
                row: 0,
                col: 1,
                value: -0.5
            }
        );
        let one_sided = matrix(3, &[(0, 2, 0.5)]);
        assert_eq!(
            NormalisedAffinity::new(&one_sided).unwrap_err(),
            ClusterError::NotSymmetric {
                row: 0,
                col: 2,
                value: 0.5,
                transposed: 0.0
            }
        );
        let skewed = matrix(2, &[(0, 1, 0.5), (1, 0, 0.5 + 1e-9)]);
        assert!(matches!(
            NormalisedAffinity::new(&skewed).unwrap_err(),
            ClusterError::NotSymmetric { row: 0, col: 1, .. }
        ));
    }

    #[test]
    fn symmetrises_within_tolerance_and_normalises() {
        let s = matrix(
            3,
            &[
                (0, 0, 1.0),
                (0, 1, 0.5),
                (1, 0, 0.5 * (1.0 + 1e-13)),
                (1, 2, 0.25),
                (2, 1, 0.25),
                (0, 2, 0.0),
                (2, 0, 0.0),
            ],
        );
        let a = NormalisedAffinity::new(&s).unwrap();
        let d = a.degrees();
        assert!((d[0] - 0.5).abs() < 1e-12 && (d[1] - 0.75).abs() < 1e-12);
        assert_eq!(d[2], 0.25);
        // The explicit zeros and the diagonal are not stored.
        assert_eq!(a.nnz(), 4);
        let dense = a.operator.to_dense();
        let dense = dense.view();
        assert_eq!(dense[(0, 1)], dense[(1, 0)]);
        assert!((dense[(1, 2)] - 0.25 / (0.75f64 * 0.25).sqrt()).abs() < 1e-12);
        assert_eq!(dense[(0, 0)], 0.0);
    }

    #[test]
    fn sparse_from_dense_holds_exactly_the_non_zero_entries() {
        let c = ndarray::Array2::from_shape_fn((7, 7), |(i, j)| {
            if (i * 7 + j) % 3 == 0 {
                0.0
            } else {
                ((i + 1) * (j + 1)) as f64 / 64.0
            }
        });
        let s = sparse_from_dense(c.view());
        assert_eq!(s, CsMat::csr_from_dense(c.view(), 0.0));
        assert_eq!(s.nnz(), c.iter().filter(|&&v| v != 0.0).count());
        assert_eq!(s.to_dense(), c);
    }

    proptest::proptest! {
        /// The dense constructor gives the sparse one's affinity, bit for bit,
        /// or its error: on symmetric matrices with zeros (`sparsity` of them
        /// made zero, for components that store few of their pairs and
        /// isolated entries), and with skewed, one-sided, negative or
        /// non-finite entries. The degrees, components, stored counts and `L`
        /// agree, and so does the operator of every component, in form too.
        #[test]
        fn dense_path_agrees_with_the_sparse_one(
            n in 1usize..16,
            cells in proptest::collection::vec((0u8..10, 0.0f64..1.0, 0.0f64..1.0), 256),
            sparsity in 0.0f64..1.0,
            symmetric: bool,
        ) {
            let c = ndarray::Array2::from_shape_fn((n, n), |(i, j)| {
                let (kind, v, keep) = cells[i.min(j) * 16 + i.max(j)];
                let upper = i <= j;
                match kind {
                    _ if keep < sparsity => 0.0,
                    0 | 1 => 0.0,
                    2 if !symmetric && upper => -v,
                    3 if !symmetric && upper => f64::NAN,
                    4 if !symmetric => if upper { v } else { 0.0 },
                    5 => v * if upper { 1.0 } else { 1.0 + 1e-13 },
                    6 if !symmetric => v * if upper { 1.0 } else { 1.0 + 1e-9 },
                    _ => v,
                }
            });
            let sparse = NormalisedAffinity::new(&sparse_from_dense(c.view()));
            match (NormalisedAffinity::from_dense(c.view()), sparse) {
                (Ok(dense), Ok(sparse)) => {
                    proptest::prop_assert!(matches!(dense.operator, Operator::Dense(_)));
                    proptest::prop_assert!(matches!(sparse.operator, Operator::Sparse(_)));
                    proptest::prop_assert_eq!(
                        &dense.operator.to_dense().values,
                        &sparse.operator.to_dense().values
                    );
                    proptest::prop_assert_eq!(
                        bits(&dense.operator.to_dense().values),
                        bits(&sparse.operator.to_dense().values)
                    );
                    proptest::prop_assert_eq!(bits(dense.degrees()), bits(sparse.degrees()));
                    proptest::prop_assert_eq!(dense.components(), sparse.components());
                    proptest::prop_assert_eq!(&dense.stored, &sparse.stored);
                    proptest::prop_assert_eq!(dense.nnz(), sparse.nnz());
                    for c in 0..dense.components().len() {
                        let (d, s) = (dense.component_operator(c), sparse.component_operator(c));
                        proptest::prop_assert_eq!(entries(&d), entries(&s));
                        if let (Operator::Sparse(d), Operator::Sparse(s)) = (&*d, &*s) {
                            proptest::prop_assert_eq!(d, s);
                        }
                    }
                }
                // Errors compare as text: a NaN entry is reported as NaN.
                (dense, sparse) => proptest::prop_assert_eq!(
                    dense.err().map(|e| e.to_string()),
                    sparse.err().map(|e| e.to_string())
                ),
            }
        }

        /// The one-pass path agrees with the transpose merge, bit for bit,
        /// whenever it applies, and applies to every valid matrix with a
        /// symmetric pattern of positive pairs.
        #[test]
        fn fast_path_agrees_with_the_merge(
            n in 1usize..12,
            cells in proptest::collection::vec((0u8..8, 0.0f64..1.0, -2i8..=2), 144),
            defects: bool,
        ) {
            let mut entries = Vec::new();
            let mut positive = true;
            let mut symmetric = true;
            for i in 0..n {
                for j in i..n {
                    let (kind, v, skew) = cells[i * 12 + j];
                    // Without defects: no one-sided, zero, negative or skewed pair.
                    let kind = if defects || !matches!(kind, 2 | 3 | 6) { kind } else { 4 };
                    // A relative skew within (±1e-13) or beyond (±1e-9) the tolerance.
                    let w = v * (1.0 + f64::from(skew) * if kind == 6 { 1e-9 } else { 1e-13 });
                    match kind {
                        0 | 1 => {}
                        2 if i != j => {
                            entries.push((i, j, v));
                            symmetric = false;
                        }
                        3 => {
                            // Stored zeros, or a negative entry.
                            let x = if v < 0.1 { -v } else { 0.0 };
                            entries.push((i, j, x));
                            if i != j {
                                entries.push((j, i, x));
                                positive = false;
                            } else if x < 0.0 {
                                positive = false;
                            }
                        }
                        _ => {
                            entries.push((i, j, v));
                            if i != j {
                                entries.push((j, i, w));
                                positive &= v > 0.0;
                                symmetric &= kind != 6 || skew == 0 || v == 0.0;
                            }
                        }
                    }
                }
            }
            let s = matrix(n, &entries);
            let fast = symmetrised_fast(s.view());
            let merged = symmetrised(s.view());
            if let Some(fast) = &fast {
                proptest::prop_assert_eq!(fast, merged.as_ref().unwrap());
            }
            if positive && symmetric {
                proptest::prop_assert!(fast.is_some(), "{:?}", entries);
            }
            proptest::prop_assert!(defects || fast.is_some() || entries.iter().any(|e| e.2 == 0.0));
            // Whichever path runs, `new` reports what the merge reports.
            let checked = check_entries(s.view()).and(merged);
            proptest::prop_assert_eq!(
                NormalisedAffinity::new(&s).map(|a| a.degrees().to_vec()),
                checked.map(|m| {
                    NormalisedAffinity::from_symmetric(Operator::Sparse(m)).degrees().to_vec()
                })
            );
        }
    }

    #[test]
    fn csc_input_is_accepted() {
        let s = matrix(3, &[(0, 1, 0.5), (1, 0, 0.5), (1, 2, 0.2), (2, 1, 0.2)]);
        let a = NormalisedAffinity::new(&s).unwrap();
        let b = NormalisedAffinity::new(&s.to_csc()).unwrap();
        assert_eq!(a.degrees(), b.degrees());
        assert_eq!(a.operator, b.operator);
    }

    #[test]
    fn components_in_order_with_local_operators() {
        let s = matrix(
            6,
            &[
                (0, 3, 1.0),
                (3, 0, 1.0),
                (1, 4, 2.0),
                (4, 1, 2.0),
                (4, 5, 1.0),
                (5, 4, 1.0),
            ],
        );
        let a = NormalisedAffinity::new(&s).unwrap();
        assert_eq!(a.components(), &[vec![0, 3], vec![1, 4, 5], vec![2]]);
        assert_eq!(a.largest_component(), 3);
        // Four of the nine pairs of {1, 4, 5} are stored: dense.
        let op = a.component_operator(1);
        assert!(matches!(*op, Operator::Dense(_)));
        assert_eq!(op.n(), 3);
        let dense = op.to_dense();
        let dense = dense.view();
        assert!((dense[(0, 1)] - 2.0 / (2.0f64 * 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(dense[(0, 2)], 0.0);
        // Both forms apply the matrix.
        let Operator::Dense(d) = &*op else {
            unreachable!()
        };
        let csr = Operator::Sparse(d.to_csr());
        assert_eq!(csr.to_dense().view(), dense);
        let x = Mat::from_fn(3, 2, |i, j| (i + 2 * j) as f64);
        let expected = dense * &x;
        for op in [&*op, &csr] {
            assert!((&op.apply_block(x.as_ref()) - &expected).norm_max() < 1e-15);
            assert_eq!(op.apply_block(x.as_ref().subcols(0, 0)).ncols(), 0);
        }
        assert_eq!(a.component_operator(2).n(), 1);
    }

    #[test]
    fn dense_input_gives_a_dense_operator_and_sparse_components_as_csr() {
        // A path 0 - 2 - 4 - 6 - 8 - 10 - 12 (12 of 49 pairs stored: CSR) and
        // a triangle 1 - 3 - 5 (6 of 9: dense), interleaved.
        let mut c = ndarray::Array2::<f64>::eye(13);
        for (i, j, v) in [
            (0, 2, 0.5),
            (2, 4, 0.25),
            (4, 6, 0.5),
            (6, 8, 0.125),
            (8, 10, 0.5),
            (10, 12, 0.75),
            (1, 3, 0.5),
            (3, 5, 0.5),
            (1, 5, 0.25),
        ] {
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
        let dense = NormalisedAffinity::from_dense(c.view()).unwrap();
        let sparse = NormalisedAffinity::new(&sparse_from_dense(c.view())).unwrap();
        assert!(matches!(dense.operator, Operator::Dense(_)));
        assert_eq!(
            dense.components(),
            &[
                vec![0, 2, 4, 6, 8, 10, 12],
                vec![1, 3, 5],
                vec![7],
                vec![9],
                vec![11]
            ]
        );
        assert_eq!(dense.stored, [12, 6, 0, 0, 0]);
        assert_eq!(dense.nnz(), 18);
        assert_eq!(bits(dense.degrees()), bits(sparse.degrees()));
        // Isolated entries: degree 0, as the (empty) sum of the sparse row.
        assert_eq!(
            bits(&dense.degrees()[7..8]),
            bits(&[std::iter::empty::<f64>().sum()])
        );
        // The path as CSR, the triangle dense (isolated entries are not solved).
        assert!(matches!(*dense.component_operator(0), Operator::Sparse(_)));
        assert!(matches!(*dense.component_operator(1), Operator::Dense(_)));
        for c in 0..5 {
            assert_eq!(
                entries(&dense.component_operator(c)),
                entries(&sparse.component_operator(c))
            );
        }
        assert_eq!(*dense.component_operator(0), *sparse.component_operator(0));
    }
}
