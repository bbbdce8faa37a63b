//! Properties of the metrics, the reordering and the clustering.

use ndarray::Array2;
use proptest::prelude::*;
use sprs::{CsMat, TriMat};
use umwelt_cluster::affinity::{NormalisedAffinity, sparse_from_dense};
use umwelt_cluster::eigen::{
    RESIDUAL_TOLERANCE, VALUE_TOLERANCE, gap_eigenvalues, leading_eigenpairs, refine_eigenpairs,
};
use umwelt_cluster::spectral::truncated;
use umwelt_cluster::synthetic::PlantedBlocks;
use umwelt_cluster::{
    ClusterError, Clustering, K, Solver, SpectralOptions, adjusted_rand_index, cluster_means,
    eigengap, objects_recovered, order_by_cluster, permute, spectral, spectral_affinity,
};

/// The options of a property test: `k` clusters (`K::Auto` for 0), three
/// k-means restarts.
fn options(k: usize, seed: u64, solver: Option<Solver>) -> SpectralOptions {
    SpectralOptions {
        k: if k == 0 { K::Auto } else { K::Fixed(k) },
        seed,
        restarts: 3,
        solver,
        ..SpectralOptions::default()
    }
}

/// A labelling of `n` entries into at most `k` clusters.
fn labelling(n: usize, k: usize) -> impl Strategy<Value = Vec<usize>> {
    prop::collection::vec(0..k, n)
}

/// A random symmetric non-negative matrix with a unit diagonal: each pair is
/// present with probability ~`density` (some values are explicit zeros).
fn similarity(max_n: usize) -> impl Strategy<Value = CsMat<f64>> {
    (1..=max_n).prop_flat_map(|n| {
        prop::collection::vec((0..n, 0..n, prop_oneof![Just(0.0), 0.0..1.0f64]), 0..3 * n).prop_map(
            move |pairs| {
                let mut seen = std::collections::HashSet::new();
                let mut t = TriMat::new((n, n));
                for i in 0..n {
                    t.add_triplet(i, i, 1.0);
                }
                for (i, j, v) in pairs {
                    let (a, b) = (i.min(j), i.max(j));
                    if a != b && seen.insert((a, b)) {
                        t.add_triplet(a, b, v);
                        t.add_triplet(b, a, v);
                    }
                }
                t.to_csr()
            },
        )
    })
}

/// A dense similarity matrix with a unit diagonal whose entries fall, in
/// random order, into up to five groups or none: a pair inside group `g` is
/// linked with probability `density[g]` (similarity in `[0.05, 1)`), any other
/// pair is 0. So several connected components, some that store few of their
/// pairs, and isolated entries.
fn several_components(max_n: usize) -> impl Strategy<Value = Array2<f64>> {
    (1..=max_n).prop_flat_map(|n| {
        (
            prop::collection::vec(0..6usize, n),
            prop::collection::vec(0.0..1.0f64, 5),
            prop::collection::vec((0.0..1.0f64, 0.05..1.0f64), n * n),
        )
            .prop_map(move |(group, density, pairs)| {
                Array2::from_shape_fn((n, n), |(i, j)| {
                    let (a, b) = (i.min(j), i.max(j));
                    let (draw, value) = pairs[a * n + b];
                    let g = group[a];
                    if a == b {
                        1.0
                    } else if g < 5 && g == group[b] && draw < density[g] {
                        value
                    } else {
                        0.0
                    }
                })
            })
    })
}

/// A clustering's labels, k, eigenvalues and inertia (as bits) and solver.
type ClusteringBits = (Vec<usize>, usize, Vec<u64>, u64, Solver);

/// Everything a clustering holds, floats as bits; an error as its message.
fn bits(result: &Result<Clustering, ClusterError>) -> Result<ClusteringBits, String> {
    match result {
        Ok(c) => Ok((
            c.labels.clone(),
            c.k,
            c.eigenvalues.iter().map(|v| v.to_bits()).collect(),
            c.inertia.to_bits(),
            c.solver,
        )),
        Err(e) => Err(e.to_string()),
    }
}

/// A bijective renaming of labels `0..k` (a permutation shifted by 100).
fn renaming(k: usize) -> impl Strategy<Value = Vec<usize>> {
    Just((100..100 + k).collect::<Vec<_>>()).prop_shuffle()
}

proptest! {
    #[test]
    fn ari_is_symmetric_bounded_and_invariant_under_renaming(
        (a, b, rename) in (1usize..60, 1usize..6).prop_flat_map(|(n, k)| (labelling(n, k), labelling(n, k), renaming(k)))
    ) {
        let ari = adjusted_rand_index(&a, &b);
        prop_assert!(ari.is_finite() && ari <= 1.0 + 1e-12);
        prop_assert_eq!(ari, adjusted_rand_index(&b, &a));
        let renamed: Vec<usize> = a.iter().map(|&l| rename[l]).collect();
        prop_assert!((adjusted_rand_index(&renamed, &b) - ari).abs() < 1e-12);
        prop_assert_eq!(adjusted_rand_index(&a, &renamed), 1.0);
    }

    #[test]
    fn objects_recovered_is_bounded_and_invariant_under_renaming(
        (truth, labels, rename) in (1usize..60, 1usize..5).prop_flat_map(|(n, k)| (
            prop::collection::vec(prop::option::of(0usize..4), n),
            labelling(n, k),
            renaming(k),
        ))
    ) {
        let objects: std::collections::HashSet<_> = truth.iter().flatten().collect();
        let recovered = objects_recovered(&truth, &labels);
        prop_assert!(recovered <= objects.len());
        let renamed: Vec<usize> = labels.iter().map(|&l| rename[l]).collect();
        prop_assert_eq!(objects_recovered(&truth, &renamed), recovered);
        // Labelling by the truth itself recovers every object.
        let perfect: Vec<usize> = truth.iter().map(|t| t.map_or(4, |o| o)).collect();
        prop_assert_eq!(objects_recovered(&truth, &perfect), objects.len());
    }

    #[test]
    fn order_by_cluster_is_a_grouping_permutation(
        (s, labels) in similarity(40).prop_flat_map(|s| { let n = s.rows(); (Just(s), labelling(n, 5)) })
    ) {
        let n = s.rows();
        let order = order_by_cluster(&s, &labels);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        prop_assert_eq!(sorted, (0..n).collect::<Vec<_>>());
        // Clusters are contiguous, with non-increasing means, each in index order.
        let means = cluster_means(&s, &labels, 5);
        let mut seen = Vec::new();
        for w in order.windows(2) {
            let (a, b) = (labels[w[0]], labels[w[1]]);
            if a == b {
                prop_assert!(w[0] < w[1]);
            } else {
                prop_assert!(!seen.contains(&b));
                prop_assert!(means[a] >= means[b]);
                seen.push(a);
            }
        }
        // Permuting and permuting back gives the matrix again.
        let mut inverse = vec![0; n];
        for (new, &old) in order.iter().enumerate() {
            inverse[old] = new;
        }
        let reordered = permute(&s, &order);
        prop_assert_eq!(permute(&reordered, &inverse), s.clone());
        let reordered_labels: Vec<usize> = order.iter().map(|&i| labels[i]).collect();
        for (x, y) in cluster_means(&reordered, &reordered_labels, 5).iter().zip(&means) {
            prop_assert!((x - y).abs() <= 1e-12);
        }
    }

    #[test]
    fn spectral_never_fails_on_valid_matrices(
        (s, k, seed) in similarity(30).prop_flat_map(|s| { let n = s.rows(); (Just(s), 0..=n, any::<u64>()) }),
        solver in prop_oneof![Just(None), Just(Some(Solver::Dense)), Just(Some(Solver::Sparse))],
    ) {
        let n = s.rows();
        let opts = options(k, seed, solver);
        let c = spectral(&s, &opts).unwrap();
        prop_assert_eq!(c.labels.len(), n);
        prop_assert!(c.k >= 1 && c.k <= n);
        prop_assert!(c.labels.iter().all(|&l| l < c.k));
        prop_assert_eq!(c.labels[0], 0);
        prop_assert!(c.inertia.is_finite() && c.inertia >= 0.0);
        prop_assert!(c.eigenvalues.iter().all(|v| v.is_finite() && v.abs() <= 1.0 + 1e-9));
        if k == 0 {
            // Past the first ceiling (10) only when the search grew, and it
            // stops complete or at n eigenvalues.
            prop_assert!(c.k <= 10 || c.eigenvalues.len() > 11);
            prop_assert!(
                !truncated(&c.eigenvalues, c.k) || c.eigenvalues.len() >= n
            );
        }
        prop_assert_eq!(&spectral(&s, &opts).unwrap(), &c);
    }

    /// The affinity built from the dense matrix and from its sparse copy
    /// give the same clustering and eigenpairs, bit for bit, with either
    /// solver (and the one picked by size).
    #[test]
    fn dense_and_sparse_input_cluster_identically(
        (c, k, seed) in several_components(80).prop_flat_map(|c| {
            let n = c.nrows();
            (Just(c), 0..=n.min(6), any::<u64>())
        }),
        solver in prop_oneof![Just(None), Just(Some(Solver::Dense)), Just(Some(Solver::Sparse))],
    ) {
        let dense = NormalisedAffinity::from_dense(c.view()).unwrap();
        let sparse = NormalisedAffinity::new(&sparse_from_dense(c.view())).unwrap();
        prop_assert_eq!(dense.components(), sparse.components());
        let opts = options(k, seed, solver);
        prop_assert_eq!(
            bits(&spectral_affinity(&dense, &opts)),
            bits(&spectral_affinity(&sparse, &opts))
        );
        let solver = solver.unwrap_or_else(|| Solver::for_affinity(&dense));
        let count = c.nrows().min(11);
        let pairs = |affinity| {
            leading_eigenpairs(affinity, count, count.min(4), solver).map(|p| {
                let mut all = p.values.clone();
                (0..p.values.len()).for_each(|j| all.extend_from_slice(p.vector(j)));
                let all: Vec<u64> = all.iter().map(|v| v.to_bits()).collect();
                (p.accurate, all)
            })
        };
        prop_assert_eq!(pairs(&dense), pairs(&sparse));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// `K::Auto`'s second solve, started from its first one's vectors,
    /// gives the labels of a fresh solve (`K::Fixed` with the k found) and
    /// eigenpairs as accurate, on planted blocks like simulation 2's C with
    /// 3 to 6 objects and a background.
    #[test]
    fn auto_reuses_its_first_solve_without_changing_the_labels(
        sizes in prop::collection::vec(60usize..110, 3..=6),
        inter in 0.001f64..0.01,
        seed in any::<u64>(),
    ) {
        let mut intra = vec![0.65; sizes.len()];
        *intra.last_mut().unwrap() = 0.03;
        let c = PlantedBlocks::dense(sizes, intra, inter).sample(seed);
        let affinity = NormalisedAffinity::new(&c).unwrap();
        let auto = spectral_affinity(&affinity, &SpectralOptions::default()).unwrap();
        let fixed = SpectralOptions {
            k: K::Fixed(auto.k),
            ..SpectralOptions::default()
        };
        prop_assert_eq!(&auto.labels, &spectral_affinity(&affinity, &fixed).unwrap().labels);
        let first = leading_eigenpairs(&affinity, 11, 0, Solver::Sparse).unwrap();
        let refined = refine_eigenpairs(&affinity, &first, auto.k, auto.k, Solver::Sparse).unwrap();
        let fresh = leading_eigenpairs(&affinity, auto.k, auto.k, Solver::Sparse).unwrap();
        prop_assert_eq!(refined.accurate, auto.k);
        for (r, f) in refined.values.iter().zip(&fresh.values) {
            prop_assert!((r - f).abs() <= 2.0 * RESIDUAL_TOLERANCE, "{} against {}", r, f);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 16,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x1abe1),
        ..ProptestConfig::default()
    })]

    /// The sparse solver (narrow blocks, eight-lane sums) clusters as the
    /// exact one (faer's full eigendecomposition) on planted blocks like
    /// simulation 2's C, every pair stored or a few partners per entry: the
    /// same k and labels, `K::Fixed` and `K::Auto`, and eigenvalues within
    /// `RESIDUAL_TOLERANCE` for the pairs whose vectors are used (within
    /// `VALUE_TOLERANCE` for `K::Auto`'s others, which only read the gap).
    #[test]
    fn sparse_solver_clusters_as_the_exact_one(
        sizes in prop::collection::vec(40usize..100, 3..=6),
        background: bool,
        inter in 0.001f64..0.01,
        sparse in prop::option::of((12usize..30, 1usize..4)),
        fixed: bool,
        seed in any::<u64>(),
    ) {
        let mut intra = vec![0.65; sizes.len()];
        if background {
            *intra.last_mut().unwrap() = 0.03;
        }
        let k = sizes.len();
        let blocks = PlantedBlocks {
            intra_degree: sparse.map(|(intra, _)| intra),
            inter_degree: sparse.map(|(_, inter)| inter),
            ..PlantedBlocks::dense(sizes, intra, inter)
        };
        let affinity = NormalisedAffinity::new(&blocks.sample(seed)).unwrap();
        let opts = |solver| options(if fixed { k } else { 0 }, seed, Some(solver));
        let exact = spectral_affinity(&affinity, &opts(Solver::Dense)).unwrap();
        let lanczos = spectral_affinity(&affinity, &opts(Solver::Sparse)).unwrap();
        prop_assert_eq!(lanczos.k, exact.k);
        prop_assert_eq!(&lanczos.labels, &exact.labels);
        prop_assert_eq!(lanczos.eigenvalues.len(), exact.eigenvalues.len());
        for (j, (l, e)) in lanczos.eigenvalues.iter().zip(&exact.eigenvalues).enumerate() {
            let tolerance = if j < exact.k { RESIDUAL_TOLERANCE } else { VALUE_TOLERANCE };
            prop_assert!((l - e).abs() <= tolerance, "eigenvalue {}: {} against {}", j, l, e);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 12,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6a9),
        ..ProptestConfig::default()
    })]

    /// Eigenvalues settled only as far as the eigengap reads them
    /// (`gap_eigenvalues`, `K::Auto`'s grown searches) read as the fully
    /// converged ones (`leading_eigenpairs`) on planted blocks with more
    /// clusters than the first ceiling: the same gap, the same truncation
    /// verdict, the values on both sides of the gap within twice
    /// `VALUE_TOLERANCE`, and the later ones, lower bounds, at most the
    /// converged ones.
    /// On a disconnected affinity it converges every value, bit for bit
    /// `leading_eigenpairs`.
    #[test]
    fn settled_eigenvalues_read_as_converged_ones(
        objects in 11usize..24,
        size in 16usize..30,
        inter in 0.002f64..0.01,
        count in prop::sample::select(vec![21usize, 41]),
        seed in any::<u64>(),
    ) {
        let mut sizes = vec![size; objects];
        sizes.push(150);
        let mut intra = vec![0.65; objects];
        intra.push(0.03);
        let affinity = NormalisedAffinity::new(&PlantedBlocks::dense(sizes.clone(), intra.clone(), inter).sample(seed)).unwrap();
        let settled = gap_eigenvalues(&affinity, count, Solver::Sparse, None).unwrap();
        let converged = leading_eigenpairs(&affinity, count, 0, Solver::Sparse).unwrap();
        let k = eigengap(&converged.values);
        prop_assert_eq!(eigengap(&settled.values), k, "{:?} against {:?}", settled.values, converged.values);
        prop_assert_eq!(truncated(&settled.values, k), truncated(&converged.values, k));
        for (s, c) in settled.values.iter().zip(&converged.values).take(k + 1) {
            prop_assert!((s - c).abs() <= 2.0 * VALUE_TOLERANCE, "{} against {}", s, c);
        }
        for (s, c) in settled.values.iter().zip(&converged.values).skip(k + 1) {
            prop_assert!(s <= &(c + VALUE_TOLERANCE), "{} against {}", s, c);
        }
        let apart = NormalisedAffinity::new(&PlantedBlocks::dense(sizes, intra, 0.0).sample(seed)).unwrap();
        prop_assert_eq!(
            gap_eigenvalues(&apart, count, Solver::Sparse, None).unwrap(),
            leading_eigenpairs(&apart, count, 0, Solver::Sparse).unwrap()
        );
    }
}
