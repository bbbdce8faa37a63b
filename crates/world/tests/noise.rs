//! The noisy scan against the definition: at every position, the reading
//! cell by cell ([`SceneNoise::reading`]) and its salience
//! ([`Saliency::is_salient`]), on random worlds, sensors, filters, noise
//! rates and kinds of dimension 1, 2 and 3.

use proptest::prelude::*;
use umwelt_world::{
    Grid, Noise, NoiseKind, NoiseSpec, Rational, Saliency, Scale, ScanBuffer, Sensor, State, volume,
};

type Case<const D: usize> = (Grid<D>, [usize; D], Vec<i64>, u8, NoiseSpec, u64);

fn cases<const D: usize>(max: usize) -> impl Strategy<Value = Case<D>> {
    (
        prop_oneof![Just(2u8), Just(10), Just(15)],
        proptest::array::uniform::<_, D>(3..=max),
        proptest::array::uniform::<_, D>(1usize..=3),
        prop_oneof![Just(0.0), 0.0f64..0.2, Just(1.0)],
        prop_oneof![Just(NoiseKind::Uniform), Just(NoiseKind::Jitter)],
        any::<u64>(),
    )
        .prop_flat_map(|(values, shape, sensor, p, kind, seed)| {
            let sensor: [usize; D] = std::array::from_fn(|k| sensor[k].min(shape[k]));
            (
                proptest::collection::vec(1..=values, volume(shape))
                    .prop_map(move |v| Grid::from_values(shape, v)),
                Just(sensor),
                proptest::collection::vec(-3i64..=3, volume(sensor)),
                Just(values),
                Just(NoiseSpec { p, kind }),
                Just(seed),
            )
        })
}

fn check<const D: usize>(
    (grid, shape, filter, values, spec, seed): Case<D>,
) -> Result<(), TestCaseError> {
    let sensor = Sensor::new(grid.shape(), shape, values).unwrap();
    let filter: Vec<Rational> = filter.iter().map(|&c| Rational::new(c, 1)).collect();
    let Ok(saliency) = Saliency::new(&filter, Rational::new(0, 1), Scale::Raw, values) else {
        return Ok(()); // no state can pass the threshold
    };
    let noise = Noise::new(spec, &sensor, values, seed, 2).unwrap();
    let mut buffer = ScanBuffer::default();
    for scene in 0..3 {
        let noise = noise.scene(scene);
        let mut fast: Vec<(usize, State)> = Vec::new();
        noise.scan(&sensor, &grid, &saliency, &mut buffer, |p, s| {
            fast.push((p, s));
        });
        let literal: Vec<(usize, State)> = (0..sensor.len())
            .map(|p| (p, noise.reading(&sensor, &grid, p)))
            .filter(|&(_, s)| saliency.is_salient(&sensor.cells(s)))
            .collect();
        prop_assert_eq!(fast, literal);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn noisy_scan_is_the_definition_in_1d(case in cases::<1>(60)) { check(case)?; }

    #[test]
    fn noisy_scan_is_the_definition_in_2d(case in cases::<2>(12)) { check(case)?; }

    #[test]
    fn noisy_scan_is_the_definition_in_3d(case in cases::<3>(6)) { check(case)?; }
}
