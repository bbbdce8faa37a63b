//! The agent's memory: one entry `(m_i, s_i)` per salient position of the first scene.
//!
//! Entries are in the order of their positions (row-major). Two positions with
//! the same state give two entries; entries sharing a state form a *class*, so
//! that a sensed state is looked up once per position. The transition from
//! entry `i` to entry `j` is `Δm_ij = m_j − m_i`.
//!
//! Beyond the paper, a memory can keep learning ([`MemoryMode::Continuous`],
//! built by [`Memory::learn`]): after each scene it takes in the salient
//! readings of that scene that match no state it held before the scene, with
//! all their positions there, in position order, until it holds `max_entries`.
//! Each entry remembers the scene in which it was acquired
//! ([`Entry::scene`]), entries are numbered in acquisition order, and the
//! paper's memory is the first step of the same rule.
//!
//! ```
//! use umwelt_explore::Memory;
//! use umwelt_world::{Filter, Grid, Rational, Saliency, Scale, Sensor};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! let scene = Grid::from_values([8], vec![1, 9, 1, 5, 5, 1, 9, 1]);
//! let sensor = Sensor::new([8], [3], 10).unwrap();
//! let memory = Memory::from_scene(&sensor, &saliency, &scene).unwrap();
//! // (1, 9, 1) is salient at positions 0 and 5: two entries, one class.
//! assert_eq!(memory.len(), 2);
//! assert_eq!(memory.transition(0, 1), [5]);
//! assert_eq!(memory.members(memory.entries()[0].state), Some(&[0, 1][..]));
//! ```

use umwelt_world::{
    Grid, Layout, Motor, Noise, Saliency, ScanBuffer, SceneBuffer, SceneNoise, Sensor, State, World,
};

use crate::{Algorithm, ExploreError, Neighbours, Tolerance};

/// One memory entry: a salient position of a scene and its state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry<const D: usize> {
    /// The motor configuration `m_i`.
    pub motor: Motor<D>,
    /// The sensor position index of `m_i`.
    pub position: usize,
    /// The sensory state `s_i`.
    pub state: State,
    /// The scene in which the entry was acquired (0, the first, for the
    /// paper's memory).
    pub scene: u32,
}

/// How the memory is acquired.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MemoryMode {
    /// The paper's: the salient positions of the first scene, and nothing after.
    #[default]
    FirstScene,
    /// After each scene, the salient readings that match no state held
    /// before it (under the matching tolerance), with all their positions,
    /// until the memory holds `max_entries`.
    Continuous {
        /// The most entries the memory takes in, the first scene's included.
        max_entries: usize,
    },
}

/// The agent's memory of its first scene.
#[derive(Clone, Debug)]
pub struct Memory<const D: usize> {
    entries: Vec<Entry<D>>,
    /// The classes, in the order of their first entry.
    classes: Vec<Class>,
    /// The entries of every class, class after class: class `c`'s are
    /// `members[first..end]` of `classes[c]`.
    members: Vec<u32>,
    /// The classes, an open-addressing table: a state's class + 1
    /// lies in slot [`Memory::bucket`] or the first slot after it (cyclically)
    /// that is not another class's; 0 marks a free slot. With at least 8
    /// slots per class, most states no entry has (about 70 % of a sim2
    /// scene's salient states) meet a free slot at once.
    slots: Vec<u32>,
    /// `64 − log2(slots)`.
    shift: u32,
}

/// What a lookup reads of a class, side by side: its state, the range of
/// its entries in [`Memory`]'s `members`, and the scene in which it was
/// acquired (that of its entries).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Class {
    state: State,
    first: u32,
    end: u32,
    acquired: u32,
}

impl<const D: usize> Memory<D> {
    /// The memory of `scene`: one entry per salient position; an error if there is none.
    pub fn from_scene(
        sensor: &Sensor<D>,
        saliency: &Saliency,
        scene: &Grid<D>,
    ) -> Result<Self, ExploreError> {
        Self::from_readings(sensor, saliency, Noise::none().scene(0), scene)
    }

    /// The memory of `scene` read through `noise`: one entry per position
    /// whose reading is salient, holding the reading (what the agent sensed);
    /// an error if there is none.
    pub fn from_readings(
        sensor: &Sensor<D>,
        saliency: &Saliency,
        noise: SceneNoise<'_>,
        scene: &Grid<D>,
    ) -> Result<Self, ExploreError> {
        let mut entries = Vec::new();
        noise.scan(
            sensor,
            scene,
            saliency,
            &mut ScanBuffer::default(),
            |position, state| {
                entries.push(Entry {
                    motor: sensor.motor(position),
                    position,
                    state,
                    scene: 0,
                });
            },
        );
        if entries.is_empty() {
            return Err(ExploreError::EmptyMemory);
        }
        Ok(Self::from_entries(entries))
    }

    /// The memory an agent acquires over `plan`'s scenes of `world`, read
    /// through `noise`, under `mode`: for [`MemoryMode::FirstScene`] the
    /// memory of scene 0 ([`Memory::from_readings`]); for
    /// [`MemoryMode::Continuous`] that memory (its first `max_entries`
    /// entries), then, scene after scene until it holds `max_entries`, the
    /// positions whose salient reading matches no state held before the
    /// scene under `tolerance`, in position order. An error if scene 0 has
    /// no salient position.
    ///
    /// [`Algorithm::Literal`] tests "matches no state" entry by entry, as
    /// written; [`Algorithm::Fast`] asks the memory's classes (exact
    /// matching) or a [`Neighbours`] index (tolerant matching). Each scene is
    /// rendered and read once, in order, and only while the memory grows.
    pub fn learn(
        world: &World<D>,
        plan: &[Layout<D>],
        noise: &Noise,
        (tolerance, mode): (Tolerance, MemoryMode),
        algorithm: Algorithm,
    ) -> Result<Self, ExploreError> {
        let mut buffer = SceneBuffer::new(world);
        let scenes = plan.iter().map(|layout| buffer.render(layout).clone());
        let (sensor, saliency) = (world.sensor(), world.saliency());
        Self::acquire(
            sensor,
            saliency,
            noise,
            (tolerance, mode),
            algorithm,
            scenes,
        )
    }

    /// [`Memory::learn`] over `scenes`, the scenes in order (taken only
    /// while the memory grows), read by `sensor` through `noise`.
    pub fn acquire(
        sensor: &Sensor<D>,
        saliency: &Saliency,
        noise: &Noise,
        (tolerance, mode): (Tolerance, MemoryMode),
        algorithm: Algorithm,
        scenes: impl IntoIterator<Item = Grid<D>>,
    ) -> Result<Self, ExploreError> {
        let mut scenes = scenes.into_iter();
        let first = scenes.next().ok_or(ExploreError::EmptyMemory)?;
        let first = Self::from_readings(sensor, saliency, noise.scene(0), &first)?;
        let MemoryMode::Continuous { max_entries } = mode else {
            return Ok(first);
        };
        let mut memory = first;
        if memory.len() > max_entries {
            memory.entries.truncate(max_entries);
            memory = Self::from_entries(memory.entries);
        }
        let (mut scan, mut sensed) = (ScanBuffer::default(), Vec::new());
        let mut index: Option<Neighbours> = None;
        for scene in 1.. {
            let room = max_entries.saturating_sub(memory.len());
            if room == 0 {
                break;
            }
            let Some(grid) = scenes.next() else {
                break;
            };
            sensed.clear();
            let grid = &grid;
            noise
                .scene(scene)
                .scan(sensor, grid, saliency, &mut scan, |p, s| {
                    sensed.push((p, s));
                });
            let mut known = |state: State| match algorithm {
                Algorithm::Literal => {
                    let reading = sensor.cells(state);
                    memory
                        .entries
                        .iter()
                        .any(|e| tolerance.matches(&reading, &sensor.cells(e.state)))
                }
                Algorithm::Fast if tolerance.is_exact() => memory.class(state).is_some(),
                Algorithm::Fast => !index
                    .get_or_insert_with(|| Neighbours::new(&memory, sensor, tolerance))
                    .matches(&memory, state)
                    .is_empty(),
            };
            let fresh: Vec<Entry<D>> = sensed
                .iter()
                .filter(|&&(_, state)| !known(state))
                .take(room)
                .map(|&(position, state)| Entry {
                    motor: sensor.motor(position),
                    position,
                    state,
                    scene: scene as u32,
                })
                .collect();
            if !fresh.is_empty() {
                let mut entries = std::mem::take(&mut memory.entries);
                entries.extend(fresh);
                memory = Self::from_entries(entries);
                index = None;
            }
        }
        Ok(memory)
    }

    /// A memory of the given entries (they need not come from one scene).
    ///
    /// # Panics
    /// If two entries of one state were acquired in different scenes (a
    /// state is acquired once, with all its positions in that scene).
    pub fn from_entries(entries: Vec<Entry<D>>) -> Self {
        // Classes are at most the entries: 8 slots for each entry is room enough.
        let slots = (8 * entries.len()).next_power_of_two().max(64);
        let mut memory = Self {
            entries,
            classes: Vec::new(),
            members: Vec::new(),
            slots: vec![0; slots],
            shift: 64 - slots.trailing_zeros(),
        };
        let mut members: Vec<Vec<u32>> = Vec::new();
        for i in 0..memory.entries.len() {
            let entry = memory.entries[i];
            let class = match memory.probe(entry.state) {
                Ok(class) => class,
                Err(slot) => {
                    members.push(Vec::new());
                    memory.classes.push(Class {
                        state: entry.state,
                        first: 0,
                        end: 0,
                        acquired: entry.scene,
                    });
                    memory.slots[slot] = memory.classes.len() as u32;
                    memory.classes.len() - 1
                }
            };
            assert_eq!(
                memory.classes[class].acquired, entry.scene,
                "a state acquired in two scenes"
            );
            members[class].push(i as u32);
        }
        for (class, entries) in memory.classes.iter_mut().zip(&members) {
            class.first = memory.members.len() as u32;
            memory.members.extend_from_slice(entries);
            class.end = memory.members.len() as u32;
        }
        memory
    }

    /// The first slot of `state`: the top bits of a multiplicative hash of
    /// its two halves.
    #[inline]
    fn bucket(&self, state: State) -> usize {
        let folded = state.0 as u64 ^ (state.0 >> 64) as u64;
        (folded.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> self.shift) as usize
    }

    /// The class of `state` (`Ok`), or the free slot where it would go (`Err`).
    #[inline]
    fn probe(&self, state: State) -> Result<usize, usize> {
        let mut slot = self.bucket(state);
        loop {
            match self.slots[slot] {
                0 => return Err(slot),
                c if self.classes[c as usize - 1].state == state => return Ok(c as usize - 1),
                _ => slot = (slot + 1) & (self.slots.len() - 1),
            }
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the memory holds no entry.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The entries, in position order.
    pub fn entries(&self) -> &[Entry<D>] {
        &self.entries
    }

    /// The entries whose state is `state`, if any.
    #[inline]
    pub fn members(&self, state: State) -> Option<&[u32]> {
        self.class(state).map(|c| self.class_members(c))
    }

    /// The scene in which class `class` was acquired.
    #[inline]
    pub fn class_scene(&self, class: usize) -> usize {
        self.classes[class].acquired as usize
    }

    /// Whether every entry comes from the first scene (the paper's memory).
    pub fn is_first_scene(&self) -> bool {
        self.classes.iter().all(|c| c.acquired == 0)
    }

    /// The scene in which each entry was acquired, in entry order.
    pub fn acquisitions(&self) -> Vec<u32> {
        self.entries.iter().map(|e| e.scene).collect()
    }

    /// The class whose state is `state`, if any.
    #[inline]
    pub fn class(&self, state: State) -> Option<usize> {
        self.probe(state).ok()
    }

    /// Number of distinct states.
    pub fn classes(&self) -> usize {
        self.classes.len()
    }

    /// The entries of class `class` (classes are numbered `0..classes()`
    /// in the order of their first entry).
    #[inline]
    pub fn class_members(&self, class: usize) -> &[u32] {
        let Class { first, end, .. } = self.classes[class];
        &self.members[first as usize..end as usize]
    }

    /// The state of class `class`.
    pub fn class_state(&self, class: usize) -> State {
        self.classes[class].state
    }

    /// `Δm_ij = m_j − m_i`.
    pub fn transition(&self, i: usize, j: usize) -> Motor<D> {
        let (a, b) = (self.entries[i].motor, self.entries[j].motor);
        std::array::from_fn(|k| b[k] - a[k])
    }
}
