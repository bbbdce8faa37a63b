//! Helpers shared by the command-line tests.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `umwelt` binary with `args`.
pub fn umwelt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_umwelt"))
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
