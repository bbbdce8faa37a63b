//! The leading eigenpairs (largest eigenvalues) of a normalised affinity,
//! by a dense or a sparse iterative solver.
//!
//! * [`Solver::Dense`]: faer's dense self-adjoint eigendecomposition of each
//!   connected component (`O(n³)` time, `O(n²)` memory); exact.
//! * [`Solver::Sparse`]: thick-restart block Lanczos on the sparse operator.
//!   The basis grows by blocks of `wanted + OVERSAMPLING` vectors (`L` applied
//!   to a whole block per pass over the matrix), each made orthonormal to the
//!   basis by block Gram–Schmidt applied twice (full reorthogonalisation);
//!   Rayleigh–Ritz gives the Ritz pairs, and a restart keeps the leading Ritz
//!   vectors and grows again from the residuals of those not yet accurate
//!   (a pair with residual at most [`RESIDUAL_TOLERANCE`] is locked: its
//!   vector stays, its residual is not grown from, and the rest grow in
//!   narrower blocks to a higher Krylov degree). It stops when every pair
//!   whose eigenvector is wanted has residual `‖L y − θ y‖ ≤`
//!   [`RESIDUAL_TOLERANCE`] and every other wanted pair `≤`
//!   [`VALUE_TOLERANCE`] ([`gap_eigenvalues`], for an eigengap search's
//!   grown ceilings, stops once the search's verdict is certain). A block
//!   wider than the wanted pairs finds repeated eigenvalues; the random
//!   starting block has a fixed seed. A component
//!   that stores at least a quarter of its pairs (a dense C) is applied as a
//!   dense matrix, one GEMM per block (a connected affinity built by
//!   [`NormalisedAffinity::from_dense`] is used as it is, without a copy).
//!   The basis restarts after three blocks (at least 64 vectors
//!   with a sparse operator): on C, whose spectrum beyond the clusters is
//!   small, short cycles of narrow blocks cost less than long ones.
//!
//! Both solve each connected component separately and merge the spectra, so
//! a disconnected graph is handled exactly: every component of two or more
//! entries has eigenvalue exactly `1` with eigenvector `∝ √d` on the
//! component (set exactly, not left to the solver), an isolated entry `i`
//! contributes the eigenpair `(0, e_i)`, and equal eigenvalues (such as
//! those exact 1s and 0s) are ordered by component (by smallest entry), then
//! by rank within the component. Each eigenvector is signed so that its
//! entry of largest magnitude is positive.
//!
//! Everything runs sequentially (faer with `Par::Seq`, own loops elsewhere)
//! except a large component's products: the sparse operator's, whose rows
//! are split over rayon's threads, each entry summed by one thread in a
//! fixed order; and, from `PARALLEL_ROWS` (4 096) entries on, the sparse
//! solver's dense products with its basis (Rayleigh–Ritz's `Qᵀ L Q`, `Q S`
//! and `L Q S`, Gram–Schmidt's `Qᵀ X` and `X − Q H`), whose rows are cut
//! into chunks of a fixed 2 048, each chunk one sequential faer `matmul` on
//! some thread and the chunks' partial `Qᵀ X` added in chunk order. So
//! results are bit-identical whatever the number of threads; below the
//! threshold (the paper's presets, n = 327) each product is one sequential
//! `matmul`, as before the split. Callers get their parallelism across
//! independent clusterings (agents, sweeps), and a single large clustering
//! (a large world's kNN graph) its products on every core.
//!
//! ```
//! use umwelt_cluster::affinity::NormalisedAffinity;
//! use umwelt_cluster::eigen::{leading_eigenpairs, Solver};
//! use umwelt_cluster::synthetic::PlantedBlocks;
//! let similarity = PlantedBlocks::dense(vec![30, 30], vec![0.8, 0.6], 0.01).sample(1);
//! let affinity = NormalisedAffinity::new(&similarity).unwrap();
//! let dense = leading_eigenpairs(&affinity, 3, 3, Solver::Dense).unwrap();
//! let sparse = leading_eigenpairs(&affinity, 3, 3, Solver::Sparse).unwrap();
//! assert_eq!(dense.values[0], 1.0);
//! for (d, s) in dense.values.iter().zip(&sparse.values) {
//!     assert!((d - s).abs() < 1e-9);
//! }
//! ```

use crate::ClusterError;
use crate::affinity::{NormalisedAffinity, Operator};
use crate::spectral::eigengap;
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::matrix_free::LinOp;
use faer::{Accum, ColMut, Mat, MatRef, Par};
use multiversion::multiversion;
use products::{row_product, transposed_product};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::fmt;

mod products;

/// Largest connected component (in entries) that [`Solver::for_affinity`]
/// still hands to the dense solver; larger ones go to the sparse solver.
///
/// Chosen by measurement (`benches/cluster.rs`: planted 4-block matrices
/// like simulation 2's C, 2-core machine, release build, criterion medians):
///
/// | n     | stored values        | dense (all pairs) | sparse, 11 values (`Auto`) | sparse, 4 pairs (`Fixed(4)`) |
/// |-------|----------------------|-------------------|----------------------------|------------------------------|
/// | 350   | 122 k (every pair)   | 24.7 ms           | 24.3 ms                    | 10.1 ms                      |
/// | 500   | 250 k (every pair)   | 58.9 ms           | 41.6 ms                    | 18.5 ms                      |
/// | 2000  | 4.0 M (every pair)   | 3.52 s            | 512 ms                     | 247 ms                       |
/// | 20000 | 2.2 M (sparse blocks)| — (≈ 1 h, 6.4 GB) | ≈ 5 s (not benched)        | 624 ms                       |
///
/// (The table predates the dense operator below; with CSR products the
/// default `Auto` request broke even near n = 350.)
///
/// Since the sparse solver applies a matrix that stores most of its pairs as
/// one dense GEMM per block, it wins well below that: on a simulation-2 C
/// (n = 327, every pair stored) a whole `spectral` call costs 104 M
/// instructions on the dense path against 23 M (`Fixed(4)`) and 45 M (`Auto`)
/// on the sparse one (callgrind, 12-13, with wider blocks than now: see
/// [`OVERSAMPLING`]; the sparse path is cheaper since, 12.8 M and 21.5 M). The
/// dense path's cost falls as n³, so the switch sat at 160, where both were a
/// few million instructions; it was not re-measured with the narrower blocks,
/// which can only move it lower.
pub const DENSE_MAX_N: usize = 160;

/// Largest residual `‖L y − θ y‖` the sparse solver accepts for an eigenpair
/// whose eigenvector is wanted (`‖L‖ ≤ 1`). The eigenvalue is then within
/// this distance of a true one, and within its square over the gap to the
/// rest of the spectrum.
pub const RESIDUAL_TOLERANCE: f64 = 1e-10;

/// Largest residual the sparse solver accepts for a pair whose eigenvalue
/// only is wanted (the eigengap of [`K::Auto`](crate::K::Auto)): the
/// eigenvalue is then within this distance of a true one (in practice within
/// about 1e-4, as the error shrinks with the residual's square). Tighter
/// values cost many restarts in the dense bulk of a large spectrum.
pub const VALUE_TOLERANCE: f64 = 1e-3;

/// Extra vectors in the sparse solver's block beyond the wanted pairs.
///
/// With `KRYLOV_BLOCKS`, chosen by measurement on the sim2 preset's C
/// (n = 327, `spectral_affinity`, `Fixed(4)` / `Auto`, callgrind): 8 extra
/// vectors 16.2 M / 28.9 M instructions, 2 extra vectors (and the eight-lane
/// sums of `orthonormalise`) 10.0 M / 18.7 M; and on a 300² world's kNN
/// graph (n = 12 857, `Auto`, k = 13, wall time on a loaded machine): 8
/// extra vectors and five blocks 3.36 s, 2 and three blocks 1.27 s; the same
/// labels.
pub const OVERSAMPLING: usize = 2;

/// The sparse solver's Krylov basis holds this many blocks beyond the first
/// before a restart (and at least [`MIN_BASIS`] vectors with a sparse
/// operator): a block gains about 50× in residual per product on a C, whose
/// spectrum beyond the clusters is small, and short cycles spend less on
/// Rayleigh–Ritz (its `d × d` eigendecomposition and `d² n` projection)
/// than a long basis saves in restarts. (Measured with sequential basis
/// products; on a component of `PARALLEL_ROWS` entries or more they are
/// split over threads, which makes the projection cheaper there; not
/// re-measured.)
const KRYLOV_BLOCKS: usize = 2;

/// Smallest Krylov basis of the sparse solver before a restart, with a
/// sparse operator.
const MIN_BASIS: usize = 64;

/// Restarts after which the sparse solver gives up.
const MAX_RESTARTS: usize = 500;

/// A new basis vector is dropped as linearly dependent when projecting out
/// the basis leaves less than this fraction of its norm.
const DROP_TOLERANCE: f64 = 1e-10;

/// Seed of the sparse solver's random starting block. The eigenpairs do not
/// depend on the clustering seed.
const START_SEED: u64 = 0x5EED_5EED_5EED_5EED;

/// Which eigensolver computes the embedding.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Solver {
    /// Dense self-adjoint eigendecomposition (faer), per connected component.
    Dense,
    /// Thick-restart block Lanczos on the sparse operator, per connected
    /// component.
    Sparse,
}

impl Solver {
    /// The solver used when none is asked for: [`Solver::Dense`] when the
    /// largest connected component has at most [`DENSE_MAX_N`] entries,
    /// [`Solver::Sparse`] otherwise.
    pub fn for_affinity(affinity: &NormalisedAffinity) -> Self {
        if affinity.largest_component() <= DENSE_MAX_N {
            Solver::Dense
        } else {
            Solver::Sparse
        }
    }
}

impl fmt::Display for Solver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Solver::Dense => "dense",
            Solver::Sparse => "sparse",
        })
    }
}

/// The leading eigenpairs of a normalised affinity.
#[derive(Clone, Debug, PartialEq)]
pub struct Eigenpairs {
    /// Eigenvalues, descending.
    pub values: Vec<f64>,
    /// How many leading pairs have accurate eigenvectors (residual at most
    /// [`RESIDUAL_TOLERANCE`]); the others only have accurate eigenvalues
    /// (residual at most [`VALUE_TOLERANCE`]). The dense solver makes every
    /// pair accurate.
    pub accurate: usize,
    /// Unit eigenvectors, column-major: vector `j` is
    /// `vectors[j * n..(j + 1) * n]`.
    vectors: Vec<f64>,
    /// Length of each eigenvector.
    n: usize,
}

impl Eigenpairs {
    /// The unit eigenvector of `values[j]`.
    ///
    /// # Panics
    /// If `j >= values.len()`.
    pub fn vector(&self, j: usize) -> &[f64] {
        assert!(j < self.values.len(), "eigenvector {j} was not computed");
        &self.vectors[j * self.n..(j + 1) * self.n]
    }
}

/// The leading eigenpairs of one connected component, in its local indices.
struct Spectrum {
    /// Eigenvalues, descending.
    values: Vec<f64>,
    /// Unit eigenvectors, one column per eigenvalue.
    vectors: Mat<f64>,
    /// How many leading pairs have residual at most `RESIDUAL_TOLERANCE`.
    accurate: usize,
}

impl Spectrum {
    /// Overwrites the leading pair with the exact one of a connected
    /// component: eigenvalue 1, eigenvector `√d / ‖√d‖` on its members.
    fn set_perron_pair(&mut self, degrees: &[f64], members: &[usize]) {
        let norm = members.iter().map(|&g| degrees[g]).sum::<f64>().sqrt();
        self.values[0] = 1.0;
        for (l, &g) in members.iter().enumerate() {
            self.vectors[(l, 0)] = degrees[g].sqrt() / norm;
        }
    }
}

/// The `min(count, n)` leading eigenpairs of `affinity` (largest eigenvalues
/// first), of which at least the first `min(vectors, count, n)` have accurate
/// eigenvectors, computed by `solver` on each connected component and merged
/// as the module documentation describes.
///
/// Fails only when the sparse solver does not converge.
pub fn leading_eigenpairs(
    affinity: &NormalisedAffinity,
    count: usize,
    vectors: usize,
    solver: Solver,
) -> Result<Eigenpairs, ClusterError> {
    solve(affinity, count, vectors, solver, None, Rest::Values)
}

/// The `min(count, n)` leading eigenvalues of `affinity`, converged only as
/// far as their eigengap ([`eigengap`]) reads them: the values on both
/// sides of the largest gap to [`VALUE_TOLERANCE`], the rest only until
/// they lie too low to hold a larger gap or to leave the search truncated
/// ([`truncated`](crate::spectral::truncated)). Those later values are the
/// solver's Ritz values then, lower bounds of the true ones, not converged.
///
/// This is how [`K::Auto`](crate::K::Auto)'s search reads a grown
/// ceiling: a large world's 16 or 24 leading values reach into the dense
/// bulk of its spectrum, where converging every value costs most of the
/// restarts (a 300² world's 21 values, measured when the ceiling doubled:
/// 15 restarts, 0.80 s, against 2). The sparse
/// solver settles the gap so when the affinity has at most one connected
/// component of two or more entries (a gap between components' spectra is
/// not known until each is converged); otherwise, and with the dense solver,
/// every value is converged as [`leading_eigenpairs`] converges them.
///
/// ```
/// use umwelt_cluster::affinity::NormalisedAffinity;
/// use umwelt_cluster::eigen::{gap_eigenvalues, leading_eigenpairs, Solver};
/// use umwelt_cluster::eigengap;
/// use umwelt_cluster::synthetic::PlantedBlocks;
/// let similarity = PlantedBlocks::dense(vec![90, 80, 100], vec![0.8, 0.6, 0.7], 0.01).sample(1);
/// let affinity = NormalisedAffinity::new(&similarity).unwrap();
/// let settled = gap_eigenvalues(&affinity, 21, Solver::Sparse, None).unwrap();
/// let converged = leading_eigenpairs(&affinity, 21, 0, Solver::Sparse).unwrap();
/// assert_eq!(eigengap(&settled.values), eigengap(&converged.values));
/// assert_eq!(eigengap(&settled.values), 3);
/// for (s, c) in settled.values.iter().zip(&converged.values).take(4) {
///     assert!((s - c).abs() < 1e-3);
/// }
/// ```
///
/// [`eigengap`]: crate::eigengap
pub fn gap_eigenvalues(
    affinity: &NormalisedAffinity,
    count: usize,
    solver: Solver,
    earlier: Option<&Eigenpairs>,
) -> Result<Eigenpairs, ClusterError> {
    let pairs = affinity.components().iter().filter(|c| c.len() > 1).count();
    let rest = if pairs <= 1 && count < affinity.n() {
        Rest::Gap
    } else {
        Rest::Values
    };
    solve(affinity, count, 0, solver, earlier, rest)
}

/// How far the sparse solver converges the pairs beyond those whose
/// eigenvectors are wanted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rest {
    /// Every eigenvalue to [`VALUE_TOLERANCE`].
    Values,
    /// As far as the eigengap reads them ([`gap_eigenvalues`]).
    Gap,
}

/// [`leading_eigenpairs`] again, from an earlier solve of the same affinity
/// whose eigenvectors are not all accurate (the eigenvalues that [`K::Auto`]
/// computes first): the sparse solver starts from `earlier`'s leading
/// vectors, restricted to each component (its starting block padded with
/// random columns), rather than from a random block, so the work already
/// done is not repeated. The dense solver ignores `earlier`. The result
/// meets the same tolerances as [`leading_eigenpairs`]'s; its values agree
/// with it within them, not bit for bit.
///
/// ```
/// use umwelt_cluster::affinity::NormalisedAffinity;
/// use umwelt_cluster::eigen::{leading_eigenpairs, refine_eigenpairs, Solver};
/// use umwelt_cluster::synthetic::PlantedBlocks;
/// let similarity = PlantedBlocks::dense(vec![90, 80, 100], vec![0.8, 0.6, 0.7], 0.01).sample(1);
/// let affinity = NormalisedAffinity::new(&similarity).unwrap();
/// let values = leading_eigenpairs(&affinity, 11, 0, Solver::Sparse).unwrap();
/// let refined = refine_eigenpairs(&affinity, &values, 3, 3, Solver::Sparse).unwrap();
/// let fresh = leading_eigenpairs(&affinity, 3, 3, Solver::Sparse).unwrap();
/// assert_eq!(refined.accurate, 3);
/// for (r, f) in refined.values.iter().zip(&fresh.values) {
///     assert!((r - f).abs() < 1e-9);
/// }
/// ```
///
/// [`K::Auto`]: crate::K::Auto
pub fn refine_eigenpairs(
    affinity: &NormalisedAffinity,
    earlier: &Eigenpairs,
    count: usize,
    vectors: usize,
    solver: Solver,
) -> Result<Eigenpairs, ClusterError> {
    solve(
        affinity,
        count,
        vectors,
        solver,
        Some(earlier),
        Rest::Values,
    )
}

/// [`leading_eigenpairs`], the sparse solver starting from `warm`'s vectors
/// when given.
fn solve(
    affinity: &NormalisedAffinity,
    count: usize,
    vectors: usize,
    solver: Solver,
    warm: Option<&Eigenpairs>,
    rest: Rest,
) -> Result<Eigenpairs, ClusterError> {
    let n = affinity.n();
    let count = count.min(n);
    let mut spectra = Vec::with_capacity(affinity.components().len());
    for (c, members) in affinity.components().iter().enumerate() {
        let wanted = count.min(members.len());
        let spectrum = if members.len() == 1 {
            Spectrum {
                values: vec![0.0],
                vectors: Mat::from_fn(1, 1, |_, _| 1.0),
                accurate: 1,
            }
        } else {
            let op = affinity.component_operator(c);
            let solved = match solver {
                Solver::Dense => {
                    dense_leading(op.to_dense().view(), wanted).map(|(values, vectors)| Spectrum {
                        values,
                        vectors,
                        accurate: wanted,
                    })
                }
                Solver::Sparse => {
                    let start = warm.map(|warm| {
                        let columns = warm.values.len();
                        Mat::from_fn(members.len(), columns, |l, j| warm.vector(j)[members[l]])
                    });
                    block_lanczos(&op, wanted, vectors.min(wanted), start.as_ref(), rest)
                }
            };
            let mut spectrum = solved.ok_or(ClusterError::NoConvergence {
                solver,
                size: members.len(),
            })?;
            spectrum.set_perron_pair(affinity.degrees(), members);
            spectrum
        };
        spectra.push(spectrum);
    }
    // Merge: by eigenvalue descending, then component, then rank.
    let mut candidates: Vec<(f64, usize, usize)> = spectra
        .iter()
        .enumerate()
        .flat_map(|(c, spectrum)| {
            spectrum
                .values
                .iter()
                .enumerate()
                .map(move |(r, &v)| (v, c, r))
        })
        .collect();
    candidates.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    candidates.truncate(count);
    let mut pairs = Eigenpairs {
        values: candidates.iter().map(|&(v, _, _)| v).collect(),
        accurate: candidates
            .iter()
            .take_while(|&&(_, c, r)| r < spectra[c].accurate)
            .count(),
        vectors: vec![0.0; n * count],
        n,
    };
    for (j, &(_, c, r)) in candidates.iter().enumerate() {
        let column = &mut pairs.vectors[j * n..(j + 1) * n];
        let local = spectra[c].vectors.col(r);
        for (l, &g) in affinity.components()[c].iter().enumerate() {
            column[g] = local[l];
        }
        orient(column);
    }
    Ok(pairs)
}

/// The `count` largest eigenvalues (descending) and their eigenvectors of the
/// symmetric matrix `a` (its lower triangle is read), or `None` if the dense
/// solver fails.
fn dense_leading(a: MatRef<'_, f64>, count: usize) -> Option<(Vec<f64>, Mat<f64>)> {
    let n = a.nrows();
    let mut s = Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let params = Default::default();
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        Par::Seq,
        params,
    ));
    self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        params,
    )
    .ok()?;
    // faer returns eigenvalues in ascending order.
    let s = s.column_vector();
    let values = (0..count).map(|j| s[n - 1 - j]).collect();
    let vectors = Mat::from_fn(n, count, |i, j| u[(i, n - 1 - j)]);
    Some((values, vectors))
}

/// The `count` leading eigenpairs of a component's operator by thick-restart
/// block Lanczos, at least the first `tight` of them accurate; `None` if it
/// does not converge within `MAX_RESTARTS`.
///
/// The basis grows block by block (`L` times the newest block, made
/// orthonormal to the whole basis) up to `max_dim` vectors; Rayleigh–Ritz then
/// gives the Ritz pairs `(Θ, Y)`. A restart keeps the `block` leading Ritz
/// vectors and grows the basis again from their residuals `R = L Y − Y Θ`,
/// so that `L Y = Y Θ + R` holds in the new basis and nothing the basis knew
/// about the wanted pairs is lost.
///
/// The starting block is random, or `start`'s leading columns (those that
/// are not zero on the component) padded with random ones, up to `block`.
///
/// The products with the basis (here and in [`orthonormalise`]) are
/// [`transposed_product`] and [`row_product`]: one sequential faer `matmul`
/// each on a small component, split over rayon's threads in fixed chunks of
/// rows on a large one, bit-identical whatever the number of threads.
fn block_lanczos(
    op: &Operator,
    count: usize,
    tight: usize,
    start: Option<&Mat<f64>>,
    rest: Rest,
) -> Option<Spectrum> {
    let n = op.n();
    let block = n.min(count + OVERSAMPLING);
    // A component that stores most of its pairs (C is dense by construction)
    // comes as a dense matrix, applied as one cache-friendly GEMM per block.
    let max_dim = n.min(match op {
        Operator::Dense(_) => block + KRYLOV_BLOCKS * block,
        Operator::Sparse(_) => (block + KRYLOV_BLOCKS * block).max(MIN_BASIS),
    });
    let mut q = Mat::<f64>::zeros(n, max_dim);
    let mut aq = Mat::<f64>::zeros(n, max_dim);
    // The products' scratch, for blocks of up to `block` vectors, reused.
    let mut scratch = MemBuffer::new(op.apply_scratch(block, Par::Seq));
    let mut d = 0;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(START_SEED);
    let warm: Vec<usize> = start.map_or(Vec::new(), |start| {
        (0..start.ncols())
            .filter(|&j| start.col(j).iter().any(|&x| x != 0.0))
            .take(block)
            .collect()
    });
    let mut next = Mat::from_fn(n, block, |i, j| match (start, warm.get(j)) {
        (Some(start), Some(&w)) => start[(i, w)],
        _ => rng.random_range(-1.0..1.0),
    });
    for _ in 0..MAX_RESTARTS {
        // Grow the basis from `next`.
        let mut invariant = false;
        while d < max_dim {
            let new = {
                let basis = q.as_ref().subcols(0, d);
                orthonormalise(basis, orthonormalise(basis, next))
            };
            let take = new.ncols().min(max_dim - d);
            if take == 0 {
                // The basis spans an invariant subspace.
                invariant = true;
                break;
            }
            let new = new.as_ref().subcols(0, take);
            q.as_mut().subcols_mut(d, take).copy_from(new);
            let images = aq.as_mut().subcols_mut(d, take);
            op.apply(images, new, Par::Seq, MemStack::new(&mut scratch));
            next = aq.as_ref().subcols(d, take).to_owned();
            d += take;
        }
        // Rayleigh–Ritz on the basis.
        let (basis, images) = (q.as_ref().subcols(0, d), aq.as_ref().subcols(0, d));
        let t = transposed_product(basis, images);
        let t = Mat::from_fn(d, d, |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
        let ritz = block.min(d);
        if ritz < count {
            return None;
        }
        let (theta, s) = dense_leading(t.as_ref(), ritz)?;
        let mut y = Mat::<f64>::zeros(n, ritz);
        let mut ay = Mat::<f64>::zeros(n, ritz);
        row_product(y.as_mut(), Accum::Replace, basis, s.as_ref(), 1.0);
        row_product(ay.as_mut(), Accum::Replace, images, s.as_ref(), 1.0);
        let mut residuals = ay.clone();
        for (j, &t) in theta.iter().enumerate().take(ritz) {
            let yj = y.col_as_slice(j);
            for (r, &yi) in residuals.col_as_slice_mut(j).iter_mut().zip(yj) {
                *r -= t * yi;
            }
        }
        let norms: Vec<f64> = (0..count)
            .map(|j| norm(residuals.col_as_slice(j)))
            .collect();
        let tolerance = |j: usize| {
            if j < tight {
                RESIDUAL_TOLERANCE
            } else {
                VALUE_TOLERANCE
            }
        };
        let converged = match rest {
            Rest::Values => norms.iter().enumerate().all(|(j, &r)| r <= tolerance(j)),
            Rest::Gap => gap_settled(&theta[..count], &norms, tolerance),
        };
        if converged || invariant || d == n {
            let accurate = norms
                .iter()
                .take_while(|&&r| r <= RESIDUAL_TOLERANCE)
                .count();
            y.truncate(n, count);
            return Some(Spectrum {
                values: theta[..count].to_vec(),
                vectors: y,
                accurate,
            });
        }
        q.as_mut().subcols_mut(0, ritz).copy_from(&y);
        aq.as_mut().subcols_mut(0, ritz).copy_from(&ay);
        // Locking: a pair already accurate (residual at most
        // RESIDUAL_TOLERANCE) keeps its Ritz vector in the basis, but its
        // residual, noise by now, is not grown from; the others grow in
        // narrower blocks, to a higher Krylov degree in the same basis.
        let open: Vec<usize> = (0..ritz)
            .filter(|&j| norms.get(j).is_none_or(|&r| r > RESIDUAL_TOLERANCE))
            .collect();
        next = if open.len() == ritz {
            residuals
        } else {
            Mat::from_fn(n, open.len(), |i, c| residuals[(i, open[c])])
        };
        d = ritz;
    }
    None
}

/// Whether the Ritz values `theta` (descending, with residual norms
/// `norms`) settle what an eigengap search reads from them: every pair meets
/// `tolerance` (as [`Rest::Values`] asks); or, the pairs `tolerance` holds
/// tighter than [`VALUE_TOLERANCE`] meeting it, the search's verdict is
/// certain already.
///
/// A Ritz value is at most the true eigenvalue of its rank (Cauchy
/// interlacing), and in practice each true one is at most the least of
/// `θ_i + ‖r_i‖` over the ranks `i` up to its own. So the gap after rank `j`
/// is at most `upper_j − θ_{j+1}`. The search is truncated for certain when
/// the last value exceeds every such bound; it is complete for certain, at
/// the largest gap `k` of `theta`, when the values up to the one after the
/// gap meet `tolerance` and every later gap's bound and the last value's
/// upper bound stay below the gap's least (`θ_{k−1} − upper_k`).
fn gap_settled(theta: &[f64], norms: &[f64], tolerance: impl Fn(usize) -> f64) -> bool {
    let within = |j: usize| norms[j] <= tolerance(j);
    let m = theta.len();
    if (0..m).all(within) {
        return true;
    }
    if m < 2 || !(0..m).all(|j| tolerance(j) >= VALUE_TOLERANCE || within(j)) {
        return false;
    }
    let upper: Vec<f64> = theta
        .iter()
        .zip(norms)
        .scan(f64::INFINITY, |least, (&t, &r)| {
            *least = least.min(t + r);
            Some(*least)
        })
        .collect();
    let gap_bound = |j: usize| upper[j] - theta[j + 1];
    if (0..m - 1).all(|j| gap_bound(j) < theta[m - 1]) {
        return true;
    }
    let k = eigengap(theta);
    let least = theta[k - 1] - upper[k];
    (0..=k).all(within) && (k..m - 1).all(|j| gap_bound(j) < least) && upper[m - 1] <= least
}

/// One round of block Gram–Schmidt: projects `block` off the orthonormal
/// `basis`, then orthonormalises its columns among themselves (modified
/// Gram–Schmidt), dropping those that keep less than `DROP_TOLERANCE` of
/// their norm. Applied twice, the result is orthonormal to working precision
/// ("twice is enough").
///
/// Norms and inner products are sums in eight lanes ([`norm`], [`dot`]),
/// many times cheaper than faer's overflow-safe `norm_l2` and a sequential
/// sum; the basis's vectors are of unit order, so nothing overflows or
/// underflows.
fn orthonormalise(basis: MatRef<'_, f64>, mut block: Mat<f64>) -> Mat<f64> {
    let before: Vec<f64> = (0..block.ncols())
        .map(|j| norm(block.col_as_slice(j)))
        .collect();
    if basis.ncols() > 0 {
        let h = transposed_product(basis, block.as_ref());
        row_product(block.as_mut(), Accum::Add, basis, h.as_ref(), -1.0);
    }
    let mut kept: Vec<usize> = Vec::with_capacity(block.ncols());
    for (j, &before) in before.iter().enumerate() {
        for &i in &kept {
            let (x, w) = block.two_cols_mut(i, j);
            project_out(contiguous(w), contiguous(x));
        }
        let norm = norm(block.col_as_slice(j));
        if norm > DROP_TOLERANCE * before && norm > 0.0 {
            for w in block.col_as_slice_mut(j) {
                *w /= norm;
            }
            kept.push(j);
        }
    }
    if kept.len() == block.ncols() {
        return block;
    }
    Mat::from_fn(block.nrows(), kept.len(), |i, c| block[(i, kept[c])])
}

/// `w ← w − (x · w) x`, a step of modified Gram–Schmidt against the unit
/// vector `x`.
#[multiversion(targets = "simd")]
fn project_out(w: &mut [f64], x: &[f64]) {
    let r = dot(x, w);
    for (wk, xk) in w.iter_mut().zip(x) {
        *wk -= r * xk;
    }
}

/// The Euclidean norm of `v`, for vectors whose squares neither overflow
/// nor underflow (the Lanczos basis's and its residuals): `√(v · v)`.
#[multiversion(targets = "simd")]
fn norm(v: &[f64]) -> f64 {
    dot(v, v).sqrt()
}

/// The inner product of `x` and `w` (of equal lengths), its products summed
/// in eight lanes, then the lanes and the remainder in order. Inlined into
/// [`project_out`] and [`norm`], which are compiled for the widest
/// instruction set the CPU has: each lane is a multiply then an add (never
/// fused), so the bits do not depend on which one runs.
#[inline(always)]
fn dot(x: &[f64], w: &[f64]) -> f64 {
    let ((xs, x_rest), (ws, w_rest)) = (x.as_chunks::<8>(), w.as_chunks::<8>());
    let mut lanes = [0.0; 8];
    for (a, b) in xs.iter().zip(ws) {
        for ((lane, &p), &q) in lanes.iter_mut().zip(a).zip(b) {
            *lane += p * q;
        }
    }
    lanes.iter().sum::<f64>() + x_rest.iter().zip(w_rest).map(|(p, q)| p * q).sum::<f64>()
}

/// A column of an owned matrix as a slice (owned matrices are column-major).
fn contiguous(c: ColMut<'_, f64>) -> &mut [f64] {
    c.try_as_col_major_mut()
        .expect("columns of an owned matrix are contiguous")
        .as_slice_mut()
}

/// Signs `v` so that its entry of largest magnitude (the first one on ties)
/// is positive.
fn orient(v: &mut [f64]) {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if x.abs() > v[best].abs() {
            best = i;
        }
    }
    if v[best] < 0.0 {
        for x in v.iter_mut() {
            *x = -*x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::PlantedBlocks;
    use faer::dyn_stack::StackReq;
    use faer::matrix_free::eigen::{
        PartialEigenParams, partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch,
    };
    use faer::{Col, MatMut};
    use proptest::prelude::*;
    use sprs::TriMat;

    /// `L + I`, whose spectrum lies in `[0, 2]`: faer's Lanczos finds the
    /// eigenvalues of largest magnitude, which for `L + I` are the largest
    /// of `L` (shifted by 1).
    #[derive(Debug)]
    struct Shifted<'a>(&'a Operator);

    impl LinOp<f64> for Shifted<'_> {
        fn apply_scratch(&self, rhs_ncols: usize, par: Par) -> StackReq {
            self.0.apply_scratch(rhs_ncols, par)
        }

        fn nrows(&self) -> usize {
            self.0.nrows()
        }

        fn ncols(&self) -> usize {
            self.0.ncols()
        }

        fn apply(
            &self,
            mut out: MatMut<'_, f64>,
            rhs: MatRef<'_, f64>,
            par: Par,
            stack: &mut MemStack,
        ) {
            self.0.apply(out.as_mut(), rhs, par, stack);
            out += rhs;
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

    /// Residual up to which faer's Lanczos locks an eigenpair of `L + I`.
    const ORACLE_TOLERANCE: f64 = 1e-12;

    /// The oracle: the `count` largest eigenvalues of `op` (descending), by
    /// faer's matrix-free (single-vector, Krylov–Schur restarted) Lanczos
    /// on `L + I`, from a random start. `op` must have more than 64 entries
    /// (faer's smallest basis).
    fn faer_leading(op: &Operator, count: usize) -> Vec<f64> {
        let n = op.n();
        let shifted = Shifted(op);
        let params = PartialEigenParams::default();
        let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch(
            &shifted,
            count,
            Par::Seq,
            params,
        ));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let start = Col::from_fn(n, |_| rng.random_range(-1.0..1.0));
        let mut vectors = Mat::zeros(n, count);
        let mut values = vec![0.0; count];
        let info = partial_self_adjoint_eigen(
            vectors.as_mut(),
            &mut values,
            &shifted,
            start.as_ref(),
            ORACLE_TOLERANCE,
            Par::Seq,
            MemStack::new(&mut mem),
            params,
        );
        assert_eq!(
            info.n_converged_eigen, count,
            "faer's Lanczos did not converge"
        );
        values.iter().map(|v| v - 1.0).collect()
    }

    proptest! {
        // A fixed seed and a bound on shrinking: faer's Lanczos may not return
        // on the degenerate inputs that shrinking a failure walks towards.
        #![proptest_config(ProptestConfig {
            cases: 32,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed),
            max_shrink_time: 20_000,
            ..ProptestConfig::default()
        })]

        /// The block Lanczos's leading eigenvalues are faer's, within the
        /// sum of the two solvers' residual tolerances (a Ritz value with
        /// residual `r` lies within `r` of an eigenvalue), on planted-block
        /// matrices like simulation 2's C: three to five objects, the last
        /// sometimes a weak background, every pair stored (a dense operator)
        /// or a few partners per entry (CSR, unless the component is small
        /// enough to store a quarter of its pairs).
        #[test]
        fn block_lanczos_matches_faers_lanczos(
            sizes in proptest::collection::vec(20usize..110, 3..=5),
            intra in proptest::collection::vec(0.3f64..0.9, 5),
            background: bool,
            inter in 0.001f64..0.02,
            sparse in proptest::option::of((6usize..24, 1usize..4)),
            count in 1usize..=10,
            seed: u64,
        ) {
            let mut intra = intra[..sizes.len()].to_vec();
            if background {
                intra[sizes.len() - 1] = 0.03;
            }
            let blocks = PlantedBlocks {
                intra_degree: sparse.map(|(intra, _)| intra),
                inter_degree: sparse.map(|(_, inter)| inter),
                ..PlantedBlocks::dense(sizes, intra, inter)
            };
            let affinity = NormalisedAffinity::new(&blocks.sample(seed)).unwrap();
            let largest = (0..affinity.components().len())
                .max_by_key(|&c| affinity.components()[c].len())
                .unwrap();
            let op = affinity.component_operator(largest);
            prop_assume!(op.n() > 64);
            let lanczos = block_lanczos(&op, count, count, None, Rest::Values).unwrap();
            prop_assert_eq!(lanczos.accurate, count);
            let oracle = faer_leading(&op, count);
            for (j, (b, f)) in lanczos.values.iter().zip(&oracle).enumerate() {
                prop_assert!(
                    (b - f).abs() <= RESIDUAL_TOLERANCE + ORACLE_TOLERANCE + 1e-14,
                    "eigenvalue {}: block Lanczos {} against faer {}", j, b, f
                );
            }
        }
    }

    #[test]
    fn components_are_merged_in_order() {
        // Component {0, 2} (weight 1), component {1, 3, 4} (a path), isolated 5.
        let mut t = TriMat::new((6, 6));
        for &(i, j, v) in &[(0, 2, 1.0), (1, 3, 0.5), (3, 4, 0.5)] {
            t.add_triplet(i, j, v);
            t.add_triplet(j, i, v);
        }
        let affinity = NormalisedAffinity::new(&t.to_csr()).unwrap();
        for solver in [Solver::Dense, Solver::Sparse] {
            let pairs = leading_eigenpairs(&affinity, 6, 6, solver).unwrap();
            // Spectra: {1, -1}, {1, 0, -1}, {0}.
            let expected = [1.0, 1.0, 0.0, 0.0, -1.0, -1.0];
            for (v, e) in pairs.values.iter().zip(expected) {
                assert!((v - e).abs() < 1e-12, "{:?}", pairs.values);
            }
            assert_eq!(pairs.accurate, 6);
            // Equal eigenvalues: by component. The Perron vectors are exact.
            let h = 0.5f64.sqrt();
            let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15);
            assert!(close(pairs.vector(0), &[h, 0.0, h, 0.0, 0.0, 0.0]));
            let p = pairs.vector(1);
            assert_eq!((p[0], p[2], p[5]), (0.0, 0.0, 0.0));
            assert!((p[3] - h).abs() < 1e-15 && (p[1] - 0.5).abs() < 1e-15);
            // Eigenvalue 0 twice: the path's (1, 0, -1)/√2 and the isolated
            // entry's e_5 (in an order left to rounding).
            let (z, e) = if pairs.vector(2)[5] == 1.0 {
                (pairs.vector(3), pairs.vector(2))
            } else {
                (pairs.vector(2), pairs.vector(3))
            };
            assert_eq!(e, &[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
            assert!(
                (z[1].abs() - h).abs() < 1e-12 && (z[1] + z[4]).abs() < 1e-12 && z[3].abs() < 1e-12
            );
        }
    }

    #[test]
    fn count_is_clamped_and_vectors_are_unit() {
        let s = PlantedBlocks::dense(vec![10, 15], vec![0.9, 0.4], 0.05).sample(2);
        let affinity = NormalisedAffinity::new(&s).unwrap();
        let pairs = leading_eigenpairs(&affinity, 40, 0, Solver::Dense).unwrap();
        assert_eq!(pairs.values.len(), 25);
        for j in 0..25 {
            let norm: f64 = pairs.vector(j).iter().map(|x| x * x).sum();
            assert!((norm - 1.0).abs() < 1e-12);
        }
        // The sparse solver on a component no larger than its basis is exact.
        let sparse = leading_eigenpairs(&affinity, 40, 0, Solver::Sparse).unwrap();
        assert_eq!(sparse.accurate, 25);
        for (d, s) in pairs.values.iter().zip(&sparse.values) {
            assert!((d - s).abs() < 1e-12);
        }
    }

    #[test]
    fn solver_by_size() {
        let small = PlantedBlocks::dense(vec![DENSE_MAX_N], vec![0.5], 0.0).sample(0);
        let affinity = NormalisedAffinity::new(&small).unwrap();
        assert_eq!(Solver::for_affinity(&affinity), Solver::Dense);
        // Two components of DENSE_MAX_N entries: still dense.
        let two = PlantedBlocks {
            inter: 0.0,
            ..PlantedBlocks::dense(vec![DENSE_MAX_N; 2], vec![0.5, 0.5], 0.0)
        };
        let affinity = NormalisedAffinity::new(&two.sample(0)).unwrap();
        assert_eq!(Solver::for_affinity(&affinity), Solver::Dense);
        let large = PlantedBlocks::dense(vec![DENSE_MAX_N + 1], vec![0.5], 0.0).sample(0);
        let affinity = NormalisedAffinity::new(&large).unwrap();
        assert_eq!(Solver::for_affinity(&affinity), Solver::Sparse);
        assert_eq!(Solver::Sparse.to_string(), "sparse");
    }

    #[test]
    fn a_solve_with_split_products_does_not_depend_on_the_number_of_threads() {
        let blocks = PlantedBlocks {
            intra_degree: Some(30),
            inter_degree: Some(3),
            ..PlantedBlocks::dense(vec![1600, 1800, 1500, 1700], vec![0.6, 0.5, 0.6, 0.4], 0.02)
        };
        let affinity = NormalisedAffinity::new(&blocks.sample(3)).unwrap();
        // One component, applied as CSR, large enough for split products.
        assert_eq!(affinity.components().len(), 1);
        assert!(matches!(
            *affinity.component_operator(0),
            Operator::Sparse(_)
        ));
        assert!(affinity.n() >= products::PARALLEL_ROWS + products::ROW_CHUNK);
        let solve = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| leading_eigenpairs(&affinity, 11, 4, Solver::Sparse).unwrap())
        };
        let bits = |pairs: &Eigenpairs| -> Vec<u64> {
            let vectors = (0..pairs.values.len()).flat_map(|j| pairs.vector(j).to_vec());
            pairs
                .values
                .iter()
                .copied()
                .chain(vectors)
                .map(f64::to_bits)
                .collect()
        };
        let one = solve(1);
        assert!(one.accurate >= 4);
        // The four planted blocks: four eigenvalues near 1, then a gap.
        assert!(
            one.values[3] > 0.9 && one.values[4] < 0.5,
            "{:?}",
            one.values
        );
        for threads in [2, 3] {
            let many = solve(threads);
            assert_eq!(many.accurate, one.accurate, "{threads} threads");
            assert_eq!(bits(&many), bits(&one), "{threads} threads");
        }
    }

    #[test]
    fn orientation_makes_the_largest_entry_positive() {
        let mut v = [0.1, -0.7, 0.7, 0.2];
        orient(&mut v);
        assert_eq!(v, [-0.1, 0.7, -0.7, -0.2]);
        let mut w = [0.0, 0.3, -0.2];
        orient(&mut w);
        assert_eq!(w, [0.0, 0.3, -0.2]);
    }
}
