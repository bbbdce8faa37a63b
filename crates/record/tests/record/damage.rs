//! Damaged logs: cut, corrupt, unfinished. Each is an error naming the damage
//! and the complete scenes still recoverable; none panics.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use proptest::prelude::*;
use umwelt_explore::{Agent, Algorithm, Counts};
use umwelt_record::{Damage, RecordError, RecordOptions, Recorder, ReplayError, replay};

use crate::common::{record, world_1d, world_2d};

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
fn a_recorder_dropped_unfinished_leaves_a_cut_log_of_its_scenes() {
    let agent = tiny_agent();
    let (_dir, path) = temp_log();
    let recorder = Recorder::create(&path, "{}", 4, &agent).unwrap();
    observe(&recorder, &agent, 0..12);
    drop(recorder);
    let error = replay(&path).unwrap_err();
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
    assert!(matches!(
        replay(&path).unwrap_err().damage(),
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

/// The intact log rewritten by a standard writer, with `edit` applied to each
/// message's data (by topic): a log whose every CRC checks out.
fn rewrite(bytes: &[u8], edit: impl Fn(&str, &mut Vec<u8>)) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = mcap::Writer::new(&mut out).unwrap();
    for message in mcap::MessageStream::new(bytes).unwrap() {
        let mut message = message.unwrap();
        let mut data = message.data.into_owned();
        edit(&message.channel.topic, &mut data);
        message.data = data.into();
        writer.write(&message).unwrap();
    }
    writer.finish().unwrap();
    drop(writer);
    out.into_inner()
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
            "log inconsistent: /memory entry 0 is not the state scene 0 shows at its position"
        ),
        "{error}"
    );
    assert_eq!(error.recovered(), Some(*scenes));
}
