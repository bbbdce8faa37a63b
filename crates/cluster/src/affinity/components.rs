//! The connected components of the affinity's graph (an edge per positive
//! off-diagonal similarity), and `L` restricted to each of them in the form the eigensolvers apply
//! best: dense when the component stores at least one pair in
//! [`DENSE_OPERATOR_SHARE`], CSR otherwise.
//!
//! ```
//! use ndarray::arr2;
//! use umwelt_cluster::affinity::NormalisedAffinity;
//! // 0 - 2 linked, 1 isolated.
//! let c = arr2(&[[1.0, 0.0, 0.3], [0.0, 1.0, 0.0], [0.3, 0.0, 1.0]]);
//! let affinity = NormalisedAffinity::from_dense(c.view()).unwrap();
//! assert_eq!(affinity.components(), &[vec![0, 2], vec![1]]);
//! assert_eq!(affinity.largest_component(), 2);
//! ```

use super::NormalisedAffinity;
use super::operator::Operator;
use std::borrow::Cow;

/// A connected component is handed to the eigensolvers as a dense matrix when
/// it stores at least one pair in this many, as CSR otherwise.
const DENSE_OPERATOR_SHARE: usize = 4;

impl NormalisedAffinity {
    /// The connected components of the graph whose edges are the positive
    /// off-diagonal similarities: each sorted ascending, ordered by their
    /// smallest entry. An isolated entry is a component of its own.
    pub fn components(&self) -> &[Vec<usize>] {
        &self.components
    }

    /// Size of the largest connected component.
    pub fn largest_component(&self) -> usize {
        self.components.iter().map(Vec::len).max().unwrap_or(0)
    }

    /// `L` restricted to component `c`, in the component's local indices
    /// (its members in ascending order): dense when it stores at least one
    /// pair in [`DENSE_OPERATOR_SHARE`], CSR otherwise. `L` itself when it is
    /// connected and already in that form.
    pub(crate) fn component_operator(&self, c: usize) -> Cow<'_, Operator> {
        let members = &self.components[c];
        let operator = if members.len() == self.n() {
            Cow::Borrowed(&self.operator)
        } else {
            Cow::Owned(self.operator.restrict(members))
        };
        let dense = self.stored[c] * DENSE_OPERATOR_SHARE >= members.len() * members.len();
        let converted = match (&*operator, dense) {
            (Operator::Sparse(a), true) => Some(Operator::Dense(a.to_dense())),
            (Operator::Dense(a), false) => Some(Operator::Sparse(a.to_csr())),
            _ => None,
        };
        converted.map_or(operator, Cow::Owned)
    }
}

/// The connected components of a symmetric matrix's graph, whose row `i`
/// has the stored columns `neighbours(i)`: by breadth-first search from each
/// unvisited entry in index order, each sorted ascending; and the number of
/// stored values in each, the sum of its rows' `stored`. Once every entry has
/// been visited no further row is read (a dense C is one component, found
/// from its first row).
pub(super) fn walk<I: Iterator<Item = usize>>(
    stored: &[usize],
    neighbours: impl Fn(usize) -> I,
) -> (Vec<Vec<usize>>, Vec<usize>) {
    let n = stored.len();
    let mut seen = vec![false; n];
    let mut unseen = n;
    let mut components = Vec::new();
    for start in 0..n {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        unseen -= 1;
        let mut members = vec![start];
        let mut next = 0;
        // With every entry visited, the members are the whole component.
        while next < members.len() && unseen > 0 {
            for j in neighbours(members[next]) {
                if !seen[j] {
                    seen[j] = true;
                    unseen -= 1;
                    members.push(j);
                }
            }
            next += 1;
        }
        members.sort_unstable();
        components.push(members);
    }
    let stored = components
        .iter()
        .map(|members| members.iter().map(|&i| stored[i]).sum())
        .collect();
    (components, stored)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::affinity::sparse_from_dense;
    use crate::affinity::tests::{bits, entries, matrix};

    #[test]
    fn components_in_order_with_local_operators() {
        let s = matrix(
            6,
            &[
                (0, 3, 1.0),
                (3, 0, 1.0),
                (1, 4, 2.0),
                (4, 1, 2.0),
                (4, 5, 1.0),
                (5, 4, 1.0),
            ],
        );
        let a = NormalisedAffinity::new(&s).unwrap();
        assert_eq!(a.components(), &[vec![0, 3], vec![1, 4, 5], vec![2]]);
        assert_eq!(a.largest_component(), 3);
        // Four of the nine pairs of {1, 4, 5} are stored: dense.
        let op = a.component_operator(1);
        assert!(matches!(*op, Operator::Dense(_)));
        assert_eq!(op.n(), 3);
        let dense = op.to_dense();
        let dense = dense.view();
        assert!((dense[(0, 1)] - 2.0 / (2.0f64 * 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(dense[(0, 2)], 0.0);
        assert_eq!(a.component_operator(2).n(), 1);
    }

    #[test]
    fn dense_input_gives_a_dense_operator_and_sparse_components_as_csr() {
        // A path 0 - 2 - 4 - 6 - 8 - 10 - 12 (12 of 49 pairs stored: CSR) and
        // a triangle 1 - 3 - 5 (6 of 9: dense), interleaved.
        let mut c = ndarray::Array2::<f64>::eye(13);
        for (i, j, v) in [
            (0, 2, 0.5),
            (2, 4, 0.25),
            (4, 6, 0.5),
            (6, 8, 0.125),
            (8, 10, 0.5),
            (10, 12, 0.75),
            (1, 3, 0.5),
            (3, 5, 0.5),
            (1, 5, 0.25),
        ] {
            c[(i, j)] = v;
            c[(j, i)] = v;
        }
        let dense = NormalisedAffinity::from_dense(c.view()).unwrap();
        let sparse = NormalisedAffinity::new(&sparse_from_dense(c.view())).unwrap();
        assert!(matches!(dense.operator, Operator::Dense(_)));
        assert_eq!(
            dense.components(),
            &[
                vec![0, 2, 4, 6, 8, 10, 12],
                vec![1, 3, 5],
                vec![7],
                vec![9],
                vec![11]
            ]
        );
        assert_eq!(dense.stored, [12, 6, 0, 0, 0]);
        assert_eq!(dense.nnz(), 18);
        assert_eq!(bits(dense.degrees()), bits(sparse.degrees()));
        // Isolated entries: degree 0, as the (empty) sum of the sparse row.
        assert_eq!(
            bits(&dense.degrees()[7..8]),
            bits(&[std::iter::empty::<f64>().sum()])
        );
        // The path as CSR, the triangle dense (isolated entries are not solved).
        assert!(matches!(*dense.component_operator(0), Operator::Sparse(_)));
        assert!(matches!(*dense.component_operator(1), Operator::Dense(_)));
        for c in 0..5 {
            assert_eq!(
                entries(&dense.component_operator(c)),
                entries(&sparse.component_operator(c))
            );
        }
        assert_eq!(*dense.component_operator(0), *sparse.component_operator(0));
    }
}
