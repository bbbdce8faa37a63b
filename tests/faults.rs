//! Faults on the write path and kills at many moments: `run`, `study` and
//! `merge` leave either the earlier complete state or the new complete one,
//! never a mix, and a killed study resumes to the files of an uninterrupted one.
//!
//! Faults: a file-size limit (`ulimit -f`, with SIGXFSZ ignored so that writes
//! fail with EFBIG, and not ignored so that the limit kills), a directory made
//! immutable (`chattr +i`, which stops root too; skipped where the file system
//! has no such attribute) and a blocked name.

mod common;
use common::{copy_dir, ok, strs, tmp, tree, umwelt};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_umwelt")
}

/// Runs `umwelt args` under a file-size limit of `blocks` shell blocks;
/// SIGXFSZ is ignored when `ignore` (writes then fail), else it kills.
fn limited(args: &[&str], blocks: u32, ignore: bool) -> Output {
    let trap = if ignore { "trap '' XFSZ; " } else { "" };
    Command::new("sh")
        .arg("-c")
        .arg(format!("{trap}ulimit -f {blocks}; exec \"$0\" \"$@\""))
        .arg(bin())
        .args(args)
        .output()
        .expect("sh runs")
}

/// A one-line error with this exit code.
fn failed(out: &Output, code: i32) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// Sets or clears the immutable attribute; false where it cannot be set.
fn immutable(path: &Path, on: bool) -> bool {
    Command::new("chattr")
        .arg(if on { "+i" } else { "-i" })
        .arg(path)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// A run's files without its summary (whose timings differ from run to run).
fn files_but_summary(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = tree(dir);
    files.remove("summary.json");
    files
}

/// `dir` holds a complete run equal to `reference` (all but the timings).
fn complete_run(dir: &Path, reference: &Path) -> bool {
    let summary = std::fs::read_to_string(dir.join("summary.json")).ok();
    let parsed = summary.and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok());
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference.join("summary.json")).unwrap())
            .unwrap();
    parsed.is_some_and(|p| p["labels"] == expected["labels"] && p["source"] == expected["source"])
        && files_but_summary(dir) == files_but_summary(reference)
}

const OLD: &[&str] = &["run", "sim1", "--set", "scenes.changes=40"];
const NEW: &[&str] = &["run", "sim2", "--set", "scenes.changes=150"];

fn with_out(args: &[&str], out: &Path) -> Vec<String> {
    args.iter()
        .map(|a| a.to_string())
        .chain(["--out".into(), out.display().to_string()])
        .collect()
}

/// An earlier complete run at `root/out` and a reference of the new run.
fn setup(root: &Path) -> (PathBuf, BTreeMap<String, Vec<u8>>, PathBuf) {
    let out = root.join("out");
    ok(&umwelt(&strs(&with_out(OLD, &out))));
    let reference = root.join("reference");
    ok(&umwelt(&strs(&with_out(NEW, &reference))));
    (out.clone(), tree(&out), reference)
}

#[test]
fn a_run_that_fails_while_writing_leaves_the_earlier_run_whole() {
    let root = tmp("fault-run");
    let (out, old, reference) = setup(&root);
    let args = with_out(NEW, &out);
    // Writes fail with EFBIG past 100 blocks (C.npy alone is larger).
    failed(&limited(&strs(&args), 100, true), 1);
    assert_eq!(tree(&out), old, "a failed write changed the earlier run");
    // The limit kills the process in the middle of a write.
    let killed = limited(&strs(&args), 100, false);
    assert!(!killed.status.success());
    assert_eq!(tree(&out), old, "a killed write changed the earlier run");
    // The directory's parent is immutable: nothing can be staged beside it.
    if immutable(&root, true) {
        let out_cmd = umwelt(&strs(&args));
        immutable(&root, false);
        failed(&out_cmd, 1);
        assert_eq!(tree(&out), old);
    }
    // The staging directories that the killed runs left are removed by the
    // next run, which completes.
    ok(&umwelt(&strs(&args)));
    assert!(complete_run(&out, &reference));
    let left: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".out.partial-"))
        .collect();
    assert!(left.is_empty(), "staging left behind: {left:?}");
}

/// Spawns `args`, waits for `moment`, kills it with SIGKILL.
fn kill_at(args: &[&str], moment: &Moment, root: &Path) {
    let mut child = Command::new(bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("umwelt starts");
    let start = Instant::now();
    loop {
        let due = match moment {
            Moment::After(delay) => start.elapsed() >= *delay,
            Moment::Appears(prefix, name) => staged(root, prefix, name),
        };
        if due || child.try_wait().unwrap().is_some() || start.elapsed() > Duration::from_secs(60) {
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let _ = child.kill();
    let _ = child.wait();
}

/// When to kill: after a delay, or once a file appears in a staging
/// directory (`root/<prefix>…/<name>`).
#[derive(Debug)]
enum Moment {
    After(Duration),
    Appears(&'static str, &'static str),
}

fn staged(root: &Path, prefix: &str, name: &str) -> bool {
    std::fs::read_dir(root).is_ok_and(|entries| {
        entries.flatten().any(|e| {
            e.file_name().to_string_lossy().starts_with(prefix) && e.path().join(name).exists()
        })
    })
}

fn moments(prefix: &'static str, files: &[&'static str]) -> Vec<Moment> {
    [0, 2, 5, 10, 20, 40, 80, 160, 320, 640, 1280, 10_000]
        .into_iter()
        .map(|ms| Moment::After(Duration::from_millis(ms)))
        .chain(files.iter().map(|f| Moment::Appears(prefix, f)))
        .collect()
}

#[test]
fn a_run_killed_at_any_moment_leaves_the_old_run_or_the_new_one() {
    let root = tmp("kill-run");
    let (out, old, reference) = setup(&root);
    let saved = root.join("saved");
    copy_dir(&out, &saved);
    let args = with_out(NEW, &out);
    let files = [
        "scene.npy",
        "salient.npy",
        "C.npy",
        "counts.npy",
        "T.npy",
        "memory.npy",
        "truth.npy",
        "labels.npy",
        "order.npy",
        "figures/scene.png",
        "figures/C_reordered.png",
        "summary.json",
    ];
    let (mut olds, mut news) = (0, 0);
    for moment in moments(".out.partial-", &files) {
        let _ = std::fs::remove_dir_all(&out);
        copy_dir(&saved, &out);
        kill_at(&strs(&args), &moment, &root);
        if tree(&out) == old {
            olds += 1;
        } else {
            assert!(
                complete_run(&out, &reference),
                "killed at {moment:?}: {} holds neither the old run nor the new one",
                out.display()
            );
            news += 1;
        }
    }
    // Both outcomes occur over the spread of moments.
    assert!(olds > 0 && news > 0, "old {olds}, new {news}");
}

const STUDY: &[&str] = &[
    "study",
    "sim1",
    "--agents",
    "40",
    "--sweep",
    "scenes.p_env=0,0.05",
    "--set",
    "scenes.changes=60",
];

/// `runs.csv` without its measured columns, and `summary.csv`.
fn study_results(dir: &Path) -> Option<(String, Vec<u8>)> {
    let text = std::fs::read_to_string(dir.join("runs.csv")).ok()?;
    let measured = umwelt::study::measured_columns();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !measured.iter().any(|m| m == header[i]))
        .collect();
    let rows: Vec<String> = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",")
        })
        .collect();
    Some((
        rows.join("\n"),
        std::fs::read(dir.join("summary.csv")).ok()?,
    ))
}

#[test]
fn a_study_killed_at_any_moment_resumes_to_the_same_files() {
    let root = tmp("kill-study");
    let reference = root.join("reference");
    ok(&umwelt(&strs(&with_out(STUDY, &reference))));
    let expected = study_results(&reference).unwrap();
    let figures = tree(&reference.join("figures"));
    for (i, moment) in moments(".finish-", &["runs.csv", "figures"])
        .iter()
        .enumerate()
    {
        let out = root.join(format!("out-{i}"));
        kill_at(&strs(&with_out(STUDY, &out)), moment, &out);
        // runs.csv marks a complete study: its summary and figures are there.
        if let Some(found) = study_results(&out) {
            assert_eq!(found, expected, "killed at {moment:?}");
            assert_eq!(tree(&out.join("figures")), figures);
        }
        let mut resume = with_out(STUDY, &out);
        resume.push("--resume".into());
        ok(&umwelt(&strs(&resume)));
        assert_eq!(
            study_results(&out).unwrap(),
            expected,
            "resumed after {moment:?}"
        );
        assert_eq!(tree(&out.join("figures")), figures);
    }
}

#[test]
fn a_study_or_merge_that_fails_while_writing_loses_nothing() {
    let root = tmp("fault-study");
    let reference = root.join("reference");
    ok(&umwelt(&strs(&with_out(STUDY, &reference))));
    let expected = study_results(&reference).unwrap();
    let out = root.join("out");
    let args = with_out(STUDY, &out);
    let mut resume = args.clone();
    resume.push("--resume".into());

    // A blocked block name: the study fails at run time, the other blocks stay.
    std::fs::create_dir_all(out.join("parts").join("block-000001.csv")).unwrap();
    failed(&umwelt(&strs(&args)), 1);
    std::fs::remove_dir(out.join("parts").join("block-000001.csv")).unwrap();
    // Writes fail past the size limit while the outputs are drawn.
    let limit = limited(&strs(&resume), 8, true);
    failed(&limit, 1);
    ok(&umwelt(&strs(&resume)));
    assert_eq!(study_results(&out).unwrap(), expected);
    let complete = tree(&out);

    // merge into a complete directory of the same study, failing: it keeps it.
    let merge = [
        "merge".to_string(),
        reference.display().to_string(),
        "--out".into(),
        out.display().to_string(),
    ];
    failed(&limited(&strs(&merge), 8, true), 1);
    assert_eq!(tree(&out), complete, "a failed merge changed the study");
    if immutable(&out, true) {
        let refused = umwelt(&strs(&merge));
        immutable(&out, false);
        failed(&refused, 1);
        assert_eq!(tree(&out), complete);
    }
    // A figures path that is a file: refused before anything moves.
    let other = root.join("other");
    copy_dir(&reference, &other);
    std::fs::remove_dir_all(other.join("figures")).unwrap();
    std::fs::write(other.join("figures"), b"in the way").unwrap();
    let before = tree(&other);
    failed(
        &umwelt(&[
            "merge",
            reference.to_str().unwrap(),
            "--out",
            other.to_str().unwrap(),
        ]),
        2,
    );
    assert_eq!(tree(&other), before);
}

#[test]
fn a_merge_killed_at_any_moment_leaves_no_false_completeness() {
    let root = tmp("kill-merge");
    let shards: Vec<PathBuf> = (0..2).map(|i| root.join(format!("shard-{i}"))).collect();
    for (i, shard) in shards.iter().enumerate() {
        let mut args = with_out(STUDY, shard);
        args.extend(["--shard".into(), format!("{i}/2")]);
        ok(&umwelt(&strs(&args)));
    }
    let reference = root.join("reference");
    let merge = |out: &Path| -> Vec<String> {
        ["merge".to_string()]
            .into_iter()
            .chain(shards.iter().map(|s| s.display().to_string()))
            .chain(["--out".into(), out.display().to_string()])
            .collect()
    };
    ok(&umwelt(&strs(&merge(&reference))));
    let expected = study_results(&reference).unwrap();
    for (i, moment) in [0, 1, 2, 4, 8, 16, 32, 10_000]
        .into_iter()
        .map(|ms| Moment::After(Duration::from_millis(ms)))
        .chain(["runs.csv", "summary.csv", "figures"].map(|f| Moment::Appears(".finish-", f)))
        .enumerate()
    {
        let out = root.join(format!("out-{i}"));
        kill_at(&strs(&merge(&out)), &moment, &out);
        if let Some(found) = study_results(&out) {
            assert_eq!(found, expected, "killed at {moment:?}");
        }
        ok(&umwelt(&strs(&merge(&out))));
        assert_eq!(study_results(&out).unwrap(), expected);
    }
}

#[test]
fn a_study_directory_in_use_is_refused_with_who_holds_it() {
    let root = tmp("lock");
    let out = root.join("out");
    let done = root.join("done");
    ok(&umwelt(&strs(&with_out(STUDY, &done))));
    std::fs::create_dir_all(&out).unwrap();
    // Another process's lock, as a running study holds it.
    let lock = std::fs::File::create(out.join(".lock")).unwrap();
    lock.try_lock().unwrap();
    let refused = umwelt(&strs(&with_out(STUDY, &out)));
    failed(&refused, 2);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("another umwelt study or merge"));
    let merged = umwelt(&[
        "merge",
        done.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    failed(&merged, 2);
    assert!(String::from_utf8_lossy(&merged.stderr).contains("another umwelt study or merge"));
    assert!(
        !out.join("study.json").exists(),
        "the refused study wrote its manifest"
    );
    lock.unlock().unwrap();
    ok(&umwelt(&strs(&with_out(STUDY, &out))));
}

/// `log` holds the log of `before`, or a complete log that replays.
fn old_or_replayable(log: &Path, before: &[u8], root: &Path) -> bool {
    let now = std::fs::read(log).unwrap_or_default();
    if now == before {
        return true;
    }
    let replayed = root.join("replayed");
    let _ = std::fs::remove_dir_all(&replayed);
    umwelt(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
    ])
    .status
    .success()
}

#[test]
fn a_recorded_run_that_fails_or_is_killed_keeps_the_earlier_log() {
    let root = tmp("fault-record");
    let (out, old, reference) = setup(&root);
    let log = root.join("keep.mcap");
    let mut first = with_out(OLD, &root.join("first"));
    first.extend(["--record".into(), log.display().to_string()]);
    ok(&umwelt(&strs(&first)));
    let before = std::fs::read(&log).unwrap();
    let mut args = with_out(NEW, &out);
    args.extend(["--record".into(), log.display().to_string()]);
    // Writes fail past the size limit: exit 1, the run and the log as they were.
    failed(&limited(&strs(&args), 100, true), 1);
    assert_eq!(tree(&out), old);
    assert_eq!(std::fs::read(&log).unwrap(), before);
    // Killed at a spread of moments: the old log, or a new one that replays,
    // and the old run or the new one.
    let saved = root.join("saved");
    copy_dir(&out, &saved);
    let (mut olds, mut news) = (0, 0);
    for moment in moments(
        ".out.partial-",
        &["C.npy", "figures/C_reordered.png", "summary.json"],
    ) {
        let _ = std::fs::remove_dir_all(&out);
        copy_dir(&saved, &out);
        std::fs::write(&log, &before).unwrap();
        kill_at(&strs(&args), &moment, &root);
        assert!(
            old_or_replayable(&log, &before, &root),
            "killed at {moment:?}: the log is neither"
        );
        if tree(&out) == old {
            olds += 1;
        } else {
            assert!(complete_run(&out, &reference), "killed at {moment:?}");
            news += 1;
        }
    }
    assert!(olds > 0 && news > 0, "old {olds}, new {news}");
}
