//! The symmetrised affinity `A = (S + Sᵀ)/2` without its diagonal, keeping
//! only positive values, in three ways that give the same matrix bit for bit:
//!
//! * [`symmetrised`]: the general path for CSR input — the transpose is built
//!   and merged row by row; it reports the first pair out of tolerance.
//! * [`symmetrised_fast`]: one pass over the CSR arrays, with no transpose,
//!   when the stored pattern is symmetric and every entry valid; `None`
//!   otherwise, and the general path runs.
//! * [`symmetrised_dense`]: for dense input, as a dense matrix; `None` when
//!   anything is amiss, and the sparse paths report it.

use super::matrix::{SymmetricCsr, SymmetricDense};
use super::validation::{all_valid, asymmetric};
use crate::ClusterError;
use ndarray::ArrayView2;
use sprs::CsMatView;

/// [`symmetrised`] in one pass over the CSR arrays, for a valid matrix whose
/// stored pattern is symmetric (a dense C stores every pair). Rows are scanned
/// in order and columns are sorted, so the transpose of an entry `(i, j)`
/// with `j > i` is the first not yet matched entry of row `j`: a cursor per
/// row finds it, and every entry below the diagonal must have been matched
/// by the time its row is reached. `None` when anything is amiss (an invalid
/// entry, a pair out of tolerance, an unmatched entry): the general path then
/// finds and reports the first offending entry.
pub(super) fn symmetrised_fast(csr: CsMatView<'_, f64>) -> Option<SymmetricCsr> {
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

/// [`symmetrised`] of a dense, square, non-empty matrix whose entries are all
/// valid and whose pairs are within tolerance, as a dense matrix; `None`
/// otherwise (the sparse path then reports the first offending entry). Entry
/// `(i, j)`, `j ≠ i`, is the mean `(s_ij + s_ji)/2` when positive, 0 otherwise:
/// the values the sparse paths keep (the sum is commutative, so both entries
/// of a pair get the same bits). `Sᵀ` is written first, then every entry is
/// replaced by its mean with `S`'s, in one pass over contiguous rows that
/// vectorises.
pub(super) fn symmetrised_dense(s: ArrayView2<'_, f64>) -> Option<SymmetricDense> {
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
    for (i, row) in data.chunks_exact(n).enumerate() {
        for (j, &v) in row.iter().enumerate() {
            values[j * n + i] = v;
        }
    }
    let mut skewed = false;
    for (m, &v) in values.iter_mut().zip(data) {
        let w = *m;
        skewed |= asymmetric(v, w);
        let mean = (v + w) / 2.0;
        *m = if mean > 0.0 { mean } else { 0.0 };
    }
    if skewed {
        return None;
    }
    for i in 0..n {
        values[i * n + i] = 0.0;
    }
    Some(SymmetricDense { n, values })
}

/// Checks symmetry and returns `(S + Sᵀ)/2` without its diagonal, keeping
/// only positive values.
pub(super) fn symmetrised(csr: CsMatView<'_, f64>) -> Result<SymmetricCsr, ClusterError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::affinity::tests::matrix;
    use crate::affinity::validation::check_entries;
    use crate::affinity::{NormalisedAffinity, Operator};

    proptest::proptest! {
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
}
