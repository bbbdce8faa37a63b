//! The tally against the literal count: for each transition, the number of
//! scenes whose validity holds it. Scene counts and capacities cross the
//! tally's boundaries: a row's low counters are flushed into its high ones
//! every 7 scenes of that row and when drained, and a count of `2^k` scenes
//! needs one more plane. Tallies are drained part-way and reset and reused
//! for other capacities, as the explorer's pool of tallies is.

use proptest::prelude::*;
use umwelt_explore::{Counts, Tally, Validity};
use umwelt_world::mix;

/// Scene `scene` of an `n`-entry memory: each row has its own habit (empty,
/// full in every scene, in every other scene, or in a random third of them)
/// and its bits are drawn with its own density, so rows reach a flush at
/// different scenes and some counters reach the scene count.
fn validity(n: usize, seed: u64, scene: u64) -> Validity {
    let mut v = Validity::new(n);
    for i in 0..n {
        let habit = mix(seed ^ (i as u64) << 20);
        let touched = match habit % 4 {
            0 => false,
            1 => true,
            2 => scene.is_multiple_of(2),
            _ => mix(habit ^ scene).is_multiple_of(3),
        };
        if !touched {
            continue;
        }
        let density = 1 + (habit >> 8) % 5;
        for j in 0..n {
            let full = habit % 4 == 1 && j % 3 == 0;
            if full || mix(habit ^ (scene << 32) ^ j as u64).is_multiple_of(density) {
                v.set(i, j);
            }
        }
    }
    v
}

/// Scenes `scenes` of the memory.
fn validities(n: usize, seed: u64, scenes: std::ops::Range<u64>) -> Vec<Validity> {
    scenes.map(|s| validity(n, seed, s)).collect()
}

/// The literal count: for each `(i, j)`, the scenes in which it is valid.
fn literal(n: usize, scenes: &[Validity]) -> Vec<u32> {
    let mut counts = vec![0; n * n];
    for v in scenes {
        for i in 0..n {
            for j in 0..n {
                counts[i * n + j] += u32::from(v.get(i, j));
            }
        }
    }
    counts
}

/// Whether `counts` are the literal count of `scenes`.
fn counts_literally(counts: &Counts, n: usize, scenes: &[Validity]) -> bool {
    let expected = literal(n, scenes);
    counts.scenes() as usize == scenes.len()
        && (0..n).all(|i| (0..n).all(|j| counts.valid().get(i, j) == expected[i * n + j]))
}

/// Scene counts at the tally's boundaries: around a row's flush (7, 14, …)
/// and around a new plane (`2^k`).
fn boundary_scenes() -> impl Strategy<Value = u64> {
    prop_oneof![
        Just(1u64),
        5u64..=16,
        prop::sample::select(vec![20u64, 21, 22, 31, 32, 33, 63, 64, 127, 128, 129]),
        prop::sample::select(vec![254u64, 255, 256, 300]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// A fresh tally of `scenes` scenes, for a capacity of exactly `scenes`
    /// or more, counts literally, drained into counts of its own capacity
    /// or of a wider type.
    #[test]
    fn a_tally_counts_literally(
        n in 1usize..140,
        scenes in boundary_scenes(),
        extra in prop::sample::select(vec![0u32, 1, 2, 200, 70_000]),
        seed in any::<u64>(),
    ) {
        let scenes = validities(n, seed, 0..scenes);
        let capacity = scenes.len() as u32 + extra;
        let mut tally = Tally::new(n, capacity);
        scenes.iter().for_each(|v| tally.add(v));
        prop_assert_eq!(tally.scenes() as usize, scenes.len());
        let mut wide = Counts::zeros(n, u32::MAX);
        tally.clone().drain_into(&mut wide);
        prop_assert!(counts_literally(&wide, n, &scenes));
        let counts = tally.drain();
        prop_assert!(counts_literally(&counts, n, &scenes));
        prop_assert_eq!(tally.scenes(), 0);
    }

    /// A tally drained part-way and added to again, and one reset (drained
    /// or not) to a smaller or larger capacity, count as fresh ones.
    #[test]
    fn drained_and_reset_tallies_count_literally(
        n in 1usize..140,
        first in boundary_scenes(),
        second in boundary_scenes(),
        drained in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let (first, second) = (validities(n, seed, 0..first), validities(n, !seed, 0..second));
        let both: Vec<Validity> = first.iter().chain(&second).cloned().collect();
        let mut tally = Tally::new(n, both.len() as u32);
        let mut counts = Counts::zeros(n, both.len() as u32);
        first.iter().for_each(|v| tally.add(v));
        tally.drain_into(&mut counts);
        second.iter().for_each(|v| tally.add(v));
        tally.drain_into(&mut counts);
        prop_assert!(counts_literally(&counts, n, &both));

        let mut reused = Tally::new(n, first.len() as u32);
        first.iter().for_each(|v| reused.add(v));
        if drained {
            reused.drain_into(&mut Counts::zeros(n, first.len() as u32));
        }
        reused.reset(second.len() as u32);
        prop_assert_eq!(reused.scenes(), 0);
        prop_assert_eq!(reused.capacity(), Tally::new(n, second.len() as u32).capacity());
        second.iter().for_each(|v| reused.add(v));
        prop_assert!(counts_literally(&reused.drain(), n, &second));
    }
}

/// Counts beyond 16 planes (more than 65 535 scenes) are summed in wider lanes.
#[test]
fn a_tally_of_more_than_65_535_scenes_counts_literally() {
    let n = 70;
    let scenes = 70_000;
    let every = |j: usize| 1 + j as u32 % 3;
    // Column j is valid in the scenes that are multiples of `every(j)`, a
    // divisor of 6: scene s is the validity v[s % 6].
    let mut v = vec![Validity::new(n); 6];
    for (k, v) in v.iter_mut().enumerate() {
        (0..n)
            .filter(|&j| (k as u32).is_multiple_of(every(j)))
            .for_each(|j| v.set(1, j));
    }
    let mut tally = Tally::new(n, scenes);
    (0..scenes).for_each(|s| tally.add(&v[s as usize % 6]));
    let counts = tally.drain();
    assert_eq!(counts.scenes(), scenes);
    for j in 0..n {
        assert_eq!(
            counts.valid().get(1, j),
            scenes.div_ceil(every(j)),
            "(1, {j})"
        );
        assert_eq!(counts.valid().get(0, j), 0);
    }
}
