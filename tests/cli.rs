//! The command line as a user meets it: outputs, determinism and bad input.

mod common;
use common::{succeed, tmp, umwelt};

use std::path::Path;
use std::process::Output;

fn run(preset: &str, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", preset, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    umwelt(&args)
}

/// `umwelt run PRESET --out OUT EXTRA... --record LOG`, which must succeed.
fn record(preset: &str, out: &Path, log: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["run", preset, "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--record", log.to_str().unwrap()]);
    succeed(&args)
}

/// `umwelt replay LOG --out OUT`, which must succeed.
fn replay(log: &Path, out: &Path) -> Output {
    succeed(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

#[test]
fn presets_are_listed_with_a_description() {
    let out = umwelt(&["presets"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let names = [
        "sim1",
        "sim1-changing",
        "sim2",
        "sim2-continuous",
        "sim2-rotating",
    ];
    assert_eq!(lines.len(), names.len());
    for (line, name) in lines.iter().zip(names) {
        assert!(
            line.starts_with(name) && line.len() > name.len() + 20,
            "{line}"
        );
    }
}

#[test]
fn run_writes_every_output() {
    let dir = tmp("outputs");
    let out = run("sim2", &dir, &["--set", "scenes.changes=10"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for file in [
        "summary.json",
        "scene.npy",
        "salient.npy",
        "C.npy",
        "counts.npy",
        "T.npy",
        "memory.npy",
        "truth.npy",
    ] {
        assert!(dir.join(file).is_file(), "{file} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let n = summary["memory_size"].as_u64().unwrap() as usize;
    assert_eq!(summary["scenes"], 11);
    let c: ndarray::Array2<f64> = ndarray_npy::read_npy(dir.join("C.npy")).unwrap();
    // Eleven scenes: the counts are bytes.
    let counts: ndarray::Array2<u8> = ndarray_npy::read_npy(dir.join("counts.npy")).unwrap();
    let t: ndarray::Array3<i32> = ndarray_npy::read_npy(dir.join("T.npy")).unwrap();
    let memory: ndarray::Array2<i32> = ndarray_npy::read_npy(dir.join("memory.npy")).unwrap();
    let truth: ndarray::Array1<i32> = ndarray_npy::read_npy(dir.join("truth.npy")).unwrap();
    let salient: ndarray::ArrayD<bool> = ndarray_npy::read_npy(dir.join("salient.npy")).unwrap();
    assert_eq!(c.dim(), (n, n));
    assert_eq!(counts.mapv(|x| f64::from(x) / 11.0), c);
    assert_eq!(t.dim(), (n, n, 2));
    assert_eq!(memory.dim(), (n, 2 + 9));
    assert_eq!(truth.len(), n);
    assert!(truth.iter().all(|&t| (-2..3).contains(&t)));
    assert_eq!(salient.iter().filter(|&&s| s).count(), n);
    // T[i][j] = m_j − m_i, read against memory's positions.
    assert_eq!(t[[3, 7, 0]], memory[[7, 0]] - memory[[3, 0]]);
    assert_eq!(t[[3, 7, 1]], memory[[7, 1]] - memory[[3, 1]]);
    for stage in umwelt::profile::Stage::ALL {
        assert!(summary["timing"][stage.name()].as_f64().unwrap() >= 0.0);
    }
    assert!(summary["peak_rss_bytes"].as_u64().unwrap() > 1 << 20);
}

#[test]
fn a_large_memory_is_clustered_sparse_and_writes_no_derivable_matrix() {
    let dir = tmp("large");
    let out = run(
        "sim2",
        &dir,
        &[
            "--set",
            "world.shape=[200,200]",
            "--set",
            "objects.count=8",
            "--set",
            "scenes.changes=30",
            "--k",
            "auto",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let n = summary["memory_size"].as_u64().unwrap() as usize;
    assert!(n >= umwelt::agent::LARGE, "{n} entries");
    assert!(!dir.join("C.npy").exists() && !dir.join("T.npy").exists());
    // 31 scenes: bytes, and no more than one byte per pair on disk for C's data.
    let counts: ndarray::Array2<u8> = ndarray_npy::read_npy(dir.join("counts.npy")).unwrap();
    assert_eq!(counts.dim(), (n, n));
    assert!(std::fs::metadata(dir.join("counts.npy")).unwrap().len() < (n * n + 1024) as u64);
    assert_eq!(counts.iter().max(), Some(&31));
    // The sparse path finds the eight objects and the background.
    assert_eq!(summary["k"], 9);
    assert_eq!(summary["metrics"]["objects_recovered"], 8);
}

#[test]
fn the_same_seed_gives_the_same_bytes_whatever_the_threads() {
    let (a, b, c) = (tmp("same-a"), tmp("same-b"), tmp("same-c"));
    assert!(
        run("sim2", &a, &["--seed", "5", "--threads", "1"])
            .status
            .success()
    );
    assert!(
        run("sim2", &b, &["--seed", "5", "--threads", "2"])
            .status
            .success()
    );
    assert!(run("sim2", &c, &["--seed", "6"]).status.success());
    for file in [
        "scene.npy",
        "salient.npy",
        "C.npy",
        "counts.npy",
        "T.npy",
        "memory.npy",
        "truth.npy",
    ] {
        let read = |d: &Path| std::fs::read(d.join(file)).unwrap();
        assert_eq!(read(&a), read(&b), "{file} differs across thread counts");
        if file == "scene.npy" {
            assert_ne!(read(&a), read(&c), "another seed gives the same scene");
        }
    }
}

#[test]
fn literal_and_fast_write_the_same_counts() {
    let (a, b) = (tmp("literal"), tmp("fast"));
    let set = ["--set", "scenes.changes=30"];
    assert!(
        run(
            "sim2",
            &a,
            &[&set[..], &["--algorithm", "literal"]].concat()
        )
        .status
        .success()
    );
    assert!(
        run("sim2", &b, &[&set[..], &["--algorithm", "fast"]].concat())
            .status
            .success()
    );
    assert_eq!(
        std::fs::read(a.join("counts.npy")).unwrap(),
        std::fs::read(b.join("counts.npy")).unwrap()
    );
}

#[test]
fn a_recorded_run_replays_to_the_same_counts() {
    let (plain, recorded, replayed) = (tmp("plain"), tmp("recorded"), tmp("replayed"));
    let log = std::env::temp_dir().join(format!("umwelt-cli-{}.mcap", std::process::id()));
    let set = ["--set", "scenes.changes=25"];
    assert!(run("sim2", &plain, &set).status.success());
    let out = run(
        "sim2",
        &recorded,
        &[&set[..], &["--record", log.to_str().unwrap()]].concat(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for file in ["counts.npy", "C.npy", "labels.npy"] {
        assert_eq!(
            read(&plain, file),
            read(&recorded, file),
            "recording changed {file}"
        );
    }
    replay(&log, &replayed);
    assert_eq!(read(&plain, "counts.npy"), read(&replayed, "counts.npy"));
    assert_eq!(read(&plain, "C.npy"), read(&replayed, "C.npy"));

    let bytes = std::fs::read(&log).unwrap();
    let cut = log.with_extension("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = umwelt(&[
        "replay",
        cut.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("recoverable"), "{stderr}");
}

#[test]
fn record_images_false_writes_a_lean_log_that_replays_the_same() {
    let set = ["--set", "scenes.changes=15"];
    let mut logs = Vec::new();
    for images in ["true", "false"] {
        let (recorded, replayed) = (
            tmp(&format!("img-{images}")),
            tmp(&format!("img-rep-{images}")),
        );
        let log = recorded.with_extension("mcap");
        let key = format!("record.images={images}");
        record("sim2", &recorded, &log, &[set[0], set[1], "--set", &key]);
        replay(&log, &replayed);
        let bytes = std::fs::read(&log).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("a summary section");
        let topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
        let per_topic = |topic: &str| {
            let stats = summary.stats.as_ref().expect("statistics");
            summary
                .channels
                .iter()
                .find(|(_, c)| c.topic == topic)
                .map_or(0, |(id, _)| stats.channel_message_counts[id])
        };
        logs.push((
            topics.contains(&"/scene/image".to_string()),
            topics.contains(&"/scene/annotations".to_string()),
            per_topic("/scene/image"),
            per_topic("/outcomes"),
            std::fs::read(replayed.join("counts.npy")).unwrap(),
            bytes.len(),
        ));
    }
    let (watchable, lean) = (&logs[0], &logs[1]);
    assert_eq!((watchable.0, watchable.1, watchable.2), (true, true, 16));
    assert_eq!(
        (lean.0, lean.1, lean.2),
        (false, false, 0),
        "no image channel in a lean log"
    );
    assert_eq!(
        (watchable.3, lean.3),
        (16, 16),
        "every scene's outcomes in both"
    );
    assert_eq!(watchable.4, lean.4, "both replay to the same counts");
    assert!(
        lean.5 < watchable.5,
        "{} bytes against {}",
        lean.5,
        watchable.5
    );
}

#[test]
fn a_large_memory_logs_its_counts_in_row_blocks_that_replay_to_the_run_counts() {
    // 2 378 entries: 22.6 MB of counts, more than one 16 MiB block.
    let (recorded, replayed) = (tmp("blocks"), tmp("blocks-rep"));
    let log = recorded.with_extension("mcap");
    record(
        "sim2",
        &recorded,
        &log,
        &[
            "--set",
            "world.shape=[130,130]",
            "--set",
            "objects.count=5",
            "--set",
            "scenes.changes=30",
            "--set",
            "record.images=false",
        ],
    );
    replay(&log, &replayed);
    let bytes = std::fs::read(&log).unwrap();
    let blocks: Vec<umwelt_record::schema::Counts> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/counts")
        .map(|m| prost::Message::decode(m.data.as_ref()).unwrap())
        .collect();
    let n = blocks[0].entries as usize;
    assert!(blocks.len() > 1, "{} blocks of {n} entries", blocks.len());
    assert!(blocks.iter().all(|b| 4 * b.valid.len() <= 16 << 20));
    // The blocks, in order, are the run's counts row after row.
    let counts: ndarray::Array2<u8> = ndarray_npy::read_npy(recorded.join("counts.npy")).unwrap();
    let mut next = 0;
    for b in &blocks {
        assert_eq!(b.first_row as usize, next);
        let rows = b.valid.len() / n;
        let expected = counts.slice(ndarray::s![next..next + rows, ..]);
        assert!(
            b.valid
                .iter()
                .zip(expected)
                .all(|(&v, &c)| v == u32::from(c))
        );
        next += rows;
    }
    assert_eq!(next, n);
    assert_eq!(
        std::fs::read(replayed.join("counts.npy")).unwrap(),
        std::fs::read(recorded.join("counts.npy")).unwrap()
    );
}

#[test]
fn record_compression_sets_the_chunks_compression_and_every_log_replays() {
    let plain = tmp("compression-plain");
    let set = ["--set", "scenes.changes=15"];
    assert!(run("sim1", &plain, &set).status.success());
    for (key, chunks) in [("lz4", "lz4"), ("zstd", "zstd"), ("none", "")] {
        let (recorded, replayed) = (tmp(&format!("rec-{key}")), tmp(&format!("rep-{key}")));
        let log = recorded.with_extension("mcap");
        let compression = format!("record.compression=\"{key}\"");
        record(
            "sim1",
            &recorded,
            &log,
            &[set[0], set[1], "--set", &compression],
        );
        let bytes = std::fs::read(&log).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("a summary section");
        assert!(!summary.chunk_indexes.is_empty());
        for chunk in &summary.chunk_indexes {
            assert_eq!(chunk.compression, chunks, "{key}");
        }
        replay(&log, &replayed);
        assert_eq!(
            std::fs::read(plain.join("counts.npy")).unwrap(),
            std::fs::read(replayed.join("counts.npy")).unwrap(),
            "{key}"
        );
    }
}
