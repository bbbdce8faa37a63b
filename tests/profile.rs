//! Where the time goes: stage timings, the `--profile` table and `--trace`.

mod common;
use common::{ok, tmp, umwelt};

use std::collections::HashMap;
use std::path::Path;
use umwelt::profile::Stage;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Asserts that the `stages`, timed one after another inside the run's own
/// clock, never count more than its `total` (no time counted twice), and that
/// they hold all but a few percent of it: the steps between stages are not
/// timed (5.6 % of a run once on a loaded machine, hence the 15 % allowed).
fn covers(stages: f64, total: f64, what: &str) {
    assert!(total > 0.0, "{what}: no total time");
    assert!(
        stages <= total * (1.0 + 1e-9) && stages >= 0.85 * total,
        "{what}: the stages sum to {stages} s of {total} s"
    );
}

#[test]
fn run_stages_add_up_to_the_total_and_the_profile_table_shows_them() {
    let dir = tmp("profile-run");
    let log = dir.with_extension("mcap");
    let text = ok(&umwelt(&[
        "run",
        "sim2",
        "--out",
        dir.to_str().unwrap(),
        "--record",
        log.to_str().unwrap(),
        "--profile",
    ]));
    let summary = json(&dir.join("summary.json"));
    let timing = &summary["timing"];
    let stages: f64 = Stage::ALL
        .iter()
        .map(|s| timing[s.name()].as_f64().unwrap())
        .sum();
    covers(stages, timing["total"].as_f64().unwrap(), "summary.json");
    for stage in [Stage::Scan, Stage::Match, Stage::Count, Stage::Record] {
        assert!(timing[stage.name()].as_f64().unwrap() > 0.0, "{stage:?}");
    }
    let utilisation = timing["utilisation"].as_f64().unwrap();
    assert!(utilisation > 0.0 && utilisation <= 1.0 + 1e-9);

    // The table: a row per stage, then the total, whose share is the stages' cover.
    let rows: HashMap<&str, Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|f| f.len() >= 3)
        .map(|f| (f[0], f))
        .collect();
    let share = |f: &Vec<&str>| f[2].trim_end_matches('%').parse::<f64>().unwrap();
    let mut shares = 0.0;
    for stage in Stage::ALL {
        let row = &rows[stage.name()];
        let seconds: f64 = row[1].parse().unwrap();
        assert!((seconds - timing[stage.name()].as_f64().unwrap()).abs() < 1e-5);
        shares += share(row);
    }
    let total = &rows["total"];
    assert!((shares - share(total)).abs() < 0.5, "{text}");
    assert!(share(total) >= 85.0 && share(total) < 100.1, "{text}");
    assert!(rows["scan"].join(" ").contains("scenes"), "{text}");
    assert!(rows["match"].join(" ").contains("transitions"), "{text}");
}

#[test]
fn study_rows_carry_stage_seconds_that_add_up_to_the_agent_total() {
    let dir = tmp("profile-study");
    ok(&umwelt(&[
        "study",
        "sim2",
        "--agents",
        "3",
        "--set",
        "scenes.changes=40",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let mut reader = csv::Reader::from_path(dir.join("runs.csv")).unwrap();
    let header = reader.headers().unwrap().clone();
    let column = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3);
    for row in &rows {
        let value = |name: &str| row[column(name)].parse::<f64>().unwrap();
        let stages: f64 = Stage::ALL
            .iter()
            .map(|s| value(&format!("{}_seconds", s.name())))
            .sum();
        covers(stages, value("total_seconds"), "runs.csv");
        assert!(value("scan_seconds") > 0.0 && value("cluster_seconds") > 0.0);
        assert!(value("peak_rss_bytes") > 1e6);
    }
}

/// The complete spans (`B` … `E` on one thread) named `name` in a Chrome trace.
fn spans<'a>(events: &'a [serde_json::Value], name: &str) -> Vec<&'a serde_json::Value> {
    let mut open: HashMap<u64, usize> = HashMap::new();
    let mut done = Vec::new();
    for e in events.iter().filter(|e| e["name"] == name) {
        let tid = e["tid"].as_u64().unwrap();
        match e["ph"].as_str().unwrap() {
            "B" => *open.entry(tid).or_default() += 1,
            "E" => {
                let depth = open.get_mut(&tid).expect("an end without a begin");
                *depth -= 1;
                done.push(e);
            }
            other => panic!("unexpected phase {other}"),
        }
    }
    assert!(open.values().all(|&d| d == 0), "unclosed {name} spans");
    done
}

/// Runs `umwelt ARGS --out DIR --trace FILE` and returns the trace's events.
fn traced(name: &str, args: &[&str]) -> Vec<serde_json::Value> {
    let dir = tmp(name);
    let trace = dir.with_extension("json");
    let mut all = args.to_vec();
    all.extend([
        "--out",
        dir.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
    ]);
    ok(&umwelt(&all));
    json(&trace).as_array().unwrap().clone()
}

#[test]
fn run_trace_has_a_span_per_stage_and_per_batch() {
    let events = &traced(
        "trace-run",
        &[
            "run",
            "sim2",
            "--set",
            "scenes.changes=60",
            "--threads",
            "2",
        ],
    );
    for stage in ["world", "explore", "merge", "cluster", "output"] {
        assert!(!spans(events, stage).is_empty(), "no {stage} span");
    }
    // 61 scenes in batches of at most 8, none straddling scenes 1, 5 and 50.
    let batches = spans(events, "batch");
    assert!(batches.len() >= 61 / 8 + 3, "{} batches", batches.len());
    let scenes: u64 = batches
        .iter()
        .map(|e| {
            e["args"]["scenes"]
                .as_str()
                .unwrap()
                .parse::<u64>()
                .unwrap()
        })
        .sum();
    assert_eq!(scenes, 61);
}

#[test]
fn study_trace_has_a_span_per_agent() {
    let events = &traced(
        "trace-study",
        &[
            "study",
            "sim1",
            "--agents",
            "20",
            "--set",
            "scenes.changes=20",
        ],
    );
    assert_eq!(spans(events, "agent").len(), 20);
    assert_eq!(spans(events, "cluster").len(), 20);
    assert_eq!(spans(events, "block").len(), 2);
}

#[test]
fn an_unwritable_trace_is_a_one_line_error() {
    let out = umwelt(&[
        "run",
        "sim1",
        "--out",
        tmp("trace-bad").to_str().unwrap(),
        "--trace",
        "/nonexistent-dir/t.json",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("--trace") && err.contains("/nonexistent-dir/t.json"),
        "{err}"
    );
}
