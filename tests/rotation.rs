//! Rotating objects and rotation-aware matching from the command line: the
//! `sim2-rotating` preset runs bit for bit the same on any thread count and
//! with either algorithm, its resolved config holds both keys (and the
//! paper's presets hold neither), and a study sweeps both keys.

mod common;

use common::{tmp, tree, umwelt};

fn run(args: &[&str]) -> std::path::PathBuf {
    let out = tmp(&args.join("-").replace(['/', '=', '[', ']', ' ', ','], "_"));
    let mut all = vec!["run"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let output = umwelt(&all);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    out
}

/// The run's outputs but the summary's timings and thread count.
fn outputs(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    tree(dir)
        .into_iter()
        .filter(|(name, _)| name != "summary.json")
        .collect()
}

fn config(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str::<serde_json::Value>(&text).unwrap()["config"].clone()
}

#[test]
fn sim2_rotating_is_the_same_for_any_thread_count_and_algorithm() {
    let short = ["--set", "scenes.changes=12"];
    let one = run(&[&["sim2-rotating", "--threads", "1"][..], &short].concat());
    let two = run(&[&["sim2-rotating", "--threads", "2"][..], &short].concat());
    let literal = run(&[&["sim2-rotating", "--algorithm", "literal"][..], &short].concat());
    assert_eq!(outputs(&one), outputs(&two));
    let counts = |dir: &std::path::Path| std::fs::read(dir.join("counts.npy")).unwrap();
    assert_eq!(counts(&one), counts(&literal));
    let config = config(&one);
    assert_eq!(config["objects"]["p_rotate"], 0.5);
    assert_eq!(config["matching"]["rotations"], true);
    for dir in [one, two, literal] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn the_papers_presets_resolve_without_the_rotation_keys() {
    for preset in ["sim1", "sim2"] {
        let out = run(&[preset, "--set", "scenes.changes=3"]);
        let config = config(&out);
        assert!(config["objects"].get("p_rotate").is_none(), "{config}");
        assert!(config.get("matching").is_none(), "{config}");
        std::fs::remove_dir_all(out).unwrap();
    }
}

#[test]
fn a_study_sweeps_p_rotate_and_rotations() {
    let out = tmp("rotation-study");
    let output = umwelt(&[
        "study",
        "sim2",
        "--agents",
        "2",
        "--set",
        "scenes.changes=20",
        "--sweep",
        "objects.p_rotate=0,1",
        "--sweep",
        "matching.rotations=false,true",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mean = |p: &str, rotations: &str| -> f64 {
        let prefix = format!("{p},{rotations},object_block_mean,");
        let line = summary.lines().find(|l| l.starts_with(&prefix)).unwrap();
        line.split(',').nth(4).unwrap().parse().unwrap()
    };
    // Turning objects lower the object blocks under exact matching only.
    assert!(mean("1", "false") < 0.7 * mean("0", "false"), "{summary}");
    assert!(mean("1", "true") > 0.9 * mean("0", "true"), "{summary}");
    std::fs::remove_dir_all(out).unwrap();
}
