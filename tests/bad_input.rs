//! The bad-input suite: every case of `tests/bad-input/cases.toml` exits with
//! its code and one stderr line naming the problem, never panics, leaves every
//! fixture (complete runs, logs and studies it may point at) byte for byte as
//! it was, and leaves no `summary.json` but theirs.

mod common;
use common::{copy_dir, ok, tree, umwelt_in};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde::Deserialize;

#[derive(Deserialize)]
struct Cases {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    args: Vec<String>,
    names: String,
    #[serde(default = "bad_input")]
    code: i32,
}

fn bad_input() -> i32 {
    2
}

/// The fixtures, made once: complete outputs the cases must not disturb, and
/// damaged or foreign logs.
fn fixtures() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::tmp("bad-input-fixtures");
        std::fs::create_dir_all(&dir).unwrap();
        let short = ["--set", "scenes.changes=5"];
        ok(&umwelt_in(
            &dir,
            &[&["run", "sim1", "--out", "prev"], &short[..]].concat(),
        ));
        ok(&umwelt_in(
            &dir,
            &[
                &["run", "sim1", "--out", "recorded", "--record", "log.mcap"],
                &short[..],
            ]
            .concat(),
        ));
        std::fs::remove_dir_all(dir.join("recorded")).unwrap();
        for (name, agents) in [("study", "3"), ("other", "4")] {
            ok(&umwelt_in(
                &dir,
                &[
                    &["study", "sim1", "--agents", agents, "--out", name],
                    &short[..],
                ]
                .concat(),
            ));
        }
        let log = std::fs::read(dir.join("log.mcap")).unwrap();
        std::fs::write(dir.join("cut.mcap"), &log[..log.len() * 2 / 3]).unwrap();
        let mut flipped = log.clone();
        flipped[log.len() / 2] ^= 0x5a;
        std::fs::write(dir.join("flip.mcap"), flipped).unwrap();
        std::fs::write(dir.join("empty.mcap"), b"").unwrap();
        std::fs::write(dir.join("text.mcap"), b"not a log\n").unwrap();
        // A valid MCAP file that is no umwelt log (Python's `mcap` writer, one JSON message).
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/record/tests/data/foreign.mcap"),
            dir.join("foreign.mcap"),
        )
        .unwrap();
        std::fs::write(dir.join("file"), b"a plain file\n").unwrap();
        copy_dir(&dir.join("prev"), &dir.join("stray"));
        std::fs::create_dir(dir.join("stray").join("order.npy.tmp")).unwrap();
        dir
    })
}

fn expand(arg: &str, tmp: &Path) -> String {
    let configs = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-input/configs");
    let path = |name: &str| tmp.join(name).display().to_string();
    arg.replace("{configs}", &configs.display().to_string())
        .replace("{tmp}", &tmp.display().to_string())
        .replace("{out}", &path("out"))
        .replace("{prev}", &path("prev"))
        .replace("{log}", &path("log.mcap"))
        .replace("{study}", &path("study"))
        .replace("{other}", &path("other"))
        .replace("{cut}", &path("cut.mcap"))
        .replace("{flip}", &path("flip.mcap"))
        .replace("{empty}", &path("empty.mcap"))
        .replace("{text}", &path("text.mcap"))
        .replace("{foreign}", &path("foreign.mcap"))
        .replace("{file}", &path("file"))
        .replace("{stray}", &path("stray"))
}

/// Runs one case in a fresh copy of the fixtures; returns what went wrong.
fn check(index: usize, case: &Case, fixtures: &Path) -> Vec<String> {
    let tmp = common::tmp(&format!("bad-input-{index}"));
    copy_dir(fixtures, &tmp);
    let before: BTreeMap<String, Vec<u8>> = tree(&tmp);
    let args: Vec<String> = case.args.iter().map(|a| expand(a, &tmp)).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = umwelt_in(&tmp, &args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut wrong = Vec::new();
    if out.status.code() != Some(case.code) {
        wrong.push(format!(
            "exit code {:?}, not {}",
            out.status.code(),
            case.code
        ));
    }
    if stderr.trim_end().lines().count() != 1 {
        wrong.push("stderr is not one line".into());
    }
    if !stderr.contains(&case.names) {
        wrong.push(format!("stderr does not name `{}`", case.names));
    }
    if stderr.contains("panicked") {
        wrong.push("panicked".into());
    }
    // Nothing of the fixtures changed, and nothing new but an output
    // directory that vouches for nothing.
    let after = tree(&tmp);
    for (name, bytes) in &before {
        match after.get(name) {
            None => wrong.push(format!("{name} was removed")),
            Some(now) if now != bytes => wrong.push(format!("{name} was changed")),
            Some(_) => {}
        }
    }
    for name in after.keys().filter(|n| !before.contains_key(*n)) {
        let harmless = name.starts_with("out/")
            && !name.ends_with("summary.json")
            && !name.ends_with("runs.csv");
        if !harmless {
            wrong.push(format!("{name} was left behind"));
        }
    }
    let _ = std::fs::remove_dir_all(&tmp);
    wrong
        .into_iter()
        .map(|w| {
            format!(
                "case {index} {:?}: {w}; stderr: {}",
                case.args,
                stderr.trim_end()
            )
        })
        .collect()
}

#[test]
fn every_bad_input_gets_one_line_and_its_exit_code_and_destroys_nothing() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad-input/cases.toml");
    let cases: Cases = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert!(
        cases.case.len() >= 60,
        "the suite has {} cases",
        cases.case.len()
    );
    let fixtures = fixtures();
    let wrong: Vec<String> = cases
        .case
        .iter()
        .enumerate()
        .flat_map(|(i, case)| check(i, case, fixtures))
        .collect();
    assert!(
        wrong.is_empty(),
        "{} problems:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
