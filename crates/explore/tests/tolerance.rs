//! Noisy sensors and tolerant matching: the fast path (noisy scan, multi-index
//! [`Neighbours`], offset cliques) equals the literal algorithm on random
//! worlds of every dimension for random tolerances `(h, d)`, noise rates and
//! kinds; whole noisy, tolerant explorations count the same with both
//! algorithms and with any thread count.

mod common;

use common::{Case, cases, moved, saliency, same_for_any_thread_count_and_batch, small_sim2};
use proptest::prelude::*;
use umwelt_explore::{
    Agent, Algorithm, Matcher, Memory, MemoryMode, Neighbours, Tolerance, Validity, literal,
};
use umwelt_world::{Noise, NoiseKind, NoiseSpec, Sensor};

const FIRST: MemoryMode = MemoryMode::FirstScene;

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
    fn noisy_tolerant_fast_equals_literal_in_1d(case in cases::<1>(40, false, usize::MAX)) { check(case)?; }

    #[test]
    fn noisy_tolerant_fast_equals_literal_in_2d(case in cases::<2>(9, false, usize::MAX)) { check(case)?; }

    #[test]
    fn noisy_tolerant_fast_equals_literal_in_3d(case in cases::<3>(5, false, usize::MAX)) { check(case)?; }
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
        let agent = Agent::sensing(small_sim2(4, 8, 0.1), (NoiseSpec { p, kind }, tolerance), FIRST, seed, 3).unwrap();
        let fast = agent.explorer(Algorithm::Fast).batch(0..9, |_| {});
        let literal = agent.explorer(Algorithm::Literal).batch(0..9, |_| {});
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
    let agent = Agent::sensing(small_sim2(4, 60, 0.1), (noise, tolerance), FIRST, 4, 0).unwrap();
    let explorer = agent.explorer(Algorithm::Fast);
    same_for_any_thread_count_and_batch(&explorer, &[1, 5, 61]);
}

#[test]
fn noise_reaches_the_memory_and_tolerance_recovers_matches() {
    let exact = Agent::new(small_sim2(4, 30, 0.1), 8, 0).unwrap();
    let noise = NoiseSpec {
        p: 0.05,
        kind: NoiseKind::Uniform,
    };
    let noisy = Agent::sensing(
        small_sim2(4, 30, 0.1),
        (noise, Tolerance::EXACT),
        FIRST,
        8,
        0,
    )
    .unwrap();
    // The first scene is read through the noise too: its memory differs.
    assert_ne!(exact.memory.entries(), noisy.memory.entries());
    let tolerant = Agent::sensing(
        small_sim2(4, 30, 0.1),
        (noise, Tolerance { cells: 1, delta: 0 }),
        FIRST,
        8,
        0,
    )
    .unwrap();
    assert_eq!(noisy.memory.entries(), tolerant.memory.entries());
    let valid = |agent: &Agent<2>| -> u64 {
        let counts = agent.explorer(Algorithm::Fast).batch(0..31, |_| {});
        counts.valid().to_u32().iter().map(|&c| u64::from(c)).sum()
    };
    // Noise breaks exact matches; one cell of tolerance brings many back.
    assert!(valid(&tolerant) > valid(&noisy));
    assert!(
        Agent::sensing(
            small_sim2(4, 3, 0.1),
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
