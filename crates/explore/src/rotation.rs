//! Rotation-aware matching (`matching.rotations`): a transition also holds in
//! a scene when its quarter-turned copy holds.
//!
//! Under a [`Turn`] `R` (quarter turns in the plane of axes 0 and 1), the
//! triplet `(s_i, Δm_ij, s_j)` holds in a scene when some position `p` senses
//! `R s_i` (the state turned as a sensor grid) and `p + R Δm_ij` senses
//! `R s_j`; with rotations, `(i, j)` is valid when it holds under one of the
//! four turns (with a [`Tolerance`], "senses" is the tolerant match of the
//! reading against the turned state). A state turns into a state of the same
//! sensor only when the sensor is square in axes 0 and 1; [`turns`] keeps the
//! turns that do (all four for a square sensor, the half turn otherwise, none
//! but the identity in 1D), and the command line refuses rotations unless all
//! four apply.
//!
//! - [`literal_rotating`] is the definition written plainly: a loop over the
//!   turns, the positions and the pairs.
//! - [`TurnMatcher`] is the fast form: under `R` the question is the one the
//!   [`Matcher`] answers for the turned memory ([`turned_memory`]: states
//!   `R s_i`, motors `R m_i` moved into the turned motor box, which leaves
//!   every `R Δm_ij` and the classes as they were), so it keeps one matcher
//!   per turn, senses each scene once and ORs the turns' validities.
//!
//! Both are property-tested equal in 2D and 3D (`tests/rotation.rs`). For
//! the turned copies to be sensed at all, a turned salient state must be
//! salient: the saliency filter must be invariant under quarter turns of the
//! sensor, as `paper2d` and `center-surround` (on a square sensor) are.
//!
//! ```
//! use umwelt_explore::{Memory, Tolerance, TurnMatcher, Validity, literal, literal_rotating};
//! use umwelt_world::{Filter, Grid, Noise, Rational, Saliency, Scale, Sensor, Turn};
//! let filter = Filter::Paper2d.coefficients([3, 3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! let sensor = Sensor::new([8, 8], [3, 3], 10).unwrap();
//! // A bright 1×2 bar in the first scene; the scene turned by a quarter turn.
//! let mut values = vec![1; 64];
//! (values[2 * 8 + 2], values[2 * 8 + 3]) = (9, 8);
//! let first = Grid::from_values([8, 8], values);
//! let turned = Turn::new(1).grid(&first);
//! let memory = Memory::from_scene(&sensor, &saliency, &first).unwrap();
//! let (exact, none) = (Tolerance::EXACT, Noise::none());
//! let reading = (none.scene(1), exact);
//! let plain = literal(&memory, &sensor, &saliency, reading, &turned, 1);
//! let rotating = literal_rotating(&memory, &sensor, &saliency, reading, true, &turned, 1);
//! assert_eq!(plain.count(), 0);
//! assert_eq!(rotating.count(), memory.len() * memory.len());
//! let mut fast = Validity::new(memory.len());
//! let mut matcher = TurnMatcher::new(&memory, &sensor, exact, true);
//! matcher.sense_through(&sensor, &saliency, none.scene(1), &turned);
//! matcher.check(&memory, &mut fast);
//! assert_eq!(fast, rotating);
//! ```

use umwelt_world::{Grid, Saliency, SceneNoise, Sensor, State, Turn};

use crate::validity::literal_turned;
use crate::{Agent, Entry, Matcher, Memory, Tolerance, Validity};

/// The turns under which a state of `sensor` is again a state of `sensor`:
/// every turn that keeps the sensor's extent when `rotations` is on (in 2D
/// and 3D), only [`Turn::NONE`] otherwise.
pub fn turns<const D: usize>(sensor: &Sensor<D>, rotations: bool) -> Vec<Turn> {
    let shape = sensor.shape();
    match rotations && D >= 2 {
        true => Turn::ALL
            .into_iter()
            .filter(|t| t.extent(shape) == shape)
            .collect(),
        false => vec![Turn::NONE],
    }
}

/// The cells of `state` turned by `turn` as a grid of the sensor's shape,
/// row-major (a state of `sensor` when `turn` keeps its extent).
pub fn turned_cells<const D: usize>(sensor: &Sensor<D>, state: State, turn: Turn) -> Vec<u8> {
    let cells = sensor.cells(state);
    match turn.is_none() {
        true => cells,
        false => turn
            .grid(&Grid::from_values(sensor.shape(), cells))
            .values()
            .to_vec(),
    }
}

/// `memory` turned by `turn`: entry `i` holds `R s_i` at motor `R m_i`,
/// moved into the turned motor box ([`Turn::cell`]). Its transitions are
/// `R Δm_ij` and its classes are `memory`'s (a turn is a bijection of
/// states); positions are the original entries'.
pub fn turned_memory<const D: usize>(
    memory: &Memory<D>,
    sensor: &Sensor<D>,
    turn: Turn,
) -> Memory<D> {
    let motors = sensor.motor_shape();
    Memory::from_entries(
        memory
            .entries()
            .iter()
            .map(|e| Entry {
                motor: turn.cell(e.motor, motors),
                position: e.position,
                state: sensor.pack_cells(&turned_cells(sensor, e.state, turn)),
                scene: e.scene,
            })
            .collect(),
    )
}

/// The literal validity of `scene` ([`literal`](crate::literal)), with the
/// quarter-turned copies of every transition when `rotations` is on (under
/// [`turns`]).
pub fn literal_rotating<const D: usize>(
    memory: &Memory<D>,
    sensor: &Sensor<D>,
    saliency: &Saliency,
    reading: (SceneNoise<'_>, Tolerance),
    rotations: bool,
    scene: &Grid<D>,
    index: usize,
) -> Validity {
    let turns = turns(sensor, rotations);
    literal_turned(memory, sensor, saliency, reading, &turns, scene, index)
}

/// The fast validity with rotations: a [`Matcher`] for the memory and one
/// for each of its turned copies, sharing one scan of the scene.
#[derive(Clone, Debug)]
pub struct TurnMatcher<const D: usize> {
    /// The memory's own matcher, which senses the scene.
    matcher: Matcher,
    /// Each other turn's memory and matcher (none without rotations).
    turned: Vec<(Memory<D>, Matcher)>,
    /// One turn's validity, before it is ORed into the result.
    scratch: Validity,
}

impl<const D: usize> TurnMatcher<D> {
    /// Scratch space for `memory` under `sensor` and `tolerance`, with the
    /// turned copies of [`turns`]`(sensor, rotations)`; without rotations it
    /// is a plain [`Matcher`].
    pub fn new(
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        tolerance: Tolerance,
        rotations: bool,
    ) -> Self {
        let turned = turns(sensor, rotations)
            .into_iter()
            .filter(|t| !t.is_none())
            .map(|turn| {
                let memory = turned_memory(memory, sensor, turn);
                let extent = turn.extent(sensor.motor_shape());
                let matcher = Matcher::spanning(&memory, sensor, tolerance, extent);
                (memory, matcher)
            })
            .collect();
        Self {
            matcher: Matcher::with_tolerance(memory, sensor, tolerance),
            turned,
            scratch: Validity::new(memory.len()),
        }
    }

    /// Reads `scene` through `noise` ([`Matcher::sense_through`]), once for every turn.
    pub fn sense_through(
        &mut self,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        noise: SceneNoise<'_>,
        scene: &Grid<D>,
    ) {
        self.matcher.sense_through(sensor, saliency, noise, scene);
    }

    /// The salient positions of the scene last sensed, ascending, with their
    /// readings ([`Matcher::sensed`]).
    pub fn sensed(&self) -> &[(u32, State)] {
        self.matcher.sensed()
    }

    /// The offset cliques of the scene last checked, under every turn
    /// ([`Matcher::cliques`]): the validity [`TurnMatcher::check`] wrote is
    /// the union of their squares.
    pub fn cliques(&self) -> impl Iterator<Item = &[u32]> + Clone + '_ {
        let turned = self.turned.iter().flat_map(|(_, m)| m.cliques());
        self.matcher.cliques().chain(turned)
    }

    /// Writes into `out` the validity of every transition of `memory` (the
    /// memory this matcher was made for) in the scene last sensed: valid
    /// under one of the turns.
    pub fn check(&mut self, memory: &Memory<D>, out: &mut Validity) {
        self.check_at(memory, usize::MAX, out);
    }

    /// [`TurnMatcher::check`] for scene `scene`: only the entries acquired
    /// by then take part ([`Matcher::check_at`]).
    pub fn check_at(&mut self, memory: &Memory<D>, scene: usize, out: &mut Validity) {
        self.matcher.check_at(memory, scene, out);
        let sensed = self.matcher.sensed();
        for (turned, matcher) in &mut self.turned {
            matcher.check_sensed(turned, sensed, scene, &mut self.scratch);
            out.union(&self.scratch);
        }
    }
}

impl<const D: usize> Agent<D> {
    /// This agent with rotation-aware matching on or off (off by default):
    /// see [`TurnMatcher`] and [`literal_rotating`].
    pub fn with_rotations(mut self, rotations: bool) -> Self {
        self.rotations = rotations;
        self
    }

    /// Whether objects may turn in its scenes or it matches turned copies.
    pub fn rotates(&self) -> bool {
        self.rotations || self.world.spec().appearance.p_rotate > 0.0
    }
}
