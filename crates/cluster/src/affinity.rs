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
//! eigensolvers apply as it is; from exactly symmetric entries and a map to
//! their values ([`NormalisedAffinity::from_dense_map`], as for C
//! read from its integer counts) it is the same dense array, written from
//! the entries in one pass with no `f64` copy of the matrix to validate and
//! symmetrise. All give the same affinity, bit for bit, and the same errors.
//!
//! The module's parts, by concern: `matrix` (the two forms, CSR and dense,
//! and the conversions between them), `operator` (`L` as the eigensolvers
//! apply it, a faer `LinOp`), `validation` (what a similarity must be),
//! `symmetrise` (`(S + Sᵀ)/2` from CSR or dense input), `components`
//! (connected components and the operator of each) and `knn` (a sparse
//! k-nearest-neighbour similarity, read row by row, for matrices too large
//! to hold densely: [`knn_similarity`]).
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

mod components;
mod knn;
mod matrix;
mod operator;
mod symmetrise;
mod validation;

pub use knn::{DEFAULT_NEIGHBOURS, knn_ranked, knn_similarity};
pub(crate) use operator::Operator;
pub use validation::SYMMETRY_TOLERANCE;

use crate::ClusterError;
use components::walk;
use matrix::SymmetricDense;
use multiversion::multiversion;
use ndarray::ArrayView2;
use sprs::CsMat;
use std::borrow::Cow;
use symmetrise::{symmetrised, symmetrised_dense, symmetrised_fast};
use validation::{check_entries, own_mean};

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

    /// [`NormalisedAffinity::from_dense`] of `entries.mapv(value)`, without
    /// that matrix: for C read from its counts, `C_ij = count_ij / scenes`.
    ///
    /// `value` must give entries that compare equal the same value (as any
    /// function of integer counts does). When the entries are square and
    /// exactly symmetric (`entries[[i, j]] == entries[[j, i]]`, so the values
    /// are too) and every value is valid and at most `f64::MAX / 2` (so that
    /// the mean of a pair, `(v + v) / 2`, is `v`), the symmetrised affinity
    /// `A` is the positive values themselves off the diagonal: it is written
    /// in one pass over the entries and `L` made from it as `from_dense`
    /// makes it, with no `f64` copy of C validated, transposed or averaged.
    /// Otherwise `from_dense` of the values reports what is amiss. The same
    /// affinity, bit for bit, and the same errors.
    ///
    /// ```
    /// use ndarray::arr2;
    /// use umwelt_cluster::affinity::NormalisedAffinity;
    /// let counts = arr2(&[[4u8, 2, 0], [2, 4, 0], [0, 0, 4]]);
    /// let value = |c: u8| f64::from(c) / 4.0;
    /// let affinity = NormalisedAffinity::from_dense_map(counts.view(), value).unwrap();
    /// let dense = NormalisedAffinity::from_dense(counts.mapv(value).view()).unwrap();
    /// assert_eq!(affinity.degrees(), dense.degrees());
    /// assert_eq!(affinity.components(), &[vec![0, 1], vec![2]]);
    /// ```
    pub fn from_dense_map<T: Copy + PartialEq>(
        entries: ArrayView2<'_, T>,
        value: impl Fn(T) -> f64,
    ) -> Result<Self, ClusterError> {
        let n = entries.nrows();
        let standard = entries.as_standard_layout();
        let data = match standard.as_slice() {
            Some(data) if n > 0 && entries.ncols() == n => data,
            _ => return Self::from_dense(entries.mapv(value).view()),
        };
        // Row `i` against column `i`, read down its stride.
        let symmetric = data.chunks_exact(n).enumerate().fold(true, |ok, (i, row)| {
            let column = data[i..].iter().step_by(n);
            row[..i]
                .iter()
                .zip(column)
                .fold(ok, |ok, (c, d)| ok & (c == d))
        });
        // The affinity `A`: the positive values, 0 elsewhere and on the
        // diagonal, as `symmetrised_dense` leaves it.
        let mut values = vec![0.0; data.len()];
        let valid = positive_values(&mut values, data, &value);
        if !(symmetric && valid) {
            return Self::from_dense(entries.mapv(value).view());
        }
        for i in 0..n {
            values[i * n + i] = 0.0;
        }
        Ok(Self::from_symmetric(Operator::Dense(SymmetricDense {
            n,
            values,
        })))
    }

    /// Builds `L` from the symmetrised affinity `A` (no diagonal; positive
    /// values only, zeros elsewhere in the dense form): the degrees (the
    /// positive values of each row summed in column order, as the sparse
    /// form stores them), the components ([`walk`]), then `A` is scaled in
    /// place.
    fn from_symmetric(mut operator: Operator) -> Self {
        let n = operator.n();
        let (degrees, stored): (Vec<f64>, Vec<usize>) = (0..n)
            .map(|i| match &operator {
                Operator::Sparse(a) => {
                    let (columns, values) = a.row(i);
                    (values.iter().sum::<f64>(), columns.len())
                }
                // The dense row's other entries are +0.0: added before the
                // first positive value they leave a zero sum, which that
                // value replaces; after it they change nothing. So the sum
                // of the row is the sum of its positive values when it has
                // any, and a row without is the empty sum, as in the CSR form.
                Operator::Dense(a) => {
                    let stored = a.row(i).iter().filter(|&&v| v > 0.0).count();
                    let degree = match stored {
                        0 => std::iter::empty::<f64>().sum(),
                        _ => a.row(i).iter().sum::<f64>(),
                    };
                    (degree, stored)
                }
            })
            .unzip();
        let (components, stored) = match &operator {
            Operator::Sparse(a) => walk(&stored, |i| a.row(i).0.iter().copied()),
            Operator::Dense(a) => walk(&stored, |i| {
                a.row(i)
                    .iter()
                    .enumerate()
                    .filter(|&(_, &v)| v > 0.0)
                    .map(|(j, _)| j)
            }),
        };
        let scale: Vec<f64> = degrees
            .iter()
            .map(|&d| if d > 0.0 { d.sqrt().recip() } else { 0.0 })
            .collect();
        match &mut operator {
            Operator::Sparse(a) => a.scale(&scale),
            Operator::Dense(a) => a.scale(&scale),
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
}

/// `out = value(entry)` where positive, 0 elsewhere, and whether every value
/// is valid and its own mean ([`own_mean`]); compiled for the widest
/// instruction set the CPU has (a conversion or a division gives the same
/// bits on each).
#[multiversion(targets = "simd")]
fn positive_values<T: Copy, F: Fn(T) -> f64>(out: &mut [f64], entries: &[T], value: &F) -> bool {
    let mut valid = true;
    for (o, &c) in out.iter_mut().zip(entries) {
        let v = value(c);
        valid &= own_mean(v);
        *o = if v > 0.0 { v } else { 0.0 };
    }
    valid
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

#[cfg(test)]
mod tests {
    use super::*;
    use sprs::TriMat;

    /// The bits of every value: `-0.0` and `0.0` differ.
    pub(super) fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    /// The operator's form and the bits of its dense entries.
    pub(super) fn entries(op: &Operator) -> (bool, Vec<u64>) {
        (
            matches!(op, Operator::Dense(_)),
            bits(&op.to_dense().values),
        )
    }

    /// The CSR matrix with these `(row, column, value)` entries.
    pub(super) fn matrix(n: usize, entries: &[(usize, usize, f64)]) -> CsMat<f64> {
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
    }

    proptest::proptest! {
        /// The affinity from a map of counts is `from_dense`'s of their values,
        /// bit for bit, or its error: on symmetric counts with zeros (isolated
        /// entries, several components), on asymmetric ones, and with values
        /// that are negative, non-finite or too large to be their own mean.
        #[test]
        fn a_map_of_entries_agrees_with_the_dense_matrix_of_its_values(
            n in 0usize..14,
            cells in proptest::collection::vec(0u8..6, 196),
            symmetric: bool,
            scenes in 1u8..6,
            defect in 0u8..8,
        ) {
            let counts = ndarray::Array2::from_shape_fn((n, n), |(i, j)| {
                cells[if symmetric { i.min(j) * 14 + i.max(j) } else { i * 14 + j }]
            });
            let value = |c: u8| match defect {
                0 if c == 5 => -1.0,
                1 if c == 5 => f64::NAN,
                2 if c == 5 => f64::INFINITY,
                3 if c == 5 => f64::MAX,
                4 => -f64::from(c),
                _ => f64::from(c) / f64::from(scenes),
            };
            let rows = NormalisedAffinity::from_dense_map(counts.view(), value);
            match (rows, NormalisedAffinity::from_dense(counts.mapv(value).view())) {
                (Ok(rows), Ok(dense)) => {
                    proptest::prop_assert_eq!(entries(&rows.operator), entries(&dense.operator));
                    proptest::prop_assert_eq!(bits(rows.degrees()), bits(dense.degrees()));
                    proptest::prop_assert_eq!(rows.components(), dense.components());
                    proptest::prop_assert_eq!(&rows.stored, &dense.stored);
                }
                (rows, dense) => proptest::prop_assert_eq!(
                    rows.err().map(|e| e.to_string()),
                    dense.err().map(|e| e.to_string())
                ),
            }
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
}
