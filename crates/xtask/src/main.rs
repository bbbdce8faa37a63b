//! umwelt's project tasks, run as `cargo xtask TASK` (an alias in
//! `.cargo/config.toml`).
//!
//! `cargo xtask instructions` runs the instruction-count benchmarks
//! (`benches/instructions.rs`, gungraun on valgrind's callgrind), reads the
//! instruction count of each from gungraun's `summary.json` files, and
//! compares them with the committed baseline `benches/instructions.baseline.json`.
//! It fails, naming the benchmark, when one rose by more than the baseline's
//! tolerance, when one has no baseline, or when a baseline's benchmark did
//! not run. `cargo xtask instructions --bless` writes the counts just measured
//! as the new baseline, to be committed with the change that justifies it.
//!
//! ```text
//! $ cargo xtask instructions
//! benchmark                    baseline          now    change
//! scan.sim2_scene                303907       303907    +0.00%
//! ...
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

/// The committed baseline.
#[derive(Debug, Serialize, Deserialize)]
struct Baseline {
    /// How much a benchmark's instruction count may rise, in percent.
    tolerance_percent: f64,
    /// Instructions per benchmark (`function.id`).
    instructions: BTreeMap<String, u64>,
}

const BENCH: &str = "instructions";
const USAGE: &str = "usage: cargo xtask instructions [--bless]";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("crates/xtask lies two levels below the workspace")
        .to_path_buf()
}

fn baseline_path() -> PathBuf {
    root()
        .join("benches")
        .join(format!("{BENCH}.baseline.json"))
}

/// Where gungraun writes this bench's results.
fn results_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target"));
    let target = if target.is_absolute() {
        target
    } else {
        root().join(target)
    };
    target.join("gungraun").join("umwelt").join(BENCH)
}

/// Runs the benchmarks; returns the instruction count of each.
fn measure() -> Result<BTreeMap<String, u64>> {
    let dir = results_dir();
    if dir.exists() {
        std::fs::remove_dir_all(&dir).with_context(|| format!("cannot clear {}", dir.display()))?;
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(root())
        .args(["bench", "--package", "umwelt", "--bench", BENCH, "--"])
        .arg("--save-summary=json")
        .status()
        .context("cannot run cargo bench")?;
    if !status.success() {
        bail!(
            "cargo bench --bench {BENCH} failed ({status}): are valgrind and the matching gungraun-runner installed?"
        );
    }
    let mut counts = BTreeMap::new();
    for summary in summaries(&dir)? {
        let text = std::fs::read_to_string(&summary)
            .with_context(|| format!("cannot read {}", summary.display()))?;
        let json: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not JSON", summary.display()))?;
        let name = format!(
            "{}.{}",
            json["function_name"].as_str().unwrap_or("?"),
            json["id"].as_str().unwrap_or("?")
        );
        let ir = json["profiles"][0]["data"]["total"]["metrics"]["Ir"]["values"]["new"]
            .as_u64()
            .with_context(|| format!("{}: no instruction count (Ir)", summary.display()))?;
        counts.insert(name, ir);
    }
    if counts.is_empty() {
        bail!("no gungraun summary under {}", dir.display());
    }
    Ok(counts)
}

/// Every `summary.json` below `dir`.
fn summaries(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for entry in
            std::fs::read_dir(&dir).with_context(|| format!("cannot list {}", dir.display()))?
        {
            let path = entry?.path();
            if path.is_dir() {
                todo.push(path);
            } else if path.file_name().is_some_and(|n| n == "summary.json") {
                found.push(path);
            }
        }
    }
    Ok(found)
}

/// Compares `now` with `baseline`: the report, and the failures.
fn compare(baseline: &Baseline, now: &BTreeMap<String, u64>) -> (String, Vec<String>) {
    let mut report = format!(
        "{:<28} {:>12} {:>12} {:>9}\n",
        "benchmark", "baseline", "now", "change"
    );
    let mut failures = Vec::new();
    for (name, &count) in now {
        match baseline.instructions.get(name) {
            Some(&base) => {
                let change = 100.0 * (count as f64 - base as f64) / base as f64;
                report += &format!("{name:<28} {base:>12} {count:>12} {change:>+8.2}%\n");
                if change > baseline.tolerance_percent {
                    failures.push(format!(
                        "{name} rose {change:+.2}% ({base} → {count} instructions), over the {}% tolerance",
                        baseline.tolerance_percent
                    ));
                }
            }
            None => {
                report += &format!("{name:<28} {:>12} {count:>12}\n", "-");
                failures.push(format!("{name} has no baseline"));
            }
        }
    }
    for name in baseline
        .instructions
        .keys()
        .filter(|n| !now.contains_key(*n))
    {
        failures.push(format!("{name} is in the baseline but did not run"));
    }
    (report, failures)
}

fn instructions(bless: bool) -> Result<bool> {
    let now = measure()?;
    let path = baseline_path();
    if bless {
        let tolerance_percent = read_baseline(&path).map_or(5.0, |b| b.tolerance_percent);
        let baseline = Baseline {
            tolerance_percent,
            instructions: now,
        };
        std::fs::write(&path, serde_json::to_string_pretty(&baseline)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!(
            "wrote {}: commit it with the change that justifies it",
            path.display()
        );
        return Ok(true);
    }
    let baseline = read_baseline(&path)?;
    let (report, failures) = compare(&baseline, &now);
    print!("{report}");
    for failure in &failures {
        eprintln!("error: instruction count: {failure}");
    }
    if !failures.is_empty() {
        eprintln!(
            "error: if the change justifies it, refresh the baseline with `cargo xtask instructions --bless` and commit benches/{BENCH}.baseline.json with it"
        );
    }
    Ok(failures.is_empty())
}

fn read_baseline(path: &Path) -> Result<Baseline> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a baseline", path.display()))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let result = match args.as_slice() {
        ["instructions"] => instructions(false),
        ["instructions", "--bless"] => instructions(true),
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").replace('\n', " "));
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn baseline() -> Baseline {
        Baseline {
            tolerance_percent: 5.0,
            instructions: [("a.x".to_string(), 1000), ("b.y".to_string(), 2000)].into(),
        }
    }

    #[test]
    fn a_rise_within_the_tolerance_passes_and_one_beyond_fails_by_name() {
        let now = [("a.x".to_string(), 1050), ("b.y".to_string(), 1500)].into();
        assert!(compare(&baseline(), &now).1.is_empty());
        let now = [("a.x".to_string(), 1051), ("b.y".to_string(), 2000)].into();
        let failures = compare(&baseline(), &now).1;
        assert_eq!(failures.len(), 1);
        assert!(failures[0].starts_with("a.x rose +5.10%"), "{failures:?}");
    }

    #[test]
    fn benchmarks_missing_on_either_side_fail() {
        let now = [("a.x".to_string(), 1000), ("c.z".to_string(), 1)].into();
        let failures = compare(&baseline(), &now).1;
        assert_eq!(
            failures,
            [
                "c.z has no baseline",
                "b.y is in the baseline but did not run"
            ]
        );
    }
}
