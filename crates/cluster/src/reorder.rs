//! Reordering a similarity matrix by cluster, as in the paper's reordered C:
//! clusters of high similarity appear as squares on the diagonal.
//!
//! ```
//! use sprs::TriMat;
//! use umwelt_cluster::{order_by_cluster, permute};
//! // Entries 1 and 3 are strongly similar; 0 and 2 weakly.
//! let mut t = TriMat::new((4, 4));
//! for &(i, j, v) in &[(1, 3, 0.9), (0, 2, 0.1)] {
//!     t.add_triplet(i, j, v);
//!     t.add_triplet(j, i, v);
//! }
//! let s = t.to_csr();
//! let order = order_by_cluster(&s, &[0, 1, 0, 1]);
//! assert_eq!(order, vec![1, 3, 0, 2]);
//! let reordered = permute(&s, &order);
//! assert_eq!(reordered.get(0, 1), Some(&0.9));
//! assert_eq!(reordered.get(2, 3), Some(&0.1));
//! ```

use crate::metrics::cluster_means;
use sprs::{CsMat, TriMat};

/// The order that groups entries by cluster: clusters by decreasing mean
/// intra-cluster similarity ([`cluster_means`]; equal means by label), and
/// entries of a cluster in their original order.
///
/// # Panics
/// If the matrix is not square with one row per label.
pub fn order_by_cluster(similarity: &CsMat<f64>, labels: &[usize]) -> Vec<usize> {
    let k = labels.iter().max().map_or(0, |&m| m + 1);
    order_by_means(labels, &cluster_means(similarity, labels, k))
}

/// [`order_by_cluster`] given the clusters' means (`means[c]` for cluster
/// `c`), for a caller that has them without a sparse matrix.
///
/// ```
/// use umwelt_cluster::order_by_means;
/// assert_eq!(order_by_means(&[0, 1, 0, 1], &[0.1, 0.9]), vec![1, 3, 0, 2]);
/// ```
///
/// # Panics
/// If a label has no mean.
pub fn order_by_means(labels: &[usize], means: &[f64]) -> Vec<usize> {
    let k = means.len();
    let mut clusters: Vec<usize> = (0..k).collect();
    clusters.sort_by(|&a, &b| means[b].total_cmp(&means[a]).then(a.cmp(&b)));
    let mut rank = vec![0; k];
    for (r, &c) in clusters.iter().enumerate() {
        rank[c] = r;
    }
    let mut order: Vec<usize> = (0..labels.len()).collect();
    // A stable sort keeps the original order within a cluster.
    order.sort_by_key(|&i| rank[labels[i]]);
    order
}

/// The matrix with rows and columns permuted by `order`: entry `(i, j)` of
/// the result is `similarity[order[i]][order[j]]`. The result is CSR.
///
/// # Panics
/// If the matrix is not square or `order` is not a permutation of its rows.
pub fn permute(similarity: &CsMat<f64>, order: &[usize]) -> CsMat<f64> {
    let n = order.len();
    assert_eq!(
        similarity.shape(),
        (n, n),
        "permute: the matrix must be square with one row per index of order"
    );
    let mut position = vec![usize::MAX; n];
    for (new, &old) in order.iter().enumerate() {
        assert!(
            old < n && position[old] == usize::MAX,
            "permute: order is not a permutation of 0..{n}"
        );
        position[old] = new;
    }
    let mut permuted = TriMat::with_capacity((n, n), similarity.nnz());
    for (&value, (i, j)) in similarity.iter() {
        permuted.add_triplet(position[i], position[j], value);
    }
    permuted.to_csr()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clusters_sorted_by_mean_and_stable_within() {
        let mut t = TriMat::new((6, 6));
        // Cluster 2 = {1, 4} mean 0.8; cluster 0 = {0, 3, 5} mean 0.2;
        // cluster 1 = {2} singleton, mean 0.
        for &(i, j, v) in &[
            (1, 4, 0.8),
            (0, 3, 0.2),
            (0, 5, 0.2),
            (3, 5, 0.2),
            (2, 2, 1.0),
        ] {
            t.add_triplet(i, j, v);
            if i != j {
                t.add_triplet(j, i, v);
            }
        }
        let s = t.to_csr();
        let labels = [0, 2, 1, 0, 2, 0];
        assert_eq!(order_by_cluster(&s, &labels), vec![1, 4, 0, 3, 5, 2]);
        // Equal means: by label.
        let empty: CsMat<f64> = CsMat::zero((3, 3));
        assert_eq!(order_by_cluster(&empty, &[1, 0, 1]), vec![1, 0, 2]);
        assert!(order_by_cluster(&CsMat::zero((0, 0)), &[]).is_empty());
    }

    #[test]
    fn permute_moves_entries_and_round_trips() {
        let mut t = TriMat::new((3, 3));
        t.add_triplet(0, 1, 1.0);
        t.add_triplet(2, 2, 3.0);
        t.add_triplet(2, 0, 4.0);
        let s = t.to_csc();
        let order = [2, 0, 1];
        let p = permute(&s, &order);
        assert!(p.is_csr());
        assert_eq!(p.get(1, 2), Some(&1.0));
        assert_eq!(p.get(0, 0), Some(&3.0));
        assert_eq!(p.get(0, 1), Some(&4.0));
        assert_eq!(p.nnz(), 3);
        let mut inverse = [0; 3];
        for (new, &old) in order.iter().enumerate() {
            inverse[old] = new;
        }
        assert_eq!(permute(&p, &inverse), s.to_csr());
    }

    #[test]
    #[should_panic(expected = "not a permutation")]
    fn permute_rejects_repeated_indices() {
        permute(&CsMat::zero((2, 2)), &[0, 0]);
    }
}
