//! The cost of recording: a full simulation-2 run (the `sim2` preset: 50×50
//! world, three 20×20 objects, 3×3 sensor with the paper's filter, threshold
//! 0.4 minmax, V = 10, 350 changes, p_env 0.05) explored in the batches `umwelt run` uses, without
//! and with an MCAP recorder; and the log's size per scene and per triplet.
//!
//! Before criterion's measurements it prints, on a pool of 2 threads, the
//! ratio with/without of the median wall time and of the process's CPU time
//! (all threads, from `/proc/self/stat`; the wall ratio depends on what else
//! the machine runs) of the exploration alone: the recorder's own cost, from
//! creating the log to its fsync and rename, against the same exploration
//! without a recorder; and the ratio of the exploration's stage times (the
//! `record` stage plus the exploration's, thread time summed over the
//! batches, as `umwelt run --profile` shows them), medians. It does so for
//! each lever: the default LZ4, zstd (with 0, 1 or 2 worker threads beside
//! the writer thread), no compression, a lean log without the scenes' images
//! (`record.images = false`), and smaller chunks. Then it compares
//! the whole `umwelt run sim2` (world, exploration, clustering, figures and
//! outputs) with and without `--record`.
//!
//! `cargo bench --bench record`

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion, Throughput};
use umwelt::config::Config;
use umwelt::run::{self, RunOptions};
use umwelt_explore::{Agent, Algorithm, Counts};
use umwelt_record::{Compression, RecordOptions, RecordStats, Recorder};
use umwelt_world::WorldSpec;

fn sim2() -> WorldSpec<2> {
    Config::preset("sim2", &[]).unwrap().world_spec().unwrap()
}

/// The exploration's counts and its stages' thread time.
fn explore(agent: &Agent<2>) -> (Counts, Duration) {
    let explorer = agent.explorer(Algorithm::Fast);
    let scenes = agent.plan.len();
    let ends = run::snapshot_ends(scenes);
    let mut explored = explorer.explore(&run::batches(scenes, &ends), &ends, &|_| {});
    let counts = explored.counts.pop().expect("the counts after every scene");
    (counts, explored.stages.total())
}

/// What the recording wrote, and the exploration's stages' thread time (`record` included).
fn explore_and_record(
    agent: &Agent<2>,
    path: &Path,
    options: RecordOptions,
) -> (RecordStats, Duration) {
    let recorder =
        Recorder::with_options(path, r#"{"preset": "sim2"}"#, 1, agent, options).unwrap();
    let explorer = agent.explorer(Algorithm::Fast);
    let scenes = agent.plan.len();
    let ends = run::snapshot_ends(scenes);
    let mut explored = explorer.explore_with(&run::batches(scenes, &ends), &ends, &|_| {}, |r| {
        recorder.observer(r)
    });
    let counts = explored.counts.pop().expect("the counts after every scene");
    (
        recorder.finish(&counts, "{}").unwrap(),
        explored.stages.total(),
    )
}

/// Removes the previous log: overwriting a file just written makes ext4 flush
/// it on close, milliseconds that belong to the file system, not the recorder.
fn fresh(path: &Path) {
    let _ = std::fs::remove_file(path);
}

/// CPU time of the whole process (every thread), if `/proc` tells it.
fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the 12th and 13th.
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

fn median(mut times: Vec<Duration>) -> Duration {
    times.sort_unstable();
    times[times.len() / 2]
}

/// Interleaved runs without and with recording under `options`: ratios of
/// wall and CPU time, and the log's size.
fn report(agent: &Agent<2>, path: &Path, lever: &str, options: RecordOptions) {
    const RUNS: usize = 40;
    let (mut plain, mut recorded) = (Vec::new(), Vec::new());
    let (mut plain_stages, mut recorded_stages) = (Vec::new(), Vec::new());
    let (mut plain_cpu, mut recorded_cpu) = (Duration::ZERO, Duration::ZERO);
    let mut stats = None;
    for _ in 0..RUNS {
        let (cpu, start) = (cpu_time(), Instant::now());
        let (_, stages) = black_box(explore(agent));
        plain.push(start.elapsed());
        plain_stages.push(stages);
        plain_cpu += cpu_time().zip(cpu).map_or(Duration::ZERO, |(b, a)| b - a);
        fresh(path);
        let (cpu, start) = (cpu_time(), Instant::now());
        let (written, stages) = explore_and_record(agent, path, options);
        recorded.push(start.elapsed());
        recorded_stages.push(stages);
        recorded_cpu += cpu_time().zip(cpu).map_or(Duration::ZERO, |(b, a)| b - a);
        stats = Some(written);
    }
    let ratio = |a: Vec<Duration>, b: Vec<Duration>| {
        let (a, b) = (median(a), median(b));
        (a, b, b.as_secs_f64() / a.as_secs_f64().max(1e-12))
    };
    let (plain, recorded, wall) = ratio(plain, recorded);
    let (_, _, stages) = ratio(plain_stages, recorded_stages);
    let stats = stats.unwrap();
    println!(
        "record/sim2 [{lever}]: {} scenes, {} entries, {} threads: explore {plain:.2?}, \
         explore+record {recorded:.2?} (medians of {RUNS}): wall ratio {wall:.2}×, CPU ratio \
         {:.2}×, exploration stages ratio {stages:.2}×",
        stats.scenes,
        stats.entries,
        rayon::current_num_threads(),
        recorded_cpu.as_secs_f64() / plain_cpu.as_secs_f64().max(1e-9)
    );
    println!(
        "record/sim2 [{lever}]: log {} bytes in {} chunks ({:?}): {:.0} bytes per scene, {:.4} \
         bytes per triplet",
        stats.bytes,
        stats.chunks,
        options.compression,
        stats.bytes_per_scene(),
        stats.bytes_per_triplet()
    );
}

/// Interleaved whole runs of the `sim2` preset without and with `--record`.
fn report_run(path: &Path) {
    const RUNS: usize = 11;
    let out = std::env::temp_dir().join(format!("umwelt-bench-run-{}", std::process::id()));
    let options = |record: Option<PathBuf>| RunOptions {
        source: "sim2".into(),
        out: Some(out.clone()),
        record,
        ..RunOptions::default()
    };
    let (mut plain, mut recorded) = (Vec::new(), Vec::new());
    for _ in 0..RUNS {
        let start = Instant::now();
        black_box(run::run(&options(None)).unwrap());
        plain.push(start.elapsed());
        fresh(path);
        let start = Instant::now();
        black_box(run::run(&options(Some(path.to_path_buf()))).unwrap());
        recorded.push(start.elapsed());
    }
    let (plain, recorded) = (median(plain), median(recorded));
    println!(
        "record/run-sim2: umwelt run sim2 {plain:.1?}, with --record {recorded:.1?} (medians of \
         {RUNS}): wall ratio {:.2}×",
        recorded.as_secs_f64() / plain.as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(out);
}

fn main() {
    let agent = Agent::new(sim2(), 1, 0).unwrap();
    let path: PathBuf =
        std::env::temp_dir().join(format!("umwelt-bench-record-{}.mcap", std::process::id()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let zstd = RecordOptions {
        compression: Compression::Zstd,
        ..RecordOptions::default()
    };
    let levers = [
        ("default", RecordOptions::default()),
        ("zstd", zstd),
        (
            "zstd, 1 worker",
            RecordOptions {
                compression_threads: 1,
                ..zstd
            },
        ),
        (
            "zstd, 2 workers",
            RecordOptions {
                compression_threads: 2,
                ..zstd
            },
        ),
        (
            "uncompressed",
            RecordOptions {
                compression: Compression::None,
                ..RecordOptions::default()
            },
        ),
        (
            "no images",
            RecordOptions {
                images: false,
                ..RecordOptions::default()
            },
        ),
        (
            "no images, uncompressed",
            RecordOptions {
                images: false,
                compression: Compression::None,
                ..RecordOptions::default()
            },
        ),
        (
            "256 KiB chunks",
            RecordOptions {
                chunk_size: 256 << 10,
                ..RecordOptions::default()
            },
        ),
    ];
    pool.install(|| {
        for (lever, options) in levers {
            report(&agent, &path, lever, options);
        }
    });
    report_run(&path);

    let mut c = Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .configure_from_args();
    let mut group = c.benchmark_group("record/sim2");
    group.throughput(Throughput::Elements(agent.plan.len() as u64));
    group.bench_function("explore", |b| {
        b.iter(|| black_box(pool.install(|| explore(&agent).0)));
    });
    group.bench_function("explore+record", |b| {
        b.iter_batched(
            || fresh(&path),
            |()| {
                black_box(
                    pool.install(|| explore_and_record(&agent, &path, RecordOptions::default()).0),
                )
            },
            BatchSize::PerIteration,
        );
    });
    let lean = RecordOptions {
        images: false,
        ..RecordOptions::default()
    };
    group.bench_function("explore+record-lean", |b| {
        b.iter_batched(
            || fresh(&path),
            |()| black_box(pool.install(|| explore_and_record(&agent, &path, lean).0)),
            BatchSize::PerIteration,
        );
    });
    group.finish();
    c.final_summary();
    fresh(&path);
}
