//! Property-based fuzzing on stable Rust: valid configs and valid logs,
//! mutated (bit flips, cuts, splices, huge numbers), must give an error of one
//! line or a result, never a panic.
//!
//! The default test run tries 64 cases per target; for thousands:
//!
//! ```sh
//! PROPTEST_CASES=5000 cargo test --release --test fuzz
//! ```

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;
use umwelt::config::{Config, ForDimension, PRESETS};
use umwelt::run::{RunOptions, resolve, run};

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(64)
}

/// A mutation of a byte string.
#[derive(Clone, Debug)]
enum Mutation {
    /// Flip bit `bit` of the byte at `at` (a fraction of the length).
    Flip { at: f64, bit: u8 },
    /// Keep the first `at` of the bytes.
    Cut { at: f64 },
    /// Copy `len` bytes from `from` over `to`.
    Splice { from: f64, to: f64, len: usize },
    /// Write a huge little-endian number at `at`.
    Huge { at: f64, value: u64 },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), 0..8u8).prop_map(|(at, bit)| Mutation::Flip { at, bit }),
        at.clone().prop_map(|at| Mutation::Cut { at }),
        (at.clone(), at.clone(), 1..64usize).prop_map(|(from, to, len)| Mutation::Splice {
            from,
            to,
            len
        }),
        (
            at,
            prop_oneof![
                Just(u64::MAX),
                Just(u32::MAX as u64),
                Just(i64::MAX as u64),
                Just(1u64 << 40)
            ]
        )
            .prop_map(|(at, value)| Mutation::Huge { at, value }),
    ]
}

fn apply(bytes: &mut Vec<u8>, mutation: &Mutation) {
    let index = |f: f64, len: usize| ((f * len as f64) as usize).min(len.saturating_sub(1));
    let len = bytes.len();
    if len == 0 {
        return;
    }
    match *mutation {
        Mutation::Flip { at, bit } => bytes[index(at, len)] ^= 1 << bit,
        Mutation::Cut { at } => bytes.truncate(index(at, len)),
        Mutation::Splice { from, to, len: n } => {
            let (from, to) = (index(from, len), index(to, len));
            let n = n.min(len - from).min(len - to);
            let piece = bytes[from..from + n].to_vec();
            bytes[to..to + n].copy_from_slice(&piece);
        }
        Mutation::Huge { at, value } => {
            let at = index(at, len);
            for (k, b) in value.to_le_bytes().iter().enumerate() {
                if let Some(slot) = bytes.get_mut(at + k) {
                    *slot = *b;
                }
            }
        }
    }
}

/// A value a mutated config key takes.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("1e9".to_string()),
        Just("-1".to_string()),
        Just("18446744073709551615".to_string()),
        Just("9223372036854775807".to_string()),
        Just("4294967295".to_string()),
        Just("0".to_string()),
        Just("nan".to_string()),
        Just("1e-300".to_string()),
        Just("\"x\"".to_string()),
        Just("[]".to_string()),
        Just("[1000000, 1000000]".to_string()),
        Just("[0]".to_string()),
        Just("{}".to_string()),
        Just("\"disc\"".to_string()),
        Just("[\"ring\", \"blob\", \"L\"]".to_string()),
        Just("\"data/images/star-20.png\"".to_string()),
        Just("\"data/images/waves-50.png\"".to_string()),
        Just("\"Cargo.toml\"".to_string()),
        Just("\"knn\"".to_string()),
        Just("\"jitter\"".to_string()),
        Just("\"shift\"".to_string()),
        Just("\"continuous\"".to_string()),
        Just("0.5".to_string()),
        Just("true".to_string()),
        Just("9".to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
    ]
}

const KEYS: &[&str] = &[
    "seed",
    "world.shape",
    "world.values",
    "world.scale",
    "objects.count",
    "objects.shape",
    "objects.placement_tries",
    "sensor.shape",
    "saliency.filter",
    "saliency.threshold",
    "scenes.changes",
    "scenes.p_env",
    "cluster.k",
    "cluster.restarts",
    "cluster.max_k",
    "cluster.affinity",
    "cluster.neighbours",
    "world.image",
    "world.image_changes",
    "objects.shapes",
    "objects.images",
    "noise.p",
    "noise.kind",
    "matching.cells",
    "matching.delta",
    "objects.p_rotate",
    "matching.rotations",
    "memory.mode",
    "memory.max_entries",
];

/// Validates a config as far as a run does before it explores: the keys, the
/// memory estimate of the world, and the agent (world, plan, noise, memory).
struct Build<'a>(&'a Config);

impl ForDimension for Build<'_> {
    type Output = anyhow::Result<()>;
    fn call<const D: usize>(self) -> anyhow::Result<()> {
        let config = self.0;
        umwelt::budget::Budget::new(Some(64 << 20)).check_world(config)?;
        // The world, its plan, the sensor's noise and the first scene's memory.
        umwelt::agent::AgentRun::<D>::new(config, 0)?;
        Ok(())
    }
}

fn one_line(result: std::thread::Result<anyhow::Result<()>>) -> Result<(), TestCaseError> {
    match result {
        Err(_) => Err(TestCaseError::fail("panicked")),
        Ok(Err(e)) => {
            let text = umwelt::error::one_line(&e);
            prop_assert!(!text.is_empty() && !text.contains('\n'), "{text:?}");
            Ok(())
        }
        Ok(Ok(())) => Ok(()),
    }
}

fn tmpdir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("umwelt-fuzz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    /// Config keys set to hostile values.
    #[test]
    fn mutated_config_values_give_one_line_or_a_world(
        preset in 0..PRESETS.len(),
        sets in prop::collection::vec((0..KEYS.len(), value()), 1..4),
    ) {
        let options = RunOptions {
            source: PRESETS[preset].0.into(),
            sets: sets.iter().map(|(k, v)| format!("{}={v}", KEYS[*k])).collect(),
            ..RunOptions::default()
        };
        one_line(catch_unwind(|| {
            let (_, config) = resolve(&options)?;
            config.dispatch(Build(&config))
        }))?;
    }

    /// Config files mutated as bytes.
    #[test]
    fn mutated_config_files_give_one_line_or_a_world(
        preset in 0..PRESETS.len(),
        mutations in prop::collection::vec(mutation(), 1..4),
        case in any::<u64>(),
    ) {
        let mut bytes = PRESETS[preset].1.as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let path = tmpdir().join(format!("config-{case}.toml"));
        std::fs::write(&path, &bytes).unwrap();
        let options = RunOptions {
            source: path.display().to_string(),
            ..RunOptions::default()
        };
        let result = catch_unwind(|| {
            let (_, config) = resolve(&options)?;
            config.dispatch(Build(&config))
        });
        let _ = std::fs::remove_file(&path);
        one_line(result)?;
    }

    /// Logs mutated as bytes: replay refuses them in one line, or agrees.
    #[test]
    fn mutated_logs_give_one_line_or_a_replay(
        mutations in prop::collection::vec(mutation(), 1..4),
        case in any::<u64>(),
    ) {
        let mut bytes = valid_log().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let path = tmpdir().join(format!("log-{case}.mcap"));
        std::fs::write(&path, &bytes).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            umwelt_record::replay(&path).map(drop).map_err(anyhow::Error::from)
        }));
        let _ = std::fs::remove_file(&path);
        one_line(result)?;
    }
}

/// A complete log of a short sim2 run.
fn valid_log() -> &'static [u8] {
    static LOG: OnceLock<Vec<u8>> = OnceLock::new();
    LOG.get_or_init(|| {
        let dir = tmpdir().join("valid");
        let path = tmpdir().join("valid.mcap");
        run(&RunOptions {
            source: "sim2".into(),
            out: Some(dir),
            sets: vec!["scenes.changes=6".into()],
            record: Some(path.clone()),
            ..RunOptions::default()
        })
        .unwrap();
        std::fs::read(path).unwrap()
    })
}

/// The fuzzed log is a valid one to start from: it replays and agrees.
#[test]
fn the_log_to_mutate_replays() {
    let path = tmpdir().join("unmutated.mcap");
    std::fs::write(&path, valid_log()).unwrap();
    let replayed = umwelt_record::replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.scenes, 7);
}
