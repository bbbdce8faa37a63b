//! Spectral clustering benchmarks: dense against sparse eigensolving of the
//! normalised affinity, and the whole `spectral` call, on planted-block
//! matrices shaped like simulation 2's C (three objects and a weak
//! background).
//!
//! * `eigen/dense/n`: faer's full dense eigendecomposition, which serves any
//!   request (it always computes the whole spectrum).
//! * `eigen/sparse_k4/n`: 4 leading eigenpairs with accurate eigenvectors,
//!   what `spectral` asks for with `K::Fixed(4)`.
//! * `eigen/sparse_auto/n`: 11 leading eigenvalues, what `spectral` asks for
//!   first with `K::Auto` (`max_k = 10`).
//! * `spectral/auto/350`: the whole default call on a simulation-2-sized C.
//! * `spectral/sim2/fixed4` and `spectral/sim2/auto`: clustering the sim2
//!   preset's own C (327 entries) as `umwelt run sim2` does (affinity from
//!   the integer counts, then `spectral_affinity`), with the preset's `k = 4`
//!   and with `K::Auto`, on one thread.
//! * `run/sim2`: `umwelt run sim2` end to end (world, exploration on all
//!   threads, clustering, `.npy` outputs, figures and summary).
//!
//! Up to n = 2000 every pair is stored, as in the paper's C. At n = 20000 the
//! blocks are sparse (about 110 stored values per row): storing every pair
//! would take 400 M values (4.8 GB). The dense solver is skipped there: it
//! needs the dense matrix and its eigenvectors (2 × 3.2 GB) and, from its
//! cubic cost (3.5 s at n = 2000), about an hour. `sparse_auto` is skipped
//! there too (≈ 5 s a call, a minute for ten samples), to keep the whole
//! benchmark near a minute.

mod common;

use common::sim2_counts;
use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use umwelt::agent::dense_affinity;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::eigen::{Solver, leading_eigenpairs};
use umwelt_cluster::synthetic::PlantedBlocks;
use umwelt_cluster::{K, SpectralOptions, spectral, spectral_affinity};

/// Four blocks of about `n / 4` entries: three objects (intra 0.65), a background
/// (intra 0.03), noise up to 0.01 between blocks. Every pair is stored up to
/// n = 2000; beyond, each entry draws 50 partners in its block and 5 outside.
fn sim2_like(n: usize) -> PlantedBlocks {
    let q = n / 4;
    let blocks = PlantedBlocks::dense(
        vec![q, q, q, n - 3 * q],
        vec![0.65, 0.65, 0.65, 0.03],
        0.005,
    );
    if n <= 2000 {
        blocks
    } else {
        PlantedBlocks {
            intra_degree: Some(50),
            inter_degree: Some(5),
            ..blocks
        }
    }
}

fn eigensolvers(c: &mut Criterion) {
    let mut group = c.benchmark_group("eigen");
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_millis(500));
    for n in [350, 500, 2000, 20000] {
        let affinity = NormalisedAffinity::new(&sim2_like(n).sample(1)).expect("valid matrix");
        if n <= 2000 {
            group.bench_with_input(BenchmarkId::new("dense", n), &affinity, |b, a| {
                b.iter(|| leading_eigenpairs(black_box(a), 11, 11, Solver::Dense).expect("dense"));
            });
            group.bench_with_input(BenchmarkId::new("sparse_auto", n), &affinity, |b, a| {
                b.iter(|| leading_eigenpairs(black_box(a), 11, 0, Solver::Sparse).expect("sparse"));
            });
        }
        group.bench_with_input(BenchmarkId::new("sparse_k4", n), &affinity, |b, a| {
            b.iter(|| leading_eigenpairs(black_box(a), 4, 4, Solver::Sparse).expect("sparse"));
        });
    }
    group.finish();
}

fn whole_call(c: &mut Criterion) {
    let mut group = c.benchmark_group("spectral");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_millis(500));
    let similarity = sim2_like(350).sample(1);
    group.bench_function("auto/350", |b| {
        b.iter(|| {
            spectral(black_box(&similarity), &SpectralOptions::default()).expect("clustering")
        });
    });
    let counts = sim2_counts();
    for (name, k) in [("sim2/fixed4", K::Fixed(4)), ("sim2/auto", K::Auto)] {
        let options = SpectralOptions {
            k,
            ..SpectralOptions::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let affinity = dense_affinity(black_box(&counts), None).expect("valid");
                spectral_affinity(&affinity, &options).expect("clustering")
            });
        });
    }
    group.finish();
}

fn end_to_end(c: &mut Criterion) {
    let mut group = c.benchmark_group("run");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(3));
    let out = std::env::temp_dir().join(format!("umwelt-bench-run-{}", std::process::id()));
    let options = umwelt::run::RunOptions {
        source: "sim2".into(),
        out: Some(out.clone()),
        ..umwelt::run::RunOptions::default()
    };
    group.bench_function("sim2", |b| {
        b.iter(|| {
            umwelt::run::run(&options)
                .expect("sim2 runs")
                .findings
                .memory_size
        });
    });
    group.finish();
    let _ = std::fs::remove_dir_all(out);
}

criterion_group!(benches, eigensolvers, whole_call, end_to_end);
criterion_main!(benches);
