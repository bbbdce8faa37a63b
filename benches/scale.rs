//! Large worlds: a whole `umwelt run` of sim2 scaled up (100² with 4 objects,
//! 200² with 8; `--k auto`), outputs included, with the run's own stage times
//! and peak memory printed once per size, so the bench says where the time
//! and the bytes go as n grows.
//!
//! `cargo bench --bench scale`; the 300² and 500² figures of the README come
//! from `umwelt run sim2 --set 'world.shape=[S,S]' --set objects.count=O --k auto --profile`.

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use umwelt::run::{RunOptions, Summary, run};

fn options(side: usize, objects: usize, out: &std::path::Path) -> RunOptions {
    RunOptions {
        source: "sim2".into(),
        out: Some(out.to_path_buf()),
        sets: vec![
            format!("world.shape=[{side},{side}]"),
            format!("objects.count={objects}"),
            "cluster.k=\"auto\"".into(),
        ],
        ..RunOptions::default()
    }
}

/// The stage shares of one run, as the bench's note on where the time goes.
fn describe(side: usize, summary: &Summary) {
    let t = &summary.timing;
    let n = summary.findings.memory_size;
    let rss = summary.peak_rss_bytes.unwrap_or(0);
    eprintln!(
        "scale {side}x{side}: n = {n}, k = {}, ARI {:.3}, {} objects recovered; total {:.2} s \
         (explore {:.2}, merge {:.2}, cluster {:.2}, output {:.2}); peak RSS {:.2} GB = {:.1} bytes per pair",
        summary.findings.k,
        summary.findings.metrics.ari,
        summary.findings.metrics.objects_recovered,
        t.total,
        t.exploration(),
        t[umwelt::profile::Stage::Merge],
        t[umwelt::profile::Stage::Cluster],
        t[umwelt::profile::Stage::Output],
        rss as f64 / 1e9,
        rss as f64 / (n * n) as f64,
    );
}

fn scale(c: &mut Criterion) {
    let mut group = c.benchmark_group("scale");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100));
    for (side, objects) in [(100, 4), (200, 8)] {
        let out =
            std::env::temp_dir().join(format!("umwelt-bench-scale-{}-{side}", std::process::id()));
        let summary = run(&options(side, objects, &out)).expect("the run completes");
        describe(side, &summary);
        group.throughput(Throughput::Elements(summary.findings.scenes as u64));
        group.bench_with_input(
            BenchmarkId::new(format!("{side}x{side}"), format!("{objects}-objects")),
            &side,
            |b, _| b.iter(|| run(&options(side, objects, &out)).expect("the run completes")),
        );
        let _ = std::fs::remove_dir_all(&out);
    }
    group.finish();
}

criterion_group!(benches, scale);
criterion_main!(benches);
