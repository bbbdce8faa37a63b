//! Block means of C against the ground truth (the experimenter's view), and
//! the means of any grouping of its entries.
//!
//! ```
//! use ndarray::arr2;
//! use umwelt::metrics::blocks;
//! use umwelt::world::Truth;
//! let c = arr2(&[[1.0, 1.0, 0.2], [1.0, 1.0, 0.3], [0.2, 0.3, 1.0]]);
//! let b = blocks(&c, &[Truth::Object(0), Truth::Object(0), Truth::Background], 1);
//! assert_eq!(b.object_blocks, vec![Some(1.0)]);
//! assert_eq!(b.background_block, None); // one background entry: no off-diagonal pair
//! ```

use ndarray::Array2;
use serde::Serialize;
use umwelt_world::Truth;

/// Mean of C over each true block's off-diagonal pairs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Blocks {
    /// For each object, the mean of C over pairs of distinct entries on it
    /// (`null` when it has fewer than two entries).
    pub object_blocks: Vec<Option<f64>>,
    /// The same over background entries.
    pub background_block: Option<f64>,
}

/// Mean of `c` over the off-diagonal pairs of the entries labelled `label`
/// (row by row, in index order), or `None` if there are fewer than two.
pub fn group_mean<L: PartialEq>(c: &Array2<f64>, labels: &[L], label: &L) -> Option<f64> {
    let members: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == *label).collect();
    let pairs = members.len() * members.len().saturating_sub(1);
    (pairs > 0).then(|| {
        let sum = members
            .iter()
            .flat_map(|&i| {
                members
                    .iter()
                    .filter(move |&&j| j != i)
                    .map(move |&j| c[[i, j]])
            })
            .fold(0.0, |sum, x| sum + x);
        sum / pairs as f64
    })
}

/// Block means of `c` for `objects` objects under `truth`.
pub fn blocks(c: &Array2<f64>, truth: &[Truth], objects: usize) -> Blocks {
    Blocks {
        object_blocks: (0..objects)
            .map(|k| group_mean(c, truth, &Truth::Object(k)))
            .collect(),
        background_block: group_mean(c, truth, &Truth::Background),
    }
}
