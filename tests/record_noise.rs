//! `umwelt run … --record` with a noisy sensor and tolerant matching, then
//! `umwelt replay`: the replay reads every scene through the logged noise and
//! rebuilds the run's counts bit for bit.

mod common;

use std::path::Path;

use common::{tmp, umwelt};

#[test]
fn a_noisy_tolerant_run_records_and_replays_to_its_counts() {
    let (run, replayed) = (tmp("noisy-run"), tmp("noisy-replayed"));
    let log = std::env::temp_dir().join(format!("umwelt-noisy-{}.mcap", std::process::id()));
    let (run_dir, log_path) = (run.to_str().unwrap(), log.to_str().unwrap());
    let out = umwelt(&[
        "run",
        "sim2",
        "--set",
        "noise.p=0.02",
        "--set",
        "matching.cells=1",
        "--set",
        "scenes.changes=40",
        "--record",
        log_path,
        "--out",
        run_dir,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = umwelt(&["replay", log_path, "--out", replayed.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("counts from outcomes equal, re-derived equal"),
        "{stdout}"
    );
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert_eq!(read(&run, "counts.npy"), read(&replayed, "counts.npy"));
    assert_eq!(read(&run, "C.npy"), read(&replayed, "C.npy"));
    for dir in [&run, &replayed] {
        let _ = std::fs::remove_dir_all(dir);
    }
    let _ = std::fs::remove_file(&log);
}
