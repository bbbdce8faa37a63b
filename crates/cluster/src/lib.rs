//! # umwelt-cluster
//!
//! Spectral clustering of similarity matrices, as used by Laflaquière &
//! Hemion (ICDL 2015) to find objects in the matrix C of transition
//! probabilities — but this crate knows nothing of worlds: it takes any
//! sparse, symmetric, non-negative similarity matrix (`sprs::CsMat<f64>`), or a
//! dense one (`ndarray`), whose affinity [`affinity::NormalisedAffinity::from_dense`]
//! builds without a sparse copy for [`spectral_affinity`].
//!
//! * [`spectral()`]: Ng, Jordan & Weiss (2002) — normalised affinity
//!   ([`affinity`]), leading eigenvectors ([`eigen`]: dense faer or sparse
//!   block Lanczos, chosen by size, per connected component), unit rows,
//!   k-means++ ([`kmeans`]); `k` given or by the largest eigengap
//!   ([`eigengap`]). Invalid input is an error ([`ClusterError`]), never a
//!   panic; the result is deterministic for a seed, whatever the number of
//!   threads, with labels numbered by first appearance.
//! * [`order_by_cluster`] and [`permute`]: the reordered matrix, clusters as
//!   squares on the diagonal.
//! * Metrics against a ground truth: [`adjusted_rand_index`],
//!   [`objects_recovered`], [`cluster_means`].
//! * [`synthetic`]: planted-block matrices for tests and benchmarks.
//!
//! ```
//! use umwelt_cluster::synthetic::PlantedBlocks;
//! use umwelt_cluster::{adjusted_rand_index, order_by_cluster, permute, spectral, SpectralOptions};
//! // Three objects and a weak background, like simulation 2's C.
//! let blocks = PlantedBlocks::dense(vec![30, 25, 20, 40], vec![0.65, 0.65, 0.65, 0.03], 0.005);
//! let c = blocks.sample(42);
//! let clustering = spectral(&c, &SpectralOptions::default()).unwrap();
//! assert_eq!(clustering.k, 4);
//! assert_eq!(adjusted_rand_index(&clustering.labels, &blocks.labels()), 1.0);
//! // Reordered, the objects come first as squares of high values, the
//! // background last.
//! let reordered = permute(&c, &order_by_cluster(&c, &clustering.labels));
//! assert!(*reordered.get(0, 1).unwrap() > 0.3);
//! assert!(*reordered.get(114, 113).unwrap() < 0.05);
//! ```

pub mod affinity;
pub mod eigen;
mod error;
pub mod kmeans;
pub mod metrics;
pub mod reorder;
pub mod spectral;
pub mod synthetic;

pub use affinity::{DEFAULT_NEIGHBOURS, knn_ranked, knn_similarity};
pub use eigen::Solver;
pub use error::ClusterError;
pub use metrics::{adjusted_rand_index, cluster_means, objects_recovered};
pub use reorder::{order_by_cluster, order_by_means, permute};
pub use spectral::{Clustering, K, SpectralOptions, eigengap, spectral, spectral_affinity};
