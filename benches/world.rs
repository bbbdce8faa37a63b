//! Scenes generated and scanned per second, for the paper's two worlds.
//!
//! `cargo bench --bench world`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use umwelt::config::Config;
use umwelt_world::{ScanBuffer, SceneBuffer, World, WorldSpec};

fn spec<const D: usize>(preset: &str) -> WorldSpec<D> {
    Config::preset(preset, &[]).unwrap().world_spec().unwrap()
}

fn scenes<const D: usize>(c: &mut Criterion, preset: &str) {
    let world = World::new(spec::<D>(preset), 1, 0).unwrap();
    let plan = world.plan().unwrap();
    let mut group = c.benchmark_group(format!("world/{preset}"));
    group.throughput(Throughput::Elements(plan.len() as u64));
    group.bench_function("plan", |b| b.iter(|| black_box(world.plan().unwrap())));
    group.bench_function("render", |b| {
        b.iter(|| {
            let mut buffer = SceneBuffer::new(&world);
            plan.iter()
                .map(|l| buffer.render(l).values()[0] as u64)
                .sum::<u64>()
        });
    });
    group.bench_function("render+scan", |b| {
        b.iter(|| {
            let mut buffer = SceneBuffer::new(&world);
            let (mut salient, mut scratch) = (0usize, ScanBuffer::default());
            for layout in &plan {
                let scene = buffer.render(layout);
                world
                    .sensor()
                    .scan(scene, world.saliency(), &mut scratch, |_, _| salient += 1);
            }
            salient
        });
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    scenes::<1>(c, "sim1");
    scenes::<2>(c, "sim2");
}

criterion_group! {
    name = world;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(world);
