//! Noisy sensors and tolerant matching: the fast path (noisy scan, multi-index
//! [`Neighbours`], offset cliques) equals the literal algorithm on random
//! worlds of every dimension for random tolerances `(h, d)`, noise rates and
//! kinds; whole noisy, tolerant explorations count the same with both
//! algorithms and with any thread count.

use proptest::prelude::*;
use umwelt_explore::split;
use umwelt_explore::{
    Agent, Algorithm, Matcher, Memory, MemoryMode, Neighbours, Tolerance, Validity, literal,
};

const FIRST: MemoryMode = MemoryMode::FirstScene;
use umwelt_world::{
    Appearance, Filter, Grid, Noise, NoiseKind, NoiseSpec, Rational, Saliency, Scale, Sensor,
    WorldSpec, volume,
};

/// Two scenes, a sensor, a filter, values, noise, a tolerance's `(h, d)` and a seed.
type Case<const D: usize> = (
    Grid<D>,
    Grid<D>,
    [usize; D],
    Vec<i64>,
    u8,
    NoiseSpec,
    (usize, u8),
    u64,
);

fn cases<const D: usize>(max_extent: usize) -> impl Strategy<Value = Case<D>> {
    (
        2u8..=5,
        proptest::array::uniform::<_, D>(3..=max_extent),
        proptest::array::uniform::<_, D>(1usize..=3),
        prop_oneof![Just(0.0), 0.0f64..0.3, Just(1.0)],
        prop_oneof![Just(NoiseKind::Uniform), Just(NoiseKind::Jitter)],
        any::<u64>(),
    )
        .prop_flat_map(|(values, shape, sensor, p, kind, seed)| {
            let sensor: [usize; D] = std::array::from_fn(|k| sensor[k].min(shape[k]));
            let (n, cells) = (volume(shape), volume(sensor));
            (
                proptest::collection::vec(1..=values, n)
                    .prop_map(move |v| Grid::from_values(shape, v)),
                proptest::collection::vec(1..=values, n)
                    .prop_map(move |v| Grid::from_values(shape, v)),
                Just(sensor),
                proptest::collection::vec(-2i64..=2, cells),
                Just(values),
                Just(NoiseSpec { p, kind }),
                (0..=cells, 0u8..=2),
                Just(seed),
            )
        })
}

/// `scene` with the part of `first` after `shift` pasted at its origin (a moved object).
fn moved<const D: usize>(first: &Grid<D>, scene: &Grid<D>, shift: [usize; D]) -> Grid<D> {
    let shape = first.shape();
    let patch: [usize; D] = std::array::from_fn(|k| shape[k] - shift[k].min(shape[k] - 1));
    let values = (0..volume(patch))
        .map(|index| {
            let at = umwelt_world::unravel(patch, index);
            first.get(std::array::from_fn(|k| at[k] + shape[k] - patch[k]))
        })
        .collect();
    let mut out = scene.clone();
    out.paste(&Grid::from_values(patch, values), [0; D]);
    out
}

fn check<const D: usize>(
    (first, other, sensor, filter, values, spec, (h, d), seed): Case<D>,
) -> Result<(), TestCaseError> {
    let sensor = Sensor::new(first.shape(), sensor, values).unwrap();
    let filter: Vec<Rational> = filter.iter().map(|&c| Rational::new(c, 2)).collect();
    let coefficients = Filter::Explicit(filter)
        .coefficients([sensor.cell_count()])
        .unwrap();
    let Ok(saliency) = Saliency::new(&coefficients, Rational::new(0, 1), Scale::Raw, values) else {
        return Ok(());
    };
    let noise = Noise::new(spec, &sensor, values, seed, 1).unwrap();
    let Ok(memory) = Memory::from_readings(&sensor, &saliency, noise.scene(0), &first) else {
        return Ok(());
    };
    let tolerance = Tolerance { cells: h, delta: d };
    let mut matcher = Matcher::with_tolerance(&memory, &sensor, tolerance);
    let mut fast = Validity::new(memory.len());
    let shift = [1; D];
    for (index, scene) in [&first, &other, &moved(&first, &other, shift)]
        .into_iter()
        .enumerate()
    {
        let noise = noise.scene(index);
        matcher.sense_through(&sensor, &saliency, noise, scene);
        matcher.check(&memory, &mut fast);
        let literal = literal(
            &memory,
            &sensor,
            &saliency,
            (noise, tolerance),
            scene,
            index,
        );
        prop_assert_eq!(&fast, &literal);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn noisy_tolerant_fast_equals_literal_in_1d(case in cases::<1>(40)) { check(case)?; }

    #[test]
    fn noisy_tolerant_fast_equals_literal_in_2d(case in cases::<2>(9)) { check(case)?; }

    #[test]
    fn noisy_tolerant_fast_equals_literal_in_3d(case in cases::<3>(5)) { check(case)?; }
}

/// A state of `cells` cells with values in `1..=values`.
fn states(cells: usize, values: u8) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(1..=values, cells)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// The index finds exactly the classes that the definition matches, for
    /// sensors up to 12 cells (groups of every size, enumerated buckets).
    #[test]
    fn neighbours_are_the_definition(
        (cells, values, memory, readings, h, d) in (1usize..=12, 2u8..=15).prop_flat_map(|(cells, values)| (
            Just(cells),
            Just(values),
            proptest::collection::vec(states(cells, values), 1..40),
            proptest::collection::vec(states(cells, values), 1..40),
            0..=cells,
            0u8..=3,
        ))
    ) {
        let sensor = Sensor::new([cells + 40], [cells], values).unwrap();
        let entries = memory.iter().enumerate().map(|(k, s)| umwelt_explore::Entry {
            motor: [k as i32],
            position: k,
            state: sensor.pack_cells(s),
            scene: 0,
        }).collect();
        let memory_states = memory.clone();
        let memory = Memory::from_entries(entries);
        let tolerance = Tolerance { cells: h, delta: d };
        let mut index = Neighbours::new(&memory, &sensor, tolerance);
        // Readings of the memory's own states too (answered from their lists).
        for reading in readings.iter().chain(&memory_states) {
            let expected: Vec<u32> = (0..memory.classes())
                .filter(|&c| tolerance.matches(reading, &sensor.cells(memory.class_state(c))))
                .map(|c| c as u32)
                .collect();
            let mut found = index.matches(&memory, sensor.pack_cells(reading)).to_vec();
            found.sort_unstable();
            prop_assert_eq!(found, expected);
        }
    }
}

fn sim2_like(changes: usize) -> WorldSpec<2> {
    let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
    WorldSpec {
        shape: [24, 24],
        values: 4,
        objects: vec![[10, 10]; 2],
        sensor: [3, 3],
        saliency: Saliency::new(&filter, Rational::new(1, 5), Scale::MinMax, 4).unwrap(),
        changes,
        p_env: 0.1,
        placement_tries: 1000,
        appearance: Appearance::default(),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    /// Whole noisy, tolerant explorations: the fast explorer counts exactly
    /// what the literal one counts.
    #[test]
    fn noisy_tolerant_explorations_count_the_same(
        seed in 0u64..1000,
        p in 0.0f64..0.2,
        jitter in any::<bool>(),
        h in 0usize..=2,
        d in 0u8..=1,
    ) {
        let kind = if jitter { NoiseKind::Jitter } else { NoiseKind::Uniform };
        let tolerance = Tolerance { cells: h, delta: d };
        let agent = Agent::sensing(sim2_like(8), (NoiseSpec { p, kind }, tolerance), FIRST, seed, 3).unwrap();
        let fast = agent.explorer(Algorithm::Fast).batch(0..9, |_, _, _| {});
        let literal = agent.explorer(Algorithm::Literal).batch(0..9, |_, _, _| {});
        prop_assert_eq!(fast, literal);
    }
}

#[test]
fn noisy_explorations_are_the_same_for_any_thread_count_and_batch() {
    let noise = NoiseSpec {
        p: 0.05,
        kind: NoiseKind::Uniform,
    };
    let tolerance = Tolerance { cells: 1, delta: 0 };
    let agent = Agent::sensing(sim2_like(60), (noise, tolerance), FIRST, 4, 0).unwrap();
    let explorer = agent.explorer(Algorithm::Fast);
    let run = |threads: usize, batch: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let ends = [1, 5, 61];
                let batches = split(61, &ends, batch);
                explorer.explore(&batches, &ends, &|_| {}).counts
            })
    };
    let one = run(1, 61);
    assert_eq!(one, run(2, 7));
    assert_eq!(one, run(2, 1));
}

#[test]
fn noise_reaches_the_memory_and_tolerance_recovers_matches() {
    let exact = Agent::new(sim2_like(30), 8, 0).unwrap();
    let noise = NoiseSpec {
        p: 0.05,
        kind: NoiseKind::Uniform,
    };
    let noisy = Agent::sensing(sim2_like(30), (noise, Tolerance::EXACT), FIRST, 8, 0).unwrap();
    // The first scene is read through the noise too: its memory differs.
    assert_ne!(exact.memory.entries(), noisy.memory.entries());
    let tolerant = Agent::sensing(
        sim2_like(30),
        (noise, Tolerance { cells: 1, delta: 0 }),
        FIRST,
        8,
        0,
    )
    .unwrap();
    assert_eq!(noisy.memory.entries(), tolerant.memory.entries());
    let valid = |agent: &Agent<2>| -> u64 {
        let counts = agent.explorer(Algorithm::Fast).batch(0..31, |_, _, _| {});
        counts.valid().to_u32().iter().map(|&c| u64::from(c)).sum()
    };
    // Noise breaks exact matches; one cell of tolerance brings many back.
    assert!(valid(&tolerant) > valid(&noisy));
    assert!(
        Agent::sensing(
            sim2_like(3),
            (
                noise,
                Tolerance {
                    cells: 10,
                    delta: 0
                }
            ),
            FIRST,
            8,
            0
        )
        .is_err()
    );
}
