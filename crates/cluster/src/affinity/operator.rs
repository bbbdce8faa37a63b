//! `L`, or its restriction to a connected component, as the eigensolvers
//! apply it: an [`Operator`] in one of the two [`matrix`](super::matrix)
//! forms, and a faer [`LinOp`], so that the crate's block Lanczos and faer's
//! matrix-free solvers (the tests' oracle) apply the same products.
//!
//! The operator is real and symmetric: its conjugate is itself, and
//! [`LinOp::conj_apply`] is [`LinOp::apply`]. The CSR form takes its
//! row-major copies of the block from faer's stack ([`LinOp::apply_scratch`]),
//! the dense form needs none.

use super::matrix::{SymmetricCsr, SymmetricDense};
use faer::dyn_stack::{MemStack, StackReq};
use faer::matrix_free::LinOp;
use faer::{MatMut, MatRef, Par};
use std::borrow::Cow;

/// `L`, or its restriction to a connected component: symmetric, with an
/// empty diagonal.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Operator {
    /// Applied row by row (see [`SymmetricCsr::apply`]).
    Sparse(SymmetricCsr),
    /// Applied as one GEMM per block.
    Dense(SymmetricDense),
}

impl Operator {
    /// Order of the matrix.
    pub(crate) fn n(&self) -> usize {
        match self {
            Operator::Sparse(a) => a.n(),
            Operator::Dense(a) => a.n,
        }
    }

    /// The matrix as a dense one (no copy if it is one).
    pub(crate) fn to_dense(&self) -> Cow<'_, SymmetricDense> {
        match self {
            Operator::Sparse(a) => Cow::Owned(a.to_dense()),
            Operator::Dense(a) => Cow::Borrowed(a),
        }
    }

    /// The matrix restricted to `members` (ascending), in their local indices.
    pub(super) fn restrict(&self, members: &[usize]) -> Self {
        match self {
            Operator::Sparse(a) => Operator::Sparse(a.restrict(members)),
            Operator::Dense(a) => Operator::Dense(a.restrict(members)),
        }
    }
}

impl LinOp<f64> for Operator {
    /// The CSR form's row-major copies ([`SymmetricCsr::apply_scratch`]);
    /// the dense form needs none.
    fn apply_scratch(&self, rhs_ncols: usize, _par: Par) -> StackReq {
        match self {
            Operator::Sparse(a) => a.apply_scratch(rhs_ncols),
            Operator::Dense(_) => StackReq::EMPTY,
        }
    }

    fn nrows(&self) -> usize {
        self.n()
    }

    fn ncols(&self) -> usize {
        self.n()
    }

    /// `out = L X`; the CSR form ignores `par` (it splits a large product's
    /// rows over rayon's threads, bit-identical for any number of them).
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        match self {
            Operator::Sparse(a) => a.apply(out, rhs, stack),
            Operator::Dense(a) => a.apply(out, rhs, par),
        }
    }

    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        par: Par,
        stack: &mut MemStack,
    ) {
        self.apply(out, rhs, par, stack);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use faer::dyn_stack::MemBuffer;

    #[test]
    fn both_forms_apply_the_matrix_and_are_their_own_conjugate() {
        // A triangle 0 - 1 - 2 and a pendant entry 3 on 2.
        let dense = SymmetricDense {
            n: 4,
            values: vec![
                0.0, 0.5, 0.25, 0.0, //
                0.5, 0.0, 0.5, 0.0, //
                0.25, 0.5, 0.0, 0.75, //
                0.0, 0.0, 0.75, 0.0,
            ],
        };
        let x = Mat::from_fn(4, 2, |i, j| (i + 2 * j) as f64);
        let expected = dense.view() * &x;
        for op in [
            Operator::Sparse(dense.to_csr()),
            Operator::Dense(dense.clone()),
        ] {
            assert_eq!((op.nrows(), op.ncols()), (4, 4));
            assert_eq!(*op.to_dense(), dense);
            let mut scratch = MemBuffer::new(op.apply_scratch(2, Par::Seq));
            let stack = MemStack::new(&mut scratch);
            let (mut out, mut conj) = (Mat::zeros(4, 2), Mat::zeros(4, 2));
            op.apply(out.as_mut(), x.as_ref(), Par::Seq, stack);
            op.conj_apply(conj.as_mut(), x.as_ref(), Par::Seq, stack);
            assert_eq!(out, expected);
            assert_eq!(conj, expected);
            // An empty block.
            let mut none = Mat::zeros(4, 0);
            op.apply(none.as_mut(), x.as_ref().subcols(0, 0), Par::Seq, stack);
            assert_eq!(op.restrict(&[0, 1, 2, 3]), op);
        }
    }
}
