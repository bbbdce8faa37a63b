//! Rotating objects (`Appearance::p_rotate`): how often objects turn, that
//! their orientation accumulates, that turned objects are placed inside the
//! world by their turned box and pasted and owned as their turned grids, that
//! the first scene is never turned, and bad probabilities. Which saliency
//! filters are invariant under quarter turns of the sensor.

use proptest::prelude::*;
use umwelt_world::{
    Appearance, Filter, Rational, Saliency, Scale, SceneBuffer, Shape, Turn, World, WorldError,
    WorldSpec,
};

fn spec<const D: usize>(
    shape: [usize; D],
    object: [usize; D],
    count: usize,
    p_rotate: f64,
) -> WorldSpec<D> {
    let sensor = [3; D].map(|s: usize| s.min(shape[0]));
    let filter = Filter::CenterSurround.coefficients(sensor).unwrap();
    WorldSpec {
        shape,
        values: 10,
        objects: vec![object; count],
        sensor,
        saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
        changes: 400,
        p_env: 0.05,
        placement_tries: 1000,
        appearance: Appearance {
            p_rotate,
            shapes: vec![Shape::L],
            ..Appearance::default()
        },
    }
}

#[test]
fn objects_turn_at_about_p_rotate_of_changes_and_turns_accumulate() {
    for p in [0.0, 0.25, 1.0] {
        let (mut changed, mut total) = (0usize, 0usize);
        let mut seen = [0usize; 4];
        for agent in 0..10 {
            let world = World::new(spec([40, 40], [6, 9], 3, p), 5, agent).unwrap();
            let plan = world.plan().unwrap();
            assert!(plan[0].turns.iter().all(|t| t.is_none()));
            for pair in plan.windows(2) {
                for (before, after) in pair[0].turns.iter().zip(&pair[1].turns) {
                    total += 1;
                    changed += usize::from(before != after);
                    seen[usize::from(after.quarters())] += 1;
                }
            }
        }
        // A turn is drawn with probability p and is a non-zero one 3 times in 4.
        let expected = 0.75 * p * total as f64;
        let sd = (total as f64 * 0.75 * p * (1.0 - 0.75 * p)).sqrt();
        assert!(
            (changed as f64 - expected).abs() <= 5.0 * sd,
            "p {p}: {changed} of {total}"
        );
        if p == 1.0 {
            // Orientations are uniform once every object turns at every change.
            assert!(
                seen.iter()
                    .all(|&s| (s as f64 - total as f64 / 4.0).abs() < 150.0),
                "{seen:?}"
            );
        }
    }
}

#[test]
fn turned_objects_lie_inside_and_are_pasted_and_owned_turned() {
    // A narrow world: an object 9 tall, 3 wide fits only upright or turned by a half turn
    // along axis 0, and its odd turns must be placed by their 3×9 box.
    let world = World::new(spec([12, 30], [9, 3], 2, 1.0), 2, 0).unwrap();
    let plan = world.plan().unwrap();
    let mut buffer = SceneBuffer::new(&world);
    let mut odd = 0;
    for layout in &plan {
        let scene = buffer.render(layout).clone();
        let owners = world.owners(layout);
        // The object pasted last shows its turned grid wherever its mask is.
        if let Some(&k) = layout.paste_order.last() {
            let turn = layout.turns[k];
            odd += usize::from(turn.quarters() % 2 == 1);
            let extent = turn.extent([9, 3]);
            let origin = layout.placements[k];
            assert!(
                (0..2).all(|a| origin[a] + extent[a] <= [12, 30][a]),
                "{layout:?}"
            );
            let object = world.object(k, turn);
            assert_eq!(object, &turn.grid(&world.objects()[k]));
            for r in 0..extent[0] {
                for c in 0..extent[1] {
                    let at = [origin[0] + r, origin[1] + c];
                    let v = object.get([r, c]);
                    if v != 0 {
                        assert_eq!(scene.get(at), v);
                        assert_eq!(owners.get(at), k as u8 + 1);
                    }
                }
            }
        }
    }
    assert!(odd > 50, "{odd}");
}

#[test]
fn without_p_rotate_no_object_turns() {
    let world = World::new(spec([30, 30, 4], [5, 7, 2], 2, 0.0), 1, 0).unwrap();
    assert!(
        world
            .plan()
            .unwrap()
            .iter()
            .all(|l| l.turns == [Turn::NONE; 2])
    );
    // 3D objects turn in the plane of axes 0 and 1.
    let world = World::new(spec([30, 30, 4], [5, 7, 2], 2, 1.0), 1, 0).unwrap();
    let plan = world.plan().unwrap();
    let turned = plan[1..]
        .iter()
        .find(|l| l.turns[0].quarters() == 1)
        .unwrap();
    assert_eq!(world.object(0, turned.turns[0]).shape(), [7, 5, 2]);
}

#[test]
fn bad_rotation_probabilities_and_1d_are_errors() {
    for p in [f64::NAN, -0.1, 1.5] {
        assert!(matches!(
            World::new(spec([30, 30], [5, 5], 1, p), 0, 0),
            Err(WorldError::RotateProbability(_))
        ));
    }
    assert_eq!(
        World::new(spec([30], [5], 1, 0.5), 0, 0).unwrap_err(),
        WorldError::TurnIn1d
    );
    assert!(World::new(spec([30], [5], 1, 0.0), 0, 0).is_ok());
}

/// Whether `saliency` gives every state of a `shape` sensor the salience of its turned copies.
fn invariant(saliency: &Saliency, shape: [usize; 2], cells: &[u8]) -> bool {
    let grid = umwelt_world::Grid::from_values(shape, cells.to_vec());
    Turn::ALL
        .iter()
        .all(|t| saliency.is_salient(t.grid(&grid).values()) == saliency.is_salient(cells))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// paper2d and center-surround (on a square sensor) weigh every cell as its
    /// turned cells, so a state's salience does not change when it turns.
    #[test]
    fn paper2d_and_center_surround_are_invariant_under_quarter_turns(
        cells3 in proptest::collection::vec(1u8..=10, 9),
        cells5 in proptest::collection::vec(1u8..=10, 25),
        threshold in 0i64..=8,
    ) {
        let theta = Rational::new(threshold, 10);
        for (filter, shape, cells) in [
            (Filter::Paper2d, [3, 3], &cells3),
            (Filter::CenterSurround, [3, 3], &cells3),
            (Filter::CenterSurround, [5, 5], &cells5),
        ] {
            let coefficients = filter.coefficients(shape).unwrap();
            let saliency = Saliency::new(&coefficients, theta, Scale::MinMax, 10).unwrap();
            prop_assert!(invariant(&saliency, shape, cells));
        }
    }
}

#[test]
fn an_asymmetric_filter_is_not_invariant() {
    // A horizontal edge detector sees a vertical edge only when turned.
    let edge: Vec<Rational> = [-1, -1, -1, 0, 0, 0, 1, 1, 1]
        .into_iter()
        .map(|c| Rational::new(c, 1))
        .collect();
    let saliency = Saliency::new(&edge, Rational::new(1, 1), Scale::Raw, 10).unwrap();
    let state = [1, 1, 1, 5, 5, 5, 9, 9, 9];
    assert!(saliency.is_salient(&state));
    assert!(!invariant(&saliency, [3, 3], &state));
}
