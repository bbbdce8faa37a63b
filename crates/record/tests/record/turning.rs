//! Turning objects and rotation-aware matching: each `/scene` carries its
//! objects' quarter turns and `/world` the matching, so that replay composes
//! every scene with its turned objects and re-checks the turned copies of
//! every transition, bit for bit.

use prost::Message as _;
use umwelt_explore::{Agent, Algorithm};
use umwelt_record::schema::Scene;
use umwelt_record::{RecordOptions, replay};
use umwelt_world::{Appearance, WorldSpec};

use crate::common::{record, rewrite, world_2d, world_3d};

fn turning<const D: usize>(mut world: WorldSpec<D>, objects: Vec<[usize; D]>) -> WorldSpec<D> {
    world.objects = objects;
    world.appearance = Appearance {
        p_rotate: 0.5,
        ..Appearance::default()
    };
    world
}

fn round_trip<const D: usize>(agent: &Agent<D>, path: &std::path::Path) {
    let (counts, _) = record(agent, path, 4, 2, RecordOptions::default());
    let scenes = agent.plan.len();
    assert!(
        agent
            .plan
            .iter()
            .any(|l| l.turns.iter().any(|t| !t.is_none()))
    );
    let literal = agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {});
    assert_eq!(counts, literal);
    let replayed = replay(path).unwrap();
    assert!(replayed.agrees());
    assert_eq!(replayed.logged, counts);
}

#[test]
fn turning_objects_replay_three_ways_with_and_without_rotation_aware_matching() {
    let dir = tempfile::tempdir().unwrap();
    // Objects that are not square, so that a turn changes their box.
    let world = turning(world_2d(), vec![[6, 4], [5, 3]]);
    for rotations in [false, true] {
        let agent = Agent::new(world.clone(), 7, 3)
            .unwrap()
            .with_rotations(rotations);
        round_trip(&agent, &dir.path().join(format!("2d-{rotations}.mcap")));
    }
    let world = turning(world_3d(), vec![[4, 3, 3]]);
    let agent = Agent::new(world, 7, 1).unwrap().with_rotations(true);
    round_trip(&agent, &dir.path().join("3d.mcap"));
}

/// A log whose scenes lose their turns shows other scenes than it counted.
#[test]
fn a_scene_without_its_turns_disagrees_or_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("turning.mcap");
    let world = turning(world_2d(), vec![[6, 4], [5, 3]]);
    let agent = Agent::new(world, 7, 3).unwrap().with_rotations(true);
    record(&agent, &path, 4, 1, RecordOptions::default());
    let bytes = rewrite(&std::fs::read(&path).unwrap(), |topic, data| {
        if topic == "/scene" {
            let mut scene = Scene::decode(data.as_slice()).unwrap();
            scene.turns.clear();
            *data = scene.encode_to_vec();
        }
    });
    std::fs::write(&path, bytes).unwrap();
    match replay(&path) {
        Ok(replayed) => assert!(!replayed.agrees()),
        Err(error) => assert!(error.is_bad_input() && !error.to_string().contains('\n')),
    }
}
