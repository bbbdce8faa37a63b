//! `Grid::paste` against the element-by-element definition: every element of
//! the patch's box takes the patch's value, except where the patch holds 0
//! (transparent), on random grids, patches (with and without holes) and
//! origins of dimension 1, 2 and 3.

use proptest::prelude::*;
use umwelt_world::{Grid, unravel, volume};

/// A grid, a patch and the patch's origin in the grid.
type Case<const D: usize> = (Grid<D>, Grid<D>, [usize; D]);

fn cases<const D: usize>(max: usize) -> impl Strategy<Value = Case<D>> {
    (proptest::array::uniform::<_, D>(1..=max), any::<bool>())
        .prop_flat_map(move |(shape, holes)| {
            let patch = proptest::array::uniform::<_, D>(1..=max)
                .prop_map(move |p: [usize; D]| std::array::from_fn(|k| p[k].min(shape[k])));
            (Just(shape), patch, Just(holes))
        })
        .prop_flat_map(|(shape, patch, holes)| {
            let low = u8::from(!holes);
            let origin: [std::ops::RangeInclusive<usize>; D] =
                std::array::from_fn(|k| 0..=shape[k] - patch[k]);
            (
                proptest::collection::vec(1..=9u8, volume(shape))
                    .prop_map(move |v| Grid::from_values(shape, v)),
                proptest::collection::vec(low..=9u8, volume(patch))
                    .prop_map(move |v| Grid::from_values(patch, v)),
                origin,
            )
        })
}

fn check<const D: usize>((grid, patch, origin): Case<D>) -> Result<(), TestCaseError> {
    let mut expected = grid.values().to_vec();
    for (e, &value) in patch.values().iter().enumerate() {
        let at = unravel(patch.shape(), e);
        let at: [usize; D] = std::array::from_fn(|k| at[k] + origin[k]);
        if value != 0 {
            expected[grid.index(at)] = value;
        }
    }
    let mut pasted = grid.clone();
    pasted.paste(&patch, origin);
    prop_assert_eq!(pasted.values(), &expected[..]);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn paste_sets_every_opaque_element_of_the_patch_1d(case in cases::<1>(40)) {
        check(case)?;
    }

    #[test]
    fn paste_sets_every_opaque_element_of_the_patch_2d(case in cases::<2>(12)) {
        check(case)?;
    }

    #[test]
    fn paste_sets_every_opaque_element_of_the_patch_3d(case in cases::<3>(6)) {
        check(case)?;
    }
}
