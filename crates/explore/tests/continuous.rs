//! A memory that keeps learning (`MemoryMode::Continuous`): the fast timeline
//! and explorer equal the literal ones on random worlds of every dimension,
//! noise, tolerance and (in 2D and 3D) turning objects with rotation-aware
//! matching; the memory is what its rule says; each pair is counted
//! over the scenes since both its entries were acquired; any thread count and
//! batch split counts the same; and a memory that cannot grow is the paper's.

use std::ops::Range;

use proptest::prelude::*;
use umwelt_explore::{Agent, Algorithm, Counts, Memory, MemoryMode, Tolerance, split};
use umwelt_world::{
    Appearance, Filter, NoiseKind, NoiseSpec, Rational, Saliency, Scale, SceneBuffer, WorldSpec,
};

/// A world of dimension `D` with few values (so that states recur), two
/// objects, a centre-surround sensor of extents 1 or 3 and a low threshold.
fn world<const D: usize>(
    extent: usize,
    (values, sensor, changes, p_env): (u8, [bool; D], usize, f64),
    p_rotate: f64,
) -> WorldSpec<D> {
    let mut sensor: [usize; D] = sensor.map(|wide| if wide { 3 } else { 1 });
    sensor[0] = 3;
    let filter = Filter::CenterSurround.coefficients(sensor).unwrap();
    WorldSpec {
        shape: [extent; D],
        values,
        objects: vec![[extent / 3; D]; 2],
        sensor,
        saliency: Saliency::new(&filter, Rational::new(1, 5), Scale::MinMax, values).unwrap(),
        changes,
        p_env,
        placement_tries: 1000,
        appearance: Appearance {
            p_rotate,
            ..Appearance::default()
        },
    }
}

/// Random worlds of dimension `D`, with noise, a tolerance and a memory cap.
/// A world, its sensor's noise, the matching (tolerance, rotations), the
/// memory's cap and a seed.
type Case<const D: usize> = (WorldSpec<D>, NoiseSpec, (Tolerance, bool), usize, u64);

fn cases<const D: usize>(extent: usize) -> impl Strategy<Value = Case<D>> {
    (
        (
            2u8..=4,
            proptest::array::uniform::<_, D>(any::<bool>()),
            2usize..=7,
            0.0f64..0.5,
        ),
        prop_oneof![Just(0.0), 0.0f64..0.2],
        any::<bool>(),
        (0usize..=1, 0u8..=1),
        1usize..400,
        any::<u64>(),
        (prop_oneof![Just(0.0), 0.0f64..1.0], any::<bool>()),
    )
        .prop_map(move |(w, p, jitter, (cells, delta), max, seed, turning)| {
            let kind = if jitter {
                NoiseKind::Jitter
            } else {
                NoiseKind::Uniform
            };
            let tolerance = Tolerance { cells, delta };
            // Turning objects and rotation-aware matching exist from 2D on.
            let (p_rotate, rotations) = if D >= 2 { turning } else { (0.0, false) };
            let spec = world(extent, w, p_rotate);
            (
                spec,
                NoiseSpec { p, kind },
                (tolerance, rotations),
                max,
                seed,
            )
        })
}

/// What the rule says of a memory acquired over `agent`'s scenes: entries in
/// acquisition order, each a salient reading of its scene at its position
/// that matched no state held before that scene; at most `max` of them; and,
/// unless full, no salient reading of any scene left out that matched none.
fn follows_the_rule<const D: usize>(agent: &Agent<D>, max: usize) -> Result<(), TestCaseError> {
    let (world, memory) = (&agent.world, &agent.memory);
    let (sensor, saliency, tolerance) = (world.sensor(), world.saliency(), agent.tolerance);
    let entries = memory.entries();
    prop_assert!(entries.len() <= max);
    prop_assert!(entries.windows(2).all(|w| w[0].scene <= w[1].scene));
    let held_before = |scene: u32, cells: &[u8]| {
        entries
            .iter()
            .filter(|e| e.scene < scene)
            .any(|e| tolerance.matches(cells, &sensor.cells(e.state)))
    };
    let mut buffer = SceneBuffer::new(world);
    for (scene, layout) in agent.plan.iter().enumerate() {
        let grid = buffer.render(layout);
        let noise = agent.noise.scene(scene);
        for p in 0..sensor.len() {
            let reading = noise.reading(sensor, grid, p);
            let cells = sensor.cells(reading);
            let new = saliency.is_salient(&cells) && !held_before(scene as u32, &cells);
            let taken = entries
                .iter()
                .any(|e| e.scene == scene as u32 && e.position == p && e.state == reading);
            prop_assert!(
                !taken || new,
                "entry at scene {scene}, position {p} breaks the rule"
            );
            if entries.len() < max {
                prop_assert!(taken || !new, "scene {scene}, position {p} left out");
            }
        }
    }
    Ok(())
}

/// Counts and scenes explored per pair, by the definition: in every scene,
/// the literal validity over the entries known then; pair `(i, j)` explored
/// in every scene in which both are known.
fn literal_counts<const D: usize>(agent: &Agent<D>) -> (Vec<Vec<u32>>, Vec<Vec<u32>>) {
    let n = agent.memory.len();
    let (mut counts, mut explored) = (vec![vec![0; n]; n], vec![vec![0; n]; n]);
    let entries = agent.memory.entries();
    agent
        .explorer(Algorithm::Literal)
        .batch(0..agent.plan.len(), |seen| {
            let (scene, validity) = (seen.index, seen.validity);
            for i in 0..n {
                for j in 0..n {
                    let known = |k: usize| entries[k].scene as usize <= scene;
                    counts[i][j] += u32::from(validity.get(i, j));
                    explored[i][j] += u32::from(known(i) && known(j));
                    assert!(!validity.get(i, j) || (known(i) && known(j)));
                }
            }
        });
    (counts, explored)
}

fn agree<const D: usize>(
    (spec, noise, (tolerance, rotations), max, seed): Case<D>,
) -> Result<(), TestCaseError> {
    let mode = MemoryMode::Continuous { max_entries: max };
    let Ok(agent) = Agent::sensing(spec, (noise, tolerance), mode, seed, 1) else {
        return Ok(()); // no salient position in the first scene
    };
    let agent = agent.with_rotations(rotations);
    // The literal timeline (entry by entry) is the fast one (classes, index).
    let literal = Memory::learn(
        &agent.world,
        &agent.plan,
        &agent.noise,
        (tolerance, mode),
        Algorithm::Literal,
    )
    .unwrap();
    prop_assert_eq!(literal.entries(), agent.memory.entries());
    follows_the_rule(&agent, max)?;
    let scenes = agent.plan.len();
    let fast = agent.explorer(Algorithm::Fast).batch(0..scenes, |_| {});
    prop_assert_eq!(
        &fast,
        &agent.explorer(Algorithm::Literal).batch(0..scenes, |_| {})
    );
    let (counts, explored) = literal_counts(&agent);
    let n = agent.memory.len();
    for i in 0..n {
        for j in 0..n {
            prop_assert_eq!(fast.valid().get(i, j), counts[i][j]);
            prop_assert_eq!(fast.explored(i, j), explored[i][j]);
            let c = f64::from(counts[i][j]) / f64::from(explored[i][j].max(1));
            prop_assert_eq!(fast.probability()[[i, j]].to_bits(), c.to_bits());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn fast_equals_literal_in_1d(case in cases::<1>(30)) { agree(case)?; }

    #[test]
    fn fast_equals_literal_in_2d(case in cases::<2>(9)) { agree(case)?; }

    #[test]
    fn fast_equals_literal_in_3d(case in cases::<3>(6)) { agree(case)?; }

    /// Parallel batches of any size, with snapshots, merge to the counts of
    /// one sequential pass, and batch counts merged in any order too.
    #[test]
    fn batches_merge_exactly(
        seed in 0u64..1000,
        batch in 1usize..9,
        cut in 1usize..30,
        order in any::<u64>(),
    ) {
        let mode = MemoryMode::Continuous { max_entries: 300 };
        let spec = world::<2>(12, (3, [true, true], 30, 0.2), 0.0);
        let exact = (NoiseSpec::default(), Tolerance::EXACT);
        let agent = Agent::sensing(spec, exact, mode, seed, 0).unwrap();
        let explorer = agent.explorer(Algorithm::Fast);
        let sequential = explorer.batch(0..31, |_| {});
        let ends = [cut, 31];
        let explored = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap()
            .install(|| explorer.explore(&split(31, &ends, batch), &ends, &|_| {}));
        prop_assert_eq!(&explored.counts[1], &sequential);
        prop_assert_eq!(&explored.counts[0], &explorer.batch(0..cut, |_| {}));
        let mut ranges: Vec<Range<usize>> = split(31, &[], batch);
        let turn = order as usize % ranges.len();
        ranges.rotate_left(turn);
        let mut merged = Counts::zeros(agent.memory.len(), 31);
        for range in ranges {
            merged.merge(&explorer.batch(range, |_| {}));
        }
        prop_assert_eq!(merged, sequential);
    }
}

/// A memory that may not grow past the first scene's entries is the paper's:
/// the same memory and bit-identical C.
#[test]
fn a_memory_that_cannot_grow_is_the_papers() {
    let spec = world::<2>(15, (3, [true, true], 20, 0.2), 0.0);
    let exact = (NoiseSpec::default(), Tolerance::EXACT);
    let paper = Agent::sensing(spec.clone(), exact, MemoryMode::FirstScene, 4, 0).unwrap();
    let n = paper.memory.len();
    let capped = MemoryMode::Continuous { max_entries: n };
    let same = Agent::sensing(spec.clone(), exact, capped, 4, 0).unwrap();
    assert_eq!(same.memory.entries(), paper.memory.entries());
    let c = |agent: &Agent<2>| agent.explorer(Algorithm::Fast).batch(0..21, |_| {});
    assert_eq!(c(&same), c(&paper));
    assert!(c(&paper).uniform());
    // With room to grow it learns after the first scene, and pairs of later
    // entries are explored over fewer scenes.
    let open = MemoryMode::Continuous {
        max_entries: 10 * n,
    };
    let learning = Agent::sensing(spec, exact, open, 4, 0).unwrap();
    assert!(learning.memory.len() > n);
    assert_eq!(&learning.memory.entries()[..n], paper.memory.entries());
    let counts = c(&learning);
    let last = learning.memory.len() - 1;
    let acquired = learning.memory.entries()[last].scene;
    assert!(acquired > 0);
    assert_eq!(counts.explored(0, last), 21 - acquired);
    assert_eq!(counts.explored(0, 0), 21);
}
