//! A memory that keeps learning: the log carries each entry's acquisition
//! scene and the memory's cap; replay rebuilds the memory from the logged
//! scenes under the same rule and counts each pair over the scenes since both
//! its entries exist.

use prost::Message as _;
use umwelt_explore::{Agent, Algorithm, MemoryMode, Tolerance};
use umwelt_record::schema::Memory;
use umwelt_record::{RecordOptions, ReplayError, replay};
use umwelt_world::{NoiseKind, NoiseSpec, WorldSpec};

use crate::common::{record, rewrite, world_1d, world_2d, world_3d};

const NOISE: NoiseSpec = NoiseSpec {
    p: 0.05,
    kind: NoiseKind::Uniform,
};

fn learning<const D: usize>(world: WorldSpec<D>, tolerance: Tolerance, max: usize) -> Agent<D> {
    let mode = MemoryMode::Continuous { max_entries: max };
    let agent = Agent::sensing(world, (NOISE, tolerance), mode, 7, 3).unwrap();
    assert!(!agent.memory.is_first_scene(), "the memory learns");
    agent
}

#[test]
fn learning_memories_replay_three_ways_in_1d_2d_and_3d() {
    let dir = tempfile::tempdir().unwrap();
    let one_cell = Tolerance { cells: 1, delta: 0 };
    fn round_trip<const D: usize>(agent: &Agent<D>, path: &std::path::Path) {
        let (counts, _) = record(agent, path, 4, 2, RecordOptions::default());
        let scenes = agent.plan.len();
        let literal = agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {});
        assert_eq!(counts, literal);
        assert!(!counts.uniform());
        let replayed = replay(path).unwrap();
        assert!(replayed.agrees());
        assert_eq!(replayed.logged, counts);
    }
    round_trip(
        &learning(world_1d(), Tolerance::EXACT, 10_000),
        &dir.path().join("1d.mcap"),
    );
    round_trip(
        &learning(world_2d(), one_cell, 10_000),
        &dir.path().join("2d.mcap"),
    );
    round_trip(
        &learning(world_3d(), Tolerance::EXACT, 10_000),
        &dir.path().join("3d.mcap"),
    );
    // A memory that fills up before the last scene.
    let first = learning(world_2d(), Tolerance::EXACT, 10_000).memory.len();
    let capped = learning(world_2d(), Tolerance::EXACT, first / 2 + 40);
    round_trip(&capped, &dir.path().join("capped.mcap"));
}

/// An edit of the logged `/memory`.
type Edit = fn(&mut Memory);

/// A log whose memory says another timeline than its scenes teach is damaged.
#[test]
fn a_tampered_timeline_is_refused_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("learning.mcap");
    let agent = learning(world_2d(), Tolerance::EXACT, 10_000);
    record(&agent, &path, 4, 1, RecordOptions::default());
    let bytes = std::fs::read(&path).unwrap();
    let tampered = |edit: fn(&mut Memory)| -> ReplayError {
        let bytes = rewrite(&bytes, |topic, data| {
            if topic == "/memory" {
                let mut memory = Memory::decode(data.as_slice()).unwrap();
                edit(&mut memory);
                *data = memory.encode_to_vec();
            }
        });
        let path = dir.path().join("tampered.mcap");
        std::fs::write(&path, bytes).unwrap();
        replay(&path).unwrap_err()
    };
    let cases: [(Edit, &str); 4] = [
        // One entry fewer in the cap: the scenes teach another memory.
        (|m| m.max_entries = m.entries - 1, "teach"),
        // The first-scene rule, for a memory that learnt.
        (|m| m.max_entries = 0, "salient readings of scene 0"),
        // The first entry of a later scene said to come from the scene before.
        (
            |m| {
                let i = (1..m.acquired.len()).rfind(|&i| m.acquired[i] > m.acquired[i - 1]);
                m.acquired[i.expect("entries of two scenes")] -= 1;
            },
            "not the reading of scene",
        ),
        // The last entry acquired after the last scene.
        (|m| *m.acquired.last_mut().unwrap() += 1, "beyond the"),
    ];
    for (edit, names) in cases {
        let error = tampered(edit);
        assert!(error.is_bad_input());
        let text = error.to_string();
        assert!(text.contains(names) && !text.contains('\n'), "{text}");
    }
}
