//! Monte Carlo throughput: agents per second of `umwelt study` for sim1 and
//! sim2, with 1 and 2 threads (each iteration a whole study, outputs included).
//!
//! `cargo bench --bench study`

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use umwelt::study::{StudyOptions, study};

fn agents_per_second(c: &mut Criterion) {
    let mut group = c.benchmark_group("study");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(200));
    for (preset, agents) in [("sim1", 400), ("sim2", 64)] {
        group.throughput(Throughput::Elements(agents as u64));
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let out = std::env::temp_dir().join(format!(
                "umwelt-bench-study-{}-{preset}-{threads}",
                std::process::id()
            ));
            group.bench_with_input(
                BenchmarkId::new(preset, format!("threads-{threads}")),
                &threads,
                |b, _| {
                    b.iter(|| {
                        let _ = std::fs::remove_dir_all(&out);
                        pool.install(|| {
                            study(&StudyOptions {
                                source: preset.into(),
                                agents,
                                out: Some(out.clone()),
                                ..StudyOptions::default()
                            })
                            .expect("the study runs")
                            .rows
                        })
                    });
                },
            );
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    group.finish();
}

criterion_group!(benches, agents_per_second);
criterion_main!(benches);
