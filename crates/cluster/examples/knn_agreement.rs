//! Does the sparse k-nearest-neighbour path cluster a C as the dense one does?
//!
//! For each `C.npy` given (as `umwelt run` writes it), clusters C densely
//! (`NormalisedAffinity::from_dense`) and through [`knn_similarity`] for
//! several neighbour counts, with `K::Fixed(k)` (`k` the dense `K::Auto`'s)
//! and `K::Auto`, and prints, for each count: the stored pairs, the ARI
//! between the two paths' labels over every entry and over the entries that
//! are not mixed (`truth.npy` next to `C.npy`: −2), both k, the largest
//! eigenvalue difference and the kNN path's time.
//!
//! ```text
//! umwelt run sim2 --out /tmp/sim2
//! cargo run --release -p umwelt-cluster --example knn_agreement -- /tmp/sim2/C.npy [--neighbours 8,32]
//! ```

use ndarray::{Array1, Array2};
use std::path::Path;
use std::time::Instant;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::{
    Clustering, DEFAULT_NEIGHBOURS, K, SpectralOptions, adjusted_rand_index, knn_similarity,
    spectral_affinity,
};

/// The truth's label of a mixed entry.
const MIXED: i32 = -2;

type Error = Box<dyn std::error::Error>;

fn main() {
    if let Err(e) = compare_all() {
        eprintln!("knn_agreement: {e}");
        std::process::exit(2);
    }
}

fn compare_all() -> Result<(), Error> {
    let mut counts = vec![4, 8, 16, DEFAULT_NEIGHBOURS, 64];
    let mut paths = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--neighbours" {
            let list = args.next().ok_or("--neighbours needs a list, e.g. 8,32")?;
            counts = list.split(',').map(str::parse).collect::<Result<_, _>>()?;
        } else {
            paths.push(arg);
        }
    }
    if paths.is_empty() {
        return Err("usage: knn_agreement C.npy... [--neighbours 8,32]".into());
    }
    counts.sort_unstable();
    counts.dedup();
    for path in paths {
        compare(&path, &counts).map_err(|e| format!("{path}: {e}"))?;
    }
    Ok(())
}

fn compare(path: &str, counts: &[usize]) -> Result<(), Error> {
    let c: Array2<f64> = ndarray_npy::read_npy(path)?;
    let n = c.nrows();
    let truth_path = Path::new(path).with_file_name("truth.npy");
    let kept: Vec<bool> = if truth_path.exists() {
        let truth: Array1<i32> = ndarray_npy::read_npy(truth_path)?;
        truth.iter().map(|&t| t != MIXED).collect()
    } else {
        vec![true; n]
    };
    let dense = NormalisedAffinity::from_dense(c.view())?;
    let options = |k| SpectralOptions {
        k,
        ..SpectralOptions::default()
    };
    let start = Instant::now();
    let dense_auto = spectral_affinity(&dense, &options(K::Auto))?;
    let dense_seconds = start.elapsed().as_secs_f64();
    let k = dense_auto.k;
    let dense_fixed = spectral_affinity(&dense, &options(K::Fixed(k)))?;
    let mixed = kept.iter().filter(|&&k| !k).count();
    println!(
        "{path}: n = {n} ({mixed} mixed), dense k auto = {k}, dense auto clustering {dense_seconds:.3} s"
    );
    println!(
        "neighbours  stored  fixed ARI (all / not mixed)  max |Δλ|  auto ARI (all / not mixed)  k  max |Δλ|  knn + Fixed (s)"
    );
    for &neighbours in counts {
        let start = Instant::now();
        let knn = knn_similarity(n, neighbours, |i, out| {
            out.iter_mut().zip(c.row(i)).for_each(|(o, &v)| *o = v);
        })?;
        let affinity = NormalisedAffinity::new(&knn)?;
        let fixed = spectral_affinity(&affinity, &options(K::Fixed(k)))?;
        let seconds = start.elapsed().as_secs_f64();
        let auto = spectral_affinity(&affinity, &options(K::Auto))?;
        let (fixed_all, fixed_kept) = agreement(&dense_fixed, &fixed, &kept);
        let (auto_all, auto_kept) = agreement(&dense_auto, &auto, &kept);
        println!(
            "{neighbours:>10}  {:>6}  {fixed_all:>13.4} / {fixed_kept:.4}  {:>8.1e}  {auto_all:>12.4} / {auto_kept:.4}  {:>2}  {:>8.1e}  {seconds:>15.3}",
            knn.nnz(),
            largest_difference(&dense_fixed, &fixed),
            auto.k,
            largest_difference(&dense_auto, &auto),
        );
    }
    Ok(())
}

/// The ARI between two clusterings' labels, over every entry and over the
/// entries `kept`.
fn agreement(a: &Clustering, b: &Clustering, kept: &[bool]) -> (f64, f64) {
    let only = |labels: &[usize]| -> Vec<usize> {
        labels
            .iter()
            .zip(kept)
            .filter(|&(_, &k)| k)
            .map(|(&l, _)| l)
            .collect()
    };
    (
        adjusted_rand_index(&a.labels, &b.labels),
        adjusted_rand_index(&only(&a.labels), &only(&b.labels)),
    )
}

/// The largest difference between the eigenvalues both clusterings report.
fn largest_difference(a: &Clustering, b: &Clustering) -> f64 {
    a.eigenvalues
        .iter()
        .zip(&b.eigenvalues)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
