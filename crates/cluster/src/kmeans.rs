//! k-means (Lloyd's algorithm) with k-means++ seeding and restarts.
//!
//! Each run seeds its centres by k-means++ (Arthur & Vassilvitskii 2007)
//! from the given random stream, then alternates assignment (nearest centre,
//! the lowest-numbered one on ties) and update (centre = mean of its
//! points) until no assignment changes or [`MAX_ITERATIONS`] is reached. A
//! centre left without points takes the point farthest from its own centre.
//! The run of lowest inertia wins; on equal inertia the earliest run does.
//!
//! Degenerate inputs do not panic: when there are fewer distinct points than
//! `k`, seeding stops at as many centres as distinct points and the result
//! has fewer than `k` clusters. Labels are canonical: numbered by first
//! appearance in point order, so every label in `0..k` is used.
//!
//! ```
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//! use umwelt_cluster::kmeans::kmeans;
//! // Four 2-D points in two tight pairs.
//! let points = [0.0, 0.0, 0.0, 0.1, 5.0, 5.0, 5.0, 5.1];
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
//! let result = kmeans(&points, 2, 2, 5, &mut rng);
//! assert_eq!(result.labels, vec![0, 0, 1, 1]);
//! assert!((result.inertia - 0.01).abs() < 1e-12);
//! ```

use rand::{Rng, RngExt};

/// Assignment/update rounds after which a k-means run stops.
pub const MAX_ITERATIONS: usize = 300;

/// The outcome of [`kmeans`].
#[derive(Clone, Debug, PartialEq)]
pub struct KMeans {
    /// Cluster of every point, numbered by first appearance.
    pub labels: Vec<usize>,
    /// Number of clusters found (at most the `k` asked for).
    pub k: usize,
    /// Sum of squared distances of the points to their cluster means.
    pub inertia: f64,
}

/// Clusters the `points` (row-major, `dim` coordinates each) into at most
/// `k` clusters, keeping the best of `restarts` runs drawn from `rng`.
///
/// # Panics
/// If `dim`, `k` or `restarts` is 0, or `points.len()` is not a multiple of
/// `dim`.
pub fn kmeans<R: Rng>(
    points: &[f64],
    dim: usize,
    k: usize,
    restarts: usize,
    rng: &mut R,
) -> KMeans {
    assert!(
        dim > 0 && k > 0 && restarts > 0,
        "kmeans needs dim, k and restarts >= 1"
    );
    assert!(
        points.len().is_multiple_of(dim),
        "kmeans: {} coordinates are not a whole number of {dim}-D points",
        points.len()
    );
    let mut best: Option<(Vec<usize>, f64)> = None;
    for _ in 0..restarts {
        let run = match dim {
            2 => lloyd_in::<2, R>(points, k, rng),
            3 => lloyd_in::<3, R>(points, k, rng),
            4 => lloyd_in::<4, R>(points, k, rng),
            5 => lloyd_in::<5, R>(points, k, rng),
            6 => lloyd_in::<6, R>(points, k, rng),
            7 => lloyd_in::<7, R>(points, k, rng),
            8 => lloyd_in::<8, R>(points, k, rng),
            9 => lloyd_in::<9, R>(points, k, rng),
            10 => lloyd_in::<10, R>(points, k, rng),
            11 => lloyd_in::<11, R>(points, k, rng),
            12 => lloyd_in::<12, R>(points, k, rng),
            13 => lloyd_in::<13, R>(points, k, rng),
            14 => lloyd_in::<14, R>(points, k, rng),
            15 => lloyd_in::<15, R>(points, k, rng),
            16 => lloyd_in::<16, R>(points, k, rng),
            _ => lloyd(points, dim, k, rng),
        };
        if best.as_ref().is_none_or(|b| run.1 < b.1) {
            best = Some(run);
        }
    }
    let (labels, inertia) = best.expect("restarts >= 1");
    let (labels, k) = canonical(&labels);
    KMeans { labels, k, inertia }
}

/// [`lloyd`] for points of `D` coordinates, a constant: inlined, its
/// distances are straight-line code (the same operations in the same order,
/// so the same bits as for any `dim`).
fn lloyd_in<const D: usize, R: Rng>(points: &[f64], k: usize, rng: &mut R) -> (Vec<usize>, f64) {
    lloyd(points, D, k, rng)
}

/// One seeded run of Lloyd's algorithm: its labels (not yet canonical) and
/// inertia.
#[inline(always)]
fn lloyd<R: Rng>(points: &[f64], dim: usize, k: usize, rng: &mut R) -> (Vec<usize>, f64) {
    let n = points.len() / dim;
    if n == 0 {
        return (Vec::new(), 0.0);
    }
    let mut centres = seed(points, dim, k, rng);
    let c = centres.len() / dim;
    let mut labels = vec![usize::MAX; n];
    let mut d2 = vec![0.0; n];
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let mut changed = false;
        for i in 0..n {
            let (label, dist) = nearest(point(points, dim, i), &centres, dim);
            changed |= labels[i] != label;
            labels[i] = label;
            d2[i] = dist;
        }
        if !changed {
            converged = true;
            break;
        }
        refill_empty(c, &mut labels, &mut d2);
        centres = means(points, dim, c, &labels);
    }
    // The centres are the means of the labels either way: computed from them
    // last, or from the same labels before an assignment that kept them all.
    // On convergence `d2` holds each point's squared distance to its centre,
    // computed as the inertia would compute it.
    if !converged {
        for (i, d) in d2.iter_mut().enumerate() {
            *d = squared_distance(point(points, dim, i), point(&centres, dim, labels[i]));
        }
    }
    (labels, d2.iter().sum())
}

/// k-means++ seeding: the first centre uniformly, each next one with
/// probability proportional to the squared distance to the nearest chosen
/// centre. Stops early when every point coincides with a centre.
#[inline(always)]
fn seed<R: Rng>(points: &[f64], dim: usize, k: usize, rng: &mut R) -> Vec<f64> {
    let n = points.len() / dim;
    let first = rng.random_range(0..n);
    let mut centres = point(points, dim, first).to_vec();
    let mut d2: Vec<f64> = (0..n)
        .map(|i| squared_distance(point(points, dim, i), &centres))
        .collect();
    while centres.len() < k * dim {
        let total: f64 = d2.iter().sum();
        if total <= 0.0 {
            break;
        }
        let target = rng.random::<f64>() * total;
        let mut acc = 0.0;
        let mut chosen = 0;
        for (i, &w) in d2.iter().enumerate() {
            if w > 0.0 {
                acc += w;
                chosen = i;
                if acc > target {
                    break;
                }
            }
        }
        let start = centres.len();
        centres.extend_from_slice(point(points, dim, chosen));
        for (i, d) in d2.iter_mut().enumerate() {
            *d = d.min(squared_distance(point(points, dim, i), &centres[start..]));
        }
    }
    centres
}

/// Gives every empty cluster the point farthest from its centre, taken from
/// a cluster that keeps at least one point; a cluster stays empty when every
/// point sits on its centre.
fn refill_empty(c: usize, labels: &mut [usize], d2: &mut [f64]) {
    let mut sizes = vec![0usize; c];
    for &l in labels.iter() {
        sizes[l] += 1;
    }
    for empty in 0..c {
        if sizes[empty] > 0 {
            continue;
        }
        let mut far: Option<usize> = None;
        for i in 0..labels.len() {
            if sizes[labels[i]] > 1 && d2[i] > 0.0 && far.is_none_or(|f| d2[i] > d2[f]) {
                far = Some(i);
            }
        }
        if let Some(i) = far {
            sizes[labels[i]] -= 1;
            sizes[empty] = 1;
            labels[i] = empty;
            d2[i] = 0.0;
        }
    }
}

/// The centre nearest to `x` (lowest index on ties) and its squared distance.
#[inline(always)]
fn nearest(x: &[f64], centres: &[f64], dim: usize) -> (usize, f64) {
    let mut best = (0, f64::INFINITY);
    for (j, centre) in centres.chunks_exact(dim).enumerate() {
        let d = squared_distance(x, centre);
        if d < best.1 {
            best = (j, d);
        }
    }
    best
}

/// The mean of each of the `c` clusters (a zero vector for an empty one).
#[inline(always)]
fn means(points: &[f64], dim: usize, c: usize, labels: &[usize]) -> Vec<f64> {
    let mut sums = vec![0.0; c * dim];
    let mut sizes = vec![0usize; c];
    for (i, &l) in labels.iter().enumerate() {
        sizes[l] += 1;
        for (s, x) in sums[l * dim..(l + 1) * dim]
            .iter_mut()
            .zip(point(points, dim, i))
        {
            *s += x;
        }
    }
    for (l, &size) in sizes.iter().enumerate() {
        if size > 0 {
            for s in &mut sums[l * dim..(l + 1) * dim] {
                *s /= size as f64;
            }
        }
    }
    sums
}

/// Renumbers labels by first appearance; returns them and how many there are.
pub(crate) fn canonical(labels: &[usize]) -> (Vec<usize>, usize) {
    let mut map = vec![usize::MAX; labels.iter().max().map_or(0, |&m| m + 1)];
    let mut count = 0;
    let relabelled = labels
        .iter()
        .map(|&l| {
            if map[l] == usize::MAX {
                map[l] = count;
                count += 1;
            }
            map[l]
        })
        .collect();
    (relabelled, count)
}

/// Point `i` of a row-major array of `dim`-D points.
#[inline(always)]
fn point(points: &[f64], dim: usize, i: usize) -> &[f64] {
    &points[i * dim..(i + 1) * dim]
}

/// `‖a − b‖²`.
#[inline(always)]
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn rng() -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(3)
    }

    #[test]
    fn separates_clear_groups() {
        let mut points = Vec::new();
        for g in 0..3 {
            for i in 0..10 {
                points.extend_from_slice(&[g as f64 * 10.0 + i as f64 * 0.01, -(g as f64)]);
            }
        }
        let result = kmeans(&points, 2, 3, 10, &mut rng());
        let expected: Vec<usize> = (0..30).map(|i| i / 10).collect();
        assert_eq!(result.labels, expected);
        assert_eq!(result.k, 3);
    }

    #[test]
    fn constant_dimensions_give_the_bits_of_any_dimension() {
        // Every dimension with a constant form (2 to 16) and around it.
        let mut stream = rng();
        for dim in 1..=17 {
            let points: Vec<f64> = (0..90 * dim)
                .map(|_| stream.random_range(-1.0..1.0))
                .collect();
            let result = kmeans(&points, dim, 5, 1, &mut rng());
            let (labels, inertia) = lloyd(&points, dim, 5, &mut rng());
            assert_eq!(result.labels, canonical(&labels).0, "dim {dim}");
            assert_eq!(result.inertia.to_bits(), inertia.to_bits(), "dim {dim}");
        }
    }

    #[test]
    fn fewer_distinct_points_than_k() {
        // Two distinct points, repeated; k = 4.
        let points = [1.0, 1.0, 0.0, 0.0, 1.0, 0.0];
        let result = kmeans(&points, 1, 4, 3, &mut rng());
        assert_eq!(result.labels, vec![0, 0, 1, 1, 0, 1]);
        assert_eq!(result.k, 2);
        assert_eq!(result.inertia, 0.0);
        // All points equal.
        let same = [0.5; 8];
        let result = kmeans(&same, 2, 3, 2, &mut rng());
        assert_eq!(result.labels, vec![0; 4]);
        assert_eq!(result.k, 1);
    }

    #[test]
    fn k_equals_n_gives_singletons() {
        let points = [0.0, 1.0, 2.0, 3.0, 4.0];
        let result = kmeans(&points, 1, 5, 1, &mut rng());
        assert_eq!(result.labels, vec![0, 1, 2, 3, 4]);
        assert_eq!(result.inertia, 0.0);
    }

    #[test]
    fn same_stream_same_result() {
        let points: Vec<f64> = (0..200).map(|i| ((i * 37) % 101) as f64 / 101.0).collect();
        let a = kmeans(&points, 2, 5, 4, &mut rng());
        let b = kmeans(&points, 2, 5, 4, &mut rng());
        assert_eq!(a, b);
    }

    #[test]
    fn empty_cluster_is_refilled() {
        let mut labels = vec![0, 0, 0, 1];
        let mut d2 = vec![0.5, 2.0, 2.0, 0.0];
        refill_empty(3, &mut labels, &mut d2);
        // Cluster 2 was empty: it takes the first farthest point of cluster 0.
        assert_eq!(labels, vec![0, 2, 0, 1]);
    }

    #[test]
    fn canonical_relabels_by_first_appearance() {
        assert_eq!(canonical(&[7, 3, 7, 9, 3]), (vec![0, 1, 0, 2, 1], 3));
    }

    proptest::proptest! {
        /// The inertia is the literal one, bit for bit: the squared distance
        /// of each point, in order, to the mean of its cluster (the kept run
        /// converged, as every run on such points does well before
        /// `MAX_ITERATIONS`).
        #[test]
        fn inertia_is_the_literal_sum_over_the_means(
            dim in 1usize..10,
            k in 1usize..6,
            restarts in 1usize..4,
            cells in proptest::collection::vec(-2.0f64..2.0, 1..120),
            seed: u64,
        ) {
            let n = cells.len() / dim;
            proptest::prop_assume!(n > 0);
            let points = &cells[..n * dim];
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            let result = kmeans(points, dim, k, restarts, &mut rng);
            let centres = means(points, dim, result.k, &result.labels);
            let literal: f64 = (0..n)
                .map(|i| {
                    squared_distance(point(points, dim, i), point(&centres, dim, result.labels[i]))
                })
                .sum();
            proptest::prop_assert_eq!(result.inertia.to_bits(), literal.to_bits());
        }
    }
}
