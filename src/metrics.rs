//! Block means of C against the ground truth (the experimenter's view), and
//! the means of any grouping of its entries.
//!
//! The means are taken over `C = counts / scenes`, read from the counts at
//! the group's columns only (`Counts::fold_probability_columns`, each value
//! added as it is read): no `n × n` matrix of C is built, nor a row of it,
//! and a group of `m` entries costs `m²` reads, not `m·n`. A large group's
//! sum runs in integers ([`sequential::SequentialSum`]): the same bits, not
//! at the pace of one `f64` addition after another; from 2^20 pairs its rows
//! are summed in groups on rayon's threads, still with the loop's bits.
//!
//! ```
//! use ndarray::arr2;
//! use umwelt::explore::Counts;
//! use umwelt::metrics::blocks;
//! use umwelt::world::Truth;
//! let counts = Counts::from_parts(10, arr2(&[[10, 10, 2], [10, 10, 3], [2, 3, 10]]));
//! let b = blocks(&counts, &[Truth::Object(0), Truth::Object(0), Truth::Background], 1);
//! assert_eq!(b.object_blocks, vec![Some(1.0)]);
//! assert_eq!(b.background_block, None); // one background entry: no off-diagonal pair
//! ```

pub mod sequential;

use std::ops::Range;

use ndarray::Array2;
use rayon::prelude::*;
use serde::Serialize;
use umwelt_explore::{CountMatrix, Counts};
use umwelt_world::Truth;

use sequential::SequentialSum;

/// Mean of C over each true block's off-diagonal pairs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Blocks {
    /// For each object, the mean of C over pairs of distinct entries on it
    /// (`null` when it has fewer than two entries).
    pub object_blocks: Vec<Option<f64>>,
    /// The same over background entries.
    pub background_block: Option<f64>,
}

/// Mean of C over the off-diagonal pairs of the entries labelled `label`
/// (row by row, in index order), or `None` if there are fewer than two.
pub fn group_mean<L: PartialEq>(counts: &Counts, labels: &[L], label: &L) -> Option<f64> {
    let members: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == *label).collect();
    let pairs = members.len() * members.len().saturating_sub(1);
    (pairs > 0).then(|| {
        // Groups larger than their quotient table many times over are summed
        // in integers: the same bits as the loop below.
        let scenes = counts.scenes();
        if counts.uniform() && scenes <= u32::from(u16::MAX) && pairs >= 32 * (scenes as usize + 1)
        {
            let quotients = counts.quotients();
            let sum = match counts.valid() {
                CountMatrix::U8(a) => columns_sum(a, &members, &quotients),
                CountMatrix::U16(a) => columns_sum(a, &members, &quotients),
                CountMatrix::U32(a) => columns_sum(a, &members, &quotients),
            };
            return sum / pairs as f64;
        }
        // The diagonal adds +0.0, which changes no sum of non-negative values
        // begun at +0.0: the sum of the off-diagonal ones, with the choice
        // off the chain of additions.
        let sum = members.iter().fold(0.0, |sum, &i| {
            counts.fold_probability_columns(i, &members, sum, |sum, j, c| {
                sum + if j != i { c } else { 0.0 }
            })
        });
        sum / pairs as f64
    })
}

/// Pairs from which [`quotient_sum`] sums groups of rows in parallel.
const PARALLEL_PAIRS: usize = 1 << 20;

/// Rows of one task's group.
const GROUP_ROWS: usize = 16;

/// Most groups summed ahead of the sequential sum at once.
const WAVE: usize = 64;

/// `Σ_i Σ_j C[i][j]` over `members` (`i ≠ j`), row by row, added in order
/// (each row's columns `pieces`, which hold the members in order):
/// `C = counts / scenes` read as `quotients[count]`, the diagonal as
/// `quotients[0] = +0.0`.
///
/// From [`PARALLEL_PAIRS`] pairs, while the sum is in a binade, groups of
/// rows ahead of it are summed in that binade's units on rayon's threads
/// (integers: the same totals on any thread), as many as the binade is
/// likely to hold; they are taken up in order while the sum stays in the
/// binade ([`SequentialSum::add_units`]), and the group that would leave it
/// is added value by value, the groups after it summed again in the next
/// binade's units. Every value is thus added as [`SequentialSum::add`]
/// would add it: the loop's bits on any number of threads.
fn quotient_sum<T: Copy + Into<u32> + Sync, P: Columns>(
    counts: &Array2<T>,
    members: &[usize],
    pieces: &[P],
    quotients: &[f64],
) -> f64 {
    let row = |i: usize| {
        counts
            .row(i)
            .to_slice()
            .expect("count matrices are in standard layout")
    };
    let add_rows = |sum: &mut SequentialSum, rows: &[usize]| {
        for &i in rows {
            for piece in pieces {
                sum.add(piece.codes(row(i), i));
            }
        }
    };
    let mut sum = SequentialSum::new(quotients);
    if members.len() * members.len() < PARALLEL_PAIRS {
        add_rows(&mut sum, members);
        return sum.value();
    }
    let groups: Vec<&[usize]> = members.chunks(GROUP_ROWS).collect();
    let mut next = 0;
    while next < groups.len() {
        let (Some(increments), Some(room)) = (sum.increments(), sum.room()) else {
            add_rows(&mut sum, groups[next]);
            next += 1;
            continue;
        };
        // Each group done added about the sum over `next`.
        let wave = ((room * next as f64) as usize).clamp(1, WAVE);
        let totals: Vec<u64> = groups[next..groups.len().min(next + wave)]
            .par_iter()
            .map(|group| {
                let units = |(i, piece): (usize, &P)| {
                    piece.codes(row(i), i).map(|c| increments[c]).sum::<u64>()
                };
                group
                    .iter()
                    .flat_map(|&i| pieces.iter().map(move |piece| (i, piece)))
                    .map(units)
                    .fold(0, u64::saturating_add)
            })
            .collect();
        for total in totals {
            next += 1;
            if !sum.add_units(total) {
                add_rows(&mut sum, groups[next - 1]);
                break;
            }
        }
    }
    sum.value()
}

/// [`quotient_sum`] over `members` (increasing), read in runs of consecutive
/// columns when they run long (a large world's background: runs of about 46
/// entries at 300²), each run one contiguous slice of a row, and otherwise
/// (a preset's entries interleave) in chunks of the member list.
fn columns_sum<T: Copy + Into<u32> + Sync>(
    counts: &Array2<T>,
    members: &[usize],
    quotients: &[f64],
) -> f64 {
    let mut runs: Vec<Range<usize>> = Vec::new();
    for &j in members {
        match runs.last_mut() {
            Some(last) if last.end == j && last.len() < PIECE => last.end += 1,
            _ => runs.push(j..j + 1),
        }
    }
    if runs.len() * MIN_RUN <= members.len() {
        quotient_sum(counts, members, &runs, quotients)
    } else {
        let chunks: Vec<&[usize]> = members.chunks(PIECE).collect();
        quotient_sum(counts, members, &chunks, quotients)
    }
}

/// Most columns of a piece: a chunk of codes the sequential sum takes at once.
const PIECE: usize = 64;

/// The mean length of its runs from which a group's columns are read in runs.
const MIN_RUN: usize = 8;

/// A piece of a group's columns: the codes (counts) of a row at them, the
/// diagonal's 0.
trait Columns: Sync {
    /// The codes of `row` (row `i`) at these columns, in order.
    fn codes<'a, T: Copy + Into<u32>>(
        &'a self,
        row: &'a [T],
        i: usize,
    ) -> impl Iterator<Item = usize> + Clone + 'a;
}

/// A run of consecutive columns: one contiguous slice of the row.
impl Columns for Range<usize> {
    fn codes<'a, T: Copy + Into<u32>>(
        &'a self,
        row: &'a [T],
        i: usize,
    ) -> impl Iterator<Item = usize> + Clone + 'a {
        row[self.clone()]
            .iter()
            .zip(self.clone())
            .map(move |(&c, j)| if j == i { 0 } else { c.into() as usize })
    }
}

/// A chunk of the member list: the row read at each.
impl Columns for &[usize] {
    fn codes<'a, T: Copy + Into<u32>>(
        &'a self,
        row: &'a [T],
        i: usize,
    ) -> impl Iterator<Item = usize> + Clone + 'a {
        self.iter()
            .map(move |&j| if j == i { 0 } else { row[j].into() as usize })
    }
}

/// Block means of C for `objects` objects under `truth`.
pub fn blocks(counts: &Counts, truth: &[Truth], objects: usize) -> Blocks {
    Blocks {
        object_blocks: (0..objects)
            .map(|k| group_mean(counts, truth, &Truth::Object(k)))
            .collect(),
        background_block: group_mean(counts, truth, &Truth::Background),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The definition: C's off-diagonal values over the group, row by row,
    /// added one after another.
    fn literal(counts: &Counts, members: &[usize]) -> f64 {
        let c = counts.probability();
        members.iter().fold(0.0, |sum, &i| {
            members
                .iter()
                .fold(sum, |sum, &j| sum + if j != i { c[[i, j]] } else { 0.0 })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        /// A group large enough for the parallel sum gives the loop's bits
        /// on one thread and on three, over scene counts with and without
        /// ties (powers of two) and counts spread or clustered near 0.
        #[test]
        fn large_group_sums_are_the_loops_on_any_threads(
            scenes in prop_oneof![1u32..400, Just(256u32), Just(64u32)],
            spread in prop_oneof![Just(1.0f64), Just(0.05)],
            extra in 0usize..80,
            seed in any::<u64>(),
        ) {
            let n = 1_200 + extra;
            let values = Array2::from_shape_fn((n, n), |(i, j)| {
                let (a, b) = (i.min(j) as u64, i.max(j) as u64);
                let x = umwelt_world::mix(seed ^ (a << 32 | b)) % 1_000_000;
                ((x as f64 / 1e6).powf(1.0 / spread) * f64::from(scenes)).round() as u32
            });
            let counts = Counts::from_parts(scenes, values);
            // Runs of 16 columns (read as runs) and of 7 (read from the list).
            for period in [17, 8] {
                let labels: Vec<bool> = (0..n).map(|i| i % period != 3).collect();
                let members: Vec<usize> = (0..n).filter(|&i| labels[i]).collect();
                prop_assert!(members.len() * members.len() >= PARALLEL_PAIRS);
                let pairs = (members.len() * (members.len() - 1)) as f64;
                let expected = literal(&counts, &members) / pairs;
                for threads in [1, 3] {
                    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                    let mean = pool.install(|| group_mean(&counts, &labels, &true)).unwrap();
                    prop_assert_eq!(mean.to_bits(), expected.to_bits(), "{} threads, period {}", threads, period);
                }
            }
        }
    }
}
