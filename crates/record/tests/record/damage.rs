//! Damaged logs: cut, corrupt, unfinished. Each is an error naming the damage
//! and the complete scenes still recoverable; none panics.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;
use umwelt_explore::{Agent, Algorithm, Counts};
use umwelt_record::{
    Damage, RecordError, RecordOptions, Recorder, ReplayError, partial_path, replay,
};

use crate::common::{record, rewrite, world_1d, world_2d};

/// A 2D log in small chunks (so that cuts fall in many places), its bytes and its scenes.
struct Log {
    _dir: tempfile::TempDir,
    bytes: Vec<u8>,
    scenes: usize,
}

fn log() -> &'static Log {
    static LOG: OnceLock<Log> = OnceLock::new();
    LOG.get_or_init(|| {
        let agent = Agent::new(world_2d(), 5, 0).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("full.mcap");
        let options = RecordOptions {
            chunk_size: 2048,
            ..RecordOptions::default()
        };
        let (_, stats) = record(&agent, &path, 4, 2, options);
        assert!(stats.chunks > 5, "{} chunks", stats.chunks);
        Log {
            bytes: std::fs::read(&path).unwrap(),
            _dir: dir,
            scenes: agent.plan.len(),
        }
    })
}

/// Replays `bytes` written to a fresh file.
fn replay_bytes(bytes: &[u8]) -> Result<umwelt_record::Replay, ReplayError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.mcap");
    std::fs::write(&path, bytes).unwrap();
    replay(&path)
}

#[test]
fn the_intact_log_replays() {
    assert!(replay_bytes(&log().bytes).unwrap().agrees());
}

#[test]
fn cut_logs_name_the_cut_and_recover_more_scenes_the_later_the_cut() {
    let Log { bytes, scenes, .. } = log();
    let len = bytes.len();
    let mut cuts: Vec<usize> = (0..len).step_by(97).collect();
    cuts.extend([len - 30, len - 8, len - 1]);
    let mut last = 0;
    for cut in cuts {
        let error = replay_bytes(&bytes[..cut]).unwrap_err();
        let message = error.to_string();
        assert!(
            message.starts_with(&format!("log cut at byte {cut}")),
            "cut at {cut}: {message}"
        );
        assert!(!message.contains('\n'), "{message}");
        let recovered = error.recovered().unwrap();
        assert!(
            message.contains(&format!("{recovered} complete scenes recoverable")),
            "{message}"
        );
        assert!(recovered >= last, "cut at {cut}: {recovered} < {last}");
        assert!(recovered <= *scenes);
        last = recovered;
    }
    // Cut in the summary section, every scene is still there.
    assert_eq!(last, *scenes);
}

#[test]
fn a_cut_inside_a_chunk_names_the_chunk() {
    let Log { bytes, .. } = log();
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let chunk = &summary.chunk_indexes[3];
    let cut = (chunk.chunk_start_offset + chunk.chunk_length / 2) as usize;
    let message = replay_bytes(&bytes[..cut]).unwrap_err().to_string();
    assert_eq!(
        message.split(';').next().unwrap(),
        format!(
            "log cut at byte {cut}, inside the chunk record that starts at byte {}: no summary or \
             footer (a killed run or a truncated file)",
            chunk.chunk_start_offset
        )
    );
    assert!(message.contains("(of 41 planned)"), "{message}");
}

/// The scene indices that have a message in chunk `k` of the intact log.
fn scenes_in_chunk(bytes: &[u8], k: usize) -> Vec<u64> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut scenes: Vec<u64> = summary
        .stream_chunk(bytes, &summary.chunk_indexes[k])
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/scene" || m.channel.topic == "/outcomes")
        .map(|m| m.log_time)
        .collect();
    scenes.sort_unstable();
    scenes.dedup();
    scenes
}

#[test]
fn a_flipped_byte_inside_a_chunk_is_corruption_of_that_chunk_alone() {
    let Log { bytes, scenes, .. } = log();
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    for k in [1, summary.chunk_indexes.len() / 2] {
        let chunk = &summary.chunk_indexes[k];
        let mut damaged = bytes.clone();
        damaged[(chunk.chunk_start_offset + chunk.chunk_length / 2) as usize] ^= 0x10;
        let error = replay_bytes(&damaged).unwrap_err();
        assert!(
            matches!(error.damage(), Some(Damage::Corrupt { at, .. }) if *at == chunk.chunk_start_offset),
            "{error}"
        );
        assert!(
            error.to_string().starts_with("log corrupt at byte"),
            "{error}"
        );
        // Later chunks are still read: only this chunk's scenes are lost.
        let lost = scenes_in_chunk(bytes, k).len();
        assert!(lost > 0);
        assert_eq!(error.recovered(), Some(scenes - lost), "{error}");
    }
}

#[test]
fn flipped_bytes_outside_chunks_break_a_crc() {
    let Log { bytes, .. } = log();
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    // The message index right after the first chunk, then the summary's first record.
    let first = &summary.chunk_indexes[0];
    let index = (first.chunk_start_offset + first.chunk_length + 12) as usize;
    let footer = mcap::read::footer(bytes).unwrap();
    for (at, crc) in [
        (index, "data section CRC"),
        (footer.summary_start as usize + 12, "summary section CRC"),
    ] {
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x01;
        let message = replay_bytes(&damaged).unwrap_err().to_string();
        assert!(message.contains(crc), "{message}");
    }
    let mut damaged = bytes.clone();
    damaged[0] = b'X';
    let error = replay_bytes(&damaged).unwrap_err();
    assert_eq!(error.damage(), Some(&Damage::NotMcap));
    assert_eq!(error.recovered(), Some(0));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn any_cut_or_flip_is_an_error_never_a_panic(at in 0.0f64..1.0, flip in 1u8..=255) {
        let Log { bytes, scenes, .. } = log();
        let at = (at * bytes.len() as f64) as usize;
        let cut = replay_bytes(&bytes[..at]).unwrap_err();
        prop_assert!(cut.to_string().starts_with("log cut at byte"), "{}", cut);
        prop_assert!(cut.recovered().unwrap() <= *scenes);
        let mut damaged = bytes.clone();
        damaged[at] ^= flip;
        let flipped = replay_bytes(&damaged).unwrap_err();
        prop_assert!(flipped.recovered().unwrap() <= *scenes, "{}", flipped);
    }
}

fn tiny_agent() -> Agent<1> {
    Agent::new(world_1d(), 4, 0).unwrap()
}

fn temp_log() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.mcap");
    (dir, path)
}

/// Records scenes `range` of `agent` without finishing.
fn observe(recorder: &Recorder<1>, agent: &Agent<1>, range: Range<usize>) -> Counts {
    agent
        .explorer(Algorithm::Fast)
        .batch(range.clone(), recorder.observer(&range))
}

#[test]
fn a_recorder_dropped_unfinished_leaves_a_cut_log_of_its_scenes_under_the_partial_name() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    observe(&recorder, &agent, 0..12);
    drop(recorder);
    assert!(!path.exists());
    let error = replay(&partial_path(&path)).unwrap_err();
    assert!(
        matches!(error.damage(), Some(Damage::Cut { inside: None, .. })),
        "{error}"
    );
    assert_eq!(error.recovered(), Some(12));
    assert!(
        error
            .to_string()
            .ends_with("12 complete scenes recoverable (of 31 planned)"),
        "{error}"
    );
}

#[test]
fn finishing_with_counts_of_other_scenes_is_an_error_and_leaves_no_summary() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    let counts = observe(&recorder, &agent, 0..5);
    observe(&recorder, &agent, 5..6);
    let error = recorder.finish(&counts, "{}").unwrap_err();
    assert!(matches!(error, RecordError::Mismatch(_)), "{error}");
    assert!(error.to_string().contains("cover 5 scenes"), "{error}");
    assert!(!path.exists());
    assert!(matches!(
        replay(&partial_path(&path)).unwrap_err().damage(),
        Some(Damage::Cut { .. })
    ));
}

#[test]
fn json_that_is_not_json_is_refused() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    let error = Recorder::create(&path, "{not json", 4, &agent).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("the config to record is not valid JSON"),
        "{error}"
    );
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    let counts = observe(&recorder, &agent, 0..2);
    let error = recorder.finish(&counts, "[1,").unwrap_err();
    assert!(
        matches!(
            error,
            RecordError::Json {
                what: "summary",
                ..
            }
        ),
        "{error}"
    );
}

#[test]
fn a_log_that_cannot_be_created_or_read_names_its_path() {
    let agent = tiny_agent();
    let missing = Path::new("/nonexistent-umwelt-dir/log.mcap");
    let error = Recorder::create(missing, "{}", 4, &agent).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("/nonexistent-umwelt-dir/log.mcap"),
        "{error}"
    );
    let error = replay(missing).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("cannot read the log /nonexistent-umwelt-dir"),
        "{error}"
    );
    assert_eq!(error.recovered(), None);
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_is_an_error_naming_the_log() {
    // Every write to /dev/full fails with "no space left on device": here at
    // the first flush, when the recorder starts its first chunk.
    let agent = tiny_agent();
    let error = Recorder::create(Path::new("/dev/full"), "{}", 4, &agent).unwrap_err();
    assert!(matches!(error, RecordError::Write { .. }), "{error}");
    assert!(
        error
            .to_string()
            .starts_with("cannot write the log /dev/full: "),
        "{error}"
    );
}

#[test]
fn a_tampered_outcome_replays_but_does_not_agree() {
    use prost::Message as _;
    let Log { bytes, .. } = log();
    let tampered = rewrite(bytes, |topic, data| {
        if topic == "/outcomes" {
            let mut outcomes = umwelt_record::schema::Outcomes::decode(data.as_slice()).unwrap();
            if outcomes.index == 7 {
                // Entry 0's transition to itself (bit 0 of word 0 of row 0):
                // valid wherever its state is seen.
                let was_valid =
                    outcomes.word_index.first() == Some(&0) && outcomes.words[0] & 1 == 1;
                if outcomes.word_index.first() != Some(&0) {
                    outcomes.word_index.insert(0, 0);
                    outcomes.words.insert(0, 0);
                }
                outcomes.words[0] ^= 1;
                if outcomes.words[0] == 0 {
                    outcomes.word_index.remove(0);
                    outcomes.words.remove(0);
                }
                outcomes.valid_count = if was_valid {
                    outcomes.valid_count - 1
                } else {
                    outcomes.valid_count + 1
                };
                *data = outcomes.encode_to_vec();
            }
        }
    });
    let replayed = replay_bytes(&tampered).unwrap();
    assert!(!replayed.agrees());
    assert_eq!(replayed.rederived, replayed.logged);
    assert_ne!(replayed.from_outcomes, replayed.logged);
}

#[test]
fn a_memory_that_scene_0_does_not_show_is_inconsistent() {
    use prost::Message as _;
    let Log { bytes, scenes, .. } = log();
    let tampered = rewrite(bytes, |topic, data| {
        if topic == "/memory" {
            let mut memory = umwelt_record::schema::Memory::decode(data.as_slice()).unwrap();
            memory.states[0] = if memory.states[0] == 1 { 2 } else { 1 };
            *data = memory.encode_to_vec();
        }
    });
    let error = replay_bytes(&tampered).unwrap_err();
    assert!(
        matches!(error.damage(), Some(Damage::Invalid(_))),
        "{error}"
    );
    assert!(
        error.to_string().starts_with(
            "log inconsistent: /memory entry 0 is not the reading of scene 0 at its position"
        ),
        "{error}"
    );
    assert_eq!(error.recovered(), Some(*scenes));
}

#[test]
fn a_run_that_fails_leaves_the_log_already_at_its_path_intact() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    let scenes = agent.plan.len();
    let counts = observe(&recorder, &agent, 0..scenes);
    recorder.finish(&counts, "{}").unwrap();
    let kept = std::fs::read(&path).unwrap();
    // A second run at the same path that is dropped, then one whose finish fails.
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    observe(&recorder, &agent, 0..3);
    drop(recorder);
    assert_eq!(std::fs::read(&path).unwrap(), kept);
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    let counts = observe(&recorder, &agent, 0..3);
    recorder.finish(&counts, "not json").unwrap_err();
    assert_eq!(std::fs::read(&path).unwrap(), kept);
    assert!(replay(&path).unwrap().agrees());
    // The failed runs' scenes are left under the partial name; a run that
    // fails as it starts leaves no partial file.
    assert!(replay(&partial_path(&path)).unwrap_err().is_bad_input());
    std::fs::remove_file(partial_path(&path)).unwrap();
    let options = RecordOptions {
        scene_period: std::time::Duration::ZERO,
        ..RecordOptions::default()
    };
    Recorder::with_options(&path, "{}", 4, &agent, options).unwrap_err();
    assert!(!partial_path(&path).exists());
    // A finished run replaces the log, and leaves no partial file.
    let recorder = Recorder::create(&path, r#"{"second": 1}"#, 4, &agent).unwrap();
    let counts = observe(&recorder, &agent, 0..scenes);
    recorder.finish(&counts, "{}").unwrap();
    assert!(!partial_path(&path).exists());
    assert_eq!(replay(&path).unwrap().config_json, r#"{"second": 1}"#);
}

#[test]
fn errors_tell_bad_input_from_failures_at_run_time() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    assert!(
        Recorder::create(&path, "{", 4, &agent)
            .unwrap_err()
            .is_bad_input()
    );
    let options = RecordOptions {
        scene_period: std::time::Duration::ZERO,
        ..RecordOptions::default()
    };
    let error = Recorder::with_options(&path, "{}", 4, &agent, options).unwrap_err();
    assert!(error.is_bad_input(), "{error}");
    assert!(
        error.to_string().starts_with("record.scene_period = 0ns"),
        "{error}"
    );
    let missing = Path::new("/nonexistent-umwelt-dir/log.mcap");
    assert!(
        !Recorder::create(missing, "{}", 4, &agent)
            .unwrap_err()
            .is_bad_input()
    );
    // A path with no file, or with a directory, is the caller's mistake; a
    // file that cannot be read (permissions, I/O) is not.
    assert!(replay(missing).unwrap_err().is_bad_input());
    assert!(replay(Path::new("/")).unwrap_err().is_bad_input());
    let unreadable = ReplayError::Read {
        path: "log.mcap".into(),
        source: std::io::Error::from(std::io::ErrorKind::PermissionDenied),
    };
    assert!(!unreadable.is_bad_input());
    let Log { bytes, .. } = log();
    assert!(
        replay_bytes(&bytes[..bytes.len() / 2])
            .unwrap_err()
            .is_bad_input()
    );
}

#[test]
fn a_valid_mcap_file_of_other_topics_is_not_an_umwelt_log() {
    // Written by Python's `mcap` writer (1.6): one JSON message on `/pose`.
    let foreign = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/foreign.mcap"
    ))
    .expect("the foreign MCAP fixture");
    let error = replay_bytes(&foreign).unwrap_err();
    assert!(error.is_bad_input());
    assert_eq!(
        error.to_string(),
        "not an umwelt log: a valid MCAP file whose topics (/pose) are none of an umwelt log's; \
         0 complete scenes recoverable"
    );
    let mut empty = std::io::Cursor::new(Vec::new());
    mcap::Writer::new(&mut empty).unwrap().finish().unwrap();
    let error = replay_bytes(&empty.into_inner()).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("not an umwelt log: a valid MCAP file with no channels"),
        "{error}"
    );
}

/// The intact log with one message of `topic` re-encoded after `edit`.
fn edited<T: prost::Message + Default>(topic: &str, edit: impl Fn(&mut T)) -> Vec<u8> {
    rewrite(&log().bytes, |t, data| {
        if t == topic {
            let mut message = T::decode(data.as_slice()).unwrap();
            edit(&mut message);
            *data = message.encode_to_vec();
        }
    })
}

#[test]
fn every_size_a_log_states_must_agree_and_is_checked_before_it_sizes_anything() {
    use umwelt_record::schema::{Config, Counts, Environment, Memory, Outcomes, SceneStats, World};
    let scenes = log().scenes;
    let cases: Vec<(Vec<u8>, String)> = vec![
        (
            edited("/world", |w: &mut World| w.scenes = u32::MAX),
            format!("/world plans 4294967295 scenes, /counts counts {scenes}"),
        ),
        (
            edited("/counts", |c: &mut Counts| c.scenes = u32::MAX),
            format!("/world plans {scenes} scenes, /counts counts 4294967295"),
        ),
        (
            edited("/world", |w: &mut World| w.shape = vec![u32::MAX, u32::MAX]),
            "scene 0's environment 0 is not logged with 18446744065119617025 values".into(),
        ),
        (
            edited("/world", |w: &mut World| {
                w.shape = vec![1 << 31, 1 << 31, 1 << 31];
            }),
            "/world shape has 3 numbers, not 2".into(),
        ),
        (
            edited("/world", |w: &mut World| w.motor_shape = vec![u32::MAX, 18]),
            "/world motor shape does not match its world and sensor (shape - sensor + 1)".into(),
        ),
        (
            edited("/world", |w: &mut World| w.sensor = vec![u32::MAX, 3]),
            "/world: ".into(),
        ),
        (
            edited("/world", |w: &mut World| w.object_shapes[0] = u32::MAX),
            "object shape".into(),
        ),
        (
            edited("/memory", |m: &mut Memory| m.entries = u32::MAX),
            "/memory of 4294967295 entries".into(),
        ),
        (
            edited("/memory", |m: &mut Memory| m.cells = u32::MAX),
            "/memory of".into(),
        ),
        (
            edited("/counts", |c: &mut Counts| c.entries = u32::MAX),
            "/counts is not a".into(),
        ),
        (
            edited("/counts", |c: &mut Counts| c.first_row = 1),
            "/counts is not a 60 × 60 matrix in blocks of rows: rows 0..1 are missing".into(),
        ),
        (
            edited("/counts", |c: &mut Counts| {
                c.valid.pop();
            }),
            "/counts is not a 60 × 60 matrix in blocks of rows: the block from row 0 holds 3599"
                .into(),
        ),
        (
            edited("/outcomes", |o: &mut Outcomes| o.entries = u32::MAX),
            "/outcomes of scene".into(),
        ),
        (
            edited("/environment", |e: &mut Environment| e.values.truncate(399)),
            "scene 0's environment 0 is not logged with 400 values".into(),
        ),
        (
            edited("/environment", |e: &mut Environment| {
                if e.id > 0 {
                    e.values.push(1);
                }
            }),
            "environment ".into(),
        ),
        (
            edited("/scene/stats", |s: &mut SceneStats| {
                if s.index == 5 {
                    s.salient_readings += 1;
                }
            }),
            "/scene/stats of scene 5 states".into(),
        ),
        (
            edited("/config", |c: &mut Config| c.scene_period_ns = 7),
            "/environment of scene 1 is logged at 100000000 ns, not 1 × 7 ns".into(),
        ),
        (
            edited("/config", |c: &mut Config| c.scene_period_ns = 0),
            "/config has a scene period of 0 ns".into(),
        ),
    ];
    for (bytes, expected) in cases {
        let error = replay_bytes(&bytes).unwrap_err();
        let line = error.to_string();
        assert!(error.is_bad_input(), "{line}");
        assert!(!line.contains('\n'), "{line}");
        assert!(
            line.starts_with(&format!("log inconsistent: {expected}")),
            "expected {expected:?}, got {line}"
        );
    }
}

#[test]
fn a_log_without_the_environment_of_a_scene_is_inconsistent() {
    let Log { bytes, .. } = log();
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::Writer::new(&mut out).unwrap();
    for message in mcap::MessageStream::new(bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic != "/environment" || message.sequence == 0 {
            writer.write(&message).unwrap();
        }
    }
    writer.finish().unwrap();
    drop(writer);
    let error = replay_bytes(&out.into_inner()).unwrap_err();
    assert!(
        error.to_string().contains("its environment")
            && error.to_string().contains("is not logged"),
        "{error}"
    );
}
