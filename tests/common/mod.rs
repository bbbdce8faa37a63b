//! Helpers shared by the command-line tests (each test file uses some of them).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `umwelt` binary with `args`.
pub fn umwelt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_umwelt"))
        .args(args)
        .output()
        .expect("umwelt runs")
}

/// Runs the `umwelt` binary with `args` and checks that it succeeds (its
/// stderr, if not).
pub fn succeed(args: &[&str]) -> Output {
    let out = umwelt(args);
    assert!(
        out.status.success(),
        "umwelt {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Checks that a finished `umwelt` succeeded (its stderr, if not) and returns
/// its stdout.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone()).expect("stdout is UTF-8")
}

/// The arguments as the `&str`s that [`umwelt`] takes.
pub fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

/// `runs.csv` of the study in `dir` without its measured columns (times and
/// memory): the header, then a row per agent.
pub fn deterministic_runs(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let measured = umwelt::study::measured_columns();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !measured.contains(&header[i]))
        .collect();
    assert_eq!(
        keep.len() + measured.len(),
        header.len(),
        "every measured column is in runs.csv"
    );
    std::iter::once(keep.iter().map(|&i| header[i].clone()).collect())
        .chain(reader.records().map(|r| {
            let r = r.unwrap();
            keep.iter().map(|&i| r[i].to_string()).collect()
        }))
        .collect()
}

/// Every output of the run in `dir`, `summary.json` without what measures the
/// run (its timing, threads and memory).
pub fn run_files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = tree(dir);
    let text = files.remove("summary.json").expect("summary.json");
    let mut summary: serde_json::Value = serde_json::from_slice(&text).unwrap();
    for measured in ["timing", "threads", "peak_rss_bytes"] {
        assert!(
            summary.as_object_mut().unwrap().remove(measured).is_some(),
            "{measured} in summary.json"
        );
    }
    files.insert("summary.json".into(), summary.to_string().into_bytes());
    files
}

/// Runs the `umwelt` binary with `args` in the working directory `dir`.
pub fn umwelt_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_umwelt"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("umwelt runs")
}

/// A fresh temporary directory path for test `name` (removed if it exists).
pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("umwelt-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Copies the directory `from` to `to`, recursively.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// Every file and directory under `dir` (directories end in `/`), with the
/// files' bytes.
pub fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = path
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            if path.is_dir() {
                out.insert(format!("{name}/"), Vec::new());
                walk(root, &path, out);
            } else {
                out.insert(name, std::fs::read(&path).unwrap_or_default());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}
