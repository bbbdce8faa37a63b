//! What a similarity matrix must be: finite, non-negative and symmetric
//! within [`SYMMETRY_TOLERANCE`]. The checks shared by the three
//! symmetrisations ([`symmetrise`](super::symmetrise)), and the one that
//! reports the first non-finite or negative entry.
//!
//! ```
//! use sprs::TriMat;
//! use umwelt_cluster::ClusterError;
//! use umwelt_cluster::affinity::{NormalisedAffinity, SYMMETRY_TOLERANCE};
//! // A pair within the tolerance is averaged; one beyond it is an error.
//! for (skew, ok) in [(0.1 * SYMMETRY_TOLERANCE, true), (10.0 * SYMMETRY_TOLERANCE, false)] {
//!     let mut t = TriMat::new((2, 2));
//!     t.add_triplet(0, 1, 0.5);
//!     t.add_triplet(1, 0, 0.5 * (1.0 + skew));
//!     let affinity = NormalisedAffinity::new(&t.to_csr());
//!     assert_eq!(affinity.is_ok(), ok);
//!     if !ok {
//!         assert!(matches!(affinity.unwrap_err(), ClusterError::NotSymmetric { row: 0, col: 1, .. }));
//!     }
//! }
//! ```

use crate::ClusterError;
use sprs::CsMatView;

/// Largest accepted relative difference between an entry and its transpose:
/// `|s_ij - s_ji| <= SYMMETRY_TOLERANCE * max(|s_ij|, |s_ji|)`. The caller is
/// expected to pass an exactly symmetrised matrix such as `(C + Cᵀ)/2`; pairs
/// within the tolerance are averaged, so the affinity is exactly symmetric.
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;

/// Whether every value is finite and non-negative (NaN fails both
/// comparisons); no early exit, so that the loop vectorises.
pub(super) fn all_valid(data: &[f64]) -> bool {
    data.iter()
        .fold(true, |ok, &v| ok & (0.0..=f64::MAX).contains(&v))
}

/// Whether `v` is valid and its own mean with itself: `(v + v) / 2 = v`,
/// unless `v + v` overflows, so for `0 <= v <= f64::MAX / 2`.
#[inline]
pub(super) fn own_mean(v: f64) -> bool {
    (0.0..=f64::MAX / 2.0).contains(&v)
}

/// Whether the valid entries `v = s_ij` and `w = s_ji` differ by more than
/// [`SYMMETRY_TOLERANCE`] allows.
pub(super) fn asymmetric(v: f64, w: f64) -> bool {
    (v - w).abs() > SYMMETRY_TOLERANCE * if v > w { v } else { w }
}

/// Rejects non-finite and negative entries: the first one in row-major order.
pub(super) fn check_entries(csr: CsMatView<'_, f64>) -> Result<(), ClusterError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valid_entries_and_symmetric_pairs() {
        assert!(all_valid(&[0.0, 1.0, f64::MAX]));
        for bad in [-0.5, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(!all_valid(&[0.5, bad, 0.25]), "{bad}");
        }
        assert!(!asymmetric(0.5, 0.5 * (1.0 + 1e-13)));
        assert!(asymmetric(0.5, 0.5 * (1.0 + 1e-11)));
        assert!(asymmetric(0.5, 0.0) && asymmetric(0.0, 0.5));
        assert!(!asymmetric(0.0, 0.0));
    }
}
