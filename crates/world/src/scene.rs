//! Environments, objects, scenes and the scene-change process.
//!
//! A [`World`] is one agent's world: its [`WorldSpec`], the fixed values of its
//! objects, and the seed from which every environment and every placement is
//! drawn. [`World::plan`] draws the whole sequence of [`Layout`]s (cheap and
//! sequential: which environment, where each object lies, in which order they
//! are pasted); a [`SceneBuffer`] then renders any layout into a scene, in any
//! order, on any thread.
//!
//! Objects are boxes (`WorldSpec::objects`) of which only their
//! [`Shape`](crate::Shape)'s cells are pasted; [`Appearance`] also gives
//! them textures and the world an image as its first environment. When the
//! environment is an image, a redraw (`p_env`) draws uniform values
//! ([`ImageChanges::Random`], the default) or the image shifted cyclically
//! by a uniform offset ([`ImageChanges::Shift`]).
//!
//! With [`Appearance::p_rotate`] > 0 (2D and 3D worlds), each object turns at
//! each change with that probability by a uniformly drawn quarter turn
//! (0, 1, 2 or 3, in the plane of axes 0 and 1, [`Turn`]); its orientation
//! accumulates ([`Layout::turns`]) and it is placed, pasted and owned as its
//! turned grid (the box's axes 0 and 1 swapped when the turn is odd). The
//! first scene, where the memory and its ground truth come from, has every
//! object unturned. With `p_rotate = 0` no turn is drawn, so every other
//! draw is what it was without the option.
//!
//! ```
//! use umwelt_world::{Appearance, Filter, Rational, Saliency, Scale, SceneBuffer, World, WorldSpec};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let spec = WorldSpec {
//!     shape: [150],
//!     values: 10,
//!     objects: vec![[40]],
//!     sensor: [3],
//!     saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
//!     changes: 350,
//!     p_env: 0.0,
//!     placement_tries: 1000,
//!     appearance: Appearance::default(),
//! };
//! let world = World::new(spec, 42, 0).unwrap();
//! let plan = world.plan().unwrap();
//! assert_eq!(plan.len(), 351);
//! let mut buffer = SceneBuffer::new(&world);
//! let first = buffer.render(&plan[0]).clone();
//! assert_eq!(first.shape(), [150]);
//! ```

use rand::{Rng, RngExt};

use crate::grid::unravel;
use crate::grid::{boxes_overlap, volume};
use crate::{
    Appearance, Grid, ImageChanges, ImageOf, Purpose, Saliency, Sensor, Turn, WorldError, stream,
};

/// What a sensor position's cells lie on in a scene: the ground truth that
/// the agent's clusters are measured against (the experimenter's view, never
/// the agent's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Truth {
    /// Every cell lies on this object (its index).
    Object(usize),
    /// Every cell lies on the background.
    Background,
    /// The cells lie on more than one owner.
    Mixed,
}

impl Truth {
    /// Its code in `truth.npy` and `summary.json`: the object index, −1 for
    /// the background, −2 for mixed.
    pub fn code(self) -> i32 {
        match self {
            Truth::Object(k) => k as i32,
            Truth::Background => -1,
            Truth::Mixed => -2,
        }
    }

    /// The object, if it is one.
    pub fn object(self) -> Option<usize> {
        match self {
            Truth::Object(k) => Some(k),
            _ => None,
        }
    }
}

impl serde::Serialize for Truth {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_i32(self.code())
    }
}

/// Everything that defines a world of dimension `D`.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSpec<const D: usize> {
    /// Extent of the world along each axis.
    pub shape: [usize; D],
    /// Element values are `1..=values`.
    pub values: u8,
    /// The bounding box of each object.
    pub objects: Vec<[usize; D]>,
    /// Extent of the sensor.
    pub sensor: [usize; D],
    /// The exact saliency test.
    pub saliency: Saliency,
    /// Number of scene changes (scenes = changes + 1).
    pub changes: usize,
    /// Probability that the environment is redrawn at a change.
    pub p_env: f64,
    /// Tries to place the objects without overlap in the first scene.
    pub placement_tries: u32,
    /// The objects' shapes and textures and the environment image
    /// (default: the paper's squares of uniform values on uniform environments).
    pub appearance: Appearance<D>,
}

/// What one scene is made of.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout<const D: usize> {
    /// The environment id: the index of the scene at which it was drawn.
    pub environment: usize,
    /// The origin of each object.
    pub placements: Vec<[usize; D]>,
    /// Object indices in paste order (later ones cover earlier ones).
    pub paste_order: Vec<usize>,
    /// How each object is turned from its orientation in the first scene.
    pub turns: Vec<Turn>,
}

/// One agent's world: its spec, sensor, fixed objects and seed.
#[derive(Clone, Debug)]
pub struct World<const D: usize> {
    spec: WorldSpec<D>,
    sensor: Sensor<D>,
    objects: Vec<Grid<D>>,
    /// Each object turned by one, two and three quarter turns (none when
    /// objects do not turn).
    turned: Vec<[Grid<D>; 3]>,
    seed: u64,
    agent: u64,
}

fn draw_grid<const D: usize>(rng: &mut impl Rng, shape: [usize; D], values: u8) -> Grid<D> {
    Grid::from_values(
        shape,
        (0..volume(shape))
            .map(|_| uniform(rng, 1, values))
            .collect(),
    )
}

/// `rng.random_range(low..=high)`, draw for draw and value for value
/// (rand's single-sample method for `u8`: Canon's, on a `u32` sample), written
/// out so that it inlines into a grid's loop with the generator's state in
/// registers (rand's call does not inline: ~50 instructions a value, against
/// ~15). Tested equal to rand's.
#[inline(always)]
fn uniform(rng: &mut impl Rng, low: u8, high: u8) -> u8 {
    let range = u32::from(high.wrapping_sub(low).wrapping_add(1));
    if range == 0 {
        return rng.next_u32() as u8;
    }
    let wide = u64::from(rng.next_u32()) * u64::from(range);
    let (mut value, low_order) = ((wide >> 32) as u32, wide as u32);
    if low_order > range.wrapping_neg() {
        let next = (u64::from(rng.next_u32()) * u64::from(range)) >> 32;
        value += u32::from(low_order.checked_add(next as u32).is_none());
    }
    low.wrapping_add(value as u8)
}

/// Checks that the image `of` has `extent` and values in `1..=values`.
fn check_image<const D: usize>(
    of: ImageOf,
    image: &Grid<D>,
    extent: [usize; D],
    values: u8,
) -> Result<(), WorldError> {
    if image.shape() != extent {
        return Err(WorldError::ImageShape {
            of,
            image: image.shape().to_vec(),
            expected: extent.to_vec(),
        });
    }
    if image.values().iter().any(|&v| v == 0 || v > values) {
        return Err(WorldError::ImageValues { of, values });
    }
    Ok(())
}

/// `image` shifted cyclically by `offset`: element `c` moves to `c + offset` (mod the extent).
fn shifted<const D: usize>(image: &Grid<D>, offset: [usize; D]) -> Grid<D> {
    let shape = image.shape();
    let values = (0..volume(shape)).map(|index| {
        let c = unravel(shape, index);
        image.get(std::array::from_fn(|k| {
            (c[k] + shape[k] - offset[k] % shape[k]) % shape[k]
        }))
    });
    Grid::from_values(shape, values.collect())
}

fn draw_origin<const D: usize>(
    rng: &mut impl Rng,
    world: [usize; D],
    object: [usize; D],
) -> [usize; D] {
    std::array::from_fn(|k| rng.random_range(0..=world[k] - object[k]))
}

impl<const D: usize> World<D> {
    /// Validates `spec` and draws the objects of agent `agent` under `seed`.
    pub fn new(spec: WorldSpec<D>, seed: u64, agent: u64) -> Result<Self, WorldError> {
        if spec.shape.contains(&0) {
            return Err(WorldError::EmptyWorld(spec.shape.to_vec()));
        }
        if spec.values < 2 {
            return Err(WorldError::TooFewValues(spec.values));
        }
        if !(0.0..=1.0).contains(&spec.p_env) {
            return Err(WorldError::Probability(spec.p_env));
        }
        let p_rotate = spec.appearance.p_rotate;
        if !(0.0..=1.0).contains(&p_rotate) {
            return Err(WorldError::RotateProbability(p_rotate));
        }
        if D < 2 && p_rotate > 0.0 {
            return Err(WorldError::TurnIn1d);
        }
        let sensor = Sensor::new(spec.shape, spec.sensor, spec.values)?;
        if let Some(object) = spec
            .objects
            .iter()
            .find(|o| (0..D).any(|k| o[k] == 0 || o[k] > spec.shape[k]))
        {
            return Err(WorldError::ObjectTooLarge {
                object: object.to_vec(),
                world: spec.shape.to_vec(),
            });
        }
        let look = &spec.appearance;
        if let Some(image) = &look.environment {
            check_image(ImageOf::Environment, image, spec.shape, spec.values)?;
        }
        // Every object's values are drawn, textured or not, so that the
        // stream gives each object the paper's values whatever the others are.
        let mut rng = stream(seed, agent, 0, Purpose::ObjectValues);
        let objects = spec
            .objects
            .iter()
            .enumerate()
            .map(|(k, &extent)| {
                let drawn = draw_grid(&mut rng, extent, spec.values);
                let values = match look.texture(k) {
                    Some(texture) => {
                        check_image(ImageOf::Texture(k), texture, extent, spec.values)?;
                        texture.values()
                    }
                    None => drawn.values(),
                };
                let mask = look
                    .shape(k)
                    .mask(extent, &mut stream(seed, agent, k as u64, Purpose::Shape))?;
                Ok(Grid::from_values(
                    extent,
                    values
                        .iter()
                        .zip(mask.values())
                        .map(|(&v, &m)| if m == 0 { 0 } else { v })
                        .collect(),
                ))
            })
            .collect::<Result<Vec<_>, WorldError>>()?;
        let turned = if p_rotate > 0.0 {
            let turn = |o: &Grid<D>, r: u8| Turn::new(r).grid(o);
            objects
                .iter()
                .map(|o| [turn(o, 1), turn(o, 2), turn(o, 3)])
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            spec,
            sensor,
            objects,
            turned,
            seed,
            agent,
        })
    }

    /// The spec this world was built from.
    pub fn spec(&self) -> &WorldSpec<D> {
        &self.spec
    }

    /// The agent's sensor.
    pub fn sensor(&self) -> &Sensor<D> {
        &self.sensor
    }

    /// The saliency test.
    pub fn saliency(&self) -> &Saliency {
        &self.spec.saliency
    }

    /// The objects' fixed values over their boxes: 0 off an object's shape
    /// (transparent when pasted, see [`Grid::paste`]).
    pub fn objects(&self) -> &[Grid<D>] {
        &self.objects
    }

    /// Object `k`'s values turned by `turn` (see [`World::objects`]).
    pub fn object(&self, k: usize, turn: Turn) -> &Grid<D> {
        match turn.quarters() {
            0 => &self.objects[k],
            r => &self.turned[k][usize::from(r) - 1],
        }
    }

    /// Number of scenes: the first one and one per change.
    pub fn scenes(&self) -> usize {
        self.spec.changes + 1
    }

    /// The layout of the first scene: objects placed uniformly without overlap.
    fn first_layout(&self) -> Result<Layout<D>, WorldError> {
        let shapes = &self.spec.objects;
        let mut rng = stream(self.seed, self.agent, 0, Purpose::Placement);
        for _ in 0..self.spec.placement_tries {
            let placements: Vec<_> = shapes
                .iter()
                .map(|&shape| draw_origin(&mut rng, self.spec.shape, shape))
                .collect();
            let overlap = (0..shapes.len()).any(|a| {
                (a + 1..shapes.len())
                    .any(|b| boxes_overlap((placements[a], shapes[a]), (placements[b], shapes[b])))
            });
            if !overlap {
                return Ok(Layout {
                    environment: 0,
                    paste_order: self.paste_order(0),
                    placements,
                    turns: vec![Turn::NONE; shapes.len()],
                });
            }
        }
        Err(WorldError::Placement {
            count: shapes.len(),
            shape: shapes[0].to_vec(),
            world: self.spec.shape.to_vec(),
            tries: self.spec.placement_tries,
        })
    }

    fn paste_order(&self, scene: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.objects.len()).collect();
        let mut rng = stream(self.seed, self.agent, scene as u64, Purpose::PasteOrder);
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        order
    }

    /// The layout of scene `scene ≥ 1`, given the layout of the scene before.
    fn changed_layout(&self, scene: usize, before: &Layout<D>) -> Layout<D> {
        let s = scene as u64;
        let redraw = stream(self.seed, self.agent, s, Purpose::EnvironmentChange)
            .random_bool(self.spec.p_env);
        let p_rotate = self.spec.appearance.p_rotate;
        let turns: Vec<Turn> = if p_rotate > 0.0 {
            let mut rng = stream(self.seed, self.agent, s, Purpose::Turn);
            let mut draw = || match rng.random_bool(p_rotate) {
                true => Turn::new(rng.random_range(0..4)),
                false => Turn::NONE,
            };
            before.turns.iter().map(|&t| t.then(draw())).collect()
        } else {
            before.turns.clone()
        };
        let mut rng = stream(self.seed, self.agent, s, Purpose::Placement);
        Layout {
            environment: if redraw { scene } else { before.environment },
            placements: self
                .spec
                .objects
                .iter()
                .zip(&turns)
                .map(|(&shape, turn)| draw_origin(&mut rng, self.spec.shape, turn.extent(shape)))
                .collect(),
            paste_order: self.paste_order(scene),
            turns,
        }
    }

    /// The layouts of every scene: the first one, then one per change, in which
    /// every object moves (and turns with probability `p_rotate`) and the
    /// environment is redrawn with probability `p_env`.
    pub fn plan(&self) -> Result<Vec<Layout<D>>, WorldError> {
        let mut plan = Vec::with_capacity(self.scenes());
        plan.push(self.first_layout()?);
        for scene in 1..self.scenes() {
            let layout = self.changed_layout(scene, &plan[scene - 1]);
            plan.push(layout);
        }
        Ok(plan)
    }

    /// The element values of environment `id`: the image, if any, for the
    /// first one; a redraw is uniform, or the image shifted if so specified.
    pub fn environment(&self, id: usize) -> Grid<D> {
        let mut rng = stream(self.seed, self.agent, id as u64, Purpose::Environment);
        let look = &self.spec.appearance;
        match &look.environment {
            Some(image) if id == 0 => image.clone(),
            Some(image) if look.image_changes == ImageChanges::Shift => {
                let offset = std::array::from_fn(|k| rng.random_range(0..self.spec.shape[k]));
                shifted(image, offset)
            }
            _ => draw_grid(&mut rng, self.spec.shape, self.spec.values),
        }
    }

    /// Which object lies on top of each element (row-major): its index + 1, 0
    /// for the background.
    pub fn owners(&self, layout: &Layout<D>) -> Grid<D> {
        // Owners are stored as object index + 1 (0 = background) to reuse `Grid`.
        let mut owners = Grid::filled(self.spec.shape, 0);
        for &k in &layout.paste_order {
            let object = self.object(k, layout.turns[k]);
            let patch = object
                .values()
                .iter()
                .map(|&v| if v == 0 { 0 } else { k as u8 + 1 });
            owners.paste(
                &Grid::from_values(object.shape(), patch.collect()),
                layout.placements[k],
            );
        }
        owners
    }

    /// The owner of sensor position `index` under `owners` (from [`World::owners`]):
    /// the object if all its cells lie on it, the background if all lie on
    /// background, mixed otherwise.
    pub fn owner_of_position(&self, owners: &Grid<D>, index: usize) -> Truth {
        let base = self.sensor.base(index);
        let mut cells = self
            .sensor
            .offsets()
            .iter()
            .map(|&o| owners.values()[base + o]);
        let first = cells.next().unwrap_or(0);
        match (cells.all(|c| c == first), first) {
            (false, _) => Truth::Mixed,
            (true, 0) => Truth::Background,
            (true, owner) => Truth::Object(usize::from(owner) - 1),
        }
    }
}

/// Renders layouts into scenes, keeping the current environment between calls.
#[derive(Debug)]
pub struct SceneBuffer<'w, const D: usize> {
    world: &'w World<D>,
    environment: Option<(usize, Grid<D>)>,
    scene: Grid<D>,
}

impl<'w, const D: usize> SceneBuffer<'w, D> {
    /// An empty buffer for `world`.
    pub fn new(world: &'w World<D>) -> Self {
        Self {
            world,
            environment: None,
            scene: Grid::filled(world.spec.shape, 0),
        }
    }

    /// The scene of `layout`: its environment with the objects pasted in order.
    /// The environment is drawn only when it differs from the previous call's.
    pub fn render(&mut self, layout: &Layout<D>) -> &Grid<D> {
        let environment = match &mut self.environment {
            Some((id, grid)) if *id == layout.environment => grid,
            slot => {
                let grid = self.world.environment(layout.environment);
                &mut slot.insert((layout.environment, grid)).1
            }
        };
        self.scene.copy_from(environment);
        for &k in &layout.paste_order {
            let object = self.world.object(k, layout.turns[k]);
            self.scene.paste(object, layout.placements[k]);
        }
        &self.scene
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Filter, Rational, Scale};

    fn spec<const D: usize>(
        shape: [usize; D],
        object: [usize; D],
        count: usize,
        sensor: [usize; D],
    ) -> WorldSpec<D> {
        let filter = Filter::CenterSurround.coefficients(sensor).unwrap();
        WorldSpec {
            shape,
            values: 10,
            objects: vec![object; count],
            sensor,
            saliency: Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap(),
            changes: 50,
            p_env: 0.05,
            placement_tries: 1000,
            appearance: Appearance::default(),
        }
    }

    #[test]
    fn uniform_draws_what_rand_draws() {
        for (seed, (low, high)) in [(1, 10), (0, 255), (3, 3), (0, 0), (7, 200), (1, 15)]
            .into_iter()
            .enumerate()
        {
            let mut ours = stream(seed as u64, 0, 0, Purpose::Environment);
            let mut rands = ours.clone();
            for _ in 0..10_000 {
                assert_eq!(
                    uniform(&mut ours, low, high),
                    rands.random_range(low..=high)
                );
            }
            assert_eq!(ours, rands);
        }
        // The samples that rand's method corrects (the low half of
        // `x · range` above `2^32 − range`), too rare to meet by chance:
        // `x = 429 496 729` gives `10 x = 2^32 − 6`, followed by samples
        // whose high half overflows it (≥ 6) or does not (5 is one short).
        struct Samples(Vec<u32>);
        impl rand::TryRng for Samples {
            type Error = std::convert::Infallible;
            fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
                Ok(self.0.pop().expect("a sample"))
            }
            fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
                unreachable!("one draws u32 samples")
            }
            fn try_fill_bytes(&mut self, _: &mut [u8]) -> Result<(), Self::Error> {
                unreachable!("one draws u32 samples")
            }
        }
        let x = 429_496_729;
        let mut samples = vec![x, 7, x, 3 << 30, x, u32::MAX, 12_345, x, 0x9999_9999, x, 0];
        samples.reverse();
        let (mut ours, mut rands) = (Samples(samples.clone()), Samples(samples));
        while !ours.0.is_empty() {
            assert_eq!(uniform(&mut ours, 1, 10), rands.random_range(1..=10));
            assert_eq!(ours.0, rands.0);
        }
    }

    #[test]
    fn first_scene_has_no_overlap_and_objects_lie_inside() {
        for seed in 0..200 {
            let world = World::new(spec([50, 50], [20, 20], 3, [3, 3]), seed, 0).unwrap();
            let plan = world.plan().unwrap();
            let first = &plan[0];
            for a in 0..3 {
                for b in a + 1..3 {
                    assert!(!boxes_overlap(
                        (first.placements[a], [20, 20]),
                        (first.placements[b], [20, 20])
                    ));
                }
            }
            for layout in &plan {
                assert!(layout.placements.iter().all(|p| p[0] <= 30 && p[1] <= 30));
                let mut order = layout.paste_order.clone();
                order.sort();
                assert_eq!(order, vec![0, 1, 2]);
            }
        }
    }

    #[test]
    fn impossible_placement_is_an_error() {
        let world = World::new(spec([50, 50], [30, 30], 2, [3, 3]), 1, 0).unwrap();
        assert!(matches!(
            world.plan(),
            Err(WorldError::Placement { tries: 1000, .. })
        ));
        assert!(matches!(
            World::new(spec([50], [51], 1, [3]), 1, 0),
            Err(WorldError::ObjectTooLarge { .. })
        ));
    }

    #[test]
    fn rendered_scene_shows_objects_in_paste_order() {
        let world = World::new(spec([30, 30], [10, 10], 2, [3, 3]), 3, 0).unwrap();
        let layout = Layout {
            environment: 0,
            placements: vec![[0, 0], [5, 5]],
            paste_order: vec![1, 0],
            turns: vec![Turn::NONE; 2],
        };
        let mut buffer = SceneBuffer::new(&world);
        let scene = buffer.render(&layout).clone();
        let owners = world.owners(&layout);
        // Object 0 is pasted last, so it covers object 1 where they overlap.
        assert_eq!(scene.get([7, 7]), world.objects()[0].get([7, 7]));
        assert_eq!(owners.get([7, 7]), 1);
        assert_eq!(scene.get([12, 12]), world.objects()[1].get([7, 7]));
        assert_eq!(owners.get([12, 12]), 2);
        assert_eq!(scene.get([20, 2]), world.environment(0).get([20, 2]));
        assert_eq!(owners.get([20, 2]), 0);
    }

    #[test]
    fn owner_of_position_distinguishes_object_background_and_mixed() {
        let world = World::new(spec([20], [5], 1, [3]), 3, 0).unwrap();
        let layout = Layout {
            environment: 0,
            placements: vec![[10]],
            paste_order: vec![0],
            turns: vec![Turn::NONE],
        };
        let owners = world.owners(&layout);
        assert_eq!(world.owner_of_position(&owners, 10), Truth::Object(0));
        assert_eq!(world.owner_of_position(&owners, 12), Truth::Object(0));
        assert_eq!(world.owner_of_position(&owners, 13), Truth::Mixed);
        assert_eq!(world.owner_of_position(&owners, 9), Truth::Mixed);
        assert_eq!(world.owner_of_position(&owners, 7), Truth::Background);
    }

    #[test]
    fn environment_changes_in_about_p_env_of_changes() {
        let mut changes = 0usize;
        let mut total = 0usize;
        let mut s = spec([30], [5], 1, [3]);
        s.changes = 1000;
        s.p_env = 0.05;
        for agent in 0..40 {
            let world = World::new(s.clone(), 9, agent).unwrap();
            let plan = world.plan().unwrap();
            for t in 1..plan.len() {
                total += 1;
                if plan[t].environment != plan[t - 1].environment {
                    assert_eq!(plan[t].environment, t);
                    changes += 1;
                }
            }
        }
        // Binomial(40 000, 0.05): mean 2000, sd ≈ 43.6; allow 5 sd.
        let (n, p) = (total as f64, 0.05);
        let sd = (n * p * (1.0 - p)).sqrt();
        assert!(
            (changes as f64 - n * p).abs() < 5.0 * sd,
            "{changes} of {total}"
        );
    }

    #[test]
    fn every_object_moves_at_every_change() {
        let world = World::new(spec([150], [40], 1, [3]), 5, 0).unwrap();
        let plan = world.plan().unwrap();
        let distinct: std::collections::BTreeSet<_> =
            plan.iter().map(|l| l.placements[0]).collect();
        // Uniform over 111 positions, 51 draws: nearly all distinct, never one fixed place.
        assert!(distinct.len() > 30, "{}", distinct.len());
        // Positions are redrawn independently per scene: the same seed gives the same plan.
        assert_eq!(plan, world.plan().unwrap());
    }

    #[test]
    fn p_env_outside_unit_interval_is_an_error() {
        for p in [f64::NAN, -0.1, 1.5] {
            let mut s = spec([30], [5], 1, [3]);
            s.p_env = p;
            assert!(matches!(
                World::new(s, 0, 0),
                Err(WorldError::Probability(_))
            ));
        }
    }

    #[test]
    fn environment_is_kept_until_redrawn() {
        let mut s = spec([30], [5], 1, [3]);
        s.p_env = 0.0;
        let world = World::new(s, 2, 0).unwrap();
        let plan = world.plan().unwrap();
        assert!(plan.iter().all(|l| l.environment == 0));
        let mut s = spec([30], [5], 1, [3]);
        s.p_env = 1.0;
        let world = World::new(s, 2, 0).unwrap();
        let plan = world.plan().unwrap();
        assert!(plan.iter().enumerate().all(|(t, l)| l.environment == t));
        assert_ne!(world.environment(1), world.environment(2));
    }

    #[test]
    fn only_the_shape_is_pasted_and_owned() {
        let mut s = spec([14, 14], [10, 10], 1, [3, 3]);
        s.appearance.shapes = vec![crate::Shape::Ring];
        let world = World::new(s, 4, 0).unwrap();
        let layout = Layout {
            environment: 0,
            placements: vec![[1, 1]],
            paste_order: vec![0],
            turns: vec![Turn::NONE],
        };
        let scene = SceneBuffer::new(&world).render(&layout).clone();
        let (owners, environment) = (world.owners(&layout), world.environment(0));
        let object = &world.objects()[0];
        // The ring's hole (the 4×4 centre of the 10×10 box) and corners show the environment.
        for (at, on) in [
            ([5, 5], false),
            ([1, 1], false),
            ([1, 5], true),
            ([3, 3], true),
        ] {
            let local = [at[0] - 1, at[1] - 1];
            assert_eq!(owners.get(at), u8::from(on), "{at:?}");
            let expected = if on {
                object.get(local)
            } else {
                environment.get(at)
            };
            assert_eq!(scene.get(at), expected, "{at:?}");
            assert_eq!(object.get(local) != 0, on);
        }
        let motor = world.sensor().motor_shape();
        let truth = |m: [usize; 2]| world.owner_of_position(&owners, m[0] * motor[1] + m[1]);
        assert_eq!(truth([1, 4]), Truth::Object(0));
        // A sensor in the hole sees only background; across its edge, both.
        assert_eq!(truth([4, 4]), Truth::Background);
        assert_eq!(truth([3, 3]), Truth::Mixed);
        assert_eq!(truth([11, 0]), Truth::Background);
    }

    #[test]
    fn textures_and_environment_images_are_checked_and_used() {
        let mut s = spec([8, 8], [3, 3], 2, [3, 3]);
        let image = Grid::from_values([8, 8], (0..64).map(|v| 1 + (v % 10) as u8).collect());
        let texture = Grid::from_values([3, 3], vec![7; 9]);
        s.appearance.environment = Some(image.clone());
        s.appearance.textures = vec![texture.clone()];
        s.p_env = 1.0;
        let world = World::new(s.clone(), 1, 0).unwrap();
        assert_eq!(world.objects(), [texture.clone(), texture.clone()]);
        assert_eq!(world.environment(0), image);
        let redrawn = world.environment(1);
        assert_ne!(redrawn, image);
        // Shifted redraws are the image rolled by one offset per axis.
        s.appearance.image_changes = ImageChanges::Shift;
        let world = World::new(s.clone(), 1, 0).unwrap();
        let rolled = world.environment(1);
        let rolls: Vec<_> = (0..64)
            .map(|i| shifted(&image, unravel([8, 8], i)))
            .filter(|g| *g == rolled)
            .collect();
        assert_eq!(rolls.len(), 1);
        let mut bad = s.clone();
        bad.appearance.textures = vec![Grid::filled([3, 2], 1)];
        assert!(matches!(
            World::new(bad, 1, 0),
            Err(WorldError::ImageShape {
                of: ImageOf::Texture(0),
                ..
            })
        ));
        let mut bad = s;
        bad.appearance.environment = Some(Grid::filled([8, 8], 11));
        assert!(matches!(
            World::new(bad, 1, 0),
            Err(WorldError::ImageValues { values: 10, .. })
        ));
    }
}
