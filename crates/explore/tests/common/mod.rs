//! Fixtures shared by the explorer's property tests: random filters, random
//! scene pairs with noise and a tolerance, a moved "object", a small sim2, and
//! the check that an exploration counts the same for any thread count and
//! batch.
#![allow(dead_code)]

use proptest::prelude::*;
use umwelt_explore::{Counts, Explorer, split};
use umwelt_world::{
    Appearance, Filter, Grid, NoiseKind, NoiseSpec, Rational, Saliency, Scale, WorldSpec, volume,
};

/// A random filter with small integer coefficients (halves); threshold 0.
pub fn saliency(coefficients: &[i64], values: u8) -> Option<Saliency> {
    let filter: Vec<Rational> = coefficients.iter().map(|&c| Rational::new(c, 2)).collect();
    let cells = filter.len();
    let coefficients = Filter::Explicit(filter).coefficients([cells]).ok()?;
    Saliency::new(&coefficients, Rational::new(0, 1), Scale::Raw, values).ok()
}

/// `scene` with a box of `first` copied to another place (a moved "object").
pub fn moved<const D: usize>(first: &Grid<D>, scene: &Grid<D>, shift: [usize; D]) -> Grid<D> {
    let shape = first.shape();
    let patch: [usize; D] = std::array::from_fn(|k| (shape[k] - shift[k]).max(1));
    let values = (0..volume(patch))
        .map(|index| first.get(umwelt_world::unravel(patch, index)))
        .collect();
    let mut out = scene.clone();
    let origin = std::array::from_fn(|k| shape[k] - patch[k]);
    out.paste(&Grid::from_values(patch, values), origin);
    out
}

/// Two scenes, a sensor, a filter, values, noise, a tolerance's `(h, d)` and a seed.
pub type Case<const D: usize> = (
    Grid<D>,
    Grid<D>,
    [usize; D],
    Vec<i64>,
    u8,
    NoiseSpec,
    (usize, u8),
    u64,
);

/// Random cases of extent up to `max_extent`, tolerating up to `most_cells`
/// differing cells; `square` makes the world and the sensor square in axes 0
/// and 1.
pub fn cases<const D: usize>(
    max_extent: usize,
    square: bool,
    most_cells: usize,
) -> impl Strategy<Value = Case<D>> {
    (
        2u8..=5,
        proptest::array::uniform::<_, D>(3..=max_extent),
        proptest::array::uniform::<_, D>(1usize..=3),
        prop_oneof![Just(0.0), 0.0f64..0.3, Just(1.0)],
        prop_oneof![Just(NoiseKind::Uniform), Just(NoiseKind::Jitter)],
        any::<u64>(),
    )
        .prop_flat_map(move |(values, mut shape, mut sensor, p, kind, seed)| {
            if square && D >= 2 {
                shape[1] = shape[0];
                sensor[1] = sensor[0];
            }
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
                (0..=cells.min(most_cells), 0u8..=2),
                Just(seed),
            )
        })
}

/// A small sim2: a 24×24 world of `values` values with two 10×10 objects, the
/// paper's 3×3 filter at threshold 1/5.
pub fn small_sim2(values: u8, changes: usize, p_env: f64) -> WorldSpec<2> {
    let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
    WorldSpec {
        shape: [24, 24],
        values,
        objects: vec![[10, 10]; 2],
        sensor: [3, 3],
        saliency: Saliency::new(&filter, Rational::new(1, 5), Scale::MinMax, values).unwrap(),
        changes,
        p_env,
        placement_tries: 1000,
        appearance: Appearance::default(),
    }
}

/// The counts after each of `ends` (the last: every scene) of `explorer`'s
/// exploration in batches of `batch` scenes on `threads` threads.
pub fn explored<const D: usize>(
    explorer: &Explorer<'_, D>,
    ends: &[usize],
    threads: usize,
    batch: usize,
) -> Vec<Counts> {
    let scenes = *ends.last().expect("an end");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            explorer
                .explore(&split(scenes, ends, batch), ends, &|_| {})
                .counts
        })
}

/// Asserts that `explorer` counts the same on one thread in one batch as on
/// two threads in batches of 7 and of 1 scene, and returns the counts.
pub fn same_for_any_thread_count_and_batch<const D: usize>(
    explorer: &Explorer<'_, D>,
    ends: &[usize],
) -> Vec<Counts> {
    let one = explored(explorer, ends, 1, *ends.last().expect("an end"));
    assert_eq!(one, explored(explorer, ends, 2, 7));
    assert_eq!(one, explored(explorer, ends, 2, 1));
    one
}
