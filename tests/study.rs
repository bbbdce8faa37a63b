//! Monte Carlo studies: identical outputs across threads, shards and interruptions.

mod common;
use common::{deterministic_runs, ok, tmp, umwelt};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn summary(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("summary.csv")).unwrap()
}

const STUDY: &[&str] = &[
    "study",
    "sim1",
    "--agents",
    "20",
    "--sweep",
    "scenes.p_env=0,0.05",
    "--set",
    "scenes.changes=60",
];

fn study(out: &Path, extra: &[&str]) -> Output {
    let mut args = STUDY.to_vec();
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    args.extend_from_slice(extra);
    umwelt(&args)
}

#[test]
fn outputs_are_identical_across_threads_and_shards() {
    let (one, two) = (tmp("threads-1"), tmp("threads-2"));
    ok(&study(&one, &["--threads", "1"]));
    ok(&study(&two, &["--threads", "2"]));
    assert_eq!(deterministic_runs(&one), deterministic_runs(&two));
    assert_eq!(summary(&one), summary(&two));
    let rows = deterministic_runs(&one).len() - 1;
    assert_eq!(rows, 40);

    let shards: Vec<PathBuf> = (0..3).map(|i| tmp(&format!("shard-{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        ok(&study(dir, &["--shard", &format!("{i}/3")]));
        assert!(
            !dir.join("runs.csv").exists(),
            "a shard alone is not the study"
        );
    }
    let merged = tmp("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged.to_str().unwrap()]);
    ok(&umwelt(&args));
    assert_eq!(deterministic_runs(&one), deterministic_runs(&merged));
    assert_eq!(summary(&one), summary(&merged));

    // A merge with a shard missing names the missing block.
    let out = umwelt(&[
        "merge",
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
        "--out",
        tmp("partial").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
}

#[test]
fn a_killed_study_resumes_to_identical_files() {
    let whole = tmp("whole");
    let args = [
        "study",
        "sim2",
        "--agents",
        "48",
        "--set",
        "scenes.changes=120",
        "--threads",
        "1",
    ];
    ok(&umwelt(
        &[&args[..], &["--out", whole.to_str().unwrap()]].concat(),
    ));

    let killed = tmp("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_umwelt"))
        .args(args)
        .args(["--out", killed.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let parts = killed.join("parts");
    let start = Instant::now();
    while std::fs::read_dir(&parts).map_or(0, |d| {
        d.filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "csv")
        })
        .count()
    }) < 1
    {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no block written"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        !killed.join("runs.csv").exists(),
        "the study was killed before it ended"
    );

    // Without --resume the directory is refused, with it the study completes.
    let again = umwelt(&[&args[..], &["--out", killed.to_str().unwrap()]].concat());
    assert_eq!(again.status.code(), Some(2));
    ok(&umwelt(
        &[&args[..], &["--out", killed.to_str().unwrap(), "--resume"]].concat(),
    ));
    assert_eq!(deterministic_runs(&whole), deterministic_runs(&killed));
    assert_eq!(summary(&whole), summary(&killed));

    // Resuming with other options is refused.
    let other = umwelt(&[
        "study",
        "sim2",
        "--agents",
        "49",
        "--out",
        killed.to_str().unwrap(),
        "--resume",
    ]);
    assert_eq!(other.status.code(), Some(2));
}

#[test]
fn a_p_env_sweep_on_sim1_reproduces_the_two_background_levels() {
    let dir = tmp("p-env");
    ok(&umwelt(&[
        "study",
        "sim1",
        "--agents",
        "60",
        "--sweep",
        "scenes.p_env=0,0.05",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mean = |p: &str, metric: &str| -> f64 {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{p},{metric},")))
            .unwrap();
        line.split(',').nth(3).unwrap().parse().unwrap()
    };
    assert!((0.45..0.65).contains(&mean("0", "background_block")));
    assert!(mean("0.05", "background_block") < 0.1);
    assert_eq!(mean("0", "object_block_mean"), 1.0);
    assert_eq!(mean("0.05", "object_block_mean"), 1.0);
    for figure in ["background_block", "ari", "memory_size"] {
        assert!(dir.join("figures").join(format!("{figure}.png")).is_file());
    }
}

#[test]
fn bad_study_input_is_one_line_and_exit_code_2() {
    let dir = tmp("bad");
    for (args, needle) in [
        (vec!["--agents", "0"], "--agents"),
        (vec!["--agents", "2", "--sweep", "scenes.p_env"], "--sweep"),
        (
            vec!["--agents", "2", "--sweep", "scenes.p_env=0,2"],
            "scenes.p_env",
        ),
        (vec!["--agents", "2", "--shard", "3/2"], "--shard"),
    ] {
        let mut all = vec!["study", "sim1", "--out", dir.to_str().unwrap()];
        all.extend(args.iter());
        let out = umwelt(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"));
    }
}

#[test]
fn a_damaged_block_is_named_by_merge_and_recomputed_by_resume() {
    let (whole, damaged) = (tmp("undamaged"), tmp("damaged"));
    ok(&study(&whole, &[]));
    ok(&study(&damaged, &[]));
    let block = damaged.join("parts").join("block-000001.csv");
    let text = std::fs::read_to_string(&block).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Row 2 of the block (file line 3) gets a memory size that is not a number.
    let mut fields: Vec<String> = lines[2].split(',').map(String::from).collect();
    let memory_size = lines[0]
        .split(',')
        .position(|h| h == "memory_size")
        .unwrap();
    fields[memory_size] = "many".into();
    lines[2] = fields.join(",");
    std::fs::write(&block, lines.join("\n") + "\n").unwrap();

    let merged = tmp("damaged-merged");
    let out = umwelt(&[
        "merge",
        damaged.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("block-000001.csv line 3"), "{stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");

    ok(&study(&damaged, &["--resume"]));
    assert_eq!(deterministic_runs(&whole), deterministic_runs(&damaged));
    assert_eq!(summary(&whole), summary(&damaged));
}

#[test]
fn a_recorded_study_logs_the_selected_agents_and_changes_no_result() {
    let (plain, recorded, logs) = (tmp("unrecorded"), tmp("recorded"), tmp("logs"));
    ok(&study(&plain, &[]));
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| tmp(&format!("recorded-shard-{i}")))
        .collect();
    for (i, dir) in shards.iter().enumerate() {
        ok(&study(
            dir,
            &[
                "--shard",
                &format!("{i}/2"),
                "--record",
                logs.to_str().unwrap(),
                "--record-agents",
                "0,17",
            ],
        ));
    }
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", recorded.to_str().unwrap()]);
    ok(&umwelt(&args));
    assert_eq!(deterministic_runs(&plain), deterministic_runs(&recorded));
    assert_eq!(summary(&plain), summary(&recorded));
    // Agents 0 and 17 of both sweep points, from both shards; each replays.
    let mut names: Vec<String> = std::fs::read_dir(&logs)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "point-0000-agent-000000.mcap",
            "point-0000-agent-000017.mcap",
            "point-0001-agent-000000.mcap",
            "point-0001-agent-000017.mcap"
        ]
    );
    for name in &names {
        let replayed = tmp(&format!("replayed-{name}"));
        let path = logs.join(name);
        ok(&umwelt(&[
            "replay",
            path.to_str().unwrap(),
            "--out",
            replayed.to_str().unwrap(),
        ]));
    }
}
