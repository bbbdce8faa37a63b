//! Count matrices: in how many scenes each transition was valid.
//!
//! [`Counts`] is a dense `n × n` matrix of `u32` with the number of scenes it
//! covers; counts of the same memory merge by addition, exactly, in any order,
//! and `C = counts / scenes`. Dense is the right representation: the first
//! scene validates every transition, so C has no zero entry by construction,
//! and `n` is a few hundred for the paper's worlds. The clustering crate takes
//! C as a sprs matrix, built from it by the caller.
//!
//! [`Tally`] accumulates per-scene [`Validity`] bit matrices into counts with
//! bit-sliced ("vertical") counters: bit `k` of 64 counts lives in one word of
//! bit plane `k`, so adding a scene costs one word operation per plane per 64
//! transitions instead of one addition per valid transition, and only for the
//! non-zero words of the validity's non-empty rows (in sim2, about 2.4 of 6
//! words in each of about 90 of 327 rows).
//!
//! ```
//! use umwelt_explore::{Counts, Tally, Validity};
//! let mut v = Validity::new(3);
//! v.set(0, 1);
//! v.set(2, 2);
//! let mut tally = Tally::new(3, 10);
//! tally.add(&v);
//! tally.add(&v);
//! let counts = tally.counts();
//! assert_eq!(counts.scenes(), 2);
//! assert_eq!(counts.valid()[[0, 1]], 2);
//! assert_eq!(counts.valid()[[1, 0]], 0);
//! let mut total = Counts::zeros(3);
//! total.merge(&counts);
//! total.merge(&counts);
//! assert_eq!(total.probability()[[2, 2]], 1.0);
//! ```

use ndarray::Array2;

use crate::{Validity, ones};

/// Scenes in which each transition was valid, over a number of scenes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Counts {
    scenes: u32,
    valid: Array2<u32>,
}

impl Counts {
    /// No scene for an `n`-entry memory.
    pub fn zeros(n: usize) -> Self {
        Self {
            scenes: 0,
            valid: Array2::zeros((n, n)),
        }
    }

    /// Counts over `scenes` scenes (`valid[[i, j]] ≤ scenes`).
    pub fn from_parts(scenes: u32, valid: Array2<u32>) -> Self {
        debug_assert!(valid.iter().all(|&c| c <= scenes));
        Self { scenes, valid }
    }

    /// Number of scenes counted.
    pub fn scenes(&self) -> u32 {
        self.scenes
    }

    /// `valid[[i, j]]`: scenes in which `(i, j)` was valid.
    pub fn valid(&self) -> &Array2<u32> {
        &self.valid
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.valid.nrows()
    }

    /// Whether the memory is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds one scene's validity.
    pub fn add(&mut self, validity: &Validity) {
        for (i, mut row) in self.valid.rows_mut().into_iter().enumerate() {
            for (j, count) in row.iter_mut().enumerate() {
                *count += u32::from(validity.get(i, j));
            }
        }
        self.scenes += 1;
    }

    /// Adds counts of the same memory over other scenes.
    pub fn merge(&mut self, other: &Counts) {
        assert_eq!(self.len(), other.len(), "counts of different memories");
        self.valid += &other.valid;
        self.scenes += other.scenes;
    }

    /// `C = counts / scenes` (zeros before any scene).
    pub fn probability(&self) -> Array2<f64> {
        let scenes = f64::from(self.scenes.max(1));
        self.valid.mapv(|c| f64::from(c) / scenes)
    }
}

/// Bit-sliced counters for up to `2^planes − 1` scenes of an `n`-entry memory.
#[derive(Clone, Debug)]
pub struct Tally {
    n: usize,
    words: usize,
    planes: usize,
    scenes: u32,
    /// `[row][word][plane]`: the planes of one word of counters are adjacent.
    bits: Vec<u64>,
}

impl Tally {
    /// Counters for an `n`-entry memory and at most `capacity` scenes.
    pub fn new(n: usize, capacity: u32) -> Self {
        let words = n.div_ceil(64);
        let planes = (u32::BITS - capacity.leading_zeros()).max(1) as usize;
        Self {
            n,
            words,
            planes,
            scenes: 0,
            bits: vec![0; n * words * planes],
        }
    }

    /// Number of scenes added.
    pub fn scenes(&self) -> u32 {
        self.scenes
    }

    /// Adds one scene: every valid transition's counter goes up by one.
    ///
    /// Only the validity's non-empty rows are visited, and only their non-zero
    /// words; each of those is added through every plane, without a branch per
    /// plane (in sim2, a branch on where the carry dies costs more than
    /// finishing the ripple).
    ///
    /// # Panics
    /// If more scenes are added than the capacity given to [`Tally::new`].
    pub fn add(&mut self, validity: &Validity) {
        assert!(
            u64::from(self.scenes) < (1u64 << self.planes) - 1,
            "tally capacity exceeded"
        );
        debug_assert_eq!(validity.len(), self.n);
        let stride = self.words * self.planes;
        for &i in validity.nonempty_rows() {
            let i = i as usize;
            let counters = &mut self.bits[i * stride..(i + 1) * stride];
            for (&valid, planes) in validity
                .row(i)
                .iter()
                .zip(counters.chunks_exact_mut(self.planes))
            {
                if valid == 0 {
                    continue;
                }
                let mut carry = valid;
                for plane in planes {
                    let next = *plane & carry;
                    *plane ^= carry;
                    carry = next;
                }
            }
        }
        self.scenes += 1;
    }

    /// The counts accumulated so far.
    pub fn counts(&self) -> Counts {
        let mut valid = Array2::zeros((self.n, self.n));
        let stride = self.words * self.planes;
        for (i, mut row) in valid.rows_mut().into_iter().enumerate() {
            let row = row.as_slice_mut().expect("standard layout");
            let counters = &self.bits[i * stride..(i + 1) * stride];
            for (w, planes) in counters.chunks_exact(self.planes).enumerate() {
                for (k, &plane) in planes.iter().enumerate() {
                    for b in ones(plane) {
                        row[w * 64 + b] += 1 << k;
                    }
                }
            }
        }
        Counts::from_parts(self.scenes, valid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tally_counts_like_plain_addition() {
        let n = 130;
        let mut tally = Tally::new(n, 300);
        let mut plain = Counts::zeros(n);
        let mut v = Validity::new(n);
        for scene in 0..300u64 {
            v.clear();
            for i in 0..n {
                for j in 0..n {
                    let h = umwelt_world::mix(scene * 1_000_003 + (i * n + j) as u64);
                    if h.is_multiple_of(1 + (i as u64 % 7)) {
                        v.set(i, j);
                    }
                }
            }
            tally.add(&v);
            plain.add(&v);
        }
        assert_eq!(tally.counts(), plain);
        assert!(plain.valid().iter().any(|&c| c == 300));
    }

    #[test]
    #[should_panic(expected = "capacity")]
    fn tally_refuses_more_scenes_than_its_capacity() {
        let mut tally = Tally::new(2, 3);
        let v = Validity::new(2);
        for _ in 0..4 {
            tally.add(&v);
        }
    }
}
