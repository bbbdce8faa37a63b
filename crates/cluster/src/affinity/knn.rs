//! A sparse k-nearest-neighbour similarity, for matrices too large to hold
//! densely (a 300² world's C has 12 857² pairs, 1.3 GB as `f64`).
//!
//! [`knn_similarity`] reads the similarity one row at a time from a closure
//! and keeps, for every entry `i`, its `neighbours` most similar entries
//! `N(i)`: the positive off-diagonal values of the row, largest first. C's
//! values are counts over scenes, so **ties** are everywhere: they are broken
//! by a fixed pseudo-random key of the pair `{i, j}` (then by column), which
//! spreads a flat row's neighbours over the whole matrix as the dense
//! affinity does, rather than gathering them in the first columns (measured:
//! ties by column index gave a 100²-world C one cluster too many with
//! `K::Auto` at 32 neighbours, the pair key gives the dense path's k). The graph is then made symmetric by union: the pair
//! `(i, j)` is kept when `j ∈ N(i)` or `i ∈ N(j)`, both ways, with value
//! `C_ij` (when both rows gave it, `(C_ij + C_ji)/2`, and the two must agree
//! within [`SYMMETRY_TOLERANCE`](super::SYMMETRY_TOLERANCE)). The diagonal is
//! never kept. With `neighbours >= n − 1` every positive pair is kept: the
//! matrix is the dense one's.
//!
//! Rows are read in parallel (rayon), each thread with one row buffer of `n`
//! values; beyond those, memory is `O(n · neighbours)`. Each row's selection
//! depends on that row only, and the union runs sequentially, so the result
//! is bit-identical for any number of threads. The result feeds
//! [`NormalisedAffinity::new`](super::NormalisedAffinity::new) and
//! [`spectral_affinity`](crate::spectral_affinity) (the sparse block Lanczos).
//!
//! ```
//! use umwelt_cluster::{knn_similarity, spectral_affinity, SpectralOptions};
//! use umwelt_cluster::affinity::NormalisedAffinity;
//! use umwelt_cluster::synthetic::PlantedBlocks;
//! let blocks = PlantedBlocks::dense(vec![40, 30, 50], vec![0.6, 0.7, 0.5], 0.01);
//! let c = blocks.sample(3).to_dense();
//! let knn = knn_similarity(c.nrows(), 10, |i, out| out.copy_from_slice(&c.row(i).to_vec()))
//!     .unwrap();
//! // Each row keeps at least its 10 neighbours, and the matrix is symmetric.
//! assert!(knn.outer_iterator().all(|row| row.nnz() >= 10));
//! assert_eq!(knn.transpose_view().to_csr(), knn);
//! let affinity = NormalisedAffinity::new(&knn).unwrap();
//! let clustering = spectral_affinity(&affinity, &SpectralOptions::default()).unwrap();
//! assert_eq!(clustering.labels, blocks.labels());
//! ```

use super::validation::asymmetric;
use crate::ClusterError;
use multiversion::multiversion;
use rayon::prelude::*;
use sprs::CsMat;
use std::cmp::Ordering;

/// The number of neighbours [`knn_similarity`] is meant to be called with.
///
/// Measured with `examples/knn_agreement.rs` on the C of `umwelt run`: from
/// 16 neighbours the kNN path gives the dense path's labels on every entry
/// that is not *mixed* (truth −2, straddling an object's edge), with
/// `K::Fixed` and `K::Auto`, on sim1, sim1-changing (n = 16: every pair is
/// kept, the same eigenvalues bit for bit), sim2 (n = 327) and a 100² world
/// with 4 objects (n = 1 416); on a 200² world with 8 objects (n = 5 613)
/// 16 neighbours leave the `K::Auto` search running for minutes, while 24
/// to 64 agree. 32 leaves a margin. Mixed entries, whose rows are nearly
/// flat (every pair about one scene in all), follow their few larger
/// values: at 32 neighbours 7 of sim2's 56 land in an object's cluster
/// rather than the background's (ARI over all entries 0.936; 1 from 128
/// neighbours). The eigenvalues beyond the first differ from the dense
/// path's by 0.1–0.3: the graph is not the same one.
pub const DEFAULT_NEIGHBOURS: usize = 32;

/// The symmetric k-nearest-neighbour graph of the `n × n` similarity whose
/// row `i` the closure `row(i, out)` writes into `out` (length `n`, zeroed
/// before each call), as the module documentation describes. The similarity
/// should be symmetric, non-negative and finite, with values in `[0, 1]`.
///
/// Errors: `n = 0`, `neighbours = 0`, a non-finite or negative value (the
/// first one in row-major order), or a pair that both rows keep with values
/// out of tolerance.
pub fn knn_similarity(
    n: usize,
    neighbours: usize,
    row: impl Fn(usize, &mut [f64]) + Sync,
) -> Result<CsMat<f64>, ClusterError> {
    let keep = kept(n, neighbours)?;
    let nearest: Vec<Result<Vec<(usize, f64)>, ClusterError>> = (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0.0; n], Selection::new(keep)),
            |(values, selection), i| {
                values.fill(0.0);
                row(i, values);
                check_row(i, values)?;
                Ok(nearest_neighbours(i, keep, values, selection))
            },
        )
        .collect();
    let nearest = nearest.into_iter().collect::<Result<Vec<_>, _>>()?;
    union(&nearest)
}

/// [`knn_similarity`] of a similarity whose row `i` is `value` of each
/// *rank* of `row(i)` (length `n`), read in place: `value` must be strictly
/// increasing, with `value(0) = 0` (the ranks' zero, [`Default`]) and
/// positive values otherwise, so that the ranks order the neighbours as the
/// values do, ties included. For C read from its counts, `C_ij = count_ij /
/// scenes`: each row's neighbours are selected on its integer counts, with
/// no row of `f64` written, and only the kept ones are divided. The same
/// matrix, bit for bit, as [`knn_similarity`] of the values.
///
/// Errors: `n = 0`, `neighbours = 0`, or a pair that both rows keep with
/// values out of tolerance.
///
/// ```
/// use umwelt_cluster::affinity::{knn_ranked, knn_similarity};
/// let counts: Vec<Vec<u16>> = vec![vec![4, 3, 0], vec![3, 4, 1], vec![0, 1, 4]];
/// let value = |c: u16| f64::from(c) / 4.0;
/// let ranked = knn_ranked(3, 1, |i| &counts[i], value).unwrap();
/// let rows = knn_similarity(3, 1, |i, out| {
///     out.iter_mut().zip(&counts[i]).for_each(|(o, &c)| *o = value(c));
/// });
/// assert_eq!(ranked, rows.unwrap());
/// assert_eq!(ranked.get(0, 1), Some(&0.75));
/// ```
pub fn knn_ranked<'a, T: Copy + PartialOrd + Default + Send + Sync + 'a>(
    n: usize,
    neighbours: usize,
    row: impl Fn(usize) -> &'a [T] + Sync,
    value: impl Fn(T) -> f64 + Sync,
) -> Result<CsMat<f64>, ClusterError> {
    let keep = kept(n, neighbours)?;
    let nearest: Vec<Vec<(usize, f64)>> = (0..n)
        .into_par_iter()
        .map_init(
            || Selection::new(keep),
            |selection, i| {
                let ranks = nearest_neighbours(i, keep, row(i), selection);
                ranks.into_iter().map(|(j, r)| (j, value(r))).collect()
            },
        )
        .collect();
    union(&nearest)
}

/// The number of neighbours each row keeps, `min(neighbours, n − 1)`, or
/// the error of an empty matrix or of no neighbours.
fn kept(n: usize, neighbours: usize) -> Result<usize, ClusterError> {
    if n == 0 {
        return Err(ClusterError::Empty);
    }
    if neighbours == 0 {
        return Err(ClusterError::NoNeighbours);
    }
    Ok(neighbours.min(n - 1))
}

/// The first non-finite or negative value of row `i`, as an error.
fn check_row(i: usize, values: &[f64]) -> Result<(), ClusterError> {
    // A vectorised test that can only fail on an invalid value (or a sum
    // that overflows), then, if it fails, a search.
    if !plausibly_valid(values)
        && let Some((col, &value)) = values
            .iter()
            .enumerate()
            .find(|&(_, &v)| !v.is_finite() || v < 0.0)
    {
        return Err(if value.is_finite() {
            ClusterError::Negative { row: i, col, value }
        } else {
            ClusterError::NonFinite { row: i, col, value }
        });
    }
    Ok(())
}

/// Values a row is scanned by at a time: a chunk none of whose values
/// reaches the threshold is passed over after one (vectorised) maximum.
const CHUNK: usize = 32;

/// A thread's buffers for [`nearest_neighbours`], reused from row to row.
struct Selection<T> {
    /// The largest values seen, at most `2 · keep` ([`threshold`]).
    top: Vec<T>,
    /// The tied columns of least key so far, `(tie key, column)`.
    ties: Vec<(u32, usize)>,
}

impl<T> Selection<T> {
    fn new(keep: usize) -> Self {
        Self {
            top: Vec::with_capacity(2 * keep),
            ties: Vec::with_capacity(2 * keep),
        }
    }
}

/// The `keep` largest positive off-diagonal values of row `i` (ties: the
/// lesser [`tie_key`], then the lower column), as `(column, value)` sorted by
/// column. The values are finite and non-negative (or ranks: any `T` whose
/// zero is [`Default`] and whose order is total on the row's values).
///
/// Two passes over the row. The first finds the threshold `t`, the
/// `keep`-th largest value ([`threshold`]): every value above it is kept,
/// and of those equal to it (C has few distinct values: a background row
/// ties thousands of counts at a low one) the `keep − above` of least
/// `(tie key, column)`. The second pass collects both, reading the row in
/// chunks of [`CHUNK`] values and passing over a chunk whose largest value
/// is below `t`. A chunk's values above and tied with `t` become bit masks,
/// without a branch per value; the keys of its columns are computed in one
/// run, and a tied column joins the selection only when its key beats the
/// worst of the `2 · (keep − above)` held (most do not, ever fewer as that
/// floor falls). The selection is that of the whole row in the order value,
/// tie key, column. Compiled for the widest instruction set the CPU has
/// (the keys vectorise; integer arithmetic and comparisons give the same
/// result on each).
#[multiversion(targets = "simd")]
fn nearest_neighbours<T: Copy + PartialOrd + Default>(
    i: usize,
    keep: usize,
    values: &[T],
    selection: &mut Selection<T>,
) -> Vec<(usize, T)> {
    let zero = T::default();
    let (t, above) = threshold(i, keep, values, &mut selection.top);
    // With fewer than `keep` positive values, `t` is zero: all are above it.
    let need = if t > zero { keep - above } else { 0 };
    let ties = &mut selection.ties;
    ties.clear();
    let mut floor = (u32::MAX, usize::MAX);
    let mut nearest = Vec::with_capacity(keep);
    for (start, chunk) in (0..).step_by(CHUNK).zip(values.chunks(CHUNK)) {
        let largest = chunk.iter().fold(zero, |m, &v| if v > m { v } else { m });
        if largest < t || largest <= zero {
            continue;
        }
        // The chunk's values above and tied with `t`, as bits; never the diagonal.
        let (mut higher, mut tied) = (0u32, 0u32);
        for (k, &value) in chunk.iter().enumerate() {
            higher |= u32::from(value > t) << k;
            tied |= u32::from(value == t) << k;
        }
        if let Some(k) = i.checked_sub(start).filter(|&k| k < chunk.len()) {
            (higher, tied) = (higher & !(1 << k), tied & !(1 << k));
        }
        for k in bits(higher) {
            nearest.push((start + k, chunk[k]));
        }
        if need == 0 || tied == 0 {
            continue;
        }
        // Every key of the chunk and whether it may beat the floor, in one
        // loop that vectorises, then the tied columns' that may.
        let mut keys = [0u32; CHUNK];
        let mut below = 0u32;
        let (row, first) = (i as u32, start as u32);
        for (k, key) in keys.iter_mut().enumerate() {
            *key = tie_key(row, first.wrapping_add(k as u32));
            below |= u32::from(*key <= floor.0) << k;
        }
        for k in bits(tied & below) {
            let key = (keys[k], start + k);
            if key < floor {
                ties.push(key);
                if ties.len() == 2 * need {
                    ties.select_nth_unstable(need - 1);
                    ties.truncate(need);
                    floor = ties[need - 1];
                }
            }
        }
    }
    if ties.len() > need {
        ties.select_nth_unstable(need - 1);
        ties.truncate(need);
    }
    nearest.extend(ties.iter().map(|&(_, col)| (col, t)));
    nearest.sort_unstable_by_key(|&(col, _)| col);
    nearest
}

/// The positions of the set bits of `mask`, lowest first.
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        let k = mask.trailing_zeros() as usize;
        mask &= mask.wrapping_sub(1);
        (k < 32).then_some(k)
    })
}

/// The `keep`-th largest positive off-diagonal value `t` of row `i` and the
/// number of values above it, or zero and the number of positive values
/// when there are fewer than `keep`.
///
/// One pass holding at most `2 · keep` values in `top`: when it fills, its
/// `keep` largest are kept and the least of them becomes a floor, since a
/// later value no larger than it cannot change the `keep`-th largest. So only
/// values above the floor are held (a chunk whose largest value does not
/// exceed it is passed over), and `top` ends holding every value above `t`.
/// Inlined into [`nearest_neighbours`], so compiled for the same instruction
/// set.
#[inline(always)]
fn threshold<T: Copy + PartialOrd + Default>(
    i: usize,
    keep: usize,
    values: &[T],
    top: &mut Vec<T>,
) -> (T, usize) {
    // Larger first; the values are never NaN, so always ordered.
    let descending = |a: &T, b: &T| b.partial_cmp(a).unwrap_or(Ordering::Equal);
    top.clear();
    let mut floor = T::default();
    for (start, chunk) in (0..).step_by(CHUNK).zip(values.chunks(CHUNK)) {
        let largest = chunk.iter().fold(floor, |m, &v| if v > m { v } else { m });
        if largest <= floor {
            continue;
        }
        for (col, &value) in (start..).zip(chunk) {
            if value > floor && col != i {
                top.push(value);
                if top.len() == 2 * keep {
                    top.select_nth_unstable_by(keep - 1, descending);
                    top.truncate(keep);
                    floor = top[keep - 1];
                }
            }
        }
    }
    // (`keep` is 0 only for a single entry, whose row holds no candidate.)
    let Some(last) = keep.checked_sub(1).filter(|&last| last < top.len()) else {
        return (T::default(), top.len());
    };
    top.select_nth_unstable_by(last, descending);
    let t = top[last];
    (t, top.iter().filter(|&&v| v > t).count())
}

/// Whether every value may be finite and non-negative: their least value is
/// not negative and their sum is finite (a NaN or an infinity makes it NaN
/// or infinite), in eight lanes. `false` for every row holding an invalid
/// value, and for valid rows only when their sum overflows.
fn plausibly_valid(values: &[f64]) -> bool {
    let (chunks, rest) = values.as_chunks::<8>();
    let (mut sums, mut least) = ([0.0f64; 8], [0.0f64; 8]);
    for chunk in chunks {
        for ((sum, low), &v) in sums.iter_mut().zip(&mut least).zip(chunk) {
            *sum += v;
            *low = low.min(v);
        }
    }
    let sum = sums.iter().chain(rest).sum::<f64>();
    let low = least.iter().chain(rest).fold(0.0f64, |a, &b| a.min(b));
    sum.is_finite() && low >= 0.0
}

/// A pseudo-random key of the pair `{i, j}` (the MurmurHash3 finaliser of
/// `min · 0x9E3779B1 ⊕ max`, indices taken modulo 2³²), which spreads a
/// row's tied neighbours over the whole matrix. Broken by column index, ties
/// would favour the first entries of the memory: the entries of the first
/// scenes, often an object's. 32 bits, so that a chunk's keys take eight
/// lanes of native multiplies (a 64-bit mix has none before AVX-512): a
/// background row of a large world ties most of its columns, and their keys
/// were most of the selection's time. Two keys of a row may collide; the
/// column then decides.
#[inline(always)]
fn tie_key(i: u32, j: u32) -> u32 {
    let mut h = i.min(j).wrapping_mul(0x9E37_79B1) ^ i.max(j);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 13;
    h = h.wrapping_mul(0xC2B2_AE35);
    h ^ (h >> 16)
}

/// The symmetric CSR matrix holding `(i, j)` and `(j, i)` for every `j` in
/// `nearest[i]`: the value given, or the mean of the two when both rows gave
/// one.
fn union(nearest: &[Vec<(usize, f64)>]) -> Result<CsMat<f64>, ClusterError> {
    let n = nearest.len();
    // The transpose of the directed graph, rows sorted by column: entry
    // (i, j, C_ji) for every i in nearest[j], filled in order of j.
    let mut chosen_by = vec![0usize; n + 1];
    for &(col, _) in nearest.iter().flatten() {
        chosen_by[col + 1] += 1;
    }
    for i in 0..n {
        chosen_by[i + 1] += chosen_by[i];
    }
    let mut cursor = chosen_by[..n].to_vec();
    let mut transposed = vec![(0, 0.0); chosen_by[n]];
    for (j, list) in nearest.iter().enumerate() {
        for &(i, value) in list {
            transposed[cursor[i]] = (j, value);
            cursor[i] += 1;
        }
    }
    let mut indptr = Vec::with_capacity(n + 1);
    let mut indices = Vec::with_capacity(2 * transposed.len());
    let mut data = Vec::with_capacity(2 * transposed.len());
    indptr.push(0);
    for (i, own) in nearest.iter().enumerate() {
        let theirs = &transposed[chosen_by[i]..chosen_by[i + 1]];
        let (mut a, mut b) = (0, 0);
        loop {
            let (col, value) = match (own.get(a), theirs.get(b)) {
                (None, None) => break,
                (Some(&(j, v)), Some(&(k, w))) if j == k => {
                    if asymmetric(v, w) {
                        return Err(ClusterError::NotSymmetric {
                            row: i,
                            col: j,
                            value: v,
                            transposed: w,
                        });
                    }
                    (a, b) = (a + 1, b + 1);
                    (j, (v + w) / 2.0)
                }
                (Some(&(j, v)), Some(&(k, _))) if j < k => {
                    a += 1;
                    (j, v)
                }
                (Some(&(j, v)), None) => {
                    a += 1;
                    (j, v)
                }
                (_, Some(&(k, w))) => {
                    b += 1;
                    (k, w)
                }
            };
            indices.push(col);
            data.push(value);
        }
        indptr.push(indices.len());
    }
    Ok(CsMat::new((n, n), indptr, indices, data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use proptest::prelude::*;

    /// [`tie_key`] of two indices.
    fn key(i: usize, j: usize) -> u32 {
        tie_key(i as u32, j as u32)
    }

    /// `knn_similarity` of a dense matrix.
    fn knn(c: &Array2<f64>, neighbours: usize) -> Result<CsMat<f64>, ClusterError> {
        knn_similarity(c.nrows(), neighbours, |i, out| {
            out.iter_mut().zip(c.row(i)).for_each(|(o, &v)| *o = v);
        })
    }

    /// The literal rule, densely: sort each row's positive off-diagonal
    /// values (larger first, then the lesser tie key), keep the first
    /// `neighbours`, then keep `(i, j)` when either row kept the other.
    fn literal(c: &Array2<f64>, neighbours: usize) -> Array2<f64> {
        let n = c.nrows();
        let mut chosen = Array2::from_elem((n, n), false);
        for i in 0..n {
            let mut order: Vec<usize> = (0..n).filter(|&j| j != i && c[(i, j)] > 0.0).collect();
            order.sort_by(|&a, &b| {
                c[(i, b)]
                    .partial_cmp(&c[(i, a)])
                    .unwrap()
                    .then(key(i, a).cmp(&key(i, b)))
            });
            for &j in order.iter().take(neighbours) {
                chosen[(i, j)] = true;
            }
        }
        Array2::from_shape_fn((n, n), |(i, j)| match (chosen[(i, j)], chosen[(j, i)]) {
            (true, true) => (c[(i, j)] + c[(j, i)]) / 2.0,
            (true, false) => c[(i, j)],
            (false, true) => c[(j, i)],
            (false, false) => 0.0,
        })
    }

    proptest! {
        /// The kNN graph is the literal rule's, value for value, on symmetric
        /// matrices of few distinct values (ties everywhere) and zeros.
        #[test]
        fn knn_is_the_literal_rule(
            n in 1usize..24,
            cells in proptest::collection::vec(0u8..5, 24 * 24),
            neighbours in 1usize..30,
        ) {
            let c = Array2::from_shape_fn((n, n), |(i, j)| {
                f64::from(cells[i.min(j) * 24 + i.max(j)]) / 4.0
            });
            let sparse = knn(&c, neighbours).unwrap();
            prop_assert_eq!(sparse.to_dense(), literal(&c, neighbours));
            // Only positive values are stored, never the diagonal.
            prop_assert!(sparse.iter().all(|(&v, (i, j))| v > 0.0 && i != j));
        }
    }

    proptest! {
        /// Selected on integer ranks in place, the kNN graph is the one of
        /// their values, bit for bit: counts of few distinct values (ties
        /// everywhere, zeros, runs below the floor longer than a chunk) over
        /// any number of scenes, as `C = counts / scenes`.
        #[test]
        fn ranks_select_as_their_values(
            n in 1usize..80,
            cells in proptest::collection::vec(0u16..6, 80 * 80),
            neighbours in 1usize..40,
            scenes in 5u16..400,
        ) {
            let counts = Array2::from_shape_fn((n, n), |(i, j)| {
                cells[i.min(j) * 80 + i.max(j)] * (scenes / 5)
            });
            let value = |c: u16| f64::from(c) / f64::from(scenes);
            let c = counts.mapv(value);
            let ranked = knn_ranked(n, neighbours, |i| counts.row(i).to_slice().unwrap(), value);
            let ranked = ranked.unwrap();
            let rows = knn(&c, neighbours).unwrap();
            prop_assert_eq!(&ranked, &rows);
            let bits = |m: &CsMat<f64>| m.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&ranked), bits(&rows));
            prop_assert_eq!(ranked.to_dense(), literal(&c, neighbours));
        }
    }

    /// The literal selection of row `i`: its positive off-diagonal values,
    /// larger first, then the lesser tie key, then the lower column; the
    /// first `keep`, by column.
    fn literal_row<T: Copy + PartialOrd + Default>(
        i: usize,
        keep: usize,
        values: &[T],
    ) -> Vec<(usize, T)> {
        let mut order: Vec<usize> = (0..values.len())
            .filter(|&j| j != i && values[j] > T::default())
            .collect();
        order.sort_by(|&a, &b| {
            values[b]
                .partial_cmp(&values[a])
                .unwrap()
                .then(key(i, a).cmp(&key(i, b)))
                .then(a.cmp(&b))
        });
        order.truncate(keep);
        order.sort_unstable();
        order.into_iter().map(|j| (j, values[j])).collect()
    }

    proptest! {
        /// A row's selection (a threshold, then the tied values of least
        /// key) is the literal one, on rows of many chunks where most values
        /// tie at one count (as a background row of C does), with a few
        /// larger ones, zeros and the diagonal anywhere, for counts and for
        /// their values.
        #[test]
        fn selection_is_the_literal_one(
            n in 1usize..400,
            diagonal in 0.0f64..1.0,
            cells in proptest::collection::vec(0u16..24, 400),
            common in 1u16..4,
            keep in 1usize..48,
        ) {
            let i = (diagonal * n as f64) as usize;
            // Mostly the common count, some zeros, a few larger counts.
            let counts: Vec<u16> = cells[..n]
                .iter()
                .map(|&c| match c {
                    0..=15 => common,
                    16..=19 => 0,
                    c => c - 16 + common,
                })
                .collect();
            let mut selection = Selection::new(keep);
            let selected = nearest_neighbours(i, keep, &counts, &mut selection);
            prop_assert_eq!(&selected, &literal_row(i, keep, &counts));
            let values: Vec<f64> = counts.iter().map(|&c| f64::from(c) / 7.0).collect();
            let mut selection = Selection::new(keep);
            let selected_values = nearest_neighbours(i, keep, &values, &mut selection);
            prop_assert_eq!(selected_values, literal_row(i, keep, &values));
        }
    }

    #[test]
    fn ties_are_spread_over_the_matrix() {
        // Every pair equal: each row keeps the columns of least tie key,
        // not the lowest columns.
        let n = 64;
        let c = Array2::from_elem((n, n), 0.5);
        let sparse = knn(&c, 4).unwrap();
        for i in 0..n {
            let mut others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
            others.sort_by_key(|&j| key(i, j));
            let row = sparse.outer_view(i).unwrap();
            assert!(others[..4].iter().all(|&j| row.get(j) == Some(&0.5)));
        }
        let first: Vec<usize> = sparse.outer_view(0).unwrap().indices().to_vec();
        assert!(first.iter().any(|&j| j > 8), "{first:?}");
        // The key is of the pair, either way round.
        assert_eq!(key(3, 17), key(17, 3));
        assert_ne!(key(3, 17), key(3, 18));
    }

    #[test]
    fn many_neighbours_keep_every_positive_pair() {
        let c = Array2::from_shape_fn((9, 9), |(i, j)| ((i + j) % 4) as f64 / 8.0);
        let mut expected = c.clone();
        expected.diag_mut().fill(0.0);
        assert_eq!(knn(&c, 8).unwrap().to_dense(), expected);
        assert_eq!(knn(&c, 100).unwrap().to_dense(), expected);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(
            knn_similarity(0, 3, |_, _| {}).unwrap_err(),
            ClusterError::Empty
        );
        let c = Array2::from_elem((3, 3), 0.5);
        assert_eq!(knn(&c, 0).unwrap_err(), ClusterError::NoNeighbours);
        let mut bad = c.clone();
        bad[(2, 1)] = -0.25;
        bad[(1, 2)] = f64::NAN;
        assert!(matches!(
            knn(&bad, 1).unwrap_err(),
            ClusterError::NonFinite { row: 1, col: 2, .. }
        ));
        bad[(1, 2)] = 0.5;
        assert_eq!(
            knn(&bad, 1).unwrap_err(),
            ClusterError::Negative {
                row: 2,
                col: 1,
                value: -0.25
            }
        );
        let mut skewed = c;
        skewed[(0, 1)] = 0.75;
        assert_eq!(
            knn(&skewed, 1).unwrap_err(),
            ClusterError::NotSymmetric {
                row: 0,
                col: 1,
                value: 0.75,
                transposed: 0.5
            }
        );
        assert!(
            ClusterError::NoNeighbours
                .to_string()
                .contains("neighbours = 0")
        );
    }
}
