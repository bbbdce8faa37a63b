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
