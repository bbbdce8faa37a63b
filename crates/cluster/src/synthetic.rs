//! Synthetic similarity matrices with planted blocks, for tests, benchmarks
//! and examples: entries are laid out block after block, a pair inside block
//! `b` has a similarity around `intra[b]`, a pair across blocks is uniform
//! noise of mean `inter`, and the diagonal is 1 (as in the paper's C).
//!
//! ```
//! use umwelt_cluster::synthetic::PlantedBlocks;
//! // Like simulation 2: three objects, a weak background, noise up to 0.01.
//! let blocks = PlantedBlocks::dense(vec![90; 4], vec![0.65, 0.65, 0.65, 0.03], 0.005);
//! let c = blocks.sample(7);
//! assert_eq!(c.shape(), (360, 360));
//! assert_eq!(c.nnz(), 360 * 360);
//! assert_eq!(blocks.labels()[100], 1);
//! ```

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use sprs::{CsMat, TriMat};

/// A planted-block similarity model.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantedBlocks {
    /// Size of each block.
    pub sizes: Vec<usize>,
    /// Mean similarity of a pair inside each block.
    pub intra: Vec<f64>,
    /// Mean similarity of a pair across blocks: uniform in `[0, 2 inter]`.
    pub inter: f64,
    /// A pair inside block `b` is uniform in
    /// `[intra[b] (1 − jitter), intra[b] (1 + jitter)]` (`0 <= jitter <= 1`).
    pub jitter: f64,
    /// `None`: every pair inside a block has a value; `Some(d)`: each entry
    /// draws `d` partners in its block, uniformly with replacement.
    pub intra_degree: Option<usize>,
    /// `None`: every pair across blocks has a value; `Some(d)`: each entry
    /// draws `d` partners outside its block, uniformly with replacement.
    pub inter_degree: Option<usize>,
}

impl PlantedBlocks {
    /// Every pair has a value (like the paper's C); jitter 0.5.
    pub fn dense(sizes: Vec<usize>, intra: Vec<f64>, inter: f64) -> Self {
        Self {
            sizes,
            intra,
            inter,
            jitter: 0.5,
            intra_degree: None,
            inter_degree: None,
        }
    }

    /// Number of entries.
    pub fn n(&self) -> usize {
        self.sizes.iter().sum()
    }

    /// The block of every entry.
    pub fn labels(&self) -> Vec<usize> {
        self.sizes
            .iter()
            .enumerate()
            .flat_map(|(b, &size)| std::iter::repeat_n(b, size))
            .collect()
    }

    /// A symmetric CSR sample drawn from a stream seeded by `seed`. A pair
    /// drawn twice (sparse degrees) keeps its first value.
    ///
    /// # Panics
    /// If `intra` and `sizes` differ in length, or `jitter` is outside
    /// `[0, 1]`.
    pub fn sample(&self, seed: u64) -> CsMat<f64> {
        assert_eq!(
            self.intra.len(),
            self.sizes.len(),
            "one intra mean per block"
        );
        assert!(
            (0.0..=1.0).contains(&self.jitter),
            "jitter must lie in [0, 1]"
        );
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let n = self.n();
        let labels = self.labels();
        let mut starts = Vec::with_capacity(self.sizes.len());
        let mut start = 0;
        for &size in &self.sizes {
            starts.push(start);
            start += size;
        }
        // Pairs (i < j) in the order drawn.
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        for (i, &b) in labels.iter().enumerate() {
            let (lo, size) = (starts[b], self.sizes[b]);
            match self.intra_degree {
                None => pairs.extend((i + 1..lo + size).map(|j| (i, j))),
                Some(d) if size > 1 => {
                    for _ in 0..d {
                        // A partner in the block other than i.
                        let mut j = lo + rng.random_range(0..size - 1);
                        if j >= i {
                            j += 1;
                        }
                        pairs.push((i.min(j), i.max(j)));
                    }
                }
                Some(_) => {}
            }
            match self.inter_degree {
                None => pairs.extend(((lo + size).max(i + 1)..n).map(|j| (i, j))),
                Some(d) if size < n => {
                    for _ in 0..d {
                        // A partner outside [lo, lo + size).
                        let mut j = rng.random_range(0..n - size);
                        if j >= lo {
                            j += size;
                        }
                        pairs.push((i.min(j), i.max(j)));
                    }
                }
                Some(_) => {}
            }
        }
        let mut values: Vec<((usize, usize), f64)> = pairs
            .into_iter()
            .map(|(i, j)| {
                let u: f64 = rng.random();
                let value = if labels[i] == labels[j] {
                    self.intra[labels[i]] * (1.0 + self.jitter * (2.0 * u - 1.0))
                } else {
                    2.0 * self.inter * u
                };
                ((i, j), value)
            })
            .collect();
        // A stable sort keeps the first draw of a repeated pair first.
        values.sort_by_key(|&(pair, _)| pair);
        values.dedup_by_key(|&mut (pair, _)| pair);
        let mut t = TriMat::with_capacity((n, n), 2 * values.len() + n);
        for i in 0..n {
            t.add_triplet(i, i, 1.0);
        }
        for ((i, j), v) in values {
            t.add_triplet(i, j, v);
            t.add_triplet(j, i, v);
        }
        t.to_csr()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_sample_has_planted_means() {
        let blocks = PlantedBlocks::dense(vec![40, 60], vec![0.8, 0.2], 0.05);
        let c = blocks.sample(1);
        assert_eq!(c, blocks.sample(1));
        assert_ne!(c, blocks.sample(2));
        let means = crate::cluster_means(&c, &blocks.labels(), 2);
        assert!((means[0] - 0.8).abs() < 0.02 && (means[1] - 0.2).abs() < 0.01);
        assert_eq!(c.get(3, 3), Some(&1.0));
        for (&v, (i, j)) in c.iter() {
            assert_eq!(c.get(j, i), Some(&v));
            if blocks.labels()[i] != blocks.labels()[j] {
                assert!((0.0..=0.1).contains(&v));
            }
        }
    }

    #[test]
    fn sparse_sample_respects_degrees() {
        let blocks = PlantedBlocks {
            intra_degree: Some(5),
            inter_degree: Some(2),
            ..PlantedBlocks::dense(vec![100, 100, 1], vec![0.5, 0.5, 0.5], 0.01)
        };
        let c = blocks.sample(3);
        let labels = blocks.labels();
        // At most 5 + 2 drawn per entry, plus those drawn by others, plus the diagonal.
        assert!(c.nnz() <= 201 + 2 * 201 * 7);
        let intra = c
            .iter()
            .filter(|&(_, (i, j))| i != j && labels[i] == labels[j])
            .count();
        assert!(intra > 2 * 200 * 4, "{intra}");
        assert_eq!(c.get(200, 200), Some(&1.0));
        assert_eq!(
            c.iter()
                .filter(|&(_, (i, j))| i != j && labels[i] == labels[j] && i == 200)
                .count(),
            0
        );
    }
}
