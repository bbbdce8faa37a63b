//! `memory.mode = "continuous"` from the command line: the outputs of a memory
//! that keeps learning (acquired.npy, explored.npy, C = counts / explored),
//! the same bytes for any thread count, and a log that replays them.

mod common;

use common::{succeed, tmp, tree};
use ndarray::{Array1, Array2};
use ndarray_npy::read_npy;

fn run(dir: &std::path::Path, threads: &str) {
    succeed(&[
        "run",
        "sim2-continuous",
        "--set",
        "scenes.changes=40",
        "--set",
        "memory.max_entries=900",
        "--threads",
        threads,
        "--out",
        dir.to_str().unwrap(),
    ]);
}

#[test]
fn a_learning_memory_writes_its_timeline_and_divides_by_the_scenes_explored() {
    let (one, two) = (tmp("continuous-1"), tmp("continuous-2"));
    run(&one, "1");
    run(&two, "2");
    let timing = ["summary.json"];
    let bytes = |dir| {
        let mut files = tree(dir);
        files.retain(|name, _| !timing.contains(&name.as_str()));
        files
    };
    assert_eq!(
        bytes(&one),
        bytes(&two),
        "the same bytes with 1 and 2 threads"
    );

    let acquired: Array1<u32> = read_npy(one.join("acquired.npy")).unwrap();
    // 41 scenes: counts and scenes explored fit in bytes.
    let explored: Array2<u8> = read_npy(one.join("explored.npy")).unwrap();
    let counts: Array2<u8> = read_npy(one.join("counts.npy")).unwrap();
    let c: Array2<f64> = read_npy(one.join("C.npy")).unwrap();
    let n = acquired.len();
    assert!(n <= 900 && n > 400, "{n} entries");
    assert!(acquired.windows(2).into_iter().all(|w| w[0] <= w[1]));
    assert!(acquired[n - 1] > 0, "it learns after the first scene");
    for i in 0..n {
        for j in 0..n {
            let since = acquired[i].max(acquired[j]);
            assert_eq!(u32::from(explored[[i, j]]), 41 - since);
            assert!(counts[[i, j]] <= explored[[i, j]]);
            let expected = f64::from(counts[[i, j]]) / f64::from(explored[[i, j]]);
            assert_eq!(c[[i, j]].to_bits(), expected.to_bits());
        }
    }
    // Each entry's transition to itself holds in its acquisition scene at least.
    assert!((0..n).all(|i| c[[i, i]] > 0.0));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(one.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["memory_size"], n);
    assert_eq!(summary["config"]["memory"]["mode"], "continuous");
}

#[test]
fn the_papers_memory_writes_no_timeline() {
    let dir = tmp("first-scene");
    succeed(&[
        "run",
        "sim2",
        "--set",
        "scenes.changes=5",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(dir.join("counts.npy").exists());
    assert!(!dir.join("acquired.npy").exists() && !dir.join("explored.npy").exists());
}

#[test]
fn a_learning_run_records_and_replays_to_its_own_c() {
    let (dir, replayed) = (tmp("learning-run"), tmp("learning-replay"));
    let log = tmp("learning-log").with_extension("mcap");
    let (log_path, dir_path) = (log.to_str().unwrap(), dir.to_str().unwrap());
    let changes = "scenes.changes=20";
    succeed(&[
        "run",
        "sim2-continuous",
        "--set",
        changes,
        "--record",
        log_path,
        "--out",
        dir_path,
    ]);
    succeed(&["replay", log_path, "--out", replayed.to_str().unwrap()]);
    let c = |d: &std::path::Path| -> Array2<f64> { read_npy(d.join("C.npy")).unwrap() };
    assert_eq!(c(&dir), c(&replayed));
    let _ = std::fs::remove_file(&log);
}
