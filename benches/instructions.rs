//! Instruction counts of the hot paths, under valgrind's callgrind (gungraun):
//! deterministic for a given binary, so CI compares them with a committed
//! baseline (`benches/instructions.baseline.json`, checked by `cargo xtask
//! instructions`; see the README's "Performance" section).
//!
//! * `scan::sim2_scene`: the sensor reading one simulation-2 scene (filter
//!   responses at every position, states of the salient ones);
//! * `validity::sim2_scene`: the fast validity of one scene (scan, offset
//!   cliques, the n × n validity bits);
//! * `merge::sim2_counts`: adding one batch's counts into another's;
//! * `tally::sim2_counts`: reading the counts out of the bit-sliced tally of
//!   the sim2 agent's whole exploration, and emptying it (as each segment ends);
//! * `tally_scenes::sim2_exploration`: adding the validity of each of the sim2
//!   agent's 351 scenes to a fresh tally;
//! * `spectral::c_350`: spectral clustering of a 350-entry C shaped like
//!   simulation 2's (normalised affinity, leading eigenvectors, k-means),
//!   `K::Auto`; `spectral::sim2_fixed4` and `spectral::sim2_auto`: of the
//!   sim2 preset's own C (327 entries), with its `k = 4` and with `K::Auto`,
//!   the affinity built from the dense C;
//! * `spectral_counts::sim2_fixed4` and `spectral_counts::sim2_auto`: the
//!   same from the sim2 preset's counts, as `umwelt` clusters them (the
//!   affinity from the integer counts, `umwelt::agent::dense_affinity`);
//! * `record::sim2_scene`: encoding one scene's log messages (scene, stats,
//!   outcomes, image and annotations, from the salient readings the explorer
//!   hands its observer) and handing them to the log's writer, for scene 1 (right after
//!   the first scene, nearly every row of the validity holds: the densest
//!   outcomes) and for scene 200 (a typical one). Its observer takes up the
//!   outcomes' buffer that the setup's observer grew on scene 0, as a batch
//!   takes up an earlier batch's: no buffer grows while it is measured, so
//!   the count does not depend on where `realloc` finds room.
//!   `record::sim2_scene_200_lean` is scene 200 in a lean log
//!   (`record.images = false`: scene, stats and outcomes only).
//!
//! Each setup runs outside the measurement and warms the scratch buffers on an
//! earlier scene, so the counts are those of the steady state; a benchmark
//! hands its inputs back, so that freeing them (the agent's plan and memory)
//! is not counted either.
//!
//! `cargo bench --bench instructions` (needs valgrind and `gungraun-runner`
//! of the same version as the `gungraun` crate).

mod common;

use std::hint::black_box;

use gungraun::{library_benchmark, library_benchmark_group, main};
use umwelt::agent::dense_affinity;
use umwelt::config::Config;
use umwelt_cluster::affinity::NormalisedAffinity;
use umwelt_cluster::synthetic::PlantedBlocks;
use umwelt_cluster::{Clustering, K, SpectralOptions, spectral_affinity};
use umwelt_explore::{
    Agent, Algorithm, Counts, Matcher, Observation, Tally, Tolerance, TurnMatcher, Validity,
};
use umwelt_record::{RecordOptions, Recorder};
use umwelt_world::{Grid, Noise, ScanBuffer, SceneBuffer};

/// A simulation-2 agent (the preset, seed 1).
fn sim2() -> Agent<2> {
    let spec = Config::preset("sim2", &[]).unwrap().world_spec().unwrap();
    Agent::new(spec, 1, 0).unwrap()
}

/// The agent and its scene `index`.
fn scene(agent: &Agent<2>, index: usize) -> Grid<2> {
    SceneBuffer::new(&agent.world)
        .render(&agent.plan[index])
        .clone()
}

struct Scan {
    agent: Agent<2>,
    scene: Grid<2>,
    buffer: ScanBuffer,
}

fn scan_setup() -> Scan {
    let agent = sim2();
    let mut buffer = ScanBuffer::default();
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    sensor.scan(&scene(&agent, 1), saliency, &mut buffer, |_, _| {});
    Scan {
        scene: scene(&agent, 2),
        agent,
        buffer,
    }
}

#[library_benchmark]
#[bench::sim2_scene(setup = scan_setup)]
fn scan(mut s: Scan) -> (u128, Scan) {
    let (sensor, saliency) = (s.agent.world.sensor(), s.agent.world.saliency());
    let mut acc = 0;
    sensor.scan(&s.scene, saliency, &mut s.buffer, |_, state| acc ^= state.0);
    black_box((acc, s))
}

struct Check {
    agent: Agent<2>,
    scene: Grid<2>,
    matcher: Matcher,
    validity: Validity,
}

fn validity_setup() -> Check {
    let agent = sim2();
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    let mut matcher = Matcher::new(&agent.memory, sensor);
    let mut validity = Validity::new(agent.memory.len());
    matcher.validity(
        &agent.memory,
        sensor,
        saliency,
        &scene(&agent, 1),
        &mut validity,
    );
    Check {
        scene: scene(&agent, 2),
        agent,
        matcher,
        validity,
    }
}

#[library_benchmark]
#[bench::sim2_scene(setup = validity_setup)]
fn validity(mut s: Check) -> (usize, Check) {
    let (sensor, saliency) = (s.agent.world.sensor(), s.agent.world.saliency());
    s.matcher
        .validity(&s.agent.memory, sensor, saliency, &s.scene, &mut s.validity);
    black_box((s.validity.count(), s))
}

fn merge_setup() -> (Counts, Counts) {
    let agent = sim2();
    let explorer = agent.explorer(Algorithm::Fast);
    (
        explorer.batch(0..20, |_| {}),
        explorer.batch(20..40, |_| {}),
    )
}

#[library_benchmark]
#[bench::sim2_counts(setup = merge_setup)]
fn merge((mut total, batch): (Counts, Counts)) -> Counts {
    total.merge(&batch);
    black_box(total)
}

/// A tally of the sim2 agent's whole exploration (351 scenes).
fn tally_setup() -> Tally {
    let agent = sim2();
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    let mut matcher = Matcher::new(&agent.memory, sensor);
    let mut validity = Validity::new(agent.memory.len());
    let mut tally = Tally::new(agent.memory.len(), agent.plan.len() as u32);
    let mut buffer = SceneBuffer::new(&agent.world);
    for layout in &agent.plan {
        let scene = buffer.render(layout);
        matcher.validity(&agent.memory, sensor, saliency, scene, &mut validity);
        tally.add(&validity);
    }
    tally
}

#[library_benchmark]
#[bench::sim2_counts(setup = tally_setup)]
fn tally(mut tally: Tally) -> (Counts, Tally) {
    let counts = tally.drain();
    black_box((counts, tally))
}

/// The validity of each of the sim2 agent's scenes, and a fresh tally for them.
fn tally_scenes_setup() -> (Vec<Validity>, Tally) {
    let agent = sim2();
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    let mut matcher = Matcher::new(&agent.memory, sensor);
    let mut buffer = SceneBuffer::new(&agent.world);
    let scenes = agent
        .plan
        .iter()
        .map(|layout| {
            let mut validity = Validity::new(agent.memory.len());
            let scene = buffer.render(layout);
            matcher.validity(&agent.memory, sensor, saliency, scene, &mut validity);
            validity
        })
        .collect();
    (
        scenes,
        Tally::new(agent.memory.len(), agent.plan.len() as u32),
    )
}

#[library_benchmark]
#[bench::sim2_exploration(setup = tally_scenes_setup)]
fn tally_scenes((scenes, mut tally): (Vec<Validity>, Tally)) -> (Vec<Validity>, Tally) {
    for validity in &scenes {
        tally.add(validity);
    }
    black_box((scenes, tally))
}

fn spectral_setup(k: K) -> (ndarray::Array2<f64>, K) {
    // Three objects and a background, as in simulation 2's C.
    let blocks = PlantedBlocks::dense(vec![87, 87, 87, 89], vec![0.65, 0.65, 0.65, 0.03], 0.005);
    (blocks.sample(1).to_dense(), k)
}

/// Simulation 2's C itself (the preset, seed 1: 327 entries).
fn sim2_c_setup(k: K) -> (ndarray::Array2<f64>, K) {
    (common::sim2_counts().probability(), k)
}

/// The options of a clustering into `k` clusters.
fn options(k: K) -> SpectralOptions {
    SpectralOptions {
        k,
        ..SpectralOptions::default()
    }
}

#[library_benchmark]
#[bench::c_350(args = (K::Auto), setup = spectral_setup)]
#[bench::sim2_fixed4(args = (K::Fixed(4)), setup = sim2_c_setup)]
#[bench::sim2_auto(args = (K::Auto), setup = sim2_c_setup)]
fn spectral_clustering((c, k): (ndarray::Array2<f64>, K)) -> Clustering {
    // The affinity straight from the dense matrix.
    let affinity = NormalisedAffinity::from_dense(c.view()).unwrap();
    black_box(spectral_affinity(&affinity, &options(k)).unwrap())
}

/// Simulation 2's counts (the preset, seed 1: 327 entries), as `umwelt run
/// sim2` clusters them.
fn sim2_counts_setup(k: K) -> (Counts, K) {
    (common::sim2_counts(), k)
}

#[library_benchmark]
#[bench::sim2_fixed4(args = (K::Fixed(4)), setup = sim2_counts_setup)]
#[bench::sim2_auto(args = (K::Auto), setup = sim2_counts_setup)]
fn spectral_counts((counts, k): (Counts, K)) -> (Clustering, Counts) {
    // As `umwelt` clusters C: the affinity from the integer counts.
    let affinity = dense_affinity(&counts, None).unwrap();
    black_box((spectral_affinity(&affinity, &options(k)).unwrap(), counts))
}

struct Log {
    agent: Agent<2>,
    /// The scene encoded.
    index: usize,
    recorder: Recorder<2>,
    scene: Grid<2>,
    validity: Validity,
    /// The matcher that checked the scene: its salient readings and offset
    /// cliques, as the explorer hands them to its observer.
    matcher: TurnMatcher<2>,
}

fn record_setup((index, images): (usize, bool)) -> Log {
    let agent = sim2();
    let path =
        std::env::temp_dir().join(format!("umwelt-instructions-{}.mcap", std::process::id()));
    let options = RecordOptions {
        images,
        ..RecordOptions::default()
    };
    let recorder = Recorder::with_options(&path, "{}", 1, &agent, options).unwrap();
    let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
    let mut validity = Validity::new(agent.memory.len());
    let mut matcher = TurnMatcher::new(&agent.memory, sensor, Tolerance::EXACT, false);
    let mut check = |matcher: &mut TurnMatcher<2>, scene: &Grid<2>, validity: &mut Validity| {
        matcher.sense_through(sensor, saliency, Noise::none().scene(0), scene);
        matcher.check(&agent.memory, validity);
    };
    let first = scene(&agent, 0);
    check(&mut matcher, &first, &mut validity);
    recorder.observer(&(0..1))(Observation {
        index: 0,
        scene: &first,
        validity: &validity,
        sensed: matcher.sensed(),
        matcher: Some(&matcher),
    });
    let scene = scene(&agent, index);
    check(&mut matcher, &scene, &mut validity);
    Log {
        agent,
        index,
        recorder,
        scene,
        validity,
        matcher,
    }
}

fn record_teardown(log: Log) {
    let counts = log.agent.explorer(Algorithm::Fast).batch(0..2, |_| {}); // as many scenes as were recorded
    let path = log.recorder.finish(&counts, "{}").unwrap().path;
    std::fs::remove_file(path).unwrap();
}

#[library_benchmark]
#[bench::sim2_scene(args = ((1, true)), setup = record_setup, teardown = record_teardown)]
#[bench::sim2_scene_200(args = ((200, true)), setup = record_setup, teardown = record_teardown)]
#[bench::sim2_scene_200_lean(args = ((200, false)), setup = record_setup, teardown = record_teardown)]
fn record(log: Log) -> Log {
    let index = log.index;
    log.recorder.observer(&(index..index + 1))(Observation {
        index,
        scene: &log.scene,
        validity: &log.validity,
        sensed: log.matcher.sensed(),
        matcher: Some(&log.matcher),
    });
    log
}

library_benchmark_group!(
    name = hot_paths;
    benchmarks = scan, validity, merge, tally, tally_scenes, spectral_clustering, spectral_counts, record
);

main!(library_benchmark_groups = hot_paths);
