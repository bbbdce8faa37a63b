//! Clustering metrics: the adjusted Rand index, objects recovered, and the
//! mean similarity within each cluster.
//!
//! ```
//! use umwelt_cluster::{adjusted_rand_index, objects_recovered};
//! // The same partition under other names scores 1.
//! assert_eq!(adjusted_rand_index(&[0, 0, 1, 1], &[5, 5, 2, 2]), 1.0);
//! // Object 0 is entries 0..4, entries 4 and 5 are background.
//! let truth = [Some(0), Some(0), Some(0), Some(0), None, None];
//! assert_eq!(objects_recovered(&truth, &[1, 1, 1, 1, 0, 0]), 1);
//! assert_eq!(objects_recovered(&truth, &[1, 1, 0, 0, 0, 0]), 0);
//! ```

use sprs::CsMat;
use std::collections::HashMap;

/// Share of an object's entries one cluster must hold, and share of that
/// cluster those entries must make up, for the object to count as recovered
/// (both inclusive): 90 %, as `RECOVERY_SHARE.0 / RECOVERY_SHARE.1`.
pub const RECOVERY_SHARE: (usize, usize) = (9, 10);

/// The adjusted Rand index of two labellings of the same entries (Hubert &
/// Arabie 1985): 1 for identical partitions (whatever the label names), 0 in
/// expectation for independent random ones, negative below chance.
///
/// When the index is undefined (`0/0`) — both labellings put everything in
/// one cluster, or both put every entry in a cluster of its own, or there
/// are fewer than 2 entries — the partitions are identical and the result
/// is 1.
///
/// # Panics
/// If the labellings have different lengths.
pub fn adjusted_rand_index(a: &[usize], b: &[usize]) -> f64 {
    assert_eq!(
        a.len(),
        b.len(),
        "adjusted_rand_index: labellings of different lengths"
    );
    let pairs = |count: u128| count * count.saturating_sub(1) / 2;
    let mut joint: HashMap<(usize, usize), u128> = HashMap::new();
    let mut rows: HashMap<usize, u128> = HashMap::new();
    let mut cols: HashMap<usize, u128> = HashMap::new();
    for (&x, &y) in a.iter().zip(b) {
        *joint.entry((x, y)).or_default() += 1;
        *rows.entry(x).or_default() += 1;
        *cols.entry(y).or_default() += 1;
    }
    let index: u128 = joint.values().map(|&c| pairs(c)).sum();
    let sum_a: u128 = rows.values().map(|&c| pairs(c)).sum();
    let sum_b: u128 = cols.values().map(|&c| pairs(c)).sum();
    let total = pairs(a.len() as u128);
    if total == 0 {
        return 1.0;
    }
    let expected = sum_a as f64 * sum_b as f64 / total as f64;
    let maximum = (sum_a + sum_b) as f64 / 2.0;
    let denominator = maximum - expected;
    if denominator == 0.0 {
        return 1.0;
    }
    (index as f64 - expected) / denominator
}

/// How many true objects the labelling recovers. `truth[i]` is `Some(K)` when
/// entry `i` belongs to object `K` and `None` otherwise (background, mixed).
/// Object `K` is recovered when one cluster holds at least 90 % of its
/// entries and those entries make up at least 90 % of that cluster (see
/// [`RECOVERY_SHARE`]); every entry counts towards a cluster's size.
///
/// # Panics
/// If `truth` and `labels` have different lengths.
pub fn objects_recovered(truth: &[Option<usize>], labels: &[usize]) -> usize {
    assert_eq!(
        truth.len(),
        labels.len(),
        "objects_recovered: truth and labels of different lengths"
    );
    let mut cluster_size: HashMap<usize, usize> = HashMap::new();
    let mut object_size: HashMap<usize, usize> = HashMap::new();
    let mut overlap: HashMap<(usize, usize), usize> = HashMap::new();
    for (&t, &l) in truth.iter().zip(labels) {
        *cluster_size.entry(l).or_default() += 1;
        if let Some(object) = t {
            *object_size.entry(object).or_default() += 1;
            *overlap.entry((object, l)).or_default() += 1;
        }
    }
    let (num, den) = RECOVERY_SHARE;
    let mut recovered: Vec<usize> = overlap
        .iter()
        .filter(|&(&(object, label), &common)| {
            common * den >= num * object_size[&object] && common * den >= num * cluster_size[&label]
        })
        .map(|(&(object, _), _)| object)
        .collect();
    // More than half of an object's entries can lie in one cluster only, but
    // count each object once whatever the share.
    recovered.sort_unstable();
    recovered.dedup();
    recovered.len()
}

/// The mean off-diagonal similarity within each of the clusters `0..k`:
/// `Σ_{i≠j, both in c} s_ij / (|c| (|c| − 1))`, missing values counting as 0.
/// A cluster of fewer than two entries has no off-diagonal pair; its mean is
/// defined as 0.
///
/// # Panics
/// If the matrix is not square with one row per label, or a label is `>= k`.
pub fn cluster_means(similarity: &CsMat<f64>, labels: &[usize], k: usize) -> Vec<f64> {
    assert_eq!(
        similarity.shape(),
        (labels.len(), labels.len()),
        "cluster_means: the matrix must be square with one row per label"
    );
    let mut sizes = vec![0usize; k];
    for &l in labels {
        assert!(l < k, "cluster_means: label {l} is not below k = {k}");
        sizes[l] += 1;
    }
    let mut sums = vec![0.0; k];
    // Storage order (as `similarity.iter()`), over the raw arrays; the
    // condition is symmetric in `(i, j)`, so CSR and CSC read alike.
    let indptr = similarity.indptr();
    let indptr = indptr.to_proper();
    let (indices, data) = (similarity.indices(), similarity.data());
    for (outer, w) in indptr.windows(2).enumerate() {
        let label = labels[outer];
        for (&inner, &value) in indices[w[0]..w[1]].iter().zip(&data[w[0]..w[1]]) {
            if inner != outer && labels[inner] == label {
                sums[label] += value;
            }
        }
    }
    sums.iter()
        .zip(&sizes)
        .map(|(&sum, &size)| {
            if size < 2 {
                0.0
            } else {
                sum / (size * (size - 1)) as f64
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use sprs::TriMat;

    #[test]
    fn ari_known_values() {
        assert_eq!(adjusted_rand_index(&[0, 0, 1, 1, 2], &[0, 0, 1, 1, 2]), 1.0);
        assert_eq!(adjusted_rand_index(&[0, 0, 1, 1, 2], &[2, 2, 0, 0, 1]), 1.0);
        // Hand-computed: a = {0,1,2}{3,4,5}, b = {0,1}{2,3}{4,5}.
        // Σ C(n_ij, 2) = 2, Σ C(a_i, 2) = 6, Σ C(b_j, 2) = 3, C(6, 2) = 15:
        // (2 − 6·3/15) / ((6 + 3)/2 − 6·3/15) = 0.8 / 3.3.
        let ari = adjusted_rand_index(&[0, 0, 0, 1, 1, 1], &[0, 0, 1, 1, 2, 2]);
        assert!((ari - 0.8 / 3.3).abs() < 1e-12, "{ari}");
        // Below chance: a pairs what b separates.
        let ari = adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]);
        assert!((ari + 0.5).abs() < 1e-12, "{ari}");
    }

    #[test]
    fn ari_degenerate_cases() {
        assert_eq!(adjusted_rand_index(&[3, 3, 3], &[1, 1, 1]), 1.0);
        assert_eq!(adjusted_rand_index(&[0, 1, 2], &[2, 0, 1]), 1.0);
        assert_eq!(adjusted_rand_index(&[4], &[0]), 1.0);
        assert_eq!(adjusted_rand_index(&[], &[]), 1.0);
        // One cluster against singletons: no agreement beyond chance.
        assert_eq!(adjusted_rand_index(&[0, 0, 0], &[0, 1, 2]), 0.0);
    }

    #[test]
    fn objects_recovered_boundaries() {
        // Object 0 has 10 entries; cluster 0 holds 9 of them (90 %) and
        // nothing else: recovered.
        let mut truth = vec![Some(0); 10];
        let mut labels = vec![0; 10];
        labels[9] = 1;
        assert_eq!(objects_recovered(&truth, &labels), 1);
        // 8 of 9 entries (88.9 %): not recovered.
        truth.truncate(9);
        labels.truncate(9);
        labels[8] = 1;
        labels[7] = 1;
        assert_eq!(objects_recovered(&truth, &labels), 0);
        // All 9 entries in a cluster of 10 (90 % of the cluster): recovered.
        let truth = [vec![Some(0); 9], vec![None]].concat();
        assert_eq!(objects_recovered(&truth, &[0; 10]), 1);
        // All 9 entries in a cluster of 11 (81.8 %): not recovered.
        let truth = [vec![Some(0); 9], vec![None, Some(1)]].concat();
        assert_eq!(objects_recovered(&truth, &[0; 11]), 0);
    }

    #[test]
    fn objects_recovered_several_objects() {
        let truth = [
            Some(0),
            Some(0),
            Some(1),
            Some(1),
            Some(2),
            Some(2),
            None,
            None,
        ];
        // Objects 0 and 1 clean; object 2 shares its cluster with background.
        let labels = [5, 5, 3, 3, 1, 1, 1, 1];
        assert_eq!(objects_recovered(&truth, &labels), 2);
        // Two objects merged into one cluster: neither is recovered.
        let labels = [0, 0, 0, 0, 1, 1, 2, 2];
        assert_eq!(objects_recovered(&truth, &labels), 1);
        assert_eq!(objects_recovered(&[None, None], &[0, 1]), 0);
    }

    #[test]
    fn cluster_means_off_diagonal() {
        let mut t = TriMat::new((4, 4));
        for i in 0..4 {
            t.add_triplet(i, i, 1.0);
        }
        for &(i, j, v) in &[(0, 1, 0.6), (0, 2, 0.1), (1, 2, 0.2), (2, 3, 0.3)] {
            t.add_triplet(i, j, v);
            t.add_triplet(j, i, v);
        }
        let s = t.to_csr();
        let means = cluster_means(&s, &[0, 0, 0, 1], 3);
        assert!((means[0] - 2.0 * (0.6 + 0.1 + 0.2) / 6.0).abs() < 1e-15);
        assert_eq!(means[1], 0.0); // singleton
        assert_eq!(means[2], 0.0); // empty
        assert_eq!(cluster_means(&s.to_csc(), &[0, 0, 0, 1], 3), means);
    }
}
