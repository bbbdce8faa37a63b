//! The explorer against its floor: per-scene and whole-run times of the fast
//! and literal paths on sim2, a scan-only baseline that renders every scene and
//! reads every sensor position once, a 200-agent batch on 1 and 2 threads, and
//! sim2 read through sensor noise (`noise.p = 0.02`) with exact and tolerant
//! matching (`matching.cells = 1`) against exact sim2, a memory that keeps
//! learning (`memory.mode = "continuous"`) against the first-scene memory,
//! from building the agent to the last scene, and sim2 with rotation-aware
//! matching (`matching.rotations`, objects still and turning with
//! `objects.p_rotate = 0.5`) against the default.
//!
//! `cargo bench --bench explore`

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{
    BenchmarkGroup, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main,
};
use rayon::prelude::*;
use umwelt::config::Config;
use umwelt_explore::{Agent, Algorithm, MemoryMode, Tolerance};
use umwelt_world::{NoiseKind, NoiseSpec, ScanBuffer, SceneBuffer, WorldSpec};

fn sim2() -> WorldSpec<2> {
    Config::preset("sim2", &[]).unwrap().world_spec().unwrap()
}

fn single_agent(c: &mut Criterion) {
    let agent = Agent::new(sim2(), 1, 0).unwrap();
    let scenes = agent.plan.len();
    let mut group = c.benchmark_group("explore/sim2");
    group.throughput(Throughput::Elements(scenes as u64));
    // The floor: render every scene and read every sensor position once (the
    // filter response everywhere, the state of every salient position).
    group.bench_function("scan-only", |b| {
        let (sensor, saliency) = (agent.world.sensor(), agent.world.saliency());
        b.iter(|| {
            let mut buffer = SceneBuffer::new(&agent.world);
            let mut scratch = ScanBuffer::default();
            let mut acc = 0u128;
            for layout in &agent.plan {
                sensor.scan(buffer.render(layout), saliency, &mut scratch, |_, s| {
                    acc ^= s.0;
                });
            }
            black_box(acc)
        });
    });
    whole_exploration(&mut group, "fast", &agent);
    group.sample_size(10);
    group.throughput(Throughput::Elements(20));
    group.bench_function("literal-20-scenes", |b| {
        let explorer = agent.explorer(Algorithm::Literal);
        b.iter(|| black_box(explorer.batch(0..20, |_| {})));
    });
    group.finish();
}

/// Benchmarks `agent`'s whole fast exploration, one sequential batch, as `name`.
fn whole_exploration(group: &mut BenchmarkGroup<'_, WallTime>, name: &str, agent: &Agent<2>) {
    let scenes = agent.plan.len();
    group.throughput(Throughput::Elements(scenes as u64));
    group.bench_function(name, |b| {
        let explorer = agent.explorer(Algorithm::Fast);
        b.iter(|| black_box(explorer.batch(0..scenes, |_| {})));
    });
}

/// The whole fast exploration of one sim2 agent, exact and read through noise
/// with exact and tolerant matching (the bound: tolerant within 3× of
/// exact).
fn noisy_tolerant(c: &mut Criterion) {
    let noise = NoiseSpec {
        p: 0.02,
        kind: NoiseKind::Uniform,
    };
    let one_cell = Tolerance { cells: 1, delta: 0 };
    let mut group = c.benchmark_group("explore/sim2-noise");
    for (name, noise, tolerance) in [
        ("exact", NoiseSpec::default(), Tolerance::EXACT),
        ("p0.02-exact-matching", noise, Tolerance::EXACT),
        ("p0.02-cells1", noise, one_cell),
    ] {
        let agent =
            Agent::sensing(sim2(), (noise, tolerance), MemoryMode::FirstScene, 1, 0).unwrap();
        whole_exploration(&mut group, name, &agent);
    }
    group.finish();
}

/// One sim2 agent built and explored, with the paper's memory and with a
/// memory that keeps learning (its timeline pass and its larger memory).
fn memory_modes(c: &mut Criterion) {
    let mut group = c.benchmark_group("explore/sim2-memory");
    group.sample_size(10);
    let exact = (NoiseSpec::default(), Tolerance::EXACT);
    for (name, mode) in [
        ("first-scene", MemoryMode::FirstScene),
        ("continuous", MemoryMode::Continuous { max_entries: 2000 }),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let agent = Agent::sensing(sim2(), exact, mode, 1, 0).unwrap();
                let scenes = agent.plan.len();
                black_box(agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {}))
            });
        });
    }
    group.finish();
}

/// The whole fast exploration of one sim2 agent with rotation-aware
/// matching (four turned memories) against the default, with still and
/// turning objects.
fn rotations(c: &mut Criterion) {
    let mut group = c.benchmark_group("explore/sim2-rotations");
    for (name, sets) in [
        ("default", &[][..]),
        ("rotations", &["matching.rotations=true"][..]),
        ("p_rotate0.5", &["objects.p_rotate=0.5"][..]),
        (
            "p_rotate0.5-rotations",
            &["objects.p_rotate=0.5", "matching.rotations=true"][..],
        ),
    ] {
        let config = Config::preset("sim2", sets).unwrap();
        let agent = Agent::new(config.world_spec::<2>().unwrap(), 1, 0)
            .unwrap()
            .with_rotations(config.matching.rotations);
        whole_exploration(&mut group, name, &agent);
    }
    group.finish();
}

fn many_agents(c: &mut Criterion) {
    let spec = sim2();
    let mut group = c.benchmark_group("explore/sim2-200-agents");
    group.sample_size(10);
    group.throughput(Throughput::Elements(200));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        group.bench_with_input(BenchmarkId::new("threads", threads), &threads, |b, _| {
            b.iter(|| {
                pool.install(|| {
                    (0..200u64)
                        .into_par_iter()
                        .map(|a| {
                            let agent = Agent::new(spec.clone(), 1, a).unwrap();
                            let scenes = agent.plan.len();
                            agent
                                .explorer(Algorithm::Fast)
                                .batch(0..scenes, |_| {})
                                .scenes()
                        })
                        .sum::<u32>()
                })
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = explore;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500));
    targets = single_agent, noisy_tolerant, memory_modes, rotations, many_agents
}
criterion_main!(explore);
