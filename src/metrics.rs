//! Block means of C against the ground truth (the experimenter's view), and
//! the means of any grouping of its entries.
//!
//! The means are taken over `C = counts / scenes`, read from the counts at
//! the group's columns only (`Counts::fold_probability_columns`, each value
//! added as it is read): no `n × n` matrix of C is built, nor a row of it,
//! and a group of `m` entries costs `m²` reads, not `m·n`. A large group's
//! sum runs in integers ([`sequential::SequentialSum`]): the same bits, not
//! at the pace of one `f64` addition after another.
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

use ndarray::Array2;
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
                CountMatrix::U8(a) => quotient_sum(a, &members, &quotients),
                CountMatrix::U16(a) => quotient_sum(a, &members, &quotients),
                CountMatrix::U32(a) => quotient_sum(a, &members, &quotients),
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

/// `Σ_i Σ_j C[i][j]` over `members` (`i ≠ j`), row by row, added in order:
/// `C = counts / scenes` read as `quotients[count]`, the diagonal as
/// `quotients[0] = +0.0`.
fn quotient_sum<T: Copy + Into<u32>>(
    counts: &Array2<T>,
    members: &[usize],
    quotients: &[f64],
) -> f64 {
    let mut sum = SequentialSum::new(quotients);
    for &i in members {
        let row = counts.row(i);
        let row = row
            .to_slice()
            .expect("count matrices are in standard layout");
        for chunk in members.chunks(64) {
            sum.add(
                chunk
                    .iter()
                    .map(|&j| if j == i { 0 } else { row[j].into() as usize }),
            );
        }
    }
    sum.value()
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
