//! Noisy sensors and tolerant matching: the log carries the noise spec, the
//! agent whose noise stream it is and the tolerance, and replay reads every
//! scene through the same noise and re-checks it under the same tolerance.

use std::path::Path;

use prost::Message as _;
use umwelt_explore::{Agent, Algorithm, MemoryMode, Tolerance};
use umwelt_record::schema::World;
use umwelt_record::{Damage, RecordError, RecordOptions, Recorder, Replay, ReplayError, replay};
use umwelt_world::{NoiseKind, NoiseSpec};

use crate::common::{record, rewrite, world_1d, world_2d, world_3d};

const UNIFORM: NoiseSpec = NoiseSpec {
    p: 0.05,
    kind: NoiseKind::Uniform,
};
const ONE_CELL: Tolerance = Tolerance { cells: 1, delta: 0 };

/// Agent 3 of seed 7 (the seed `record` logs) on the 2D world, through `noise`, matching under `tolerance`.
fn agent_2d(noise: NoiseSpec, tolerance: Tolerance) -> Agent<2> {
    Agent::sensing(world_2d(), (noise, tolerance), MemoryMode::FirstScene, 7, 3).unwrap()
}

/// Records `agent` (2 threads, batches of 4) and replays the log; checks
/// that the three counts agree with the explorer's and the literal algorithm's.
fn round_trip<const D: usize>(agent: &Agent<D>, path: &Path) -> Replay {
    let (counts, _) = record(agent, path, 4, 2, RecordOptions::default());
    let scenes = agent.plan.len();
    let literal = agent.explorer(Algorithm::Literal);
    assert_eq!(counts, literal.batch(0..scenes, |_| {}));
    let replayed = replay(path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.logged, counts);
    assert_eq!(replayed.noise, agent.noise.spec());
    assert_eq!(replayed.tolerance, agent.tolerance);
    replayed
}

#[test]
fn noisy_tolerant_runs_replay_three_ways_to_the_explorers_counts_in_1d_2d_and_3d() {
    let dir = tempfile::tempdir().unwrap();
    let exact = Agent::sensing(
        world_2d(),
        (NoiseSpec::default(), Tolerance::EXACT),
        MemoryMode::FirstScene,
        7,
        3,
    )
    .unwrap();
    let noisy = agent_2d(UNIFORM, ONE_CELL);
    // The noise shows: the memory read through it, and the counts, differ from the exact run's.
    assert_ne!(noisy.memory.entries(), exact.memory.entries());
    let replayed = round_trip(&noisy, &dir.path().join("2d.mcap"));
    let scenes = exact.plan.len();
    assert_ne!(
        replayed.logged,
        exact.explorer(Algorithm::Fast).batch(0..scenes, |_| {})
    );

    let jitter = NoiseSpec {
        p: 0.1,
        kind: NoiseKind::Jitter,
    };
    let within_one = Tolerance { cells: 0, delta: 1 };
    let agent = Agent::sensing(
        world_1d(),
        (jitter, within_one),
        MemoryMode::FirstScene,
        7,
        5,
    )
    .unwrap();
    round_trip(&agent, &dir.path().join("1d.mcap"));
    let agent = Agent::sensing(
        world_3d(),
        (UNIFORM, Tolerance { cells: 2, delta: 1 }),
        MemoryMode::FirstScene,
        7,
        1,
    );
    round_trip(&agent.unwrap(), &dir.path().join("3d.mcap"));
}

#[test]
fn the_world_message_carries_the_noise_and_the_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.mcap");
    record(
        &agent_2d(UNIFORM, ONE_CELL),
        &path,
        8,
        1,
        RecordOptions::default(),
    );
    let bytes = std::fs::read(&path).unwrap();
    let world = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/world")
        .map(|m| World::decode(&*m.data).unwrap())
        .unwrap();
    assert_eq!(world.noise_p, 0.05);
    assert_eq!(world.noise_kind, "uniform");
    assert_eq!(world.noise_agent, 3);
    assert_eq!((world.matching_cells, world.matching_delta), (1, 0));
}

/// The 2D noisy log with its `/world` edited.
fn tampered(bytes: &[u8], edit: impl Fn(&mut World)) -> Result<Replay, ReplayError> {
    let tampered = rewrite(bytes, |topic, data| {
        if topic == "/world" {
            let mut world = World::decode(data.as_slice()).unwrap();
            edit(&mut world);
            *data = world.encode_to_vec();
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tampered.mcap");
    std::fs::write(&path, tampered).unwrap();
    replay(&path)
}

/// The one-line message of an inconsistent log.
fn inconsistency(replayed: Result<Replay, ReplayError>) -> String {
    let error = replayed.unwrap_err();
    assert!(
        matches!(error.damage(), Some(Damage::Invalid(_))),
        "{error}"
    );
    let message = error.to_string();
    assert!(!message.contains('\n'), "{message}");
    message
}

#[test]
fn a_log_whose_noise_or_tolerance_is_tampered_with_is_refused_or_disagrees() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("noisy.mcap");
    record(
        &agent_2d(UNIFORM, ONE_CELL),
        &path,
        4,
        2,
        RecordOptions::default(),
    );
    let bytes = std::fs::read(&path).unwrap();
    assert!(tampered(&bytes, |_| {}).unwrap().agrees());

    // Another noise stream or spec reads scene 0 otherwise than the memory logged.
    let memory = "log inconsistent: /memory entry";
    for edit in [
        (|w: &mut World| w.noise_p = 0.2) as fn(&mut World),
        |w| w.noise_agent = 4,
        |w| w.noise_kind = "jitter".into(),
        |w| {
            w.noise_p = 0.0;
            w.noise_kind.clear();
        },
    ] {
        let message = inconsistency(tampered(&bytes, edit));
        assert!(message.starts_with(memory), "{message}");
    }
    // Exact matching rebuilds other counts than the logged ones.
    let exact = tampered(&bytes, |w| w.matching_cells = 0);
    match exact {
        Ok(replayed) => assert!(!replayed.agrees()),
        Err(error) => assert!(error.to_string().contains("/scene/stats"), "{error}"),
    }
    for (edit, names) in [
        (
            (|w: &mut World| w.noise_kind = "gaussian".into()) as fn(&mut World),
            "/world noise p = 0.05 with kind \"gaussian\"",
        ),
        (|w| w.noise_kind.clear(), "with kind \"\""),
        (|w| w.noise_p = 1.5, "/world noise: "),
        (
            |w| w.matching_cells = 10,
            "/world matching tolerance (10 cells",
        ),
        (|w| w.matching_delta = 256, "delta 256"),
    ] {
        let message = inconsistency(tampered(&bytes, edit));
        assert!(message.contains(names), "{names}: {message}");
    }
}

#[test]
fn a_log_written_before_noise_was_recorded_still_replays() {
    // `umwelt run sim1 --set scenes.changes=8 --record before-noise.mcap`, by
    // the recorder whose `/world` had no noise or tolerance fields.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/before-noise.mcap");
    let replayed = replay(&path).unwrap();
    assert!(replayed.agrees());
    assert_eq!((replayed.dimension, replayed.scenes), (1, 9));
    assert_eq!(replayed.noise, NoiseSpec::default());
    assert_eq!(replayed.tolerance, Tolerance::EXACT);
    // Its descriptor has none of the new fields.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let world = summary.channels.values().find(|c| c.topic == "/world");
    let schema = world.unwrap().schema.as_ref().unwrap();
    let descriptor = String::from_utf8_lossy(&schema.data);
    assert!(descriptor.contains("object_values") && !descriptor.contains("noise_p"));
}

#[test]
fn an_agent_whose_noise_the_log_cannot_key_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("refused.mcap");
    // The noise is keyed by seed 7; the log would key it by the run's seed 8.
    let error = Recorder::create(&path, "{}", 8, &agent_2d(UNIFORM, ONE_CELL)).unwrap_err();
    assert!(matches!(error, RecordError::Unrecordable(_)), "{error:?}");
    assert!(error.is_bad_input());
    assert_eq!(
        error.to_string(),
        "a sensor noise not keyed by the run's seed 8 and the world's 10 values cannot be \
         recorded yet: replay would not rebuild the counts"
    );
    assert!(!path.exists() && !umwelt_record::partial_path(&path).exists());
    // Without noise there is no stream to key.
    let exact = Agent::sensing(
        world_2d(),
        (NoiseSpec::default(), ONE_CELL),
        MemoryMode::FirstScene,
        7,
        3,
    )
    .unwrap();
    assert!(Recorder::create(&path, "{}", 8, &exact).is_ok());
}
