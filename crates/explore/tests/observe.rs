//! What an observer of an exploration sees: every scene in order, its
//! validity, and the salient readings of the agent's sensor (through its
//! noise), the same under both algorithms and equal to the definition.

mod common;

use common::small_sim2;
use umwelt_explore::{Agent, Algorithm, MemoryMode, Tolerance, Validity};
use umwelt_world::{NoiseKind, NoiseSpec, SceneBuffer, State};

/// What an observer saw of one scene: its index, validity and salient readings.
type Seen = (usize, Validity, Vec<(u32, State)>);

/// Each scene's salient readings by the definition: every position's reading
/// (cell by cell, through the noise), kept where it is salient.
fn salient_readings(agent: &Agent<2>, index: usize) -> Vec<(u32, State)> {
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    let mut buffer = SceneBuffer::new(&agent.world);
    let scene = buffer.render(&agent.plan[index]);
    let noise = agent.noise.scene(index);
    (0..sensor.len())
        .map(|p| (p as u32, noise.reading(sensor, scene, p)))
        .filter(|&(_, state)| saliency.is_salient(&sensor.cells(state)))
        .collect()
}

#[test]
fn an_observer_sees_each_scene_its_validity_and_its_salient_readings() {
    for p in [0.0, 0.05] {
        let noise = NoiseSpec {
            p,
            kind: NoiseKind::Uniform,
        };
        let tolerance = Tolerance { cells: 1, delta: 0 };
        let spec = small_sim2(10, 6, 0.2);
        let agent = Agent::sensing(spec, (noise, tolerance), MemoryMode::FirstScene, 3, 1).unwrap();
        let scenes = agent.plan.len();
        let mut seen: Vec<Vec<Seen>> = Vec::new();
        for algorithm in [Algorithm::Fast, Algorithm::Literal] {
            let mut observed = Vec::new();
            let counts = agent.explorer(algorithm).batch(0..scenes, |o| {
                assert_eq!(o.scene.shape(), agent.world.spec().shape);
                observed.push((o.index, o.validity.clone(), o.sensed.to_vec()));
            });
            assert_eq!(counts.scenes() as usize, scenes);
            seen.push(observed);
        }
        assert_eq!(
            seen[0], seen[1],
            "p = {p}: the algorithms' observers differ"
        );
        for (k, (index, _, sensed)) in seen[0].iter().enumerate() {
            assert_eq!(*index, k);
            assert!(
                !sensed.is_empty(),
                "p = {p}: scene {k} has no salient reading"
            );
            assert_eq!(*sensed, salient_readings(&agent, k), "p = {p}, scene {k}");
        }
    }
}
