//! Properties of the explorer: the fast path equals the paper's literal
//! algorithm on random worlds of every dimension, and counts merge exactly.

mod common;

use common::{moved, saliency, same_for_any_thread_count_and_batch, small_sim2};
use proptest::prelude::*;
use umwelt_explore::{
    Agent, Algorithm, Counts, Matcher, Memory, Tally, Tolerance, Validity, literal,
};
use umwelt_world::{Grid, Noise, Sensor, volume};

/// Random world shapes and sensors of dimension D with few values.
fn grids<const D: usize>(
    max_extent: usize,
) -> impl Strategy<Value = (Grid<D>, Grid<D>, [usize; D], Vec<i64>, u8)> {
    (2u8..=4, proptest::array::uniform::<_, D>(3..=max_extent)).prop_flat_map(
        move |(values, shape)| {
            let sensor = proptest::array::uniform::<_, D>(1usize..=3)
                .prop_map(move |s| std::array::from_fn(|k| s[k].min(shape[k])));
            let n = volume(shape);
            (
                proptest::collection::vec(1..=values, n),
                proptest::collection::vec(1..=values, n),
                sensor,
                Just(values),
            )
                .prop_flat_map(move |(a, b, sensor, values)| {
                    let cells = volume(sensor);
                    (
                        Just(Grid::from_values(shape, a)),
                        Just(Grid::from_values(shape, b)),
                        Just(sensor),
                        proptest::collection::vec(-2i64..=2, cells),
                        Just(values),
                    )
                })
        },
    )
}

/// Fast validity of `scene` against the memory of `first`, and the literal one.
fn both<const D: usize>(
    first: &Grid<D>,
    scene: &Grid<D>,
    sensor: [usize; D],
    filter: &[i64],
    values: u8,
) -> Option<(Validity, Validity)> {
    let sensor = Sensor::new(first.shape(), sensor, values).ok()?;
    let saliency = saliency(filter, values)?;
    let memory = Memory::from_scene(&sensor, &saliency, first).ok()?;
    let mut fast = Validity::new(memory.len());
    let none = Noise::none();
    let matcher = &mut Matcher::new(&memory, &sensor);
    // Both reused after another scene, as the explorer reuses them.
    matcher.validity(&memory, &sensor, &saliency, first, &mut fast);
    matcher.validity(&memory, &sensor, &saliency, scene, &mut fast);
    let exact = Tolerance::EXACT;
    Some((
        fast,
        literal(
            &memory,
            &sensor,
            &saliency,
            (none.scene(1), exact),
            scene,
            1,
        ),
    ))
}

fn fast_equals_literal<const D: usize>(max_extent: usize) -> impl Strategy<Value = ()> {
    (
        grids::<D>(max_extent),
        proptest::array::uniform::<_, D>(0usize..3),
    )
        .prop_map(|((first, other, sensor, filter, values), shift)| {
            for scene in [&first, &other, &moved(&first, &other, shift)] {
                if let Some((fast, literal)) = both(&first, scene, sensor, &filter, values) {
                    assert_eq!(fast, literal);
                }
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn fast_equals_literal_in_1d(() in fast_equals_literal::<1>(40)) {}

    #[test]
    fn fast_equals_literal_in_2d(() in fast_equals_literal::<2>(9)) {}

    #[test]
    fn fast_equals_literal_in_3d(() in fast_equals_literal::<3>(5)) {}
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whole explorations (objects at the edges, overlaps, environment changes):
    /// the fast explorer counts exactly what the literal one counts.
    #[test]
    fn fast_and_literal_explorations_count_the_same(seed in 0u64..1000, p_env in 0.0f64..0.5) {
        let agent = Agent::new(small_sim2(3, 12, p_env), seed, 3).unwrap();
        let fast = agent.explorer(Algorithm::Fast).batch(0..13, |_| {});
        let literal = agent.explorer(Algorithm::Literal).batch(0..13, |_| {});
        prop_assert_eq!(fast, literal);
    }

    /// Batches merged in any order give the counts of one sequential pass.
    #[test]
    fn merging_batches_in_any_order_is_sequential(
        seed in 0u64..1000,
        cuts in proptest::collection::btree_set(1usize..40, 0..6),
        order in Just(()).prop_perturb(|_, mut rng| rng.random::<u64>()),
    ) {
        let agent = Agent::new(small_sim2(3, 40, 0.1), seed, 0).unwrap();
        let explorer = agent.explorer(Algorithm::Fast);
        let sequential = explorer.batch(0..41, |_| {});
        let mut bounds: Vec<usize> = std::iter::once(0).chain(cuts).chain(std::iter::once(41)).collect();
        bounds.dedup();
        let mut batches: Vec<Counts> = bounds.windows(2).map(|w| explorer.batch(w[0]..w[1], |_| {})).collect();
        // A deterministic shuffle driven by `order`.
        let mut state = order;
        for i in (1..batches.len()).rev() {
            state = umwelt_world::mix(state);
            batches.swap(i, (state % (i as u64 + 1)) as usize);
        }
        let mut merged = Counts::zeros(agent.memory.len(), 41);
        for b in &batches {
            merged.merge(b);
        }
        prop_assert_eq!(merged, sequential);
    }
}

#[test]
fn one_and_two_threads_count_the_same() {
    let agent = Agent::new(small_sim2(3, 100, 0.05), 11, 0).unwrap();
    let explorer = agent.explorer(Algorithm::Fast);
    let one = same_for_any_thread_count_and_batch(&explorer, &[1, 5, 50, 101]);
    assert_eq!(one[3], explorer.batch(0..101, |_| {}));
}

#[test]
fn the_first_scene_validates_every_transition() {
    let agent = Agent::new(small_sim2(3, 3, 0.0), 5, 0).unwrap();
    for algorithm in [Algorithm::Fast, Algorithm::Literal] {
        let counts = agent.explorer(algorithm).batch(0..1, |_| {});
        assert!(counts.valid().to_u32().iter().all(|&c| c == 1));
    }
}

/// Random scenes of random transitions: `(i, j)` pairs for an `n`-entry memory.
fn scenes_of_pairs() -> impl Strategy<Value = (usize, Vec<Vec<(usize, usize)>>)> {
    (1usize..200).prop_flat_map(|n| {
        (
            Just(n),
            proptest::collection::vec(proptest::collection::vec((0..n, 0..n), 0..300), 1..40),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// One validity reused across scenes (cleared each time, as the explorer
    /// does) holds exactly the scene's pairs, lists exactly its non-empty rows,
    /// and tallies like plain addition.
    #[test]
    fn reused_validity_and_tally_match_plain_counting((n, scenes) in scenes_of_pairs()) {
        let mut reused = Validity::new(n);
        let mut tally = Tally::new(n, scenes.len() as u32);
        let mut plain = Counts::zeros(n, scenes.len() as u32);
        for pairs in &scenes {
            reused.clear();
            let mut fresh = Validity::new(n);
            let mut dense = vec![false; n * n];
            for &(i, j) in pairs {
                reused.set(i, j);
                fresh.set(i, j);
                dense[i * n + j] = true;
            }
            prop_assert_eq!(&reused, &fresh);
            for i in 0..n {
                for j in 0..n {
                    prop_assert_eq!(reused.get(i, j), dense[i * n + j]);
                }
            }
            prop_assert_eq!(reused.count(), dense.iter().filter(|&&v| v).count());
            let mut rows: Vec<u32> = reused.nonempty_rows().to_vec();
            rows.sort_unstable();
            let expected: Vec<u32> = (0..n as u32)
                .filter(|&i| dense[i as usize * n..][..n].iter().any(|&v| v))
                .collect();
            let ascending: Vec<u32> = reused
                .nonempty_rows_ascending()
                .map(|(i, row)| {
                    assert_eq!(row, reused.row(i));
                    i as u32
                })
                .collect();
            prop_assert_eq!(&ascending, &expected);
            prop_assert_eq!(rows, expected);
            tally.add(&reused);
            plain.add(&reused);
        }
        prop_assert_eq!(tally.drain(), plain);
    }
}
