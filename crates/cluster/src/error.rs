//! The one error type of the crate.

use crate::eigen::Solver;
use thiserror::Error;

/// Why a similarity matrix could not be clustered. Every message is one line
/// that names the problem.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ClusterError {
    /// The similarity matrix has no rows.
    #[error("the similarity matrix is empty (0×0)")]
    Empty,
    /// The similarity matrix is not square.
    #[error("the similarity matrix is {rows}×{cols}, not square")]
    NotSquare {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// An entry is NaN or infinite.
    #[error("similarity[{row}][{col}] = {value} is not finite")]
    NonFinite {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// An entry is negative.
    #[error("similarity[{row}][{col}] = {value} is negative")]
    Negative {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// An entry differs from its transpose by more than
    /// [`SYMMETRY_TOLERANCE`](crate::affinity::SYMMETRY_TOLERANCE).
    #[error(
        "the similarity matrix is not symmetric: [{row}][{col}] = {value} but [{col}][{row}] = {transposed}"
    )]
    NotSymmetric {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// `similarity[row][col]` (0 when not stored).
        value: f64,
        /// `similarity[col][row]` (0 when not stored).
        transposed: f64,
    },
    /// A k-nearest-neighbour similarity with no neighbours was asked for.
    #[error(
        "neighbours = 0: a k-nearest-neighbour similarity needs at least one neighbour per entry"
    )]
    NoNeighbours,
    /// `K::Fixed(0)` was asked for.
    #[error("k = 0: at least one cluster is needed")]
    KZero,
    /// `K::Fixed(k)` with more clusters than entries.
    #[error("k = {k} is larger than the number of entries ({n})")]
    KTooLarge {
        /// The k asked for.
        k: usize,
        /// The number of entries (rows of the similarity matrix).
        n: usize,
    },
    /// `K::Auto` with `max_k = 0`.
    #[error("max_k = 0: the automatic choice of k needs max_k >= 1")]
    MaxKZero,
    /// `restarts = 0`.
    #[error("restarts = 0: k-means needs at least one run")]
    NoRestarts,
    /// An eigensolver did not reach its tolerance.
    #[error("the {solver} eigensolver did not converge on a connected component of {size} entries")]
    NoConvergence {
        /// The solver that failed.
        solver: Solver,
        /// Size of the connected component it failed on.
        size: usize,
    },
}
