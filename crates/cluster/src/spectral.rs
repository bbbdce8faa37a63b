//! Spectral clustering after Ng, Jordan & Weiss (2002).
//!
//! 1. The affinity `A` is the similarity without its diagonal; `L = D^-1/2 A
//!    D^-1/2` ([`NormalisedAffinity`]).
//! 2. The `k` leading eigenpairs of `L` ([`leading_eigenpairs`]). With
//!    [`K::Auto`], the `min(max_k + 1, n)` leading eigenvalues come first and
//!    `k` is the position of their largest gap ([`eigengap`]). **The search
//!    grows with the problem**: while a larger gap may lie beyond the values
//!    computed ([`truncated`]: the last value exceeds the gap chosen, so the
//!    fall from it could be larger), `max_k` grows by half (10, 15, 23, 35,
//!    53, …, at most `n − 1`) and the eigenvalues are computed again, from
//!    the last search's vectors and only as far as the gap and the verdict
//!    need them ([`gap_eigenvalues`]: the first search alone converges every
//!    value, as it always has). A C of 12 objects and a background gives
//!    `k = 13` after searching 16 values, one of 23 objects `k = 24` after
//!    36 (`tests/spectral.rs`); no fixed ceiling silently caps `k`. Growing
//!    by half rather than doubling overshoots the `k` needed by less, and a
//!    solve costs about the square of its values: a 500² world (k = 21)
//!    searches 11, 16 and 24 values where doubling searched 11, 21 and 41,
//!    in 1.7 rather than 3.0 s.
//! 3. The `n × k` matrix of the `k` leading eigenvectors, each row scaled to
//!    unit length (a zero row stays zero).
//! 4. k-means on the rows ([`kmeans`]), k-means++ seeded from a
//!    Xoshiro256++ stream seeded by [`SpectralOptions::seed`].
//!
//! **Isolated entries** (no positive off-diagonal similarity) are the
//! eigenpairs `(0, e_i)` of `L`. Their row of the embedding is zero unless
//! their eigenvector is among the `k` leading ones (only when fewer than `k`
//! eigenvalues are positive), and k-means puts a zero row in the cluster
//! whose centre is nearest the origin (the lowest-numbered one on ties), or
//! seeds a cluster of its own with it. Never NaN, always deterministic.
//!
//! **Disconnected graphs**: each connected component of two or more entries
//! has eigenvalue exactly 1, with eigenvector `∝ √d` on the component, so
//! with `k` at least the number of components every component is a distinct
//! point cloud of the embedding and lands in clusters of its own.
//!
//! ```
//! use umwelt_cluster::{spectral, K, SpectralOptions};
//! use umwelt_cluster::synthetic::PlantedBlocks;
//! let blocks = PlantedBlocks::dense(vec![20, 30], vec![0.9, 0.7], 0.02);
//! let result = spectral(&blocks.sample(1), &SpectralOptions::default()).unwrap();
//! assert_eq!(result.k, 2);
//! assert_eq!(result.labels, blocks.labels());
//! let fixed = SpectralOptions { k: K::Fixed(2), ..SpectralOptions::default() };
//! assert_eq!(spectral(&blocks.sample(1), &fixed).unwrap().labels, result.labels);
//! ```

use crate::ClusterError;
use crate::affinity::NormalisedAffinity;
use crate::eigen::{Eigenpairs, Solver, gap_eigenvalues, leading_eigenpairs, refine_eigenpairs};
use crate::kmeans::kmeans;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use sprs::CsMat;

/// How many clusters to make.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum K {
    /// Exactly this many (fewer only when the embedding has fewer distinct
    /// rows).
    Fixed(usize),
    /// The position of the largest gap among the `min(max_k + 1, n)`
    /// leading eigenvalues ([`eigengap`]), `max_k` growing by half while the
    /// search looks [`truncated`], so `1 <= k <= n - 1` (`k = 1` for a single
    /// entry). `k = 1`, no cluster structure, is a legitimate answer: the
    /// leading eigenvalue then stands alone.
    Auto,
}

/// Options of [`spectral`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SpectralOptions {
    /// Number of clusters, given or automatic. Default: [`K::Auto`].
    pub k: K,
    /// Seed of the k-means++ stream. Default: 0.
    pub seed: u64,
    /// Number of k-means runs; the one of least inertia is kept. Default: 10.
    pub restarts: usize,
    /// The first ceiling of `k` for [`K::Auto`], which computes the
    /// `min(max_k + 1, n)` leading eigenvalues; when their largest gap falls
    /// at the ceiling itself (`k = max_k`), more clusters may lie beyond it,
    /// so the search grows `max_k` by half (up to `n − 1`) until the gap
    /// falls below it. Default: 10.
    pub max_k: usize,
    /// The eigensolver; `None` picks one by size ([`Solver::for_affinity`]).
    /// Default: `None`.
    pub solver: Option<Solver>,
}

impl Default for SpectralOptions {
    fn default() -> Self {
        Self {
            k: K::Auto,
            seed: 0,
            restarts: 10,
            max_k: 10,
            solver: None,
        }
    }
}

/// The result of [`spectral`].
#[derive(Clone, Debug, PartialEq)]
pub struct Clustering {
    /// Cluster of every entry, in `0..k`, numbered by first appearance (entry
    /// 0 is in cluster 0).
    pub labels: Vec<usize>,
    /// Number of clusters; every label in `0..k` is used.
    pub k: usize,
    /// Leading eigenvalues of the normalised affinity, descending: the `k`
    /// used with [`K::Fixed`], the `min(max_k + 1, n)` the eigengap was read
    /// from with [`K::Auto`] (those beyond the `k` leading ones accurate to
    /// [`VALUE_TOLERANCE`](crate::eigen::VALUE_TOLERANCE) with the sparse
    /// solver; after a grown search, those beyond the value after the gap
    /// are Ritz values, lower bounds of the true ones, settled only as far as
    /// [`gap_eigenvalues`] needs).
    pub eigenvalues: Vec<f64>,
    /// k-means inertia in the embedding (sum of squared distances of the
    /// unit rows to their cluster means).
    pub inertia: f64,
    /// The eigensolver that ran.
    pub solver: Solver,
}

/// Spectral clustering of a symmetric, non-negative similarity matrix (CSR or
/// CSC), as the module documentation describes.
///
/// Errors: an invalid matrix (see [`NormalisedAffinity::new`]), `k = 0`,
/// `k > n`, `max_k = 0` with [`K::Auto`], `restarts = 0`, or a sparse
/// eigensolver that does not converge. The same inputs give the same result,
/// whatever the number of threads: what runs in parallel (a large
/// component's products, see [`crate::eigen`]) sums each value in an order
/// that does not depend on them.
pub fn spectral(
    similarity: &CsMat<f64>,
    opts: &SpectralOptions,
) -> Result<Clustering, ClusterError> {
    check_options(opts)?;
    spectral_affinity(&NormalisedAffinity::new(similarity)?, opts)
}

fn check_options(opts: &SpectralOptions) -> Result<(), ClusterError> {
    if opts.restarts == 0 {
        return Err(ClusterError::NoRestarts);
    }
    match opts.k {
        K::Fixed(0) => Err(ClusterError::KZero),
        K::Auto if opts.max_k == 0 => Err(ClusterError::MaxKZero),
        _ => Ok(()),
    }
}

/// [`spectral`] from steps 2–4, on an affinity already built (e.g. by
/// [`NormalisedAffinity::from_dense`], which needs no sparse copy).
///
/// ```
/// use ndarray::Array2;
/// use umwelt_cluster::affinity::NormalisedAffinity;
/// use umwelt_cluster::synthetic::PlantedBlocks;
/// use umwelt_cluster::{spectral, spectral_affinity, SpectralOptions};
/// let c = PlantedBlocks::dense(vec![20, 30], vec![0.9, 0.7], 0.02).sample(1);
/// let dense: Array2<f64> = c.to_dense();
/// let affinity = NormalisedAffinity::from_dense(dense.view()).unwrap();
/// let opts = SpectralOptions::default();
/// assert_eq!(spectral_affinity(&affinity, &opts).unwrap(), spectral(&c, &opts).unwrap());
/// ```
pub fn spectral_affinity(
    affinity: &NormalisedAffinity,
    opts: &SpectralOptions,
) -> Result<Clustering, ClusterError> {
    check_options(opts)?;
    let n = affinity.n();
    let solver = opts
        .solver
        .unwrap_or_else(|| Solver::for_affinity(affinity));
    let (k, eigenvalues, pairs) = match opts.k {
        K::Fixed(k) if k > n => return Err(ClusterError::KTooLarge { k, n }),
        K::Fixed(k) => {
            let pairs = leading_eigenpairs(affinity, k, k, solver)?;
            (k, pairs.values.clone(), pairs)
        }
        K::Auto => {
            // The eigenvalues first; eigenvectors once k is known, unless the
            // solver already made enough of them accurate, by a solve that
            // starts from the first one's vectors. The search grows
            // while it looks truncated (see [`truncated`]): its ceiling
            // grows by half, up to n - 1, each later search starting from the
            // last one's vectors and settled as far as its verdict needs.
            let mut max_k = opts.max_k;
            let mut earlier: Option<Eigenpairs> = None;
            let (k, pairs) = loop {
                let count = max_k.saturating_add(1);
                let pairs = match &earlier {
                    None => leading_eigenpairs(affinity, count, 0, solver)?,
                    Some(e) => gap_eigenvalues(affinity, count, solver, Some(e))?,
                };
                let k = eigengap(&pairs.values);
                if !truncated(&pairs.values, k) || max_k.saturating_add(1) >= n {
                    break (k, pairs);
                }
                max_k = max_k.saturating_add(max_k.div_ceil(2)).min(n - 1);
                earlier = Some(pairs);
            };
            let eigenvalues = pairs.values.clone();
            let pairs = if pairs.accurate >= k {
                pairs
            } else {
                refine_eigenpairs(affinity, &pairs, k, k, solver)?
            };
            (k, eigenvalues, pairs)
        }
    };
    // Row-normalised embedding, row-major.
    let mut points = vec![0.0; n * k];
    for j in 0..k {
        for (i, &x) in pairs.vector(j).iter().enumerate() {
            points[i * k + j] = x;
        }
    }
    for row in points.chunks_exact_mut(k) {
        let norm = row.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 0.0 {
            row.iter_mut().for_each(|x| *x /= norm);
        }
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(opts.seed);
    let result = kmeans(&points, k, k, opts.restarts, &mut rng);
    Ok(Clustering {
        labels: result.labels,
        k: result.k,
        eigenvalues,
        inertia: result.inertia,
        solver,
    })
}

/// The number of clusters by the largest eigengap: for eigenvalues
/// `λ_1 ≥ λ_2 ≥ … ≥ λ_m`, the `i` in `1..m` maximising `λ_i − λ_{i+1}` (the
/// smallest such `i` on ties), or 1 when `m <= 1`. `k = 1` means the matrix
/// shows no cluster structure: the leading eigenvalue stands alone.
///
/// A weak cluster can be missed. In the normalised affinity a cluster's
/// eigenvalue is about the share of its entries' similarity that stays
/// inside it: a background of 90 entries with intra similarity 0.03 and 0.01
/// to 270 object entries keeps half, `λ ≈ 0.48`, halfway between the objects'
/// `≈ 0.94` and the noise's `≈ 0.05`, so which gap is the largest is left to
/// the noise. With off-block similarity 0.005 it keeps two thirds and is
/// found. Give `k` when that matters.
///
/// ```
/// use umwelt_cluster::eigengap;
/// assert_eq!(eigengap(&[1.0, 0.95, 0.9, 0.2, 0.1]), 3);
/// assert_eq!(eigengap(&[1.0, 0.3, 0.2]), 1);
/// assert_eq!(eigengap(&[1.0]), 1);
/// ```
pub fn eigengap(values: &[f64]) -> usize {
    let mut best = (1, f64::NEG_INFINITY);
    for (i, pair) in values.windows(2).enumerate() {
        let gap = pair[0] - pair[1];
        if gap > best.1 {
            best = (i + 1, gap);
        }
    }
    best.0
}

/// Whether an eigengap search over `values` (descending) that chose `k` may
/// have stopped short of a larger gap: a gap beyond the last value computed
/// can be at most that value (the fall from it to 0, the spectrum beyond
/// taken as non-negative), so the search is complete when the last value is
/// no larger than the gap chosen, and truncated otherwise.
///
/// ```
/// use umwelt_cluster::spectral::truncated;
/// // Four clusters, then noise: no later gap can beat the one found.
/// assert!(!truncated(&[1.0, 0.94, 0.94, 0.48, 0.05, 0.04], 4));
/// // A plateau of clusters running past the last value computed.
/// assert!(truncated(&[1.0, 0.88, 0.88, 0.88, 0.88], 1));
/// ```
pub fn truncated(values: &[f64], k: usize) -> bool {
    match (values.get(k.wrapping_sub(1)), values.get(k), values.last()) {
        (Some(&at), Some(&after), Some(&last)) => last > at - after,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigengap_picks_the_first_largest_gap() {
        assert_eq!(eigengap(&[1.0, 0.9, 0.5, 0.1]), 2);
        // Ties: the smallest k.
        assert_eq!(eigengap(&[1.0, 0.5, 0.0]), 1);
        assert_eq!(eigengap(&[1.0, 1.0, 1.0, 0.2, 0.1]), 3);
        assert_eq!(eigengap(&[0.0, 0.0, 0.0]), 1);
        assert_eq!(eigengap(&[1.0, 0.2, -0.9]), 2);
        assert_eq!(eigengap(&[]), 1);
    }
}
