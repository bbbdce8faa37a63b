//! Per-scene validity of every memory transition, in two implementations that
//! give identical results.
//!
//! Transition `(i, j)` is valid in a scene iff there is a position `p` with
//! `S(p) = s_i` such that `p + Δm_ij` is a sensor position with `S(p + Δm_ij) = s_j`.
//! With sensor noise `S(p)` is the position's (noisy) reading in the scene;
//! only salient readings are processed; and with a [`Tolerance`],
//! `S(p) = s_i` means that the reading matches the state under it.
//!
//! - [`literal`] is the paper's active checking: at every position whose state
//!   equals some `s_i`, perform every `Δm_ij` and compare what is sensed with `s_j`.
//! - [`Matcher`] is the fast form: `(i, j)` is valid iff the offset sets
//!   `{p − m_i : S(p) = s_i}` and `{q − m_j : S(q) = s_j}` intersect. Each offset
//!   shared by several entries is a *clique* of valid transitions (a rigid object
//!   moved by `d` puts all its entries on offset `d`). Only salient readings are
//!   processed, so the fast form looks up salient positions only: exactly in
//!   the memory's classes ([`Memory::members`]), or, under a tolerance, through
//!   the multi-index [`Neighbours`].
//!
//! ```
//! use umwelt_explore::{Matcher, Memory, Tolerance, Validity, literal};
//! use umwelt_world::{Filter, Grid, Noise, Rational, Saliency, Scale, Sensor};
//! let filter = Filter::Paper1d.coefficients([3]).unwrap();
//! let saliency = Saliency::new(&filter, Rational::new(2, 5), Scale::MinMax, 10).unwrap();
//! let sensor = Sensor::new([10], [3], 10).unwrap();
//! let first = Grid::from_values([10], vec![1, 9, 1, 1, 1, 1, 8, 1, 1, 1]);
//! let memory = Memory::from_scene(&sensor, &saliency, &first).unwrap();
//! // The pattern moved right by 2: both entries are still 5 apart, on offset 2.
//! let moved = Grid::from_values([10], vec![1, 1, 1, 9, 1, 1, 1, 1, 8, 1]);
//! let mut fast = Validity::new(memory.len());
//! let (exact, none) = (Tolerance::EXACT, Noise::none());
//! Matcher::new(&memory, &sensor).validity(&memory, &sensor, &saliency, &moved, &mut fast);
//! assert_eq!(fast, literal(&memory, &sensor, &saliency, (none.scene(1), exact), &moved, 1));
//! assert!(fast.get(0, 1) && fast.get(1, 0));
//! // Both rows hold a valid transition; clearing costs nothing per row.
//! assert_eq!(fast.nonempty_rows().len(), 2);
//! fast.clear();
//! assert_eq!(fast, Validity::new(memory.len()));
//! ```

use multiversion::multiversion;
use umwelt_world::{
    Grid, Noise, Saliency, ScanBuffer, SceneNoise, Sensor, State, Turn, strides, volume,
};

use crate::{Memory, Neighbours, Tolerance};

/// The positions of the set bits of `word`, ascending (bit 0 is the least
/// significant).
///
/// ```
/// assert!(umwelt_explore::ones(0b1010_0001).eq([0, 5, 7]));
/// ```
pub fn ones(word: u64) -> impl Iterator<Item = usize> {
    let mut rest = word;
    std::iter::from_fn(move || {
        (rest != 0).then(|| {
            let bit = rest.trailing_zeros() as usize;
            rest &= rest - 1;
            bit
        })
    })
}

/// An `n × n` bit matrix: `get(i, j)` says whether transition `(i, j)` is valid.
///
/// It keeps the list of its non-empty rows, so that adding it to a
/// [`Tally`](crate::Tally) costs in proportion to the rows in use (a sim2
/// scene validates the transitions of about 110 of 327 entries), and
/// clearing it costs nothing per row: only listed rows hold bits, a row is
/// overwritten when it is first set after a clear, and the others read as
/// empty whatever their words still hold.
#[derive(Clone, Debug)]
pub struct Validity {
    n: usize,
    words: usize,
    /// Row `i` at `i · words`, meaningful only if row `i` is listed.
    bits: Vec<u64>,
    /// The non-empty rows, each once, in the order they were first set.
    rows: Vec<u32>,
    /// Bit `i` says whether row `i` is in `rows`.
    listed: Vec<u64>,
    /// A row of `words` zeros: what an unlisted row reads as.
    empty: Vec<u64>,
}

impl PartialEq for Validity {
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && (0..self.n).all(|i| self.row(i) == other.row(i))
    }
}

impl Eq for Validity {}

impl Validity {
    /// All transitions of an `n`-entry memory, none valid.
    pub fn new(n: usize) -> Self {
        let words = n.div_ceil(64);
        Self {
            n,
            words,
            bits: vec![0; n * words],
            // Room for every row: the list never grows.
            rows: Vec::with_capacity(n),
            listed: vec![0; words],
            empty: vec![0; words],
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the memory is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// 64-bit words per row.
    pub fn words(&self) -> usize {
        self.words
    }

    /// Marks every transition invalid.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.listed.fill(0);
    }

    /// Whether `(i, j)` is valid.
    pub fn get(&self, i: usize, j: usize) -> bool {
        self.row(i)[j / 64] >> (j % 64) & 1 == 1
    }

    /// Marks `(i, j)` valid.
    pub fn set(&mut self, i: usize, j: usize) {
        if self.touch(i) {
            self.row_mut(i).fill(0);
        }
        self.row_mut(i)[j / 64] |= 1 << (j % 64);
    }

    /// Marks valid `(i, j)` for every bit `j` of `bits` (a row's words, not all zero).
    #[inline]
    fn set_row(&mut self, i: usize, bits: &[u64]) {
        debug_assert!(bits.iter().any(|&b| b != 0));
        let first = self.touch(i);
        let row = self.row_mut(i);
        if first {
            row.copy_from_slice(bits);
        } else {
            for (word, &b) in row.iter_mut().zip(bits) {
                *word |= b;
            }
        }
    }

    /// Marks valid `(i, j)` for every `i` and `j` of `clique` (entries below
    /// `n`, not empty), with `scratch` as the clique's row of bits on the way
    /// (`⌈n/64⌉` words, all zero, and zero again on return).
    #[inline]
    pub fn add_square(&mut self, clique: &[u32], scratch: &mut [u64]) {
        for &i in clique {
            scratch[i as usize / 64] |= 1 << (i % 64);
        }
        for &i in clique {
            self.set_row(i as usize, scratch);
        }
        // Every set bit is a member's: clearing their words clears them all.
        for &i in clique {
            scratch[i as usize / 64] = 0;
        }
    }

    /// Whether row `i` is listed among the non-empty rows.
    #[inline]
    fn is_listed(&self, i: usize) -> bool {
        self.listed[i / 64] >> (i % 64) & 1 == 1
    }

    /// Row `i` as bits, entry `j` at bit `j % 64` of word `j / 64`.
    pub fn row(&self, i: usize) -> &[u64] {
        match self.is_listed(i) {
            true => self.listed_row(i),
            false => &self.empty,
        }
    }

    /// Row `i`, listed among the non-empty rows: [`Validity::row`] without
    /// the test.
    #[inline]
    pub(crate) fn listed_row(&self, i: usize) -> &[u64] {
        debug_assert!(self.is_listed(i));
        &self.bits[i * self.words..(i + 1) * self.words]
    }

    /// The rows with at least one valid transition, each once, in no
    /// particular order.
    pub fn nonempty_rows(&self) -> &[u32] {
        &self.rows
    }

    /// The rows with at least one valid transition, in ascending order, each
    /// with its bits (as [`Validity::row`] gives them, without its test).
    pub fn nonempty_rows_ascending(&self) -> impl Iterator<Item = (usize, &[u64])> + '_ {
        self.listed
            .iter()
            .enumerate()
            .flat_map(|(k, &word)| ones(word).map(move |b| 64 * k + b))
            .map(|i| (i, self.listed_row(i)))
    }

    #[inline]
    fn row_mut(&mut self, i: usize) -> &mut [u64] {
        &mut self.bits[i * self.words..(i + 1) * self.words]
    }

    /// Lists row `i` among the non-empty rows (before a bit of it is set);
    /// whether it was not listed yet (its words are then stale, to be
    /// overwritten).
    #[inline]
    fn touch(&mut self, i: usize) -> bool {
        let (word, bit) = (i / 64, 1 << (i % 64));
        let first = self.listed[word] & bit == 0;
        if first {
            self.listed[word] |= bit;
            self.rows.push(i as u32);
        }
        first
    }

    /// Marks valid every transition valid in `other` (of the same memory).
    pub fn union(&mut self, other: &Validity) {
        debug_assert_eq!(self.n, other.n);
        for &i in &other.rows {
            self.set_row(i as usize, other.listed_row(i as usize));
        }
    }

    /// Number of valid transitions.
    pub fn count(&self) -> usize {
        popcount(&self.rows, &self.bits, self.words)
    }
}

/// The set bits of the `words`-word rows `rows` of `bits`: compiled for
/// several instruction sets, so that a CPU with `popcnt` counts a word in one
/// instruction (the baseline x86-64 has none, and counts a word in a dozen).
#[multiversion(targets("x86_64+popcnt+avx2", "x86_64+popcnt"))]
fn popcount(rows: &[u32], bits: &[u64], words: usize) -> usize {
    let row = |i: u32| &bits[i as usize * words..(i as usize + 1) * words];
    rows.iter()
        .map(|&i| {
            row(i)
                .iter()
                .map(|w| w.count_ones() as usize)
                .sum::<usize>()
        })
        .sum()
}

/// The paper's active checking, literally: for every position `p` and every
/// entry `i` with `S(p) = s_i`, perform every `Δm_ij` and compare with `s_j`.
///
/// `S(p)` is what the sensor reads at `p` in scene `index` (`scene`, through
/// `noise`, one reading per position), only salient readings are processed
/// (the paper's "a sensory state is considered salient and processed by the
/// agent if …"), `S(p) = s_i` means that the reading matches the state under
/// `tolerance`, and only entries acquired by scene `index` take part (all of
/// them in the paper's memory). Without noise and tolerance this is the
/// paper's rule; a reading equal to a memory state is then salient by itself.
pub fn literal<const D: usize>(
    memory: &Memory<D>,
    sensor: &Sensor<D>,
    saliency: &Saliency,
    (noise, tolerance): (SceneNoise<'_>, Tolerance),
    scene: &Grid<D>,
    index: usize,
) -> Validity {
    let reading = (noise, tolerance);
    literal_turned(
        memory,
        sensor,
        saliency,
        reading,
        &[Turn::NONE],
        scene,
        index,
    )
}

/// [`literal`] under each of `turns`: `(i, j)` is valid if, for one turn
/// `R`, some position `p` senses `R s_i` and `p + R Δm_ij` senses `R s_j`
/// (the states turned as sensor grids; see
/// [`literal_rotating`](crate::literal_rotating)).
pub(crate) fn literal_turned<const D: usize>(
    memory: &Memory<D>,
    sensor: &Sensor<D>,
    saliency: &Saliency,
    (noise, tolerance): (SceneNoise<'_>, Tolerance),
    turns: &[Turn],
    scene: &Grid<D>,
    index: usize,
) -> Validity {
    let entries = memory.entries();
    let readings: Vec<Vec<u8>> = (0..sensor.len())
        .map(|p| sensor.cells(noise.reading(sensor, scene, p)))
        .collect();
    let salient: Vec<bool> = readings.iter().map(|r| saliency.is_salient(r)).collect();
    let known = |i: usize| entries[i].scene as usize <= index;
    let mut validity = Validity::new(entries.len());
    for &turn in turns {
        let states: Vec<Vec<u8>> = entries
            .iter()
            .map(|e| crate::rotation::turned_cells(sensor, e.state, turn))
            .collect();
        let senses = |p: usize, i: usize| {
            known(i) && salient[p] && tolerance.matches(&readings[p], &states[i])
        };
        for p in 0..sensor.len() {
            let m = sensor.motor(p);
            for i in 0..entries.len() {
                if !senses(p, i) {
                    continue;
                }
                for j in 0..entries.len() {
                    let dm = turn.vector(memory.transition(i, j));
                    let q = std::array::from_fn(|k| m[k] + dm[k]);
                    if sensor.index(q).is_some_and(|q| senses(q, j)) {
                        validity.set(i, j);
                    }
                }
            }
        }
    }
    validity
}

/// The fast validity of one scene: offset cliques, with reusable scratch space.
///
/// Offsets `p − m_i` are keyed in a dense table over every possible offset
/// (`Π (2 P_k − 1)` slots for `P_k` positions per axis: 9 025 slots, 72 KB, for
/// the paper's 2D world), stamped per scene so that it is never cleared.
#[derive(Clone, Debug)]
pub struct Matcher {
    /// Flat offset key of each sensor position.
    position_keys: Vec<usize>,
    /// Flat offset key of each entry's motor configuration.
    entry_keys: Vec<usize>,
    /// Added to `position_key − entry_key` to make it non-negative.
    shift: usize,
    cliques: Cliques,
    members: Vec<u64>,
    scan: ScanBuffer,
    /// The salient positions of the scene last sensed, with their readings.
    sensed: Vec<(u32, State)>,
    /// The tolerant index of the memory's classes (`None`: exact matching,
    /// through [`Memory::members`]).
    neighbours: Option<Neighbours>,
}

impl Matcher {
    /// Scratch space for `memory` under `sensor`, matching states exactly.
    pub fn new<const D: usize>(memory: &Memory<D>, sensor: &Sensor<D>) -> Self {
        Self::with_tolerance(memory, sensor, Tolerance::EXACT)
    }

    /// Scratch space for `memory` under `sensor`, matching readings to
    /// states under `tolerance`.
    pub fn with_tolerance<const D: usize>(
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        tolerance: Tolerance,
    ) -> Self {
        Self::spanning(memory, sensor, tolerance, sensor.motor_shape())
    }

    /// [`Matcher::with_tolerance`] for a memory whose motor configurations
    /// lie in `[0, E_k)` on each axis (`E` = `entries`; the sensor's motor
    /// shape for a memory of sensed positions, the turned motor shape for a
    /// turned memory): the offset table spans `P_k + E_k − 1` offsets per axis.
    pub(crate) fn spanning<const D: usize>(
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        tolerance: Tolerance,
        entries: [usize; D],
    ) -> Self {
        let positions = sensor.motor_shape();
        let span: [usize; D] = std::array::from_fn(|k| positions[k] + entries[k] - 1);
        let key_strides = strides(span);
        let key = |m: [i32; D]| -> usize { (0..D).map(|k| m[k] as usize * key_strides[k]).sum() };
        let shift = key(entries.map(|e| e as i32 - 1));
        Self {
            position_keys: (0..sensor.len()).map(|p| key(sensor.motor(p))).collect(),
            entry_keys: memory.entries().iter().map(|e| key(e.motor)).collect(),
            shift,
            cliques: Cliques {
                slots: vec![0; volume(span)],
                stamp: 0,
                cliques: Vec::new(),
                used: 0,
                last: (usize::MAX, 0),
            },
            members: vec![0; memory.len().div_ceil(64)],
            scan: ScanBuffer::default(),
            sensed: Vec::new(),
            neighbours: (!tolerance.is_exact()).then(|| Neighbours::new(memory, sensor, tolerance)),
        }
    }

    /// Writes the validity of every transition in `scene` (read without
    /// noise) into `out`: [`Matcher::sense`] then [`Matcher::check`].
    pub fn validity<const D: usize>(
        &mut self,
        memory: &Memory<D>,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        scene: &Grid<D>,
        out: &mut Validity,
    ) {
        self.sense(sensor, saliency, scene);
        self.check(memory, out);
    }

    /// Reads `scene` with the sensor, without noise: [`Matcher::sense_through`].
    pub fn sense<const D: usize>(
        &mut self,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        scene: &Grid<D>,
    ) {
        self.sense_through(sensor, saliency, Noise::none().scene(0), scene);
    }

    /// Reads `scene` with the sensor through `noise`: the position and
    /// reading of every position whose reading is salient, kept for
    /// [`Matcher::check`].
    pub fn sense_through<const D: usize>(
        &mut self,
        sensor: &Sensor<D>,
        saliency: &Saliency,
        noise: SceneNoise<'_>,
        scene: &Grid<D>,
    ) {
        let sensed = &mut self.sensed;
        sensed.clear();
        noise.scan(sensor, scene, saliency, &mut self.scan, |p, state| {
            sensed.push((p as u32, state));
        });
    }

    /// Writes into `out` the validity of every transition in the scene last
    /// read by [`Matcher::sense`], every entry of the memory known.
    pub fn check<const D: usize>(&mut self, memory: &Memory<D>, out: &mut Validity) {
        self.check_at(memory, usize::MAX, out);
    }

    /// [`Matcher::check`] for scene `scene`: only the entries acquired by
    /// then take part (all of them in the paper's memory).
    pub fn check_at<const D: usize>(
        &mut self,
        memory: &Memory<D>,
        scene: usize,
        out: &mut Validity,
    ) {
        let sensed = std::mem::take(&mut self.sensed);
        self.check_sensed(memory, &sensed, scene, out);
        self.sensed = sensed;
    }

    /// The salient positions of the scene last sensed, ascending, with their
    /// readings.
    pub fn sensed(&self) -> &[(u32, State)] {
        &self.sensed
    }

    /// The offset cliques of the scene last checked: for each offset `d`
    /// some entry was sensed at (`p − m_i = d` for a salient position `p`
    /// whose reading matches `s_i`), the entries sensed at `d`, in the order
    /// they were met, each once. The validity [`Matcher::check`] wrote is
    /// the union of their squares: `(i, j)` holds iff `i` and `j` share a
    /// clique.
    pub fn cliques(&self) -> impl Iterator<Item = &[u32]> + Clone + '_ {
        self.cliques.cliques[..self.cliques.used]
            .iter()
            .map(Vec::as_slice)
    }

    /// Writes into `out` the validity of every transition of `memory` (the
    /// memory this matcher was made for) given the salient positions and
    /// readings `sensed` of scene `scene` (the entries acquired by then).
    pub(crate) fn check_sensed<const D: usize>(
        &mut self,
        memory: &Memory<D>,
        sensed: &[(u32, State)],
        scene: usize,
        out: &mut Validity,
    ) {
        let Self {
            position_keys,
            entry_keys,
            shift,
            cliques,
            neighbours,
            ..
        } = self;
        cliques.start();
        let offset = |p: u32| position_keys[p as usize] + *shift;
        match neighbours {
            None => {
                for &(p, state) in sensed.iter() {
                    if let Some(class) = memory.class(state)
                        && memory.class_scene(class) <= scene
                    {
                        cliques.join(offset(p), entry_keys, memory.class_members(class));
                    }
                }
            }
            Some(index) => {
                for &(p, state) in sensed.iter() {
                    for &class in index.matches(memory, state) {
                        if memory.class_scene(class as usize) > scene {
                            continue;
                        }
                        let members = memory.class_members(class as usize);
                        cliques.join(offset(p), entry_keys, members);
                    }
                }
            }
        }
        out.clear();
        for clique in &self.cliques.cliques[..self.cliques.used] {
            out.add_square(clique, &mut self.members);
        }
    }
}

/// The offset cliques of one scene: a dense table over every offset, stamped
/// per scene so that it is never cleared.
#[derive(Clone, Debug)]
struct Cliques {
    /// Per offset: the scene stamp (high 32 bits) and the clique id (low 32 bits).
    slots: Vec<u64>,
    stamp: u64,
    cliques: Vec<Vec<u32>>,
    used: usize,
    /// The offset last joined and its clique: a scene's readings come in
    /// scan order, so an object's entries meet the same offset run after
    /// run, and these skip its slot.
    last: (usize, usize),
}

impl Cliques {
    /// Starts a scene: no clique.
    fn start(&mut self) {
        if self.stamp == u64::from(u32::MAX) {
            self.slots.fill(0);
            self.stamp = 0;
        }
        self.stamp += 1;
        self.used = 0;
        self.last = (usize::MAX, 0);
    }

    /// Entries `members`, sensed at the position of offset key `position`
    /// (shifted to be non-negative), join the cliques of their offsets
    /// `p − m_i`.
    #[inline(always)]
    fn join(&mut self, position: usize, entry_keys: &[usize], members: &[u32]) {
        for &i in members {
            let offset = position - entry_keys[i as usize];
            let clique = if offset == self.last.0 {
                self.last.1
            } else {
                let slot = &mut self.slots[offset];
                let clique = if *slot >> 32 == self.stamp {
                    *slot as u32 as usize
                } else {
                    *slot = self.stamp << 32 | self.used as u64;
                    if self.used == self.cliques.len() {
                        self.cliques.push(Vec::new());
                    }
                    self.cliques[self.used].clear();
                    self.used += 1;
                    self.used - 1
                };
                self.last = (offset, clique);
                clique
            };
            self.cliques[clique].push(i);
        }
    }
}
