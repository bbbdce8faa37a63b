//! Clusters a `C.npy` (as `umwelt run` writes it) as `umwelt` does — the
//! affinity straight from the dense matrix, then `spectral_affinity` — and
//! prints k, the eigenvalues and the time: for timing or profiling the
//! clustering of a given C on its own (e.g. under callgrind with
//! `--toggle-collect='*spectral_affinity*'`).
//!
//! ```text
//! umwelt run sim2 --out /tmp/sim2
//! cargo run --release -p umwelt-cluster --example cluster_npy -- /tmp/sim2/C.npy 4
//! cargo run --release -p umwelt-cluster --example cluster_npy -- /tmp/sim2/C.npy auto
//! ```

use ndarray::Array2;
use std::time::Instant;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::{K, SpectralOptions, spectral_affinity};

type Error = Box<dyn std::error::Error>;

fn main() {
    if let Err(e) = run() {
        eprintln!("cluster_npy: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, k] = args.as_slice() else {
        return Err("usage: cluster_npy C.npy <k|auto>".into());
    };
    let k = match k.as_str() {
        "auto" => K::Auto,
        k => K::Fixed(k.parse()?),
    };
    let c: Array2<f64> = ndarray_npy::read_npy(path)?;
    let start = Instant::now();
    let affinity = NormalisedAffinity::from_dense(c.view())?;
    let options = SpectralOptions {
        k,
        ..SpectralOptions::default()
    };
    let clustering = spectral_affinity(&affinity, &options)?;
    let seconds = start.elapsed().as_secs_f64();
    println!(
        "{path}: n = {}, k = {}, {} solver, {seconds:.4} s\neigenvalues {:?}",
        c.nrows(),
        clustering.k,
        clustering.solver,
        clustering.eigenvalues
    );
    Ok(())
}
