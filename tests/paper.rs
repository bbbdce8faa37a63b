//! The paper's setups behave as the paper reports.

use umwelt::config::Config;
use umwelt::metrics::blocks;
use umwelt_cluster::adjusted_rand_index;
use umwelt_explore::{Agent, Algorithm};
use umwelt_world::{SceneBuffer, Truth, World, WorldSpec};

fn spec<const D: usize>(preset: &str, sets: &[&str]) -> WorldSpec<D> {
    Config::preset(preset, sets)
        .unwrap()
        .world_spec::<D>()
        .unwrap()
}

/// One agent explored, clustered as its config says, and measured.
fn clustered<const D: usize>(config: &Config, seed: u64) -> (usize, f64, usize) {
    let spec = config.world_spec::<D>().unwrap();
    let objects = spec.objects.len();
    let agent = Agent::new(spec, seed, 0).unwrap();
    let scenes = agent.plan.len();
    let counts = agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {});
    let c = counts.probability();
    assert_eq!(c, c.t(), "C is symmetric by construction");
    let mut config = config.clone();
    config.seed = seed;
    let (clustering, metrics) =
        umwelt::agent::cluster(&config, &counts, None, &agent.truth(), objects).unwrap();
    (clustering.k, metrics.ari, metrics.objects_recovered)
}

fn config(preset: &str, sets: &[&str]) -> Config {
    Config::preset(preset, sets).unwrap()
}

#[test]
fn sim1_clusters_match_the_truth_in_nearly_every_seed() {
    for preset in ["sim1", "sim1-changing"] {
        let config = config(preset, &[]);
        let perfect = (0..40)
            .filter(|&seed| clustered::<1>(&config, seed).1 == 1.0)
            .count();
        assert!(perfect >= 38, "{preset}: ARI = 1 in {perfect} of 40 seeds");
    }
}

#[test]
fn sim2_clusters_are_the_three_objects_and_the_background() {
    let fixed = config("sim2", &[]);
    let auto = config("sim2", &["cluster.k=auto"]);
    let mut perfect = 0;
    let mut fours = 0;
    for seed in 0..10 {
        let (k, ari, recovered) = clustered::<2>(&fixed, seed);
        assert_eq!(k, 4);
        perfect += usize::from(ari == 1.0 && recovered == 3);
        fours += usize::from(clustered::<2>(&auto, seed).0 == 4);
    }
    assert!(perfect >= 9, "ARI = 1 in {perfect} of 10 seeds");
    assert!(fours >= 9, "auto chose k = 4 in {fours} of 10 seeds");
}

/// Block means of one agent's C.
fn agent_blocks<const D: usize>(spec: &WorldSpec<D>, seed: u64) -> umwelt::metrics::Blocks {
    let agent = Agent::new(spec.clone(), seed, 0).unwrap();
    let scenes = agent.plan.len();
    let counts = agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {});
    blocks(&counts, &agent.truth(), spec.objects.len())
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

#[test]
fn mean_salient_positions_of_the_first_sim1_scene_is_148_times_0_159() {
    // P(2b − a − c ≥ 8) for uniform a, b, c in 1..=10 is 159/1000.
    let spec = spec::<1>("sim1", &[]);
    let counts: Vec<f64> = (0..2000)
        .map(|seed| {
            let world = World::new(spec.clone(), seed, 0).unwrap();
            let plan = world.plan().unwrap();
            let scene = SceneBuffer::new(&world).render(&plan[0]).clone();
            world
                .sensor()
                .salient_map(&scene, world.saliency())
                .iter()
                .filter(|&&s| s)
                .count() as f64
        })
        .collect();
    let m = mean(&counts);
    let sd =
        (counts.iter().map(|c| (c - m).powi(2)).sum::<f64>() / (counts.len() - 1) as f64).sqrt();
    let se = sd / (counts.len() as f64).sqrt();
    let expected = 148.0 * 0.159;
    assert!(
        (m - expected).abs() < 4.0 * se,
        "mean {m:.3} ± {se:.3}, expected {expected}"
    );
}

/// The mean background block of 40 agents of `preset`, checking on the way that
/// every object block is exactly 1.
fn sim1_background(preset: &str) -> f64 {
    let spec = spec::<1>(preset, &[]);
    let mut backgrounds = Vec::new();
    for seed in 0..40 {
        let b = agent_blocks(&spec, seed);
        if let Some(object) = b.object_blocks[0] {
            assert_eq!(object, 1.0, "{preset} seed {seed}");
        }
        backgrounds.extend(b.background_block);
    }
    mean(&backgrounds)
}

#[test]
fn sim1_object_block_is_exactly_one_and_background_about_0_55() {
    let m = sim1_background("sim1");
    assert!((0.45..0.65).contains(&m), "background {m}");
}

#[test]
fn sim1_changing_background_falls_well_under_0_1() {
    // The first environment lasts Geometric(0.05) scenes: mean 20 of 351.
    let m = sim1_background("sim1-changing");
    assert!(m < 0.1, "background {m}");
}

#[test]
fn sim2_objects_about_0_65_background_about_0_03() {
    let spec = spec::<2>("sim2", &[]);
    let mut objects = Vec::new();
    let mut backgrounds = Vec::new();
    for seed in 0..8 {
        let b = agent_blocks(&spec, seed);
        objects.extend(b.object_blocks.iter().flatten());
        backgrounds.extend(b.background_block);
    }
    let (o, bg) = (mean(&objects), mean(&backgrounds));
    assert!((0.6..0.7).contains(&o), "objects {o}");
    assert!(objects.iter().all(|&b| b > 0.5 && b < 0.8), "{objects:?}");
    assert!(bg < 0.08, "background {bg}");
}

#[test]
fn a_3d_world_scans_and_reports_its_salient_positions() {
    let config = Config::preset(
        "sim1",
        &[
            "world.shape=[12, 10, 8]",
            "objects.shape=[4, 4, 3]",
            "objects.count=2",
            "sensor.shape=[3, 3, 3]",
            "saliency.filter=center-surround",
            "saliency.threshold=0.3",
            "scenes.changes=20",
        ],
    )
    .unwrap();
    assert_eq!(config.dimension().unwrap(), 3);
    let spec = config.world_spec::<3>().unwrap();
    let agent = Agent::new(spec, 3, 0).unwrap();
    let sensor = agent.world.sensor();
    assert_eq!(sensor.motor_shape(), [10, 8, 6]);
    let scene = agent.first_scene();
    let map = sensor.salient_map(&scene, agent.world.saliency());
    let salient: Vec<usize> = (0..map.len()).filter(|&p| map[p]).collect();
    assert!(!salient.is_empty());
    assert_eq!(salient.len(), agent.memory.len());
    for (entry, &p) in agent.memory.entries().iter().zip(&salient) {
        assert_eq!(entry.position, p);
        let cells = sensor.cells(sensor.state(&scene, p));
        assert!(agent.world.saliency().is_salient(&cells));
    }
    let fast = agent.explorer(Algorithm::Fast).batch(0..21, |_| {});
    let literal = agent.explorer(Algorithm::Literal).batch(0..21, |_| {});
    assert_eq!(fast, literal);
}

#[test]
fn the_same_config_and_seed_give_the_same_scene_bytes() {
    let spec = spec::<2>("sim2", &[]);
    let render = |seed| {
        let world = World::new(spec.clone(), seed, 0).unwrap();
        let plan = world.plan().unwrap();
        let mut buffer = SceneBuffer::new(&world);
        plan.iter()
            .flat_map(|l| buffer.render(l).values().to_vec())
            .collect::<Vec<u8>>()
    };
    assert_eq!(render(4), render(4));
    assert_ne!(render(4), render(5));
}

/// One agent's labels with `cluster.affinity` set to `affinity`, and which
/// entries are mixed.
fn labels<const D: usize>(preset: &str, affinity: &str, seed: u64) -> (Vec<usize>, Vec<bool>) {
    let mut config = config(preset, &[&format!("cluster.affinity=\"{affinity}\"")]);
    config.seed = seed;
    let spec = config.world_spec::<D>().unwrap();
    let objects = spec.objects.len();
    let agent = Agent::new(spec, seed, 0).unwrap();
    let counts = agent
        .explorer(Algorithm::Fast)
        .batch(0..agent.plan.len(), |_| {});
    let truth = agent.truth();
    let (clustering, _) = umwelt::agent::cluster(&config, &counts, None, &truth, objects).unwrap();
    let mixed = truth.iter().map(|&t| t == Truth::Mixed).collect();
    (clustering.labels, mixed)
}

#[test]
fn the_sparse_knn_affinity_clusters_the_presets_as_the_dense_one_does() {
    // Over every entry that is not mixed, the two partitions are the same; a
    // mixed entry, on an object's edge, may join the object or the background.
    fn agree<const D: usize>(preset: &str) {
        for seed in 0..5 {
            let (dense, mixed) = labels::<D>(preset, "dense", seed);
            let (knn, _) = labels::<D>(preset, "knn", seed);
            let kept = |l: &[usize]| -> Vec<usize> {
                l.iter()
                    .zip(&mixed)
                    .filter(|p| !*p.1)
                    .map(|p| *p.0)
                    .collect()
            };
            assert_eq!(
                adjusted_rand_index(&kept(&dense), &kept(&knn)),
                1.0,
                "{preset}, seed {seed}"
            );
            assert_eq!(
                dense.iter().max(),
                knn.iter().max(),
                "{preset}, seed {seed}: the same number of clusters"
            );
        }
    }
    agree::<1>("sim1");
    agree::<1>("sim1-changing");
    agree::<2>("sim2");
}
