//! Rotation-aware matching: the fast path ([`TurnMatcher`], one offset-clique
//! matcher per turned memory) equals the literal definition in 2D and 3D for
//! random worlds (square or not), sensors, filters, noise and tolerances;
//! without rotations it is the plain matcher; a turned copy of a scene
//! validates exactly the turned triplets; and whole explorations of rotating
//! objects count the same with both algorithms and any thread count.

mod common;

use common::{Case, cases, saliency, same_for_any_thread_count_and_batch};
use proptest::prelude::*;
use umwelt_explore::{
    Agent, Algorithm, Matcher, Memory, Tolerance, TurnMatcher, Validity, literal, literal_rotating,
    turned_memory, turns,
};
use umwelt_world::{
    Appearance, Filter, Grid, Noise, Rational, Saliency, Scale, Sensor, Turn, WorldSpec,
};

/// `scene` with `first` turned by `turn` pasted at its origin, where it fits
/// (a turned object), else `scene`.
fn with_turned<const D: usize>(first: &Grid<D>, scene: &Grid<D>, turn: Turn) -> Grid<D> {
    let turned = turn.grid(first);
    let mut out = scene.clone();
    if turned.shape() == scene.shape() {
        out.paste(&turned, [0; D]);
    }
    out
}

fn check<const D: usize>(
    (first, other, sensor, filter, values, spec, (h, d), seed): Case<D>,
) -> Result<(), TestCaseError> {
    let sensor = Sensor::new(first.shape(), sensor, values).unwrap();
    let Some(saliency) = saliency(&filter, values) else {
        return Ok(());
    };
    let noise = Noise::new(spec, &sensor, values, seed, 1).unwrap();
    let Ok(memory) = Memory::from_readings(&sensor, &saliency, noise.scene(0), &first) else {
        return Ok(());
    };
    let tolerance = Tolerance { cells: h, delta: d };
    let mut rotating = TurnMatcher::new(&memory, &sensor, tolerance, true);
    let mut plain = TurnMatcher::new(&memory, &sensor, tolerance, false);
    let mut matcher = Matcher::with_tolerance(&memory, &sensor, tolerance);
    let (mut fast, mut without, mut reference) = (
        Validity::new(memory.len()),
        Validity::new(memory.len()),
        Validity::new(memory.len()),
    );
    let scenes = [
        first.clone(),
        other.clone(),
        with_turned(&first, &other, Turn::new(1)),
        with_turned(&first, &other, Turn::new(2)),
    ];
    for (index, scene) in scenes.iter().enumerate() {
        let noise = noise.scene(index);
        rotating.sense_through(&sensor, &saliency, noise, scene);
        rotating.check(&memory, &mut fast);
        let turning = literal_rotating(
            &memory,
            &sensor,
            &saliency,
            (noise, tolerance),
            true,
            scene,
            index,
        );
        prop_assert_eq!(&fast, &turning);
        // Without rotations, both forms are the plain ones.
        plain.sense_through(&sensor, &saliency, noise, scene);
        plain.check(&memory, &mut without);
        matcher.sense_through(&sensor, &saliency, noise, scene);
        matcher.check(&memory, &mut reference);
        prop_assert_eq!(&without, &reference);
        let unturned = literal_rotating(
            &memory,
            &sensor,
            &saliency,
            (noise, tolerance),
            false,
            scene,
            index,
        );
        prop_assert_eq!(
            &unturned,
            &literal(
                &memory,
                &sensor,
                &saliency,
                (noise, tolerance),
                scene,
                index
            )
        );
        prop_assert_eq!(&without, &unturned);
        // Turned copies only add transitions.
        for (i, _) in without.nonempty_rows_ascending() {
            for j in 0..memory.len() {
                prop_assert!(!without.get(i, j) || fast.get(i, j));
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn rotating_fast_equals_literal_in_2d(case in cases::<2>(8, false, 2)) { check(case)?; }

    #[test]
    fn rotating_fast_equals_literal_in_square_2d(case in cases::<2>(8, true, 2)) { check(case)?; }

    #[test]
    fn rotating_fast_equals_literal_in_3d(case in cases::<3>(5, false, 2)) { check(case)?; }

    #[test]
    fn rotating_fast_equals_literal_in_square_3d(case in cases::<3>(5, true, 2)) { check(case)?; }
}

/// A filter invariant under quarter turns of a square sensor: random
/// coefficients averaged over the four turns (as integers, summed).
fn invariant<const D: usize>(
    sensor: &Sensor<D>,
    coefficients: &[i64],
    values: u8,
) -> Option<Saliency> {
    let grid =
        |c: &[i64]| Grid::from_values(sensor.shape(), c.iter().map(|&x| (x + 2) as u8).collect());
    let sum: Vec<Rational> = (0..coefficients.len())
        .map(|k| {
            let s: i64 = Turn::ALL
                .iter()
                .map(|t| i64::from(t.grid(&grid(coefficients)).values()[k]) - 2)
                .sum();
            Rational::new(s, 1)
        })
        .collect();
    let coefficients = Filter::Explicit(sum)
        .coefficients([sensor.cell_count()])
        .unwrap();
    Saliency::new(&coefficients, Rational::new(0, 1), Scale::Raw, values).ok()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// With a turn-invariant filter, turning the scene by `R` and the memory
    /// by `R` validates exactly what the unturned pair does; with rotations,
    /// the validity of a memory does not change when its scene turns.
    #[test]
    fn a_turned_scene_validates_exactly_the_turned_triplets(
        (first, scene, s, coefficients, values) in (2u8..=4, 3usize..=8, 1usize..=3).prop_flat_map(|(values, n, s)| {
            let s = s.min(n);
            let grid = proptest::collection::vec(1..=values, n * n)
                .prop_map(move |v| Grid::from_values([n, n], v));
            (grid.clone(), grid, Just(s), proptest::collection::vec(-2i64..=2, s * s), Just(values))
        }),
        quarters in 0u8..4,
    ) {
        let sensor = Sensor::new(first.shape(), [s, s], values).unwrap();
        let Some(saliency) = invariant(&sensor, &coefficients, values) else { return Ok(()); };
        let Ok(memory) = Memory::from_scene(&sensor, &saliency, &first) else { return Ok(()); };
        let turn = Turn::new(quarters);
        let turned_scene = turn.grid(&scene);
        let turned = turned_memory(&memory, &sensor, turn);
        let mut fast = Validity::new(memory.len());
        let mut matcher = Matcher::new(&memory, &sensor);
        matcher.validity(&memory, &sensor, &saliency, &scene, &mut fast);
        let none = Noise::none();
        let exact = Tolerance::EXACT;
        prop_assert_eq!(&fast, &literal(&turned, &sensor, &saliency, (none.scene(1), exact), &turned_scene, 1));
        let rotating = |scene: &Grid<2>| literal_rotating(&memory, &sensor, &saliency, (none.scene(1), exact), true, scene, 1);
        prop_assert_eq!(rotating(&scene), rotating(&turned_scene));
    }
}

#[test]
fn turns_need_a_sensor_square_in_axes_0_and_1() {
    let square = Sensor::new([9, 9, 4], [3, 3, 2], 10).unwrap();
    assert_eq!(turns(&square, true), Turn::ALL);
    assert_eq!(turns(&square, false), [Turn::NONE]);
    let oblong = Sensor::new([9, 9], [3, 5], 10).unwrap();
    assert_eq!(turns(&oblong, true), [Turn::NONE, Turn::new(2)]);
    let line = Sensor::new([9], [3], 10).unwrap();
    assert_eq!(turns(&line, true), [Turn::NONE]);
}

/// sim2 in small: a 30×30 world with three 8×8 objects that turn with `p_rotate`.
fn sim2_like(changes: usize, p_rotate: f64) -> WorldSpec<2> {
    let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
    WorldSpec {
        shape: [30, 30],
        values: 10,
        objects: vec![[8, 8]; 3],
        sensor: [3, 3],
        saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
        changes,
        p_env: 0.05,
        placement_tries: 10_000,
        appearance: Appearance {
            p_rotate,
            ..Appearance::default()
        },
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20))]

    #[test]
    fn rotating_explorations_count_the_same_with_both_algorithms(
        seed in 0u64..1000,
        p_rotate in prop_oneof![Just(0.0), 0.0f64..=1.0],
        rotations in any::<bool>(),
    ) {
        let agent = Agent::new(sim2_like(6, p_rotate), seed, 2).unwrap().with_rotations(rotations);
        let fast = agent.explorer(Algorithm::Fast).batch(0..7, |_| {});
        let literal = agent.explorer(Algorithm::Literal).batch(0..7, |_| {});
        prop_assert_eq!(fast, literal);
    }
}

#[test]
fn rotation_aware_matching_restores_turned_objects() {
    let mean = |agent: &Agent<2>| -> f64 {
        let counts = agent.explorer(Algorithm::Fast).batch(0..41, |_| {});
        let truth = agent.truth();
        let c = counts.probability();
        let (mut sum, mut pairs) = (0.0, 0usize);
        for i in 0..truth.len() {
            for j in 0..truth.len() {
                if i != j && truth[i].object().is_some() && truth[i] == truth[j] {
                    sum += c[[i, j]];
                    pairs += 1;
                }
            }
        }
        sum / pairs as f64
    };
    let still = Agent::new(sim2_like(40, 0.0), 3, 0).unwrap();
    let turning = Agent::new(sim2_like(40, 1.0), 3, 0).unwrap();
    assert!(
        turning
            .plan
            .iter()
            .any(|l| l.turns.iter().any(|t| !t.is_none()))
    );
    let aware = turning.clone().with_rotations(true);
    let (still, turning, aware) = (mean(&still), mean(&turning), mean(&aware));
    // Turned objects break exact matches; their turned copies hold.
    assert!(turning < 0.6 * still, "{turning} vs {still}");
    assert!(aware > 0.9 * still, "{aware} vs {still}");
}

#[test]
fn rotating_explorations_are_the_same_for_any_thread_count_and_batch() {
    let agent = Agent::new(sim2_like(40, 0.5), 4, 0)
        .unwrap()
        .with_rotations(true);
    let explorer = agent.explorer(Algorithm::Fast);
    same_for_any_thread_count_and_batch(&explorer, &[1, 5, 41]);
}
