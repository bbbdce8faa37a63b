//! End-to-end behaviour of `spectral` on planted-block matrices and edge cases.

use ndarray::Array2;
use sprs::{CsMat, TriMat};
use umwelt_cluster::affinity::{NormalisedAffinity, sparse_from_dense};
use umwelt_cluster::eigen::{VALUE_TOLERANCE, leading_eigenpairs};
use umwelt_cluster::synthetic::PlantedBlocks;
use umwelt_cluster::{
    ClusterError, Clustering, DEFAULT_NEIGHBOURS, K, Solver, SpectralOptions, adjusted_rand_index,
    knn_similarity, objects_recovered, spectral, spectral_affinity,
};

fn options(k: K) -> SpectralOptions {
    SpectralOptions {
        k,
        ..SpectralOptions::default()
    }
}

fn with_solver(k: K, solver: Solver) -> SpectralOptions {
    SpectralOptions {
        k,
        solver: Some(solver),
        ..SpectralOptions::default()
    }
}

/// Similarity matrix from symmetric pairs (both orders added) plus a unit
/// diagonal.
fn matrix(n: usize, pairs: &[(usize, usize, f64)]) -> CsMat<f64> {
    let mut t = TriMat::new((n, n));
    for i in 0..n {
        t.add_triplet(i, i, 1.0);
    }
    for &(i, j, v) in pairs {
        t.add_triplet(i, j, v);
        t.add_triplet(j, i, v);
    }
    t.to_csr()
}

fn sane(c: &Clustering, n: usize) {
    assert_eq!(c.labels.len(), n);
    assert!(c.labels.iter().all(|&l| l < c.k));
    assert!(
        (0..c.k).all(|l| c.labels.contains(&l)),
        "every label is used"
    );
    assert!(c.inertia.is_finite());
    assert!(c.eigenvalues.iter().all(|v| v.is_finite()));
    assert!(c.eigenvalues.windows(2).all(|w| w[0] >= w[1]));
}

/// Simulation 2's C: three objects of ~90 entries (intra ~0.65), a background
/// (intra ~0.03), off-block noise up to 0.01.
fn sim2_like() -> PlantedBlocks {
    PlantedBlocks::dense(vec![90, 85, 95, 90], vec![0.65, 0.65, 0.65, 0.03], 0.005)
}

#[test]
fn sim2_like_auto_picks_four_and_recovers_everything() {
    let blocks = sim2_like();
    let truth: Vec<Option<usize>> = blocks
        .labels()
        .iter()
        .map(|&b| (b < 3).then_some(b))
        .collect();
    for seed in 0..5 {
        let c = spectral(&blocks.sample(seed), &SpectralOptions::default()).unwrap();
        sane(&c, blocks.n());
        assert_eq!(c.k, 4, "seed {seed}: eigenvalues {:?}", c.eigenvalues);
        assert_eq!(c.solver, Solver::Sparse); // n = 360 > DENSE_MAX_N
        assert_eq!(c.eigenvalues.len(), 11);
        assert_eq!(c.eigenvalues[0], 1.0);
        assert_eq!(adjusted_rand_index(&c.labels, &blocks.labels()), 1.0);
        assert_eq!(objects_recovered(&truth, &c.labels), 3);
    }
}

#[test]
fn sim2_like_with_stronger_noise_is_recovered_with_k_given() {
    // Off-block mean 0.01: the background's eigenvalue (~0.48) lies halfway
    // between the objects' (~0.94) and the noise (~0.05), so the largest
    // eigengap is ambiguous there; with k given the blocks are exact.
    let blocks = PlantedBlocks::dense(vec![90; 4], vec![0.65, 0.65, 0.65, 0.03], 0.01);
    let c = spectral(&blocks.sample(3), &options(K::Fixed(4))).unwrap();
    sane(&c, 360);
    assert_eq!(c.k, 4);
    assert_eq!(c.eigenvalues.len(), 4);
    assert!(
        (0.4..0.6).contains(&c.eigenvalues[3]),
        "{:?}",
        c.eigenvalues
    );
    assert_eq!(adjusted_rand_index(&c.labels, &blocks.labels()), 1.0);
}

#[test]
fn sim1_like_auto_picks_two() {
    // The object (7 entries, C ~ 1) and a static or a changing background.
    for background in [0.8, 0.05] {
        let blocks = PlantedBlocks::dense(vec![7, 20], vec![0.98, background], 0.01);
        for seed in 0..5 {
            let c = spectral(&blocks.sample(seed), &SpectralOptions::default()).unwrap();
            sane(&c, 27);
            assert_eq!(
                c.k, 2,
                "background {background}, seed {seed}: {:?}",
                c.eigenvalues
            );
            assert_eq!(c.labels, blocks.labels());
        }
    }
}

#[test]
fn noisy_blocks_of_unequal_sizes_are_recovered_exactly() {
    let blocks = PlantedBlocks::dense(
        vec![12, 45, 30, 60, 20],
        vec![0.9, 0.5, 0.7, 0.35, 0.8],
        0.02,
    );
    for seed in 0..3 {
        let s = blocks.sample(seed);
        for k in [K::Fixed(5), K::Auto] {
            let c = spectral(&s, &options(k)).unwrap();
            sane(&c, blocks.n());
            assert_eq!(c.k, 5);
            assert_eq!(adjusted_rand_index(&c.labels, &blocks.labels()), 1.0);
        }
    }
}

#[test]
fn isolated_entries_are_handled_deterministically() {
    // Two blocks {0..5}, {5..10} and isolated entries 10, 11, 12.
    let mut pairs = Vec::new();
    for b in 0..2 {
        for i in 0..5 {
            for j in i + 1..5 {
                pairs.push((5 * b + i, 5 * b + j, 0.5 + 0.05 * ((i + j) % 3) as f64));
            }
        }
    }
    pairs.push((4, 5, 0.01));
    let s = matrix(13, &pairs);
    for k in [K::Fixed(2), K::Fixed(3), K::Fixed(5), K::Auto] {
        for solver in [Solver::Dense, Solver::Sparse] {
            let a = spectral(&s, &with_solver(k, solver)).unwrap();
            let b = spectral(&s, &with_solver(k, solver)).unwrap();
            sane(&a, 13);
            assert_eq!(a, b);
            // The blocks are separated whatever happens to the isolated entries.
            let truth: Vec<usize> = (0..10).map(|i| i / 5).collect();
            assert_eq!(
                adjusted_rand_index(&a.labels[..10], &truth),
                1.0,
                "{k:?} {solver:?}"
            );
        }
    }
    // Auto: two clusters; the isolated entries (zero rows) join the cluster
    // whose centre is nearest the origin.
    let auto = spectral(&s, &SpectralOptions::default()).unwrap();
    assert_eq!(auto.k, 2);
    // Five clusters with only two positive eigenvalues: the isolated entries'
    // eigenvectors are used, and every isolated entry gets a cluster of its own.
    let five = spectral(&s, &options(K::Fixed(5))).unwrap();
    assert_eq!(five.k, 5);
    assert_eq!(&five.labels[10..], &[2, 3, 4]);
}

#[test]
fn a_matrix_with_no_links_at_all() {
    // Only a diagonal: every entry is isolated, every eigenvalue 0.
    let s = matrix(6, &[]);
    let auto = spectral(&s, &SpectralOptions::default()).unwrap();
    sane(&auto, 6);
    assert_eq!(auto.k, 1);
    assert_eq!(auto.eigenvalues, vec![0.0; 6]);
    let three = spectral(&s, &options(K::Fixed(3))).unwrap();
    sane(&three, 6);
    assert_eq!(three.k, 3);
    assert_eq!(
        spectral(&s, &options(K::Fixed(6))).unwrap().labels,
        vec![0, 1, 2, 3, 4, 5]
    );
    // A single entry.
    let one = spectral(&matrix(1, &[]), &SpectralOptions::default()).unwrap();
    assert_eq!((one.k, one.labels), (1, vec![0]));
}

#[test]
fn disconnected_components_each_land_in_a_cluster() {
    // Three blocks with no similarity at all between them.
    let blocks = PlantedBlocks {
        inter: 0.0,
        ..PlantedBlocks::dense(vec![30, 50, 40], vec![0.6, 0.4, 0.8], 0.0)
    };
    let s = blocks.sample(5);
    let affinity = NormalisedAffinity::new(&s).unwrap();
    assert_eq!(affinity.components().len(), 3);
    for solver in [Solver::Dense, Solver::Sparse] {
        let c = spectral(&s, &with_solver(K::Auto, solver)).unwrap();
        sane(&c, 120);
        assert_eq!(&c.eigenvalues[..3], &[1.0, 1.0, 1.0]);
        assert!(c.eigenvalues[3] < 0.5);
        assert_eq!(c.k, 3);
        assert_eq!(c.labels, blocks.labels());
        assert_eq!(c.solver, solver);
    }
    // Fewer clusters than components: whole components are merged, never split.
    let two = spectral(&s, &options(K::Fixed(2))).unwrap();
    let labels = blocks.labels();
    for i in 0..120 {
        for j in 0..120 {
            if labels[i] == labels[j] {
                assert_eq!(two.labels[i], two.labels[j]);
            }
        }
    }
}

#[test]
fn bad_k_and_options_are_errors() {
    let s = sim2_like().sample(0);
    assert_eq!(
        spectral(&s, &options(K::Fixed(0))).unwrap_err(),
        ClusterError::KZero
    );
    assert_eq!(
        spectral(&s, &options(K::Fixed(361))).unwrap_err(),
        ClusterError::KTooLarge { k: 361, n: 360 }
    );
    assert!(spectral(&s, &options(K::Fixed(360))).is_ok());
    let no_max = SpectralOptions {
        max_k: 0,
        ..SpectralOptions::default()
    };
    assert_eq!(spectral(&s, &no_max).unwrap_err(), ClusterError::MaxKZero);
    let no_runs = SpectralOptions {
        restarts: 0,
        ..SpectralOptions::default()
    };
    assert_eq!(
        spectral(&s, &no_runs).unwrap_err(),
        ClusterError::NoRestarts
    );
    let k_too_large = spectral(&matrix(3, &[]), &options(K::Fixed(4))).unwrap_err();
    assert_eq!(
        k_too_large.to_string(),
        "k = 4 is larger than the number of entries (3)"
    );
}

#[test]
fn bad_matrices_are_errors_not_panics() {
    let mut t = TriMat::new((3, 3));
    t.add_triplet(0, 1, 0.5);
    let one_sided: CsMat<f64> = t.to_csr();
    assert!(matches!(
        spectral(&one_sided, &SpectralOptions::default()),
        Err(ClusterError::NotSymmetric { row: 0, col: 1, .. })
    ));
    let rectangular: CsMat<f64> = CsMat::zero((3, 4));
    assert_eq!(
        spectral(&rectangular, &SpectralOptions::default()).unwrap_err(),
        ClusterError::NotSquare { rows: 3, cols: 4 }
    );
    let empty: CsMat<f64> = CsMat::zero((0, 0));
    assert_eq!(
        spectral(&empty, &SpectralOptions::default()).unwrap_err(),
        ClusterError::Empty
    );
    let negative = matrix(2, &[(0, 1, -1.0)]);
    assert!(matches!(
        spectral(&negative, &SpectralOptions::default()),
        Err(ClusterError::Negative { .. })
    ));
    let nan = matrix(2, &[(0, 1, f64::NAN)]);
    assert!(matches!(
        spectral(&nan, &SpectralOptions::default()),
        Err(ClusterError::NonFinite { .. })
    ));
}

#[test]
fn csc_and_csr_give_the_same_clustering() {
    let s = sim2_like().sample(2);
    let opts = SpectralOptions::default();
    assert_eq!(
        spectral(&s, &opts).unwrap(),
        spectral(&s.to_csc(), &opts).unwrap()
    );
}

#[test]
fn same_seed_same_result_whatever_the_threads() {
    let blocks = PlantedBlocks {
        jitter: 1.0,
        ..PlantedBlocks::dense(vec![40, 40, 40], vec![0.3, 0.25, 0.2], 0.1)
    };
    let s = blocks.sample(11);
    let run = |threads: usize, opts: SpectralOptions| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| spectral(&s, &opts).unwrap())
    };
    for solver in [Solver::Dense, Solver::Sparse] {
        let opts = SpectralOptions {
            seed: 99,
            ..with_solver(K::Fixed(3), solver)
        };
        let one = run(1, opts);
        assert_eq!(one, run(2, opts));
        assert_eq!(one, spectral(&s, &opts).unwrap());
        assert_eq!(one.labels[0], 0, "labels are numbered by first appearance");
    }
}

#[test]
fn dense_and_sparse_input_give_identical_clusterings() {
    // Interleaved: two dense blocks (170 and 120 entries, every pair), a
    // path of 70 entries (138 of its 4900 pairs: solved as CSR), and five
    // isolated entries.
    let n = 365;
    let mut group = vec![0; n];
    for (i, g) in group.iter_mut().enumerate() {
        *g = match i % 73 {
            0..=33 => 0,
            34..=57 => 1,
            58..=71 => 2,
            _ => 3,
        };
    }
    let blocks = PlantedBlocks::dense(vec![n], vec![0.5], 0.0)
        .sample(3)
        .to_dense();
    let path: Vec<usize> = (0..n).filter(|&i| group[i] == 2).collect();
    let mut c = Array2::from_shape_fn((n, n), |(i, j)| {
        if i == j {
            1.0
        } else if group[i] == group[j] && group[i] < 2 {
            blocks[(i, j)]
        } else {
            0.0
        }
    });
    for w in path.windows(2) {
        c[(w[0], w[1])] = blocks[(w[0], w[1])];
        c[(w[1], w[0])] = blocks[(w[0], w[1])];
    }
    let dense = NormalisedAffinity::from_dense(c.view()).unwrap();
    let sparse = NormalisedAffinity::new(&sparse_from_dense(c.view())).unwrap();
    let sizes: Vec<usize> = dense.components().iter().map(Vec::len).collect();
    assert_eq!(&sizes[..3], &[170, 120, 70]);
    assert_eq!(sizes.len(), 3 + 5);
    assert_eq!(dense.components(), sparse.components());
    let bits = |c: &Clustering| {
        let values: Vec<u64> = c.eigenvalues.iter().map(|v| v.to_bits()).collect();
        (c.labels.clone(), c.k, values, c.inertia.to_bits(), c.solver)
    };
    for solver in [None, Some(Solver::Dense), Some(Solver::Sparse)] {
        for k in [K::Auto, K::Fixed(3), K::Fixed(6)] {
            let opts = SpectralOptions {
                k,
                solver,
                ..SpectralOptions::default()
            };
            let a = spectral_affinity(&dense, &opts).unwrap();
            assert_eq!(bits(&a), bits(&spectral_affinity(&sparse, &opts).unwrap()));
            assert_eq!(a.solver, solver.unwrap_or(Solver::Sparse));
        }
    }
}

#[test]
fn dense_and_sparse_agree_on_two_thousand_entries() {
    let blocks = PlantedBlocks {
        intra_degree: Some(60),
        inter_degree: Some(6),
        ..PlantedBlocks::dense(vec![520, 480, 500, 500], vec![0.65, 0.65, 0.65, 0.03], 0.01)
    };
    let s = blocks.sample(8);
    let affinity = NormalisedAffinity::new(&s).unwrap();
    assert_eq!(Solver::for_affinity(&affinity), Solver::Sparse);
    let dense = leading_eigenpairs(&affinity, 11, 4, Solver::Dense).unwrap();
    let sparse = leading_eigenpairs(&affinity, 11, 4, Solver::Sparse).unwrap();
    assert!(sparse.accurate >= 4);
    assert_eq!(dense.accurate, 11);
    for j in 0..11 {
        let tolerance = if j < 4 { 1e-9 } else { VALUE_TOLERANCE };
        assert!(
            (dense.values[j] - sparse.values[j]).abs() <= tolerance,
            "eigenvalue {j}: {} vs {}",
            dense.values[j],
            sparse.values[j]
        );
    }
    for j in 0..4 {
        let dot: f64 = dense
            .vector(j)
            .iter()
            .zip(sparse.vector(j))
            .map(|(a, b)| a * b)
            .sum();
        assert!((dot - 1.0).abs() < 1e-6, "eigenvector {j}: dot {dot}");
    }
    let by_dense = spectral(&s, &with_solver(K::Fixed(4), Solver::Dense)).unwrap();
    let by_sparse = spectral(&s, &with_solver(K::Fixed(4), Solver::Sparse)).unwrap();
    assert_eq!(by_dense.labels, by_sparse.labels);
    assert_eq!(
        adjusted_rand_index(&by_sparse.labels, &blocks.labels()),
        1.0
    );
    let auto = spectral(&s, &SpectralOptions::default()).unwrap();
    assert_eq!((auto.k, auto.solver), (4, Solver::Sparse));
    assert_eq!(auto.labels, by_sparse.labels);
}

#[test]
fn sparse_solver_finds_repeated_eigenvalues() {
    // Three identical cliques joined by identical weak links: λ2 = λ3 exactly.
    let mut pairs = Vec::new();
    for i in 0..120 {
        for j in i + 1..120 {
            pairs.push((i, j, if i / 40 == j / 40 { 1.0 } else { 0.01 }));
        }
    }
    let s = matrix(120, &pairs);
    let affinity = NormalisedAffinity::new(&s).unwrap();
    let dense = leading_eigenpairs(&affinity, 6, 6, Solver::Dense).unwrap();
    let sparse = leading_eigenpairs(&affinity, 6, 6, Solver::Sparse).unwrap();
    assert!((dense.values[1] - dense.values[2]).abs() < 1e-12);
    for (d, s) in dense.values.iter().zip(&sparse.values) {
        assert!(
            (d - s).abs() < 1e-9,
            "{:?} vs {:?}",
            dense.values,
            sparse.values
        );
    }
    let c = spectral(&s, &with_solver(K::Auto, Solver::Sparse)).unwrap();
    assert_eq!(c.k, 3);
    let truth: Vec<usize> = (0..120).map(|i| i / 40).collect();
    assert_eq!(c.labels, truth);
}

/// Thirteen and twenty-four clusters (objects and a background) lie beyond
/// the first ceiling of the eigengap search (10): the search grows its
/// ceiling by half (10, 15, 23, 35) until the largest gap falls below it,
/// and finds them.
#[test]
fn auto_k_finds_more_clusters_than_its_first_ceiling() {
    for objects in [12, 23] {
        let mut sizes = vec![40; objects];
        sizes.push(200);
        let mut intra = vec![0.65; objects];
        intra.push(0.03);
        let blocks = PlantedBlocks::dense(sizes, intra, 0.005);
        let truth: Vec<Option<usize>> = blocks
            .labels()
            .iter()
            .map(|&b| (b < objects).then_some(b))
            .collect();
        // The ceilings searched: 10, then grown by half while the gap is at
        // the ceiling's reach: 15 for 13 clusters, 23 and then 35 for 24.
        let searched = if objects < 20 { 16 } else { 36 };
        for seed in 0..3 {
            let c = spectral(&blocks.sample(seed), &SpectralOptions::default()).unwrap();
            sane(&c, blocks.n());
            assert_eq!(
                c.k,
                objects + 1,
                "seed {seed}: eigenvalues {:?}",
                c.eigenvalues
            );
            assert_eq!(c.eigenvalues.len(), searched, "seed {seed}");
            assert_eq!(adjusted_rand_index(&c.labels, &blocks.labels()), 1.0);
            assert_eq!(objects_recovered(&truth, &c.labels), objects);
        }
        // With the ceiling given above k, the same k from one search.
        let options = SpectralOptions {
            max_k: 30,
            ..SpectralOptions::default()
        };
        let c = spectral(&blocks.sample(0), &options).unwrap();
        assert_eq!((c.k, c.eigenvalues.len()), (objects + 1, 31));
    }
}

/// The k-nearest-neighbour similarity of a planted C, read row by row, is
/// the same matrix on any number of threads, and clusters as the dense C
/// does, with k given and by the eigengap, also beyond the first ceiling.
#[test]
fn knn_similarity_clusters_as_the_dense_matrix_whatever_the_threads() {
    let mut sizes = vec![40; 12];
    sizes.push(200);
    let mut intra = vec![0.65; 12];
    intra.push(0.03);
    let many = PlantedBlocks::dense(sizes, intra, 0.005);
    for blocks in [sim2_like(), many] {
        let c = blocks.sample(5).to_dense();
        let n = c.nrows();
        let knn = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    knn_similarity(n, DEFAULT_NEIGHBOURS, |i, out| {
                        out.iter_mut().zip(c.row(i)).for_each(|(o, &v)| *o = v);
                    })
                    .unwrap()
                })
        };
        let one = knn(1);
        for threads in [2, 3, 4] {
            let other = knn(threads);
            assert_eq!(one, other, "{threads} threads");
            let bits = |m: &CsMat<f64>| m.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&one), bits(&other));
        }
        assert!(
            one.nnz() < n * n / 4,
            "{} of {} pairs kept",
            one.nnz(),
            n * n
        );
        let sparse = NormalisedAffinity::new(&one).unwrap();
        let dense = NormalisedAffinity::from_dense(c.view()).unwrap();
        let k = blocks.sizes.len();
        for k in [K::Fixed(k), K::Auto] {
            let (d, s) = (
                spectral_affinity(&dense, &options(k)).unwrap(),
                spectral_affinity(&sparse, &options(k)).unwrap(),
            );
            assert_eq!(s.labels, d.labels, "{k:?}");
            assert_eq!(s.labels, blocks.labels(), "{k:?}");
        }
    }
}
