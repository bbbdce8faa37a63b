//! Clusters a `C.npy` or a `counts.npy` (as `umwelt run` writes them) as
//! `umwelt` does — the affinity straight from the dense C, or the sparse
//! k-nearest-neighbour similarity read row by row (`--neighbours N`, as
//! `umwelt` does from 5 000 entries on: on a `counts.npy`, selected on the
//! integer counts in place, `knn_ranked`), then `spectral_affinity` — and
//! prints k, the eigenvalues and the time of each step: for timing or
//! profiling the clustering of a given C on its own (e.g. under callgrind
//! with `--toggle-collect='*spectral_affinity*'`).
//!
//! A `counts.npy` (unsigned integers) needs the number of scenes it counts,
//! `--scenes S` (`summary.json`'s `scenes`): C is then `counts / S`, the
//! bits of `umwelt`'s C.
//!
//! ```text
//! umwelt run sim2 --out /tmp/sim2
//! cargo run --release -p umwelt-cluster --example cluster_npy -- /tmp/sim2/C.npy 4
//! cargo run --release -p umwelt-cluster --example cluster_npy -- /tmp/sim2/C.npy auto
//! umwelt run sim2 --set 'world.shape=[300,300]' --set objects.count=12 --k auto --out /tmp/s300
//! cargo run --release -p umwelt-cluster --example cluster_npy -- /tmp/s300/counts.npy auto \
//!     --scenes 351 --neighbours 32
//! ```

use ndarray::Array2;
use std::time::Instant;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::{K, SpectralOptions, knn_ranked, knn_similarity, spectral_affinity};

type Error = Box<dyn std::error::Error>;

fn main() {
    if let Err(e) = run() {
        eprintln!("cluster_npy: {e}");
        std::process::exit(2);
    }
}

/// C as `umwelt` reads it: a dense `f64` matrix, or counts over a number of
/// scenes, each row `counts / scenes`.
enum Similarity {
    Dense(Array2<f64>),
    Counts(Array2<u32>, f64),
}

impl Similarity {
    fn read(path: &str, scenes: Option<u32>) -> Result<Self, Error> {
        if let Ok(c) = ndarray_npy::read_npy::<_, Array2<f64>>(path) {
            return Ok(Self::Dense(c));
        }
        let counts = match ndarray_npy::read_npy::<_, Array2<u8>>(path) {
            Ok(c) => c.mapv(u32::from),
            Err(_) => match ndarray_npy::read_npy::<_, Array2<u16>>(path) {
                Ok(c) => c.mapv(u32::from),
                Err(_) => ndarray_npy::read_npy::<_, Array2<u32>>(path)?,
            },
        };
        let scenes = scenes.ok_or("counts need --scenes S")?;
        Ok(Self::Counts(counts, f64::from(scenes.max(1))))
    }

    fn n(&self) -> usize {
        match self {
            Self::Dense(c) => c.nrows(),
            Self::Counts(c, _) => c.nrows(),
        }
    }

    fn row(&self, i: usize, out: &mut [f64]) {
        match self {
            Self::Dense(c) => out.iter_mut().zip(c.row(i)).for_each(|(o, &v)| *o = v),
            Self::Counts(c, scenes) => out
                .iter_mut()
                .zip(c.row(i))
                .for_each(|(o, &v)| *o = f64::from(v) / scenes),
        }
    }
}

fn run() -> Result<(), Error> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: cluster_npy FILE.npy <k|auto> [--scenes S] [--neighbours N]";
    let (Some(path), Some(k)) = (args.next(), args.next()) else {
        return Err(usage.into());
    };
    let k = match k.as_str() {
        "auto" => K::Auto,
        k => K::Fixed(k.parse()?),
    };
    let (mut scenes, mut neighbours) = (None, None);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or(usage)?;
        match flag.as_str() {
            "--scenes" => scenes = Some(value.parse()?),
            "--neighbours" => neighbours = Some(value.parse()?),
            _ => return Err(usage.into()),
        }
    }
    let c = Similarity::read(&path, scenes)?;
    let n = c.n();
    let start = Instant::now();
    let affinity = match (neighbours, &c) {
        // Counts are selected on in place, as `umwelt` selects them.
        (Some(neighbours), Similarity::Counts(counts, scenes)) => {
            let row = |i| counts.row(i).to_slice().expect("standard layout");
            let value = |count: u32| f64::from(count) / scenes;
            NormalisedAffinity::new(&knn_ranked(n, neighbours, row, value)?)?
        }
        (Some(neighbours), Similarity::Dense(_)) => {
            NormalisedAffinity::new(&knn_similarity(n, neighbours, |i, out| c.row(i, out))?)?
        }
        (None, Similarity::Dense(c)) => NormalisedAffinity::from_dense(c.view())?,
        (None, Similarity::Counts(..)) => {
            let mut dense = Array2::zeros((n, n));
            for (i, mut row) in dense.rows_mut().into_iter().enumerate() {
                c.row(i, row.as_slice_mut().expect("standard layout"));
            }
            NormalisedAffinity::from_dense(dense.view())?
        }
    };
    let built = start.elapsed().as_secs_f64();
    let options = SpectralOptions {
        k,
        ..SpectralOptions::default()
    };
    let clustering = spectral_affinity(&affinity, &options)?;
    let seconds = start.elapsed().as_secs_f64() - built;
    println!(
        "{path}: n = {n}, {} stored, k = {}, {} solver, affinity {built:.4} s, clustering {seconds:.4} s\neigenvalues {:?}",
        affinity.nnz(),
        clustering.k,
        clustering.solver,
        clustering.eigenvalues
    );
    Ok(())
}
