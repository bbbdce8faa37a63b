//! Objects of any shape and worlds from images: the fast explorer counts
//! exactly what the literal algorithm counts on shaped, textured and image
//! worlds of every dimension; a shaped image world replays bit for bit; the
//! ground truth follows the masks.

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use common::{succeed, tmp, umwelt};
use proptest::prelude::*;
use proptest::test_runner::{RngAlgorithm, TestRng, TestRunner};
use umwelt::config::Config;
use umwelt_explore::{Agent, Algorithm};
use umwelt_world::{
    Appearance, Filter, Grid, ImageChanges, Rational, Saliency, Scale, Shape, Truth, WorldSpec,
    volume,
};

/// A shape: one of the built-ins, or a random mask of at most `extent`.
fn any_shape<const D: usize>(extent: [usize; D]) -> impl Strategy<Value = Shape<D>> {
    let mask = proptest::array::uniform::<_, D>(1usize..=4)
        .prop_flat_map(move |m| {
            let m: [usize; D] = std::array::from_fn(|k| m[k].min(extent[k]));
            proptest::collection::vec(0u8..=1, volume(m))
                .prop_map(move |cells| Shape::Mask(Grid::from_values(m, cells)))
        })
        .boxed();
    prop_oneof![
        (0..Shape::<D>::NAMES.len()).prop_map(|k| Shape::named(Shape::<D>::NAMES[k]).unwrap()),
        mask,
    ]
}

/// A small random world of `D` axes with shaped objects, textures and an
/// environment image, redrawn at random or shifted.
fn world<const D: usize>(max_extent: usize) -> impl Strategy<Value = (WorldSpec<D>, u64)> {
    (
        proptest::array::uniform::<_, D>(6..=max_extent),
        2u8..=5,
        1usize..=3,
        0.0f64..0.6,
        any::<bool>(),
        any::<u64>(),
    )
        .prop_flat_map(|(shape, values, count, p_env, shift, seed)| {
            let object: [usize; D] = std::array::from_fn(|k| (shape[k] / 3).max(3));
            let image = |extent: [usize; D]| {
                proptest::collection::vec(1..=values, volume(extent))
                    .prop_map(move |v| Grid::from_values(extent, v))
            };
            (
                proptest::collection::vec(any_shape(object), 1..=3),
                proptest::collection::vec(image(object), 0..=2),
                proptest::option::of(image(shape)),
            )
                .prop_map(move |(shapes, textures, environment)| {
                    let sensor = [3; D];
                    let filter = Filter::CenterSurround.coefficients(sensor).unwrap();
                    let spec = WorldSpec {
                        shape,
                        values,
                        objects: vec![object; count],
                        sensor,
                        saliency: Saliency::new(
                            &filter,
                            Rational::new(1, 10),
                            Scale::MinMax,
                            values,
                        )
                        .unwrap(),
                        changes: 8,
                        p_env,
                        placement_tries: 200,
                        appearance: Appearance {
                            p_rotate: 0.0,
                            shapes,
                            textures,
                            image_changes: if shift && environment.is_some() {
                                ImageChanges::Shift
                            } else {
                                ImageChanges::Random
                            },
                            environment,
                        },
                    };
                    (spec, seed)
                })
        })
}

/// On `CASES` random worlds (a fixed sequence, so that how many can be built
/// is the same at every run), the fast and literal explorers count the same
/// whenever the world can be built (objects placed, shapes not empty, some
/// salient state), and most can.
fn fast_equals_literal<const D: usize>(max_extent: usize) {
    const CASES: u32 = 256;
    let built = AtomicU32::new(0);
    let config = ProptestConfig {
        cases: CASES,
        failure_persistence: None,
        ..ProptestConfig::default()
    };
    TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
        .run(&world::<D>(max_extent), |(spec, seed)| {
            let Ok(agent) = Agent::new(spec, seed, 1) else {
                return Ok(());
            };
            built.fetch_add(1, Ordering::Relaxed);
            let scenes = agent.plan.len();
            let fast = agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {});
            let literal = agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {});
            prop_assert_eq!(fast, literal);
            Ok(())
        })
        .unwrap();
    let built = built.into_inner();
    assert!(
        built >= CASES / 2,
        "only {built} of {CASES} worlds could be built"
    );
}

#[test]
fn shaped_worlds_fast_equals_literal_in_1d() {
    fast_equals_literal::<1>(40);
}

#[test]
fn shaped_worlds_fast_equals_literal_in_2d() {
    fast_equals_literal::<2>(14);
}

#[test]
fn shaped_worlds_fast_equals_literal_in_3d() {
    fast_equals_literal::<3>(7);
}

/// The repository's `data/` directory.
fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/images")
        .join(name)
        .display()
        .to_string()
}

/// sim2 with a disc, a ring and the star mask, textures, the waves image as
/// environment and shifted redraws.
fn shaped_sim2() -> Vec<String> {
    [
        "scenes.changes=30".to_string(),
        "scenes.p_env=0.2".into(),
        format!(
            r#"objects.shapes=["disc", "ring", "{}"]"#,
            data("star-20.png")
        ),
        format!(
            r#"objects.images=["{}", "{}"]"#,
            data("checker-20.png"),
            data("gradient-20.png")
        ),
        format!(r#"world.image="{}""#, data("waves-50.png")),
        "world.image_changes=shift".into(),
    ]
    .into_iter()
    .flat_map(|s| ["--set".to_string(), s])
    .collect()
}

#[test]
fn a_shaped_image_world_replays_bit_for_bit_on_any_thread_count() {
    let (plain, recorded, replayed) = (tmp("shapes-plain"), tmp("shapes-rec"), tmp("shapes-rep"));
    let log = recorded.with_extension("mcap");
    let sets = shaped_sim2();
    let run = |out: &Path, record: &[&str]| {
        let mut args = vec!["run", "sim2", "--out", out.to_str().unwrap()];
        args.extend(sets.iter().map(String::as_str));
        args.extend(record);
        let out = umwelt(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    // One thread and two: the same counts (and the recorded run's are the replay's).
    run(&plain, &["--threads", "1"]);
    run(
        &recorded,
        &["--threads", "2", "--record", log.to_str().unwrap()],
    );
    succeed(&[
        "replay",
        log.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
    ]);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    for file in ["counts.npy", "C.npy"] {
        assert_eq!(read(&plain, file), read(&replayed, file), "{file}");
        assert_eq!(read(&plain, file), read(&recorded, file), "{file}");
    }
    for dir in [&plain, &recorded, &replayed] {
        let _ = std::fs::remove_dir_all(dir);
    }
    let _ = std::fs::remove_file(&log);
}

#[test]
fn the_truth_follows_the_masks() {
    let sets: Vec<String> = shaped_sim2().into_iter().filter(|s| s != "--set").collect();
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let config = Config::preset("sim2", &sets).unwrap();
    let spec = config.world_spec::<2>().unwrap();
    for seed in 0..5 {
        let agent = Agent::new(spec.clone(), seed, 0).unwrap();
        let owners = agent.world.owners(&agent.plan[0]);
        let first = agent.first_scene();
        let objects = agent.world.objects();
        // The ring's hole shows the environment image: no object owns it.
        let placement = agent.plan[0].placements[1];
        let centre = [placement[0] + 10, placement[1] + 10];
        assert_eq!(owners.get(centre), 0);
        assert_eq!(
            first.get(centre),
            spec.appearance.environment.as_ref().unwrap().get(centre)
        );
        // Every entry whose cells all lie on one object's mask is that object.
        for (entry, truth) in agent.memory.entries().iter().zip(agent.truth()) {
            let cells: Vec<u8> = agent
                .world
                .sensor()
                .offsets()
                .iter()
                .map(|&o| owners.values()[agent.world.sensor().base(entry.position) + o])
                .collect();
            let expected = match cells[0] {
                _ if cells.iter().any(|&c| c != cells[0]) => Truth::Mixed,
                0 => Truth::Background,
                k => Truth::Object(usize::from(k) - 1),
            };
            assert_eq!(truth, expected);
        }
        // Textured objects carry their texture's values on their masks.
        let texture = &spec.appearance.textures[0];
        for (v, t) in objects[0].values().iter().zip(texture.values()) {
            assert!(*v == 0 || v == t);
        }
        assert!(
            objects[0].values().contains(&0),
            "a disc leaves its corners out"
        );
    }
}

#[test]
fn shapes_are_one_name_or_a_list_and_survive_a_round_trip() {
    for (set, expected) in [
        ("objects.shapes=disc", vec![Shape::Disc]),
        (
            r#"objects.shapes=["L", "blob"]"#,
            vec![Shape::L, Shape::Blob],
        ),
    ] {
        let config = Config::preset("sim2", &[set]).unwrap();
        assert_eq!(
            config.world_spec::<2>().unwrap().appearance.shapes,
            expected
        );
        let table = toml::Table::try_from(&config).unwrap();
        assert_eq!(Config::from_table(table).unwrap(), config);
    }
    // The paper's presets serialise without the new keys.
    let sim2 = toml::Table::try_from(Config::preset("sim2", &[]).unwrap()).unwrap();
    assert!(!sim2["objects"].as_table().unwrap().contains_key("shapes"));
    assert!(
        !sim2["world"]
            .as_table()
            .unwrap()
            .contains_key("image_changes")
    );
}
