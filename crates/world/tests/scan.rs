//! The sensor's scan against the straightforward reading of every position:
//! the filter response summed cell by cell against the bound, and the state
//! read cell by cell, on random worlds, sensors and filters of dimension 1, 2
//! and 3. Worlds span one or several groups of 128 elements, the last ones
//! read from a padded copy or (1D, small sensors) all from the world itself;
//! filters are small enough for 16-bit responses or not;
//! cells take 4 or 8 bits, so sensor rows fit a row word or do not.

use proptest::prelude::*;
use umwelt_world::{Grid, Rational, Saliency, Scale, ScanBuffer, Sensor, State, volume};

/// A world of `shape`, a sensor, integer filter coefficients, a threshold and
/// the number of values.
type Case<const D: usize> = (Grid<D>, [usize; D], Vec<i64>, i64, u8);

fn cases<const D: usize>(min: [usize; D], max: [usize; D]) -> impl Strategy<Value = Case<D>> {
    let shape: [std::ops::RangeInclusive<usize>; D] = std::array::from_fn(|k| min[k]..=max[k]);
    (
        prop_oneof![Just(2u8), Just(10), Just(15), Just(16), Just(200)],
        shape,
        // Up to 6 cells along the last axis: 48 bits at 8 bits a cell, more than a row word.
        proptest::array::uniform::<_, D>(1usize..=3),
        1usize..=6,
        prop_oneof![Just(3i64), Just(2000)],
    )
        .prop_flat_map(|(values, shape, sensor, last, range)| {
            let sensor: [usize; D] = std::array::from_fn(|k| {
                let extent = if k == D - 1 { last } else { sensor[k] };
                extent.min(shape[k])
            });
            (
                proptest::collection::vec(1..=values, volume(shape))
                    .prop_map(move |v| Grid::from_values(shape, v)),
                Just(sensor),
                proptest::collection::vec(-range..=range, volume(sensor)),
                -range..=range * 4,
                Just(values),
            )
        })
}

/// The cells at position `index`, read one by one from the world.
fn cells<const D: usize>(sensor: &Sensor<D>, grid: &Grid<D>, index: usize) -> Vec<u8> {
    let base = sensor.base(index);
    sensor
        .offsets()
        .iter()
        .map(|&o| grid.values()[base + o])
        .collect()
}

fn check<const D: usize>(
    (grid, shape, filter, threshold, values): Case<D>,
) -> Result<(), TestCaseError> {
    let Ok(sensor) = Sensor::new(grid.shape(), shape, values) else {
        return Ok(()); // a state wider than 128 bits
    };
    let filter: Vec<Rational> = filter.iter().map(|&c| Rational::new(c, 1)).collect();
    let Ok(saliency) = Saliency::new(&filter, Rational::new(threshold, 1), Scale::Raw, values)
    else {
        return Ok(()); // no state can pass the threshold
    };
    let expected: Vec<(usize, State)> = (0..sensor.len())
        .filter(|&p| saliency.is_salient(&cells(&sensor, &grid, p)))
        .map(|p| (p, sensor.state(&grid, p)))
        .collect();
    for &(p, state) in &expected {
        prop_assert_eq!(sensor.cells(state), cells(&sensor, &grid, p));
    }
    let mut buffer = ScanBuffer::default();
    for _ in 0..2 {
        // The second scan reuses the buffer.
        let mut scanned = Vec::new();
        sensor.scan(&grid, &saliency, &mut buffer, |p, s| scanned.push((p, s)));
        prop_assert_eq!(&scanned, &expected);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn scan_reads_every_position_as_the_cells_say_1d(case in cases([1], [300])) {
        check(case)?;
    }

    #[test]
    fn scan_reads_every_position_as_the_cells_say_2d(case in cases([1, 1], [7, 45])) {
        check(case)?;
    }

    #[test]
    fn scan_reads_every_position_as_the_cells_say_3d(case in cases([1, 1, 1], [4, 4, 40])) {
        check(case)?;
    }
}
